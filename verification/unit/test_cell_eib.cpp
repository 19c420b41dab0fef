// Unit tests of the EIB model alone: routes, beats, idle timing, the command bus rate, and the
// data arbiter's invariants checked on every grant of random traffic (never beyond half way,
// no shared segment on a ring, at most three per ring, the ring start interval, one beat per
// bus cycle per ramp port each way), `at` against the cycle-stepped arbiter, determinism and
// traces.
#include "models/cell/eib.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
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
using rtlm::cell::Direction;
using rtlm::cell::Eib;
using rtlm::cell::EibParams;
using rtlm::cell::EibTransferRecord;
using rtlm::cell::kRampCount;
using rtlm::cell::Ramp;
using tlm::Time;

constexpr std::uint64_t k3200 = 3'200'000'000ULL;
constexpr std::uint64_t k2400 = 2'400'000'000ULL;

// One EIB with its own simulation, parameters and statistics; traces optional.
struct EibBench {
  tlm::Simulation sim;
  tlm::Config cfg;
  tlm::ParamRegistry reg{cfg};
  tlm::StatGroup stats;
  std::unique_ptr<tlm::trace::VcdWriter> vcd;
  std::unique_ptr<tlm::trace::PerfettoWriter> perfetto;
  std::unique_ptr<rtlm::ModelContext> ctx;
  std::unique_ptr<Eib> eib;
  std::vector<EibTransferRecord> records;

  explicit EibBench(Fidelity f = Fidelity::At, std::uint64_t hz = k3200,
                    const std::map<std::string, std::string>& set = {},
                    const std::string& trace_base = "") {
    for (const auto& [k, v] : set) cfg.set_override(k + "=" + v);
    if (!trace_base.empty()) {
      vcd = std::make_unique<tlm::trace::VcdWriter>(trace_base + ".vcd");
      perfetto = std::make_unique<tlm::trace::PerfettoWriter>(trace_base + ".json");
    }
    ctx = std::make_unique<rtlm::ModelContext>(
        rtlm::ModelContext{sim, reg, stats, vcd.get(), perfetto.get(), {}});
    eib = std::make_unique<Eib>(*ctx, "cell.chip0.eib", EibParams::declare(reg, "cell.eib"), hz, f);
    eib->set_observer([this](const EibTransferRecord& r) { records.push_back(r); });
  }
  ~EibBench() {
    eib.reset();
    if (vcd) vcd->close();
    if (perfetto) perfetto->close();
  }
  Time bus(std::uint64_t n) const { return eib->bus().start(n); }
};

// A small deterministic generator (the same sequence on every platform).
struct Lcg {
  std::uint64_t s;
  std::uint32_t next() {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<std::uint32_t>(s >> 33);
  }
  std::uint32_t below(std::uint32_t n) { return next() % n; }
};

struct Done {
  std::uint64_t seq;
  Time end;
  bool operator==(const Done&) const = default;
};

// Random traffic: `procs` processes, each doing `count` command + data transfers between
// random ramps after random gaps. Returns each transfer's completion (grant seq, time).
std::vector<Done> random_traffic(EibBench& b, int procs, int count, std::uint64_t seed,
                                 bool with_commands = true) {
  auto out = std::make_shared<std::vector<Done>>();
  for (int p = 0; p < procs; ++p) {
    b.sim.spawn("gen" + std::to_string(p),
                [&b, out, p, count, seed, with_commands]() -> tlm::Co<void> {
                  Lcg rng{seed * 1000 + static_cast<std::uint64_t>(p)};
                  static constexpr std::uint32_t kSizes[] = {128, 128, 128, 64, 16, 100, 32};
                  for (int i = 0; i < count; ++i) {
                    const Time gap = b.eib->bus().start(rng.below(12));
                    if (gap > Time::zero()) co_await tlm::wait(gap);
                    const auto src = static_cast<Ramp>(rng.below(kRampCount));
                    const auto dst = static_cast<Ramp>(rng.below(kRampCount));
                    const std::uint32_t bytes = kSizes[rng.below(7)];
                    if (with_commands) co_await b.eib->command();
                    const EibTransferRecord r = co_await b.eib->data(src, dst, bytes);
                    EXPECT_EQ(b.sim.now(), b.eib->bus().start(r.end));
                    out->push_back({r.seq, b.sim.now()});
                  }
                });
  }
  b.sim.run();
  return *out;
}

// Every invariant of the data arbiter, checked over all grants.
void check_invariants(const std::vector<EibTransferRecord>& recs, const EibParams& p) {
  const int per_dir = static_cast<int>(p.rings_per_direction);
  for (const auto& r : recs) {
    const int cw =
        (rtlm::cell::ramp_index(r.dst) - rtlm::cell::ramp_index(r.src) + kRampCount) % kRampCount;
    const int shortest = std::min(cw, (kRampCount - cw) % kRampCount);
    ASSERT_LE(r.hops, kRampCount / 2) << "transfer beyond half way";
    ASSERT_EQ(r.hops, shortest) << "not the shortest route";
    if (r.hops > 0 && r.hops < kRampCount / 2) {
      ASSERT_EQ(r.dir, cw < kRampCount / 2 ? Direction::Clockwise : Direction::CounterClockwise);
    }
    if (r.ring >= 0) {
      ASSERT_EQ(r.ring < per_dir, r.dir == Direction::Clockwise) << "ring of the wrong direction";
      ASSERT_EQ(std::popcount(static_cast<unsigned>(r.segments)), r.hops);
    } else {
      ASSERT_EQ(r.hops, 0);
    }
    ASSERT_GE(r.start, r.ready);
    ASSERT_EQ(r.end, r.start + static_cast<std::uint64_t>(r.hops) + r.beats);
    ASSERT_EQ(r.beats, (r.bytes + 15) / 16);
  }
  for (std::size_t i = 0; i < recs.size(); ++i) {
    const auto& a = recs[i];
    int concurrent_on_ring = 1;
    for (std::size_t j = 0; j < recs.size(); ++j) {
      if (i == j) continue;
      const auto& b = recs[j];
      // Ports: one beat per bus cycle each way per ramp.
      if (a.src == b.src) {
        ASSERT_TRUE(a.start + a.beats <= b.start || b.start + b.beats <= a.start)
            << "send port overlap";
      }
      if (a.dst == b.dst) {
        ASSERT_TRUE(a.end <= b.start + static_cast<std::uint64_t>(b.hops) ||
                    b.end <= a.start + static_cast<std::uint64_t>(a.hops))
            << "receive port overlap";
      }
      if (a.ring < 0 || a.ring != b.ring) continue;
      const bool overlap_in_time = a.start < b.end && b.start < a.end;
      if (overlap_in_time) {
        ASSERT_EQ(a.segments & b.segments, 0) << "two transfers share a segment";
      }
      if (b.start <= a.start && a.start < b.end) ++concurrent_on_ring;
      const std::uint64_t gap = a.start > b.start ? a.start - b.start : b.start - a.start;
      ASSERT_GE(gap, static_cast<std::uint64_t>(p.ring_start_interval))
          << "ring start interval violated";
    }
    ASSERT_LE(concurrent_on_ring, p.max_per_ring) << "more than max_per_ring transfers on a ring";
  }
}

TEST(CellEib, RoutesNeverGoBeyondHalfWay) {
  for (int s = 0; s < kRampCount; ++s)
    for (int d = 0; d < kRampCount; ++d) {
      const auto r = rtlm::cell::shortest_route(static_cast<Ramp>(s), static_cast<Ramp>(d));
      const int cw = (d - s + kRampCount) % kRampCount;
      EXPECT_LE(r.hops, 6);
      EXPECT_EQ(r.hops, std::min(cw, (kRampCount - cw) % kRampCount));
      EXPECT_EQ(r.either, r.hops == 6);
      EXPECT_EQ(std::popcount(static_cast<unsigned>(
                    rtlm::cell::route_segments(static_cast<Ramp>(s), r.hops, r.dir))),
                r.hops);
    }
  // MIC (position 11) to PPE (0) is one clockwise hop over segment 11; SPE0 (10) to MIC one.
  EXPECT_EQ(rtlm::cell::route_segments(Ramp::MIC, 1, Direction::Clockwise), 1u << 11);
  EXPECT_EQ(rtlm::cell::route_segments(Ramp::PPE, 1, Direction::CounterClockwise), 1u << 11);
  const auto r = rtlm::cell::shortest_route(Ramp::MIC, Ramp::SPE0);
  EXPECT_EQ(r.hops, 1);
  EXPECT_EQ(r.dir, Direction::CounterClockwise);
}

TEST(CellEib, TransfersTakeOneBeatPer16Bytes) {
  EibBench b;
  EXPECT_EQ(b.eib->beats(128), 8u);
  EXPECT_EQ(b.eib->beats(128), static_cast<std::uint32_t>(rtlm::cell::facts::kEibBeatsPerTransfer));
  EXPECT_EQ(b.eib->beats(16), 1u);
  EXPECT_EQ(b.eib->beats(1), 1u);
  EXPECT_EQ(b.eib->beats(17), 2u);
  EXPECT_EQ(b.eib->beats(100), 7u);
}

TEST(CellEib, IdleDataLatencyIsArbitrationPlusHopsPlusBeats) {
  EibBench b;
  const EibParams& p = b.eib->params();
  std::vector<std::pair<Ramp, Ramp>> pairs = {{Ramp::SPE1, Ramp::SPE3},
                                              {Ramp::PPE, Ramp::IOIF0},
                                              {Ramp::MIC, Ramp::SPE0},
                                              {Ramp::SPE2, Ramp::SPE2}};
  Time t = Time::zero();
  for (auto [s, d] : pairs) {
    b.sim.spawn("x", [&b, s = s, d = d, &t]() -> tlm::Co<void> {
      const Time t0 = b.sim.now();
      co_await b.eib->data(s, d, 128);
      t = b.sim.now() - t0;
    });
    const Time start = b.sim.now();
    b.sim.run();
    const auto hops = static_cast<std::uint64_t>(rtlm::cell::shortest_route(s, d).hops);
    const std::uint64_t cycles = static_cast<std::uint64_t>(p.data_latency) + hops + 8;
    EXPECT_EQ(t, b.eib->bus().start(b.eib->bus().edge_at_or_after(start) + cycles) - start);
    EXPECT_EQ(t, b.eib->idle_data_done(start, s, d, 128) - start);
  }
  // SPE1 -> SPE3 at 3.2 GHz: (2 + 1 + 8) bus cycles of 625 ps.
  ASSERT_EQ(b.records.size(), 4u);
  EXPECT_EQ(b.bus(b.records[0].end) - b.bus(b.records[0].ready - 2), Time::ps(11 * 625));
}

TEST(CellEib, CommandBusAcceptsOneCommandPerInterval) {
  for (std::int64_t interval : {1, 2, 5}) {
    EibBench b(Fidelity::At, k3200, {{"cell.eib.command_interval", std::to_string(interval)}});
    const auto lat = static_cast<std::uint64_t>(b.eib->params().command_latency);
    std::vector<Time> done(10);
    for (int i = 0; i < 10; ++i)
      b.sim.spawn("cmd" + std::to_string(i), [&b, &done, i]() -> tlm::Co<void> {
        co_await b.eib->command();
        done[static_cast<std::size_t>(i)] = b.sim.now();
      });
    b.sim.run();
    for (std::uint64_t i = 0; i < 10; ++i)
      EXPECT_EQ(done[i], b.bus(i * static_cast<std::uint64_t>(interval) + lat))
          << "interval " << interval;
    EXPECT_EQ(b.eib->commands(), 10u);
    EXPECT_EQ(b.eib->idle_command_done(Time::zero()), b.bus(lat));
  }
}

TEST(CellEib, RandomTrafficKeepsEveryArbiterInvariant) {
  for (const char* policy : {"shortest-path", "oldest-first"}) {
    EibBench b(Fidelity::At, k3200, {{"cell.eib.arbiter", policy}});
    const auto done = random_traffic(b, 24, 60, 7);
    EXPECT_EQ(done.size(), 24u * 60u);
    ASSERT_EQ(b.records.size(), 24u * 60u);
    check_invariants(b.records, b.eib->params());
    // The load made the arbiter wait sometimes (otherwise the checks prove little).
    const auto waited = std::count_if(b.records.begin(), b.records.end(),
                                      [](const EibTransferRecord& r) { return r.start > r.ready; });
    EXPECT_GT(waited, 100) << policy;
    EXPECT_EQ(b.eib->pending_requests(), 0u);
  }
}

TEST(CellEib, InvariantsHoldWithOtherGeometries) {
  // A sweep point: one ring per direction, two per ring, start every 5 cycles.
  EibBench b(Fidelity::At, k3200,
             {{"cell.eib.rings_per_direction", "1"},
              {"cell.eib.max_per_ring", "2"},
              {"cell.eib.ring_start_interval", "5"}});
  random_traffic(b, 16, 40, 11, false);
  check_invariants(b.records, b.eib->params());
}

TEST(CellEib, ThreeTransfersPerRingAtMostAndTheLimitIsReached) {
  // Six disjoint one-hop clockwise transfers at once: both clockwise rings fill to three.
  EibBench b;
  const std::pair<Ramp, Ramp> pairs[] = {{Ramp::PPE, Ramp::SPE1},   {Ramp::SPE3, Ramp::SPE5},
                                         {Ramp::SPE7, Ramp::IOIF1}, {Ramp::IOIF0, Ramp::SPE6},
                                         {Ramp::SPE4, Ramp::SPE2},  {Ramp::SPE0, Ramp::MIC}};
  for (int rep = 0; rep < 2; ++rep)
    for (auto [s, d] : pairs)
      b.sim.spawn("x", [&b, s = s, d = d]() -> tlm::Co<void> { co_await b.eib->data(s, d, 128); });
  b.sim.run();
  check_invariants(b.records, b.eib->params());
  int max_seen = 0;
  for (const auto& a : b.records) {
    int n = 0;
    for (const auto& o : b.records)
      if (o.ring == a.ring && o.start <= a.start && a.start < o.end) ++n;
    max_seen = std::max(max_seen, n);
    EXPECT_EQ(a.dir, Direction::Clockwise);
  }
  EXPECT_EQ(max_seen, 3);
  // Starts on one ring are ring_start_interval apart: 0, 3, 6 on ring 0 and on ring 1.
  std::vector<std::uint64_t> ring0;
  for (const auto& r : b.records)
    if (r.ring == 0) ring0.push_back(r.start - r.ready);
  ASSERT_GE(ring0.size(), 3u);
  EXPECT_EQ(ring0[0], 0u);
  EXPECT_EQ(ring0[1], 3u);
  EXPECT_EQ(ring0[2], 6u);
}

TEST(CellEib, TransfersSharingASegmentSerialise) {
  // Three transfers over segment SPE7-IOIF1 clockwise: only two rings, so one waits for a
  // ring to free the segment (hold = hops + beats).
  EibBench b;
  const std::pair<Ramp, Ramp> pairs[] = {
      {Ramp::SPE7, Ramp::IOIF0}, {Ramp::SPE5, Ramp::IOIF1}, {Ramp::SPE3, Ramp::SPE6}};
  for (auto [s, d] : pairs)
    b.sim.spawn("x", [&b, s = s, d = d]() -> tlm::Co<void> { co_await b.eib->data(s, d, 128); });
  b.sim.run();
  ASSERT_EQ(b.records.size(), 3u);
  check_invariants(b.records, b.eib->params());
  EXPECT_EQ(b.records[0].start, b.records[0].ready);
  EXPECT_EQ(b.records[1].start, b.records[1].ready);  // the second clockwise ring
  EXPECT_EQ(b.records[2].start, std::min(b.records[0].end, b.records[1].end));
}

TEST(CellEib, EventSkippingMatchesCycleSteppedArbiterExactly) {
  for (const char* policy : {"shortest-path", "oldest-first"}) {
    EibBench at(Fidelity::At, k3200, {{"cell.eib.arbiter", policy}});
    EibBench cy(Fidelity::Cycle, k3200, {{"cell.eib.arbiter", policy}});
    const auto da = random_traffic(at, 20, 50, 3);
    const auto dc = random_traffic(cy, 20, 50, 3);
    ASSERT_EQ(da, dc) << policy;
    ASSERT_EQ(at.records.size(), cy.records.size());
    for (std::size_t i = 0; i < at.records.size(); ++i) {
      EXPECT_EQ(at.records[i].seq, cy.records[i].seq);
      EXPECT_EQ(at.records[i].ring, cy.records[i].ring);
      EXPECT_EQ(at.records[i].start, cy.records[i].start);
    }
    // The cycle-stepped arbiter really did step more often.
    EXPECT_GT(cy.sim.process_activations(), at.sim.process_activations());
  }
}

TEST(CellEib, TwoIdenticalRunsGiveIdenticalStatistics) {
  EibBench a, b;
  random_traffic(a, 12, 40, 5);
  random_traffic(b, 12, 40, 5);
  EXPECT_EQ(a.stats.to_json().dump(), b.stats.to_json().dump());
  EXPECT_NE(a.stats.find("cell.chip0.eib.data.bytes"), nullptr);
}

TEST(CellEib, StatisticsCountBytesPerRingAndRamp) {
  EibBench b;
  b.sim.spawn("x", [&b]() -> tlm::Co<void> {
    for (int i = 0; i < 4; ++i) {
      co_await b.eib->command();
      co_await b.eib->data(Ramp::SPE1, Ramp::SPE5, 128);
    }
  });
  b.sim.run();
  auto value = [&](const std::string& k) {
    const auto* s = dynamic_cast<const tlm::Counter*>(b.stats.find("cell.chip0.eib." + k));
    return s ? s->value() : ~0ULL;
  };
  EXPECT_EQ(value("ramp.SPE1.tx_bytes"), 512u);
  EXPECT_EQ(value("ramp.SPE5.rx_bytes"), 512u);
  EXPECT_EQ(value("ramp.SPE5.tx_bytes"), 0u);
  EXPECT_EQ(value("ring0.bytes") + value("ring1.bytes"), 512u);
  EXPECT_EQ(value("data.transfers"), 4u);
  EXPECT_EQ(value("command.count"), 4u);
  // SPE1 -> SPE5 is positions 1 -> 3: segments 1 and 2, each held (2 + 8) cycles per transfer.
  EXPECT_EQ(value("ring0.seg01.busy") + value("ring1.seg01.busy"), 40u);
  EXPECT_EQ(value("ring0.seg00.busy") + value("ring1.seg00.busy"), 0u);
  const auto* busy =
      dynamic_cast<const tlm::Formula*>(b.stats.find("cell.chip0.eib.command.busy_fraction"));
  ASSERT_NE(busy, nullptr);
  EXPECT_GT(busy->value(), 0.0);
  EXPECT_LT(busy->value(), 0.1);
}

TEST(CellEib, BusScalesWithTheCoreClock) {
  EibBench fast(Fidelity::At, k3200), slow(Fidelity::At, k2400);
  const Time f = fast.eib->idle_data_done(Time::zero(), Ramp::SPE1, Ramp::SPE3, 128);
  const Time s = slow.eib->idle_data_done(Time::zero(), Ramp::SPE1, Ramp::SPE3, 128);
  EXPECT_EQ(f, Time::ps(6875));                                       // 11 bus cycles at 1.6 GHz
  EXPECT_EQ(s, Time::fs(11 * 2 * 1'000'000'000'000'000ULL / k2400));  // 11 bus cycles at 1.2 GHz
}

TEST(CellEib, UnknownArbiterIsAConfigError) {
  EXPECT_THROW(rtlm::cell::make_arbiter_policy("bogus"), tlm::ConfigError);
  EXPECT_THROW(EibBench(Fidelity::At, k3200, {{"cell.eib.arbiter", "bogus"}}), tlm::ConfigError);
  EXPECT_EQ(rtlm::cell::make_arbiter_policy("oldest-first")->name(), std::string("oldest-first"));
}

TEST(CellEib, OversizedTransferIsAnError) {
  EibBench b;
  b.sim.spawn("x", [&b]() -> tlm::Co<void> { co_await b.eib->data(Ramp::SPE1, Ramp::SPE3, 256); });
  EXPECT_THROW(b.sim.run(), tlm::SimulationError);
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(CellEib, TracesShowRingOccupancyCommandQueueAndSlices) {
  const std::string base = ::testing::TempDir() + "cell_eib_trace";
  {
    EibBench b(Fidelity::At, k3200, {}, base);
    b.sim.spawn("x", [&b]() -> tlm::Co<void> {
      co_await b.eib->command();
      co_await b.eib->data(Ramp::SPE1, Ramp::SPE3, 128, 42);
    });
    b.sim.spawn("y", [&b]() -> tlm::Co<void> {
      co_await b.eib->command();
      co_await b.eib->data(Ramp::SPE5, Ramp::SPE7, 128);
    });
    b.sim.run();
  }
  const std::string vcd = slurp(base + ".vcd");
  EXPECT_NE(vcd.find("ring0"), std::string::npos);
  EXPECT_NE(vcd.find("active"), std::string::npos);
  EXPECT_NE(vcd.find("queue"), std::string::npos);
  const std::string json = slurp(base + ".json");
  EXPECT_NE(json.find("SPE1->SPE3"), std::string::npos);
  EXPECT_NE(json.find("cell.chip0.eib.ring0"), std::string::npos);
  EXPECT_NE(json.find("\"id\":42"), std::string::npos);
  std::remove((base + ".vcd").c_str());
  std::remove((base + ".json").c_str());
}

}  // namespace
