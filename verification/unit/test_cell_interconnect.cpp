// Tests of the composed Cell interconnect (EIB + MIC/XDR per chip, BIF between chips) behind
// the MFC seam: the idle latency of a 128-byte get from memory as the exact sum of its
// documented parts, streaming bandwidths against the published figures (25.6 GB/s point to
// point and XDR, ~200 GB/s aggregate and 204.8 GB/s peak on the EIB), a worst-case segment
// pattern, `lt` against `at`, the 2.4 GHz part, cross-chip transfers over the BIF,
// determinism and traces. Each bandwidth test prints what it measured (docs/cell-interconnect.md
// quotes these lines).
#include "models/cell/cell_interconnect.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "models/cell/facts.hpp"
#include "tlm/config.hpp"

namespace {

using rtlm::Fidelity;
using rtlm::cell::BusTransfer;
using rtlm::cell::CellInterconnect;
using rtlm::cell::CellInterconnectConfig;
using rtlm::cell::Endpoint;
using rtlm::cell::Ramp;
using rtlm::cell::spe_ramp;
using tlm::Time;
using Settings = std::map<std::string, std::string>;

constexpr std::uint64_t k3200 = 3'200'000'000ULL;
constexpr std::uint64_t k2400 = 2'400'000'000ULL;

struct Machine {
  tlm::Simulation sim;
  tlm::Config cfg;
  tlm::ParamRegistry reg{cfg};
  tlm::StatGroup stats;
  std::unique_ptr<tlm::trace::VcdWriter> vcd;
  std::unique_ptr<tlm::trace::PerfettoWriter> perfetto;
  std::unique_ptr<rtlm::ModelContext> ctx;
  std::unique_ptr<CellInterconnect> ic;

  explicit Machine(Fidelity f = Fidelity::At, std::uint64_t hz = k3200, int chips = 1,
                   const Settings& set = {}, const std::string& trace_base = "") {
    for (const auto& [k, v] : set) cfg.set_override(k + "=" + v);
    if (!trace_base.empty()) {
      vcd = std::make_unique<tlm::trace::VcdWriter>(trace_base + ".vcd");
      perfetto = std::make_unique<tlm::trace::PerfettoWriter>(trace_base + ".json");
    }
    ctx = std::make_unique<rtlm::ModelContext>(
        rtlm::ModelContext{sim, reg, stats, vcd.get(), perfetto.get(), {}});
    ic = std::make_unique<CellInterconnect>(*ctx, "cell", CellInterconnectConfig{hz, chips, f});
  }
  ~Machine() {
    ic.reset();
    if (vcd) vcd->close();
    if (perfetto) perfetto->close();
  }
  // Runs one transfer alone and returns its latency.
  Time one(const BusTransfer& t) {
    auto lat = std::make_shared<Time>();
    sim.spawn("one", [this, t, lat]() -> tlm::Co<void> {
      const Time t0 = sim.now();
      co_await ic->transfer(t);
      *lat = sim.now() - t0;
    });
    sim.run();
    return *lat;
  }
  std::uint64_t counter(const std::string& k) const {
    const auto* c = dynamic_cast<const tlm::Counter*>(stats.find(k));
    return c ? c->value() : ~0ULL;
  }
};

Endpoint mic(int chip = 0) {
  return {chip, Ramp::MIC};
}
Endpoint spe(int i, int chip = 0) {
  return {chip, spe_ramp(i)};
}

struct Stream {
  Endpoint src, dst;
};

// Each stream moves `bytes_per_stream` in `size`-byte transfers with `outstanding` in flight
// (one process each); memory addresses advance by `stride` (default: `size`, sequential) from
// a base per stream 16 MiB apart, plus `stagger` bytes per stream (default one XDR bank:
// 2 channels x 128 B; 0 = every stream starts on the same bank). Returns the aggregate
// bandwidth in GB/s, from time 0 to the last completion.
double run_streams(Machine& m, const std::vector<Stream>& streams, int outstanding,
                   std::uint64_t bytes_per_stream, std::uint32_t size = 128,
                   std::uint64_t stride = 0, std::uint64_t stagger = 256) {
  auto last = std::make_shared<Time>();
  for (std::size_t s = 0; s < streams.size(); ++s) {
    auto next = std::make_shared<std::uint64_t>(0);
    const std::uint64_t base = (static_cast<std::uint64_t>(s) << 24) + stagger * s;
    const std::uint64_t step = stride ? stride : size;
    for (int w = 0; w < outstanding; ++w)
      m.sim.spawn(
          "s" + std::to_string(s) + "w" + std::to_string(w),
          [&m, st = streams[s], next, last, base, step, bytes_per_stream, size]() -> tlm::Co<void> {
            while (*next < bytes_per_stream) {
              BusTransfer t{st.src, st.dst, size, base + *next / size * step, 0};
              *next += size;
              co_await m.ic->transfer(t);
              *last = std::max(*last, m.sim.now());
            }
          });
  }
  m.sim.run();
  return static_cast<double>(bytes_per_stream * streams.size()) / last->to_seconds() / 1e9;
}

// One result line; `ref` says what to compare with ("published 25.6", "bound 102.4").
void report(const char* what, const char* fidelity, double gbps, const char* ref) {
  std::printf("[measured] %-48s %-3s %8.2f GB/s   (%s)\n", what, fidelity, gbps, ref);
}

// The logical ring SPE1 -> SPE5 -> SPE6 -> SPE2 -> SPE0 -> SPE4 -> SPE7 -> SPE3 -> SPE1: each
// SPE sends to its successor. Laid out zig-zag over the physical ring so that four hops run
// clockwise and four counter-clockwise, none sharing a segment with another of its direction.
std::vector<Stream> ring_pattern(int chip = 0) {
  const int order[] = {1, 5, 6, 2, 0, 4, 7, 3};
  std::vector<Stream> s;
  for (int i = 0; i < 8; ++i) s.push_back({spe(order[i], chip), spe(order[(i + 1) % 8], chip)});
  return s;
}
// The physical order SPE1 -> SPE3 -> SPE5 -> SPE7 -> SPE6 -> SPE4 -> SPE2 -> SPE0 -> SPE1:
// every hop clockwise, so only the two clockwise rings (six slots) carry it.
std::vector<Stream> clockwise_cycle() {
  const int order[] = {1, 3, 5, 7, 6, 4, 2, 0};
  std::vector<Stream> s;
  for (int i = 0; i < 8; ++i) s.push_back({spe(order[i]), spe(order[(i + 1) % 8])});
  return s;
}
// Six SPE pairs whose routes all cross the segment between SPE7 and IOIF1 (three each way):
// two rings per direction means at most two of each direction can move at once.
std::vector<Stream> one_segment_pattern() {
  return {{spe(3), spe(6)}, {spe(5), spe(4)}, {spe(7), spe(2)},
          {spe(6), spe(3)}, {spe(4), spe(5)}, {spe(2), spe(7)}};
}
std::vector<Stream> eight_from_memory() {
  std::vector<Stream> s;
  for (int i = 0; i < 8; ++i) s.push_back({mic(), spe(i)});
  return s;
}

// ---------------------------------------------------------------------------------------

TEST(CellInterconnect, DeclaresItsParametersUnderThePrefix) {
  Machine m(Fidelity::At, k3200, 2);
  for (const char* k :
       {"cell.eib.arbiter", "cell.eib.ring_start_interval", "cell.eib.command_interval",
        "cell.eib.command_latency", "cell.xdr.clock", "cell.xdr.access_latency",
        "cell.xdr.interleave", "cell.xdr.bank_busy", "cell.bif.bandwidth", "cell.bif.latency"})
    EXPECT_TRUE(m.reg.contains(k)) << k;
  for (const auto& p : m.reg.params()) EXPECT_FALSE(p.description.empty()) << p.name;
  Machine one;
  EXPECT_FALSE(one.reg.contains("cell.bif.latency"));  // no BIF on a single chip
}

TEST(CellInterconnect, IdleGetFromMemoryIsTheSumOfItsParts) {
  Machine m;
  const auto& ep = m.ic->eib_params();
  const auto& xp = m.ic->xdr_params();
  const BusTransfer get{mic(), spe(0), 128, 0, 0};
  const Time lat = m.one(get);
  // command phase + XDR (access + 128 B at 32 B per XDR clock) + data (arbitration + hops + 8
  // beats)
  const auto& bus = m.ic->eib(0).bus();
  const Time command = bus.start(static_cast<std::uint64_t>(ep.command_latency));
  const Time xdr = m.ic->xdr(0).clock().cycle_start(
      m.ic->xdr(0).access_cycles() + 128 / static_cast<std::uint64_t>(xp.bytes_per_clock));
  const std::uint64_t hops =
      static_cast<std::uint64_t>(rtlm::cell::shortest_route(Ramp::MIC, Ramp::SPE0).hops);
  const Time data = bus.start(static_cast<std::uint64_t>(ep.data_latency) + hops + 8);
  EXPECT_EQ(lat, command + xdr + data);
  // With the defaults: 12.5 ns + 50 ns + 6.875 ns.
  EXPECT_EQ(command, Time::ps(12500));
  EXPECT_EQ(xdr, Time::ns(50));
  EXPECT_EQ(data, Time::ps(6875));
  EXPECT_EQ(lat, Time::ps(69375));
  EXPECT_EQ(lat, m.ic->idle_latency(get, Time::zero()));
  // Published: a single cache-line DMA under 100 ns, the MFC's issue (< 4 ns) included.
  EXPECT_LT(lat.to_ns() + rtlm::cell::facts::kDmaIssueNsBound,
            rtlm::cell::facts::kDmaSingleCacheLineNsBound);
  std::printf(
      "[measured] idle 128 B get MIC->SPE0 at 3.2 GHz: %.3f ns (published < 100 ns incl. < 4 ns "
      "issue)\n",
      lat.to_ns());
}

TEST(CellInterconnect, IdleLatencyEqualsAtForEveryKindOfTransfer) {
  const std::vector<BusTransfer> kinds = {
      {mic(), spe(0), 128, 0, 0},   {mic(), spe(3), 128, 4096, 0},
      {spe(5), mic(), 128, 128, 0}, {spe(1), spe(3), 128, 0, 0},
      {spe(2), spe(7), 16, 0, 0},   {{0, Ramp::PPE}, {0, Ramp::IOIF0}, 64, 0, 0},
      {mic(), spe(4), 128, 64, 0},  {mic(), mic(), 128, 0, 0},
      {spe(6), spe(6), 128, 0, 0}};
  for (const auto& t : kinds) {
    Machine m;
    // Start off a bus edge to check the alignment too.
    const Time lat = [&] {
      auto out = std::make_shared<Time>();
      m.sim.spawn("x", [&m, t, out]() -> tlm::Co<void> {
        co_await tlm::wait(Time::ps(100));
        co_await m.ic->transfer(t);
        *out = m.sim.now() - Time::ps(100);
      });
      m.sim.run();
      return *out;
    }();
    EXPECT_EQ(lat, m.ic->idle_latency(t, Time::ps(100)))
        << to_string(t.src.ramp) << "->" << to_string(t.dst.ramp);
  }
}

TEST(CellInterconnect, LtEqualsAtExactlyForOneIdleTransfer) {
  const std::vector<BusTransfer> kinds = {
      {mic(), spe(0), 128, 0, 0},  {spe(5), mic(), 128, 128, 0},
      {spe(1), spe(3), 128, 0, 0}, {spe(2), spe(7), 16, 0, 0},
      {mic(), spe(4), 64, 64, 0},  {{0, Ramp::PPE}, {0, Ramp::IOIF1}, 128, 0, 0}};
  for (const auto& t : kinds) {
    Machine at(Fidelity::At), lt(Fidelity::Lt);
    EXPECT_EQ(at.one(t), lt.one(t)) << to_string(t.src.ramp) << "->" << to_string(t.dst.ramp);
    Machine lt2(Fidelity::Lt);
    EXPECT_EQ(lt2.ic->lt_delay(t, Time::ns(3)), at.ic->idle_latency(t, Time::ns(3)));
  }
  // Across the BIF too.
  const BusTransfer far{mic(1), spe(0, 0), 128, 0, 0};
  Machine at(Fidelity::At, k3200, 2), lt(Fidelity::Lt, k3200, 2);
  EXPECT_EQ(at.one(far), lt.one(far));
}

TEST(CellInterconnect, FunctionalTakesNoTime) {
  Machine m(Fidelity::Functional);
  EXPECT_EQ(m.one({mic(), spe(0), 128, 0, 0}), Time::zero());
  EXPECT_EQ(m.ic->lt_delay({mic(), spe(0), 128, 0, 0}, Time::zero()), Time::zero());
}

TEST(CellInterconnect, OneSpeStreamingFromMemoryApproachesButNeverExceeds25_6GBps) {
  Machine m;
  const double gbps = run_streams(m, {{mic(), spe(0)}}, 16, 1 << 20);
  report("1 SPE get from memory, 16 x 128 B in flight", "at", gbps,
         "published 25.6 point to point");
  EXPECT_LE(gbps, 25.6);
  EXPECT_GE(gbps, 25.0);
  // Too few in flight to cover the latency: far below.
  Machine few;
  const double g2 = run_streams(few, {{mic(), spe(0)}}, 2, 1 << 16);
  report("1 SPE get from memory, 2 x 128 B in flight", "at", g2,
         "latency-bound: 2 x 128 B / 69.375 ns = 3.69");
  EXPECT_NEAR(g2, 2 * 128 / 69.375, 0.2);
}

TEST(CellInterconnect, EightSpesFromMemorySaturateAtTheXdrBandwidth) {
  // 16 x 128 B in flight per SPE, as a full MFC queue keeps.
  Machine m;
  const double gbps = run_streams(m, eight_from_memory(), 16, 1 << 18);
  report("8 SPEs get from memory, 16 x 128 B in flight each", "at", gbps, "published XDR 25.6");
  EXPECT_LE(gbps, 25.6);
  EXPECT_GE(gbps, 25.0);
  // With 4 in flight each the reordering MIC still finds ready banks and saturates.
  Machine few;
  const double g4 = run_streams(few, eight_from_memory(), 4, 1 << 17);
  report("8 SPEs get from memory, 4 x 128 B in flight each", "at", g4, "published XDR 25.6");
  EXPECT_LE(g4, 25.6);
  EXPECT_GE(g4, 25.0);
  // A first-come-first-served MIC (reorder_window 1) does not hide the bank conflicts
  // (40 ns bank_busy) of so few requests.
  Machine fifo(Fidelity::At, k3200, 1, {{"cell.xdr.reorder_window", "1"}});
  const double g4f = run_streams(fifo, eight_from_memory(), 4, 1 << 17);
  report("8 SPEs get from memory, 4 in flight, FIFO MIC", "at", g4f, "bank conflicts not hidden");
  EXPECT_LT(g4f, 0.8 * g4);
  EXPECT_GT(fifo.counter("cell.chip0.xdr.channel0.bank_conflicts"), 1000u);
  // Both channels carried half.
  EXPECT_EQ(m.counter("cell.chip0.xdr.channel0.read_bytes"), 1u << 20);
  EXPECT_EQ(m.counter("cell.chip0.xdr.channel1.read_bytes"), 1u << 20);
  const auto* h = dynamic_cast<const tlm::Histogram*>(m.stats.find("cell.chip0.xdr.queue_depth"));
  ASSERT_NE(h, nullptr);
  EXPECT_GT(h->max(), 4.0);  // requests queue in the MIC
}

TEST(CellInterconnect, AStrideOntoOneBankIsBankBound) {
  // Stride 2048 B = 2 channels x 8 banks x 128 B: every get lands on channel 0, bank 0, so
  // the stream gets one 128 B line per bank_busy (40 ns): 3.2 GB/s, however many in flight.
  Machine m;
  const double gbps = run_streams(m, {{mic(), spe(0)}}, 16, 1 << 16, 128, 2048);
  report("1 SPE get, stride 2048 B (one bank), x16", "at", gbps, "bound 128 B / 40 ns = 3.2");
  EXPECT_LE(gbps, 3.2);
  EXPECT_GE(gbps, 3.1);
  EXPECT_EQ(m.counter("cell.chip0.xdr.channel1.requests"), 0u);
  EXPECT_GT(m.counter("cell.chip0.xdr.channel0.bank_conflicts"), 500u);
}

TEST(CellInterconnect, RingPatternReachesNearThePublished200GBps) {
  Machine other(Fidelity::At, k3200, 1, {{"cell.eib.arbiter", "oldest-first"}});
  const double g_oldest = run_streams(other, ring_pattern(), 8, 1 << 18);
  report("8 SPEs ring pattern, arbiter oldest-first", "at", g_oldest, "published ~200, peak 204.8");
  EXPECT_LE(g_oldest, 204.8);
  EXPECT_GE(g_oldest, 180.0);
  Machine m;
  const double gbps = run_streams(m, ring_pattern(), 8, 1 << 18);
  report("8 SPEs ring pattern, arbiter shortest-path", "at", gbps, "published ~200, peak 204.8");
  EXPECT_LE(gbps, 204.8);  // the published peak
  EXPECT_GE(gbps, 190.0);  // "almost 200 GB/s with collective patterns"
  // Under this load the command bus is the busiest resource (published note, ainsworth).
  const auto* busy =
      dynamic_cast<const tlm::Formula*>(m.stats.find("cell.chip0.eib.command.busy_fraction"));
  ASSERT_NE(busy, nullptr);
  EXPECT_GE(busy->value(), 0.93);
  std::printf("[measured] command bus busy fraction in the ring pattern: %.3f\n", busy->value());
}

TEST(CellInterconnect, AllClockwiseCycleIsLimitedByTwoRings) {
  Machine m;
  const double gbps = run_streams(m, clockwise_cycle(), 8, 1 << 17);
  report("8 SPEs physical-order cycle (all clockwise)", "at", gbps, "bound 6/8 x 204.8 = 153.6");
  // Six ring slots in one direction, each transfer holding its ring for hops + 8 cycles.
  EXPECT_LE(gbps, 6.0 / 8.0 * 204.8 + 0.01);
  EXPECT_GE(gbps, 100.0);
}

TEST(CellInterconnect, AllTransfersCrossingOneSegmentIsMuchLower) {
  Machine ring, worst;
  const double good = run_streams(ring, ring_pattern(), 8, 1 << 17);
  const double bad = run_streams(worst, one_segment_pattern(), 8, 1 << 17);
  report("6 SPEs all crossing segment SPE7-IOIF1", "at", bad, "bound 4 x 25.6 = 102.4");
  // At most two transfers per direction over the segment: 4 x 25.6 GB/s.
  EXPECT_LE(bad, 4 * 25.6);
  EXPECT_LT(bad, 0.55 * good);
}

// lt against at on each streaming benchmark: the bound stated in docs/cell-interconnect.md.
TEST(CellInterconnect, LtAgreesWithAtOnStreamingWithinTheStatedBound) {
  struct Case {
    const char* name;
    std::vector<Stream> streams;
    int outstanding;
    std::uint64_t bytes;
  };
  const std::vector<Case> cases = {
      {"1 SPE from memory x16", {{mic(), spe(0)}}, 16, 1 << 19},
      {"1 SPE from memory x4", {{mic(), spe(0)}}, 4, 1 << 17},
      {"8 SPEs from memory x16", eight_from_memory(), 16, 1 << 17},
      {"8 SPEs to memory x4",
       {{spe(0), mic()},
        {spe(1), mic()},
        {spe(2), mic()},
        {spe(3), mic()},
        {spe(4), mic()},
        {spe(5), mic()},
        {spe(6), mic()},
        {spe(7), mic()}},
       4,
       1 << 17},
      {"ring pattern x8", ring_pattern(), 8, 1 << 17},
      {"one-segment pattern x8", one_segment_pattern(), 8, 1 << 17},
      {"SPE1->SPE3 x8", {{spe(1), spe(3)}}, 8, 1 << 17},
  };
  for (const auto& c : cases) {
    Machine at(Fidelity::At), lt(Fidelity::Lt);
    const double a = run_streams(at, c.streams, c.outstanding, c.bytes);
    const double l = run_streams(lt, c.streams, c.outstanding, c.bytes);
    const double err = (l - a) / a;
    std::printf("[measured] lt vs at  %-28s at %8.2f  lt %8.2f GB/s  error %+6.1f%%\n", c.name, a,
                l, 100 * err);
    EXPECT_LE(std::abs(err), 0.10) << c.name;
  }
  // lt has no banks: where bank conflicts bind (a first-come-first-served MIC and few
  // requests in flight), it is optimistic.
  const Settings fifo{{"cell.xdr.reorder_window", "1"}};
  Machine at(Fidelity::At, k3200, 1, fifo), lt(Fidelity::Lt, k3200, 1, fifo);
  const double a = run_streams(at, eight_from_memory(), 4, 1 << 17);
  const double l = run_streams(lt, eight_from_memory(), 4, 1 << 17);
  std::printf(
      "[measured] lt vs at  %-28s at %8.2f  lt %8.2f GB/s  error %+6.1f%% (bank-bound: not in the "
      "bound)\n",
      "8 SPEs from memory x4, FIFO MIC", a, l, 100 * (l - a) / a);
  EXPECT_GT(l, a);
  EXPECT_LE(l, 25.6);
}

TEST(CellInterconnect, LtNeverExceedsACapacityWhenCallersAreOutOfTimeOrder) {
  // What eight MFCs do at lt: each computes its whole queue at once, so the interconnect sees
  // SPE 0's sixteen 16 KB gets (each starting when the MFC has issued the one before's 128
  // pieces, 80 ns apart), then SPE 1's from time 0 again, and so on. Whatever the order, no
  // resource may give more than it has: here the XDR's 25.6 GB/s.
  Machine m(Fidelity::Lt);
  Time last;
  for (int s = 0; s < 8; ++s)
    for (int k = 0; k < 16; ++k) {
      const Time start = Time::ns(80) * static_cast<std::uint64_t>(k);
      const BusTransfer t{mic(), spe(s), 16384,
                          (static_cast<std::uint64_t>(s) << 20) + 16384 * static_cast<std::uint64_t>(k), 0};
      last = std::max(last, start + m.ic->lt_delay(t, start));
    }
  const double gbps = 8.0 * 16 * 16384 / last.to_seconds() / 1e9;
  report("lt, 8 x 16 x 16 KB gets called out of time order", "lt", gbps, "XDR 25.6");
  EXPECT_LE(gbps, 25.6);
  EXPECT_GE(gbps, 25.0);
  // The same through the EIB between SPEs: the ring pattern against the 204.8 GB/s peak.
  Machine r(Fidelity::Lt);
  last = Time::zero();
  const auto ring = ring_pattern();
  for (const auto& st : ring)
    for (int k = 0; k < 16; ++k) {
      const Time start = Time::ns(80) * static_cast<std::uint64_t>(k);
      last = std::max(last, start + r.ic->lt_delay({st.src, st.dst, 16384, 0, 0}, start));
    }
  const double ring_gbps = 8.0 * 16 * 16384 / last.to_seconds() / 1e9;
  report("lt, ring pattern called out of time order", "lt", ring_gbps, "peak 204.8");
  EXPECT_LE(ring_gbps, 204.8);
  EXPECT_GE(ring_gbps, 190.0);
}

TEST(CellInterconnect, LtChargesPipelinedPiecesByTheBottleneckShare) {
  // A 256-byte get: its two pieces take the two XDR channels in parallel, then the MIC's ramp
  // sends them one after the other (5 ns each at 3.2 GHz): at and lt agree exactly, alone and
  // for every size up to 16 KB.
  for (std::uint32_t bytes : {256u, 512u, 1024u, 2048u, 4096u, 16384u}) {
    const BusTransfer t{mic(), spe(0), bytes, 0, 0};
    Machine at(Fidelity::At), lt(Fidelity::Lt);
    const Time a = at.one(t);
    const Time l = lt.one(t);
    EXPECT_NEAR(l.to_ns(), a.to_ns(), 0.01 * a.to_ns()) << bytes << " bytes";
    EXPECT_NEAR(a.to_ns(), 69.375 + (bytes - 128) / 25.6, 1.0) << bytes << " bytes";
  }
}

TEST(CellInterconnect, WholeCommandsAtLtPipelineLikeTheirPieces) {
  // One 16 KB get as one lt transfer vs 128 pieces at at.
  const BusTransfer big{mic(), spe(0), 16384, 0, 0};
  Machine at(Fidelity::At), lt(Fidelity::Lt);
  const Time a = at.one(big);
  const Time l = lt.one(big);
  std::printf("[measured] one 16 KB get: at %.1f ns, lt %.1f ns\n", a.to_ns(), l.to_ns());
  // Latency of the first piece plus 16 KB at 25.6 GB/s, roughly.
  EXPECT_NEAR(a.to_ns(), 69.375 + (16384 - 128) / 25.6, 20.0);
  EXPECT_NEAR(l.to_ns(), a.to_ns(), 0.05 * a.to_ns());
}

TEST(CellInterconnect, At2400MHzTheEibScalesButTheXdrDoesNot) {
  Machine fast(Fidelity::At, k3200), slow(Fidelity::At, k2400);
  // SPE to SPE is EIB only: exactly 4/3 slower (to the femtosecond rounding of 2.4 GHz edges).
  const BusTransfer s2s{spe(1), spe(3), 128, 0, 0};
  const Time f = fast.one(s2s), s = slow.one(s2s);
  EXPECT_EQ(f, fast.ic->eib(0).bus().start(20 + 2 + 1 + 8));
  EXPECT_EQ(s, slow.ic->eib(0).bus().start(20 + 2 + 1 + 8));
  EXPECT_NEAR(s.to_ns() / f.to_ns(), 4.0 / 3.0, 1e-6);
  // A get at 2.4 GHz: command 20 bus cycles (16.667 ns), the XDR from its next edge (17.5 ns)
  // for 50 ns, then the EIB from the next bus edge (81 cycles): 81 + 2 + 1 + 8 = 92 cycles.
  Machine getm(Fidelity::At, k2400);
  const Time get24 = getm.one({mic(), spe(0), 128, 0, 0});
  EXPECT_EQ(get24, getm.ic->eib(0).bus().start(92));
  EXPECT_EQ(get24, getm.ic->idle_latency({mic(), spe(0), 128, 0, 0}, Time::zero()));
  std::printf("[measured] idle 128 B get MIC->SPE0 at 2.4 GHz: %.3f ns\n", get24.to_ns());
  // The XDR part of a get is the same time at both clocks.
  for (Machine* m : {&fast, &slow}) {
    const Time x0 = m->ic->eib(0).idle_command_done(Time::zero());
    const Time x1 = m->ic->xdr(0).idle_done(x0, false, 0, 128);
    const Time aligned = m->ic->xdr(0).clock().cycle_start(m->ic->xdr(0).clock().cycle_at(x1) - 20);
    EXPECT_EQ(x1 - aligned, Time::ns(50));
  }
  // Bandwidths: the EIB ring pattern scales by 2.4/3.2; memory streaming to one SPE is now
  // limited by the MIC and SPE ramps (16 B per 1.2 GHz bus cycle = 19.2 GB/s), not the XDR.
  Machine r32(Fidelity::At, k3200), r24(Fidelity::At, k2400), m24(Fidelity::At, k2400);
  const double g32 = run_streams(r32, ring_pattern(), 8, 1 << 17);
  const double g24 = run_streams(r24, ring_pattern(), 8, 1 << 17);
  const double mem24 = run_streams(m24, eight_from_memory(), 16, 1 << 17);
  report("8 SPEs ring pattern at 2.4 GHz", "at", g24, "peak 204.8 x 2.4/3.2 = 153.6");
  report("8 SPEs get from memory x16 at 2.4 GHz", "at", mem24,
         "XDR 25.6, MIC ramp 19.2 at 2.4 GHz");
  EXPECT_NEAR(g24 / g32, 0.75, 0.02);
  EXPECT_LE(g24, 153.6);
  EXPECT_LE(mem24, 19.2);
  EXPECT_GE(mem24, 18.7);
  // The XDR clock is untouched by the core clock.
  EXPECT_EQ(fast.ic->xdr(0).clock().hz(), slow.ic->xdr(0).clock().hz());
}

TEST(CellInterconnect, CrossChipTransfersPayTheBif) {
  Machine m(Fidelity::At, k3200, 2), mn(Fidelity::At, k3200, 2);
  const BusTransfer near{mic(0), spe(0, 0), 128, 0, 0};
  const BusTransfer far{mic(1), spe(0, 0), 128, 0, 0};
  const Time tn = mn.one(near);
  const Time tf = m.one(far);
  // Far: command on chip 0, BIF command latency, command on chip 1, chip 1's XDR, its EIB
  // MIC -> IOIF0, the BIF (128 B at its bandwidth + latency), chip 0's EIB IOIF0 -> SPE0.
  const auto& bus = m.ic->eib(0).bus();
  const auto& bp = m.ic->bif_params();
  const Time cmd = bus.start(20);
  Time x = cmd + bp.latency;
  x = m.ic->eib(1).idle_command_done(x);
  x = m.ic->xdr(1).idle_done(x, false, 0, 128);
  x = m.ic->eib(1).idle_data_done(x, Ramp::MIC, Ramp::IOIF0, 128);
  x = x + m.ic->bif()->transfer_time(128) + bp.latency;
  x = m.ic->eib(0).idle_data_done(x, Ramp::IOIF0, Ramp::SPE0, 128);
  EXPECT_EQ(tf, x);
  EXPECT_EQ(tf, m.ic->idle_latency(far, Time::zero()));
  EXPECT_GE(tf - tn, bp.latency * 2);
  std::printf(
      "[measured] idle 128 B get: local %.3f ns, from the other chip %.3f ns (%.0f core cycles)\n",
      tn.to_ns(), tf.to_ns(), tf.to_ns() * 3.2);
  EXPECT_EQ(m.counter("cell.bif.chip1_to_chip0.bytes"), 128u);
  EXPECT_EQ(m.counter("cell.bif.chip0_to_chip1.bytes"), 0u);
  EXPECT_EQ(m.counter("cell.bif.chip0_to_chip1.commands"), 1u);
  EXPECT_EQ(m.counter("cell.interconnect.cross_chip"), 1u);
  // Streaming across: bounded by the BIF (25.6 GB/s) and the IOIF0 ramps.
  Machine s(Fidelity::At, k3200, 2);
  const double gbps = run_streams(
      s, {{mic(1), spe(0, 0)}, {mic(1), spe(1, 0)}, {mic(1), spe(2, 0)}, {mic(1), spe(3, 0)}}, 16,
      1 << 17);
  report("4 SPEs on chip 0 get from chip 1's memory x16", "at", gbps, "BIF 25.6 (assumed)");
  EXPECT_LE(gbps, 25.6);
  EXPECT_GE(gbps, 24.0);
  // A transfer naming a chip the machine does not have is an error.
  Machine one;
  one.sim.spawn("bad", [&one]() -> tlm::Co<void> {
    co_await one.ic->transfer({mic(1), spe(0), 128, 0, 0});
  });
  EXPECT_THROW(one.sim.run(), tlm::SimulationError);
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void mixed_workload(Machine& m) {
  std::vector<Stream> s = ring_pattern();
  for (int i = 0; i < 4; ++i) s.push_back({mic(), spe(i)});
  s.push_back({spe(6), mic()});
  run_streams(m, s, 4, 1 << 14);
}

TEST(CellInterconnect, TwoIdenticalRunsGiveIdenticalStatisticsAndTraces) {
  const std::string a = ::testing::TempDir() + "cell_ic_det_a",
                    b = ::testing::TempDir() + "cell_ic_det_b";
  std::string ja, jb;
  {
    Machine m1(Fidelity::At, k3200, 1, {}, a);
    mixed_workload(m1);
    ja = m1.stats.to_json().dump();
  }
  {
    Machine m2(Fidelity::At, k3200, 1, {}, b);
    mixed_workload(m2);
    jb = m2.stats.to_json().dump();
  }
  EXPECT_EQ(ja, jb);
  EXPECT_EQ(slurp(a + ".vcd"), slurp(b + ".vcd"));
  EXPECT_EQ(slurp(a + ".json"), slurp(b + ".json"));
  EXPECT_GT(slurp(a + ".vcd").size(), 1000u);
  for (const auto& base : {a, b}) {
    std::remove((base + ".vcd").c_str());
    std::remove((base + ".json").c_str());
  }
  Machine l1(Fidelity::Lt), l2(Fidelity::Lt);
  mixed_workload(l1);
  mixed_workload(l2);
  EXPECT_EQ(l1.stats.to_json().dump(), l2.stats.to_json().dump());
}

TEST(CellInterconnect, CycleSteppedArbiterGivesTheSameResultsAsAt) {
  Machine at(Fidelity::At), cy(Fidelity::Cycle);
  mixed_workload(at);
  mixed_workload(cy);
  EXPECT_EQ(at.sim.now(), cy.sim.now());
  EXPECT_EQ(at.stats.to_json().dump(), cy.stats.to_json().dump());
  EXPECT_GT(cy.sim.process_activations(), at.sim.process_activations());
}

TEST(CellInterconnect, TracesCarryRingOccupancyQueuesAndFlows) {
  const std::string base = ::testing::TempDir() + "cell_ic_trace";
  {
    Machine m(Fidelity::At, k3200, 1, {}, base);
    for (int i = 0; i < 4; ++i)
      m.sim.spawn("x", [&m, i]() -> tlm::Co<void> {
        co_await m.ic->transfer({mic(), spe(i), 128, static_cast<std::uint64_t>(i) * 128,
                                 1000u + static_cast<std::uint64_t>(i)});
      });
    m.sim.run();
  }
  const std::string vcd = slurp(base + ".vcd");
  for (const char* s : {"ring0", "active", "command", "queue", "xdr", "queue_depth"})
    EXPECT_NE(vcd.find(s), std::string::npos) << s;
  const std::string json = slurp(base + ".json");
  EXPECT_NE(json.find("MIC->SPE0"), std::string::npos);
  EXPECT_NE(json.find("\"id\":1000"), std::string::npos);
  EXPECT_NE(json.find("\"id\":1003"), std::string::npos);
  std::remove((base + ".vcd").c_str());
  std::remove((base + ".json").c_str());
}

TEST(CellInterconnect, StatisticsAccountEveryByte) {
  Machine m;
  run_streams(m, {{mic(), spe(2)}, {spe(3), spe(5)}}, 4, 1 << 14);
  EXPECT_EQ(m.counter("cell.interconnect.bytes"), 2u << 14);
  EXPECT_EQ(m.counter("cell.chip0.eib.data.bytes"), 2u << 14);
  EXPECT_EQ(m.counter("cell.chip0.eib.ramp.MIC.tx_bytes"), 1u << 14);
  EXPECT_EQ(m.counter("cell.chip0.eib.ramp.SPE2.rx_bytes"), 1u << 14);
  EXPECT_EQ(m.counter("cell.chip0.eib.ramp.SPE3.tx_bytes"), 1u << 14);
  EXPECT_EQ(m.counter("cell.chip0.eib.command.count"), (2u << 14) / 128);
  std::uint64_t ring_bytes = 0;
  for (int r = 0; r < 4; ++r)
    ring_bytes += m.counter("cell.chip0.eib.ring" + std::to_string(r) + ".bytes");
  EXPECT_EQ(ring_bytes, 2u << 14);
  // lt accounts per ramp and channel too.
  Machine l(Fidelity::Lt);
  run_streams(l, {{mic(), spe(2)}}, 4, 1 << 14);
  EXPECT_EQ(l.counter("cell.chip0.eib.ramp.SPE2.rx_bytes"), 1u << 14);
  EXPECT_EQ(l.counter("cell.chip0.xdr.channel0.read_bytes") +
                l.counter("cell.chip0.xdr.channel1.read_bytes"),
            1u << 14);
}

}  // namespace
