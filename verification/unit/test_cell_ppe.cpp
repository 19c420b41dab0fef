// Unit bench of the PPE (models/cell/ppe.hpp): compute serialised per hardware thread, the two
// hardware threads sharing the core through the SMT slowdown, MMIO access to an SPE's mailboxes
// and signal registers, and MFC proxy commands through the 8-entry proxy queue.
#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "verification/support/fixed_latency_interconnect.hpp"
#include "models/cell/ppe.hpp"
#include "models/cell/spe.hpp"
#include "tlm/config.hpp"
#include "tlm/stats.hpp"

namespace {

using namespace tlm::literals;
using rtlm::Fidelity;
using rtlm::cell::AddressMap;
using rtlm::cell::EaRegion;
using rtlm::cell::Endpoint;
using rtlm::cell::Mfc;
using rtlm::cell::MfcFault;
using rtlm::cell::MfcOpcode;
using rtlm::cell::Ppe;
using rtlm::cell::Ramp;
using rtlm::cell::Spe;
using rtlm::cell::SpuCostTable;
using tlm::Co;
using tlm::Time;

constexpr std::uint64_t kMemBase = 0x1000'0000ULL;
constexpr std::uint32_t kMemSize = 64 * 1024;

using FakeInterconnect = rtlm::cell::testing::FixedLatencyInterconnect;

struct PpeBench {
  explicit PpeBench(Fidelity f, std::map<std::string, nlohmann::json> overrides = {}, Time bus = 100_ns)
      : ic(bus), mem(kMemSize) {
    for (auto& [k, v] : overrides) cfg.set(k, v, "test");
    for (std::uint32_t i = 0; i < kMemSize; ++i) mem[i] = static_cast<std::uint8_t>(i * 7 + 3);
    map.add(EaRegion{"xdr0", kMemBase, kMemSize, mem.data(), Endpoint{0, Ramp::MIC}, false});
    costs = SpuCostTable::declare(params);
    spe = std::make_unique<Spe>(ctx, "cell.spe0", 0, Spe::declare(params, "cell.spe"), Mfc::declare(params, "cell.mfc"),
                                costs, f, clock, ic, map, Endpoint{0, Ramp::SPE0});
    ppe = std::make_unique<Ppe>(ctx, "cell.ppe", Ppe::declare(params, "cell.ppe"), f, clock);
  }
  ~PpeBench() {
    ppe.reset();
    spe.reset();
  }
  std::uint64_t counter(const std::string& path) const {
    const auto* s = dynamic_cast<const tlm::Counter*>(stats.find(path));
    return s ? s->value() : ~0ULL;
  }

  tlm::Simulation sim;
  tlm::Config cfg;
  tlm::ParamRegistry params{cfg};
  tlm::StatGroup stats;
  rtlm::ModelContext ctx{sim, params, stats, nullptr, nullptr, {}};
  tlm::Clock clock{3'200'000'000ULL, "core"};
  FakeInterconnect ic;
  std::vector<std::uint8_t> mem;
  AddressMap map;
  SpuCostTable costs;
  std::unique_ptr<Spe> spe;
  std::unique_ptr<Ppe> ppe;
};

// ------------------------------------------------------------------ compute

TEST(PpeCompute, SoftwareThreadsOnOneHardwareThreadTakeTurns) {
  PpeBench b(Fidelity::At);
  std::vector<std::pair<std::string, Time>> done;
  for (const char* n : {"a", "b", "c"})
    b.ppe->spawn(n, 0, [&, n]() -> Co<void> {
      co_await b.ppe->compute(3200);  // 1 us at 3.2 GHz
      done.emplace_back(n, b.sim.now());
    });
  b.sim.run();
  ASSERT_EQ(done.size(), 3u);
  EXPECT_EQ(done[0], std::make_pair(std::string("a"), Time(1_us)));
  EXPECT_EQ(done[1], std::make_pair(std::string("b"), Time(2_us)));
  EXPECT_EQ(done[2], std::make_pair(std::string("c"), Time(3_us)));
  EXPECT_EQ(b.ppe->busy_time(0), 3_us);
  EXPECT_EQ(b.counter("cell.ppe.hw0.cycles"), 9600u);
}

TEST(PpeCompute, TwoHardwareThreadsShareTheCoreThroughTheSmtSlowdown) {
  PpeBench b(Fidelity::At, {{"cell.ppe.smt_slowdown", 1.5}});
  Time a_done, b_done, c_done;
  b.ppe->spawn("a", 0, [&]() -> Co<void> {
    co_await b.ppe->compute(3200);  // 1 us alone
    a_done = b.sim.now();
  });
  b.ppe->spawn("b", 1, [&]() -> Co<void> {
    co_await b.ppe->compute(9600);  // 3 us alone
    b_done = b.sim.now();
    co_await b.ppe->compute(3200);  // alone again: 1 us
    c_done = b.sim.now();
  });
  b.sim.run();
  // Both at 1/1.5 speed until a finishes at 1.5 us; b then has 2 us of solo work left.
  EXPECT_EQ(a_done, 1500_ns);
  EXPECT_EQ(b_done, 3500_ns);
  EXPECT_EQ(c_done, 4500_ns);
  EXPECT_EQ(b.counter("cell.ppe.smt_overlap"), 1'500'000u);  // ps
}

TEST(PpeCompute, ASlowdownOfOneMeansNoInterferenceAndTwoMeansNoGain) {
  for (double s : {1.0, 2.0}) {
    PpeBench b(Fidelity::At, {{"cell.ppe.smt_slowdown", s}});
    Time a_done, b_done;
    b.ppe->spawn("a", 0, [&]() -> Co<void> {
      co_await b.ppe->compute(3200);
      a_done = b.sim.now();
    });
    b.ppe->spawn("b", 1, [&]() -> Co<void> {
      co_await tlm::wait(500_ns);
      co_await b.ppe->compute(3200);
      b_done = b.sim.now();
    });
    b.sim.run();
    if (s == 1.0) {
      EXPECT_EQ(a_done, 1_us);
      EXPECT_EQ(b_done, 1500_ns);
    } else {
      // a: 0.5 us alone + 0.5 us of work at half speed -> 1.5 us; b: 0.5 us of work by then.
      EXPECT_EQ(a_done, 1500_ns);
      EXPECT_EQ(b_done, 2_us);
    }
  }
}

TEST(PpeCompute, OnlyProcessesSpawnedOnThePpeMayCompute) {
  PpeBench b(Fidelity::At);
  b.sim.spawn("stranger", [&]() -> Co<void> { co_await b.ppe->compute(10); });
  EXPECT_THROW(b.sim.run(), std::logic_error);
  EXPECT_THROW(b.ppe->spawn("x", 2, []() -> Co<void> { co_return; }), std::out_of_range);
}

TEST(PpeCompute, FunctionalTakesNoTime) {
  PpeBench b(Fidelity::Functional);
  std::uint32_t got = 0;
  b.ppe->spawn("t", 0, [&]() -> Co<void> {
    co_await b.ppe->compute(1'000'000);
    co_await b.ppe->write_in_mbox(*b.spe, 5);
    got = co_await b.ppe->read_out_mbox(*b.spe);
  });
  b.spe->start("fw", [&]() -> Co<void> { co_await b.spe->write_out_mbox(1 + co_await b.spe->read_in_mbox()); });
  b.sim.run();
  EXPECT_EQ(got, 6u);
  EXPECT_EQ(b.sim.now(), Time::zero());
  EXPECT_EQ(b.counter("cell.ppe.hw0.cycles"), 1'000'000u);
}

// ------------------------------------------------------------------ MMIO

TEST(PpeMmio, MailboxAccessesCostBusTimeAndBlockBothWays) {
  PpeBench b(Fidelity::At);  // load 100 ns, store 10 ns
  Spe& s = *b.spe;
  std::vector<Time> writes;
  Time read_done;
  std::uint32_t from_spu = 0;
  std::optional<std::uint32_t> early;
  b.ppe->spawn("t", 0, [&]() -> Co<void> {
    early = co_await b.ppe->try_read_out_mbox(s);  // empty: one status load
    for (std::uint32_t i = 0; i < 5; ++i) {        // the fifth waits for the SPU to read
      co_await b.ppe->write_in_mbox(s, 100 + i);
      writes.push_back(b.sim.now());
    }
    from_spu = co_await b.ppe->read_out_mbox(s);
    read_done = b.sim.now();
  });
  std::vector<std::uint32_t> got;
  b.spe->start("fw", [&]() -> Co<void> {
    co_await tlm::wait(2_us);
    for (int i = 0; i < 5; ++i) got.push_back(co_await s.read_in_mbox());
    co_await tlm::wait(1_us);
    co_await s.write_out_mbox(77);
  });
  b.sim.run();
  EXPECT_FALSE(early.has_value());
  ASSERT_EQ(writes.size(), 5u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(writes[i], 100_ns + 110_ns * (i + 1)) << i;
  EXPECT_EQ(writes[4], 2_us + 110_ns);  // status re-read and store once the SPU made space
  EXPECT_EQ(got, (std::vector<std::uint32_t>{100, 101, 102, 103, 104}));
  EXPECT_EQ(from_spu, 77u);
  EXPECT_EQ(read_done, 3110_ns + 200_ns);  // status + data load after the SPU writes at 3.11 us
  EXPECT_EQ(b.counter("cell.ppe.mmio.mailbox_retries"), 2u);
  EXPECT_GE(b.counter("cell.ppe.mmio.loads"), 9u);
}

TEST(PpeMmio, TryWriteReturnsFullAndSignalsAndInterruptMailboxWork) {
  PpeBench b(Fidelity::At);
  Spe& s = *b.spe;
  bool fifth = true;
  std::uint32_t intr = 0, sig = 0;
  Time sig_at;
  b.ppe->spawn("t", 1, [&]() -> Co<void> {
    for (std::uint32_t i = 0; i < 4; ++i) EXPECT_TRUE(co_await b.ppe->try_write_in_mbox(s, i));
    fifth = co_await b.ppe->try_write_in_mbox(s, 4);
    co_await b.ppe->write_signal(s, 1, 0xABCD);
    intr = co_await b.ppe->read_out_intr_mbox(s);
  });
  b.spe->start("fw", [&]() -> Co<void> {
    sig = co_await s.read_signal(1);
    sig_at = b.sim.now();
    co_await s.write_out_intr_mbox(42);
  });
  b.sim.run();
  EXPECT_FALSE(fifth);
  EXPECT_EQ(sig, 0xABCDu);
  EXPECT_EQ(sig_at, 110_ns * 4 + 100_ns + 10_ns);
  EXPECT_EQ(intr, 42u);
  EXPECT_EQ(s.in_mbox_count(), 4u);
}

TEST(PpeMmio, ProxyDmaMovesBytesThroughTheEightEntryProxyQueue) {
  PpeBench b(Fidelity::At, {}, 5_us);
  Spe& s = *b.spe;
  Time first_queued, ninth_queued, done;
  bool try_full = true;
  std::uint32_t status = 0;
  b.ppe->spawn("t", 0, [&]() -> Co<void> {
    for (std::uint32_t i = 0; i < 9; ++i) {
      co_await b.ppe->mfc_proxy(s, MfcOpcode::Get, 0x1000 * i, kMemBase + 0x1000 * i, 512, 2);
      if (i == 0) first_queued = b.sim.now();
      if (i == 7) try_full = co_await b.ppe->try_mfc_proxy(s, MfcOpcode::Get, 0x9000, kMemBase, 16, 2);
      if (i == 8) ninth_queued = b.sim.now();
    }
    status = co_await b.ppe->wait_proxy_tags(s, 1u << 2, true);
    done = b.sim.now();
    bool fault = false;
    try {
      co_await b.ppe->mfc_proxy(s, MfcOpcode::Get, 0x100, kMemBase + 8, 16, 2);
    } catch (const MfcFault& e) {
      fault = e.rule() == rtlm::cell::MfcRule::QuadwordAlignment;
    }
    EXPECT_TRUE(fault);
  });
  b.sim.run();
  EXPECT_EQ(first_queued, 150_ns);  // five stores and the command-status load
  EXPECT_FALSE(try_full);
  EXPECT_GE(ninth_queued, 5_us);  // waited for the first command to complete
  EXPECT_EQ(status, 1u << 2);
  EXPECT_GT(done, ninth_queued);
  for (std::uint32_t i = 0; i < 9; ++i)
    EXPECT_EQ(std::memcmp(s.ls().data() + 0x1000 * i, b.mem.data() + 0x1000 * i, 512), 0) << i;
  EXPECT_EQ(b.counter("cell.ppe.mmio.proxy_retries"), 1u);
  EXPECT_EQ(b.counter("cell.spe0.mfc.commands.proxy"), 9u);
}

TEST(PpeParams, ParametersAreDeclaredWithUnitsAndSources) {
  PpeBench b(Fidelity::At, {{"cell.ppe.mmio_load_latency", "250 ns"}});
  EXPECT_EQ(b.ppe->params().mmio_load_latency, 250_ns);
  for (const char* p : {"cell.ppe.smt_slowdown", "cell.ppe.mmio_load_latency", "cell.ppe.mmio_store_cost"}) {
    const auto* info = b.params.find(p);
    ASSERT_NE(info, nullptr) << p;
    EXPECT_NE(info->description.find("assumed"), std::string::npos) << info->description;
  }
}

}  // namespace
