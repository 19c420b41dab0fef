// Unit bench of the SPE (models/cell/spe.hpp): the local-store allocator and its overflow fault,
// direct local-store access, the mailboxes blocking both ways, the signal-notification registers,
// the decrementer, the SPU cost table (defaults from the published latencies, overrides through
// parameters, firmware-defined entries), temporal decoupling at lt, and determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "verification/support/fixed_latency_interconnect.hpp"
#include "models/cell/spe.hpp"
#include "models/cell/spu_costs.hpp"
#include "tlm/config.hpp"
#include "tlm/stats.hpp"

namespace {

using namespace tlm::literals;
using rtlm::Fidelity;
using rtlm::cell::AddressMap;
using rtlm::cell::EaRegion;
using rtlm::cell::Endpoint;
using rtlm::cell::LocalStoreOverflow;
using rtlm::cell::LsKind;
using rtlm::cell::Mfc;
using rtlm::cell::Ramp;
using rtlm::cell::Spe;
using rtlm::cell::SpuCostTable;
using rtlm::cell::SpuOp;
using tlm::Co;
using tlm::Time;

constexpr std::uint64_t kMemBase = 0x1000'0000ULL;
constexpr std::uint32_t kMemSize = 64 * 1024;

using FakeInterconnect = rtlm::cell::testing::FixedLatencyInterconnect;

struct SpeBench {
  explicit SpeBench(Fidelity f, std::map<std::string, nlohmann::json> overrides = {})
      : mem(kMemSize, 0xEE) {
    for (auto& [k, v] : overrides) cfg.set(k, v, "test");
    costs = SpuCostTable::declare(params);
    spe = std::make_unique<Spe>(ctx, "cell.spe0", 0, Spe::declare(params, "cell.spe"), Mfc::declare(params, "cell.mfc"),
                                costs, f, clock, ic, map, Endpoint{0, Ramp::SPE0});
    map.add(EaRegion{"xdr0", kMemBase, kMemSize, mem.data(), Endpoint{0, Ramp::MIC}, false});
  }
  ~SpeBench() { spe.reset(); }

  std::uint64_t counter(const std::string& path) const {
    const auto* s = dynamic_cast<const tlm::Counter*>(stats.find(path));
    return s ? s->value() : ~0ULL;
  }
  double scalar(const std::string& path) const {
    const auto* s = dynamic_cast<const tlm::Scalar*>(stats.find(path));
    return s ? s->value() : -1.0;
  }
  // Time of `cycles` SPU cycles at 3.2 GHz.
  Time cyc(std::uint64_t cycles) const { return clock.cycles(cycles); }

  tlm::Simulation sim;
  tlm::Config cfg;
  tlm::ParamRegistry params{cfg};
  tlm::StatGroup stats;
  rtlm::ModelContext ctx{sim, params, stats, nullptr, nullptr, {}};
  tlm::Clock clock{3'200'000'000ULL, "core"};
  FakeInterconnect ic{100_ns};
  std::vector<std::uint8_t> mem;
  AddressMap map;
  SpuCostTable costs;
  std::unique_ptr<Spe> spe;
};

// ------------------------------------------------------------------ local store

TEST(SpeLocalStore, TheTreRayKernelLayoutFitsAndIsReportedByKind) {
  SpeBench b(Fidelity::Functional);
  Spe& s = *b.spe;
  const std::uint32_t code = s.alloc("ray_kernel.text", 30 * 1024, LsKind::Code, 128);
  const std::uint32_t heights = s.alloc("heights", 2 * 64 * 1024, LsKind::Buffer, 128);
  const std::uint32_t accum = s.alloc("accum", 212 * 1024 - 2 * 64 * 1024, LsKind::Buffer, 16);
  const std::uint32_t stack = s.alloc("stack", 5 * 1024, LsKind::Stack, 16);
  EXPECT_EQ(code, 0u);
  EXPECT_EQ(heights % 128, 0u);
  EXPECT_GE(heights, 30u * 1024);
  EXPECT_GE(accum, heights + 2 * 64 * 1024);
  EXPECT_EQ(stack, 256u * 1024 - 5 * 1024);  // stack at the top, growing down
  const auto u = s.ls_usage();
  EXPECT_EQ(u.code, 30u * 1024);
  EXPECT_EQ(u.buffer, 212u * 1024);
  EXPECT_EQ(u.stack, 5u * 1024);
  EXPECT_EQ(u.free(), 9u * 1024);
  EXPECT_EQ(b.scalar("cell.spe0.ls.code_bytes"), 30.0 * 1024);
  EXPECT_EQ(b.scalar("cell.spe0.ls.buffer_bytes"), 212.0 * 1024);
  EXPECT_EQ(b.scalar("cell.spe0.ls.stack_bytes"), 5.0 * 1024);
  EXPECT_EQ(b.scalar("cell.spe0.ls.free_bytes"), 9.0 * 1024);
  EXPECT_EQ(b.counter("cell.spe0.ls.allocations"), 4u);
  const std::string r = s.ls_report();
  for (const char* name : {"ray_kernel.text", "heights", "accum", "stack", "code 30720", "buffer 217088",
                           "stack 5120", "9216 free"})
    EXPECT_NE(r.find(name), std::string::npos) << name << "\n" << r;
}

TEST(SpeLocalStore, AskingForMoreThanFitsRaisesTheOverflowNamingRequestAndUse) {
  SpeBench b(Fidelity::Functional);
  Spe& s = *b.spe;
  s.alloc("ray_kernel.text", 30 * 1024, LsKind::Code, 128);
  s.alloc("buffers", 212 * 1024, LsKind::Buffer, 128);
  s.alloc("stack", 5 * 1024, LsKind::Stack, 16);
  try {
    s.alloc("extra", 16384, LsKind::Buffer, 16);
    FAIL() << "no overflow";
  } catch (const LocalStoreOverflow& e) {
    const std::string msg = e.what();
    for (const char* part : {"cell.spe0", "local-store overflow", "'extra'", "16384 bytes", "buffer, align 16",
                             "30720 code", "217088 buffer", "5120 stack", "252928 of 262144 bytes", "9216 free"})
      EXPECT_NE(msg.find(part), std::string::npos) << part << " in: " << msg;
    EXPECT_EQ(e.info().request, "extra");
    EXPECT_EQ(e.info().bytes, 16384u);
    EXPECT_EQ(e.info().code, 30720u);
  }
  // Nothing was reserved by the failed request: what fits still fits.
  EXPECT_NO_THROW(s.alloc("small", 8 * 1024, LsKind::Buffer, 16));
  EXPECT_THROW(s.alloc("stack2", 2 * 1024, LsKind::Stack, 16), LocalStoreOverflow);
  EXPECT_THROW(s.alloc("bad-align", 16, LsKind::Buffer, 24), std::invalid_argument);
  // 9 KB were free; 8 KB of them are now used.
  EXPECT_EQ(s.ls_usage().free(), 1024u);
}

TEST(SpeLocalStore, TheLocalStoreSizeIsAParameter) {
  SpeBench b(Fidelity::Functional, {{"cell.spe.ls_size", 512 * 1024}});
  EXPECT_EQ(b.spe->ls().size(), 512u * 1024);
  EXPECT_NO_THROW(b.spe->alloc("big", 400 * 1024, LsKind::Buffer));
  const auto* p = b.params.find("cell.spe.ls_size");
  ASSERT_NE(p, nullptr);
  EXPECT_NE(p->description.find("256"), std::string::npos);
}

TEST(SpeLocalStore, DirectAccessAndDmaSeeTheSameBytes) {
  SpeBench b(Fidelity::At);
  Spe& s = *b.spe;
  const std::uint32_t buf = s.alloc("vec", 64 * sizeof(float), LsKind::Buffer, 128);
  float* v = s.ls_ptr<float>(buf, 64);
  for (int i = 0; i < 64; ++i) v[i] = 0.5f * static_cast<float>(i);
  s.start("fw", [&]() -> Co<void> {
    co_await s.mfc().put(buf, kMemBase + 0x400, 256, 1);
    co_await s.mfc().wait_tags(2, true);
    std::memset(v, 0, 256);
    co_await s.mfc().get(buf, kMemBase + 0x400, 256, 1);
    co_await s.mfc().wait_tags(2, true);
  });
  b.sim.run();
  float back[64];
  std::memcpy(back, b.mem.data() + 0x400, 256);
  for (int i = 0; i < 64; ++i) {
    EXPECT_EQ(back[i], 0.5f * static_cast<float>(i));
    EXPECT_EQ(v[i], 0.5f * static_cast<float>(i));
  }
  EXPECT_THROW(s.ls_ptr<float>(256 * 1024 - 8, 4), std::out_of_range);
}

// ------------------------------------------------------------------ mailboxes

TEST(SpeMailbox, TheSpuWaitsOnAnEmptyInboundMailbox) {
  for (Fidelity f : {Fidelity::Functional, Fidelity::Lt, Fidelity::At}) {
    SCOPED_TRACE(rtlm::to_string(f));
    SpeBench b(f);
    Spe& s = *b.spe;
    std::vector<std::pair<std::uint32_t, Time>> got;
    s.start("fw", [&]() -> Co<void> {
      for (int i = 0; i < 3; ++i) {
        const std::uint32_t v = co_await s.read_in_mbox();
        got.emplace_back(v, b.sim.now());
      }
    });
    b.sim.spawn("ppe", [&]() -> Co<void> {
      co_await tlm::wait(100_ns);
      EXPECT_TRUE(s.in_mbox().try_write(7));
      co_await tlm::wait(100_ns);
      EXPECT_TRUE(s.in_mbox().try_write(8));
      EXPECT_TRUE(s.in_mbox().try_write(9));
    });
    b.sim.run();
    ASSERT_EQ(got.size(), 3u);
    EXPECT_EQ(got[0], std::make_pair(7u, Time(100_ns)));
    EXPECT_EQ(got[1], std::make_pair(8u, Time(200_ns)));
    EXPECT_EQ(got[2], std::make_pair(9u, Time(200_ns)));
    EXPECT_EQ(b.counter("cell.spe0.in_mbox.reader_stalls"), 2u);
  }
}

TEST(SpeMailbox, AWriterWaitsOnAFullInboundMailboxOfFourEntries) {
  SpeBench b(Fidelity::At);
  Spe& s = *b.spe;
  Time fifth_written;
  std::vector<std::uint32_t> got;
  bool fifth_try = true;
  b.sim.spawn("ppe", [&]() -> Co<void> {
    for (std::uint32_t i = 0; i < 4; ++i) EXPECT_TRUE(s.in_mbox().try_write(i));
    EXPECT_EQ(s.in_mbox_count(), 4u);
    fifth_try = s.in_mbox().try_write(4);  // "returns full"
    co_await s.in_mbox().write(4);         // "blocks"
    fifth_written = b.sim.now();
  });
  s.start("fw", [&]() -> Co<void> {
    co_await tlm::wait(1_us);
    for (int i = 0; i < 5; ++i) got.push_back(co_await s.read_in_mbox());
  });
  b.sim.run();
  EXPECT_FALSE(fifth_try);
  EXPECT_EQ(fifth_written, 1_us);
  EXPECT_EQ(got, (std::vector<std::uint32_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(b.counter("cell.spe0.in_mbox.writer_stalls"), 1u);
  EXPECT_EQ(s.in_mbox().capacity(), 4u);
}

TEST(SpeMailbox, TheSpuWaitsOnAFullOutboundAndInterruptMailbox) {
  SpeBench b(Fidelity::At);
  Spe& s = *b.spe;
  Time second_out, second_intr;
  std::vector<std::uint32_t> out, intr;
  s.start("fw", [&]() -> Co<void> {
    co_await s.write_out_mbox(1);
    co_await s.write_out_mbox(2);  // one entry: waits for the PPE
    second_out = b.sim.now();
    co_await s.write_out_intr_mbox(10);
    co_await s.write_out_intr_mbox(11);
    second_intr = b.sim.now();
  });
  b.sim.spawn("ppe", [&]() -> Co<void> {
    co_await tlm::wait(500_ns);
    out.push_back(*s.out_mbox().try_read());
    co_await tlm::wait(500_ns);
    out.push_back(*s.out_mbox().try_read());
    EXPECT_FALSE(s.out_mbox().try_read().has_value());
    co_await tlm::wait(500_ns);
    intr.push_back(co_await s.out_intr_mbox().read());
    intr.push_back(co_await s.out_intr_mbox().read());
  });
  b.sim.run();
  EXPECT_EQ(second_out, 500_ns);
  EXPECT_EQ(second_intr, 1500_ns);
  EXPECT_EQ(out, (std::vector<std::uint32_t>{1, 2}));
  EXPECT_EQ(intr, (std::vector<std::uint32_t>{10, 11}));
  EXPECT_EQ(b.counter("cell.spe0.out_mbox.writer_stalls"), 1u);
  EXPECT_EQ(b.counter("cell.spe0.out_intr_mbox.writer_stalls"), 1u);
}

TEST(SpeMailbox, AnSpuWaitingForeverIsReportedAsADeadlock) {
  SpeBench b(Fidelity::At);
  b.spe->start("fw", [&]() -> Co<void> { (void)co_await b.spe->read_in_mbox(); });
  try {
    b.sim.run();
    FAIL() << "no deadlock";
  } catch (const tlm::DeadlockError& e) {
    EXPECT_NE(std::string(e.what()).find("cell.spe0.in_mbox.data"), std::string::npos) << e.what();
  }
}

// ------------------------------------------------------------------ signals, decrementer

TEST(SpeSignals, OverwriteAndOrModesAndBlockingReads) {
  SpeBench b(Fidelity::At, {{"cell.spe.sig2_mode", "or"}});
  Spe& s = *b.spe;
  std::uint32_t v1 = 0, v2 = 0;
  Time t1;
  s.start("fw", [&]() -> Co<void> {
    v1 = co_await s.read_signal(1);  // blocks until the first write
    t1 = b.sim.now();
    co_await tlm::wait(1_us);
    v2 = co_await s.read_signal(2);
    EXPECT_FALSE(s.signal(2).pending());  // reading clears
  });
  b.sim.spawn("ppe", [&]() -> Co<void> {
    co_await tlm::wait(200_ns);
    s.signal(1).write(0x1);
    s.signal(1).write(0x4);  // overwrite: 0x4 (same time, before the SPU runs)
    s.signal(2).write(0x1);
    s.signal(2).write(0x4);  // or: 0x5
  });
  b.sim.run();
  EXPECT_EQ(v1, 0x4u);
  EXPECT_EQ(v2, 0x5u);
  EXPECT_EQ(t1, 200_ns);
  EXPECT_EQ(s.signal(1).mode(), rtlm::cell::SignalNotification::Mode::Overwrite);
  EXPECT_EQ(s.signal(2).mode(), rtlm::cell::SignalNotification::Mode::Or);
  EXPECT_THROW(s.signal(3), std::out_of_range);
}

TEST(SpeDecrementer, CountsDownAtTheTimebaseAndSignalsExpiry) {
  SpeBench b(Fidelity::At, {{"cell.spe.timebase_hz", 1'000'000}});  // one tick per microsecond
  Spe& s = *b.spe;
  std::uint32_t at30 = 0, at200 = 0;
  Time expired;
  s.start("fw", [&]() -> Co<void> {
    s.write_decrementer(100);
    co_await tlm::wait(30'500_ns);
    at30 = s.read_decrementer();
    co_await s.wait_decrementer();
    expired = b.sim.now();
    co_await tlm::wait(100_us);
    at200 = s.read_decrementer();
  });
  b.sim.run();
  EXPECT_EQ(at30, 70u);
  EXPECT_EQ(expired, 101_us);  // passes 0 -> 0xFFFFFFFF on the 101st tick
  EXPECT_EQ(at200, 0xFFFF'FFFFu - 100u);  // 100 - 201 ticks, modulo 2^32
}

// ------------------------------------------------------------------ SPU cost table

TEST(SpuCosts, DefaultsAreThePublishedLatenciesWithTheirSources) {
  SpeBench b(Fidelity::At);
  const SpuCostTable& t = b.costs;
  EXPECT_EQ(t.latency_cycles(SpuOp::LoadStore), 6.0);
  EXPECT_EQ(t.latency_cycles(SpuOp::SpFloat), 6.0);
  EXPECT_EQ(t.latency_cycles(SpuOp::DpFloat), 13.0);
  EXPECT_EQ(t.latency_cycles(SpuOp::FixedSimple), 2.0);
  EXPECT_EQ(t.latency_cycles(SpuOp::Shuffle), 4.0);
  EXPECT_EQ(t.latency_cycles(SpuOp::BranchMiss), 18.0);
  EXPECT_DOUBLE_EQ(t.throughput_cycles(SpuOp::Instruction), 0.75);  // the TRE's CPI
  EXPECT_DOUBLE_EQ(t.throughput_cycles(SpuOp::DpFloat), 7.0);
  EXPECT_DOUBLE_EQ(t.throughput_cycles(SpuOp::BranchMiss), 18.0);
  for (const char* n : {"ls", "sp_float", "dp_float", "fixed", "shuffle", "branch_miss"}) {
    const auto* p = b.params.find(fmt::format("cell.spu.cost.{}.latency", n));
    ASSERT_NE(p, nullptr) << n;
    EXPECT_EQ(p->unit, "cycles");
    EXPECT_NE(p->description.find("CBE SDK 3.0"), std::string::npos) << p->description;
    EXPECT_NE(p->description.find("published"), std::string::npos) << p->description;
  }
  EXPECT_NE(b.params.find("cell.spu.cost.dual_issue")->description.find("CPI 0.70-0.80"), std::string::npos);
  EXPECT_EQ(t.find("sp_float"), SpuOp::SpFloat);
  try {
    t.find("nope");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sp_float"), std::string::npos) << e.what();
  }
}

TEST(SpuCosts, ComputeChargesThroughputAndComputeDependentChargesLatency) {
  SpeBench b(Fidelity::At);
  Spe& s = *b.spe;
  std::vector<Time> t;
  s.start("fw", [&]() -> Co<void> {
    co_await s.compute(SpuOp::SpFloat, 3000);  // 3000 / (4/3) = 2250 cycles
    t.push_back(b.sim.now());
    co_await s.compute_dependent(SpuOp::SpFloat, 100);  // 600
    t.push_back(b.sim.now());
    co_await s.compute(SpuOp::DpFloat, 10);  // 70, no pairing
    t.push_back(b.sim.now());
    co_await s.compute(SpuOp::BranchMiss, 2);  // 36
    t.push_back(b.sim.now());
    for (int i = 0; i < 4; ++i) co_await s.compute(SpuOp::Instruction, 1);  // 0.75 each: 3 in total
    t.push_back(b.sim.now());
    co_await s.compute_cycles(1000);
    t.push_back(b.sim.now());
  });
  b.sim.run();
  ASSERT_EQ(t.size(), 6u);
  EXPECT_EQ(t[0], b.cyc(2250));
  EXPECT_EQ(t[1], b.cyc(2250) + b.cyc(600));
  EXPECT_EQ(t[2], t[1] + b.cyc(70));
  EXPECT_EQ(t[3], t[2] + b.cyc(36));
  EXPECT_EQ(t[4], t[3] + b.cyc(3));
  EXPECT_EQ(t[5], t[4] + b.cyc(1000));
  EXPECT_EQ(s.cycles(), 2250u + 600 + 70 + 36 + 3 + 1000);
  EXPECT_EQ(b.counter("cell.spe0.spu.ops.sp_float"), 3100u);
  EXPECT_EQ(b.counter("cell.spe0.spu.ops.instr"), 4u);
}

TEST(SpuCosts, TheTableIsOverriddenByParametersAndExtendedByFirmware) {
  SpeBench b(Fidelity::At, {{"cell.spu.cost.sp_float.issue", 2.0},
                            {"cell.spu.cost.dual_issue", 1.0},
                            {"cell.spu.cost.exposed_latency", 0.5},
                            {"cell.spu.cost.ray_step.cycles", 50.0}});
  // issue 2 + 0.5 * (6 - 2) = 4 cycles, no pairing gain.
  EXPECT_DOUBLE_EQ(b.costs.throughput_cycles(SpuOp::SpFloat), 4.0);
  const SpuOp step = b.costs.add(b.params, "ray_step", 42.0, "one height-field step of the TRE kernel");
  EXPECT_DOUBLE_EQ(b.costs.throughput_cycles(step), 50.0);  // the parameter wins over 42
  EXPECT_EQ(b.costs.add("ray_step", 1.0, "again"), step);
  EXPECT_EQ(b.costs.find("ray_step"), step);
  ASSERT_NE(b.params.find("cell.spu.cost.ray_step.cycles"), nullptr);
  Spe& s = *b.spe;
  Time t0, t1;
  s.start("fw", [&]() -> Co<void> {
    co_await s.compute(SpuOp::SpFloat, 100);
    t0 = b.sim.now();
    co_await s.compute(step, 10);
    t1 = b.sim.now();
  });
  b.sim.run();
  EXPECT_EQ(t0, b.cyc(400));
  EXPECT_EQ(t1, t0 + b.cyc(500));
  EXPECT_EQ(b.counter("cell.spe0.spu.ops.ray_step"), 10u);

  // The table's parameter form loads back into the same table.
  tlm::Config cfg;
  cfg.load_json_text(b.costs.to_params_json().dump(), "fitted.json");
  tlm::ParamRegistry reg(cfg);
  SpuCostTable again = SpuCostTable::declare(reg);
  again.add(reg, "ray_step", 1.0, "x");
  for (std::size_t i = 0; i < b.costs.size(); ++i)
    EXPECT_EQ(again.throughput_units(static_cast<SpuOp>(i)), b.costs.throughput_units(static_cast<SpuOp>(i))) << i;
  EXPECT_TRUE(reg.unused_keys(cfg).empty());
}

TEST(SpuCosts, FunctionalChargesCyclesButNoTime) {
  SpeBench b(Fidelity::Functional);
  Spe& s = *b.spe;
  s.start("fw", [&]() -> Co<void> { co_await s.compute(SpuOp::SpFloat, 1'000'000); });
  b.sim.run();
  EXPECT_EQ(b.sim.now(), Time::zero());
  EXPECT_EQ(s.cycles(), 750'000u);
}

TEST(SpuCosts, LtRunsAheadByAQuantumAndEndsWhereAtEnds) {
  auto program = [](SpeBench& b, std::vector<Time>& kernel_now, std::vector<Time>& dma_at) {
    Spe& s = *b.spe;
    s.start("fw", [&]() -> Co<void> {
      for (int i = 0; i < 10; ++i) {
        co_await s.compute(SpuOp::SpFloat, 400);  // 300 cycles = 93.75 ns
        kernel_now.push_back(b.sim.now());
      }
      co_await s.mfc().get(0, kMemBase, 128, 0);  // issued at the SPU's time
      co_await s.mfc().wait_tags(1, true);
      co_await s.sync();
      dma_at.push_back(b.sim.now());
    });
    b.sim.run();
  };
  std::vector<Time> lt_now, lt_end, at_now, at_end;
  {
    SpeBench b(Fidelity::Lt, {{"cell.spe.quantum", "500 ns"}});
    program(b, lt_now, lt_end);
    ASSERT_EQ(b.ic.lt_calls.size(), 1u);
    // issue at 937.5 ns + 10-cycle issue cost, then 16 setup cycles
    EXPECT_EQ(b.ic.lt_calls[0], b.cyc(3000) + b.cyc(10) + b.cyc(16));
  }
  {
    SpeBench b(Fidelity::At);
    program(b, at_now, at_end);
  }
  // lt: the kernel's time lags behind the SPU's between quantum boundaries.
  EXPECT_EQ(lt_now[0], Time::zero());
  EXPECT_LT(lt_now[4], at_now[4]);
  for (std::size_t i = 0; i < at_now.size(); ++i) EXPECT_EQ(at_now[i], Time::ns(0) + (93'750_ps) * (i + 1));
  // Both end at the same time: compute, issue, setup, the bus latency.
  EXPECT_EQ(lt_end, at_end);
}

// ------------------------------------------------------------------ determinism

TEST(SpeDeterminism, TwoIdenticalRunsGiveIdenticalStats) {
  std::vector<std::string> dumps;
  for (int run = 0; run < 2; ++run) {
    SpeBench b(Fidelity::At);
    Spe& s = *b.spe;
    const std::uint32_t buf = s.alloc("buf", 4096, LsKind::Buffer, 128);
    s.start("fw", [&]() -> Co<void> {
      for (std::uint32_t i = 0; i < 8; ++i) {
        const std::uint32_t cmd = co_await s.read_in_mbox();
        co_await s.mfc().get(buf, kMemBase + 4096 * (cmd % 8), 4096, i % 2);
        co_await s.compute(SpuOp::SpFloat, 1000 + 10 * cmd);
        co_await s.mfc().wait_tags(3, true);
        co_await s.write_out_mbox(cmd * 2);
      }
    });
    b.sim.spawn("ppe", [&]() -> Co<void> {
      for (std::uint32_t i = 0; i < 8; ++i) {
        co_await s.in_mbox().write(i * 3);
        EXPECT_EQ(co_await s.out_mbox().read(), i * 6);
      }
    });
    b.sim.run();
    dumps.push_back(b.stats.to_json().dump(1) + b.sim.now().str());
  }
  EXPECT_EQ(dumps[0], dumps[1]);
}

}  // namespace
