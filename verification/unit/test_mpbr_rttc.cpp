// RTTC (models/mpbr/rttc.hpp): order and timing on hand-worked examples, FIFO-full
// behaviour, and exact equality of the event-skipping level ("at") with the cycle-stepped
// one over many random workloads.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>

#include "models/mpbr/array_sim.hpp"

namespace rtlm::mpbr {
namespace {

using K = TaskPhase::Kind;

RayTask compute_task(std::uint32_t n) {
  return RayTask{{{K::Compute, n, 0, 0}}};
}

Workload compute_workload(std::initializer_list<std::uint32_t> lengths) {
  Workload w;
  w.name = "hand";
  for (auto n : lengths) w.tasks.push_back(compute_task(n));
  return w;
}

ArrayConfig small(std::uint32_t rows, std::uint32_t cols, const std::string& level) {
  ArrayConfig c;
  c.rows = rows;
  c.cols = cols;
  c.rttc = level;
  c.record_log = true;
  return c;
}

std::vector<LogEvent> events_of(const ArrayResult& r, EventKind k) {
  std::vector<LogEvent> out;
  for (const auto& e : r.log)
    if (e.kind == k) out.push_back(e);
  return out;
}

class BothLevels : public ::testing::TestWithParam<std::string> {};

// 4 PEs (2 x 2), GRTS on, no memory; tasks of 3, 5, 2, 7, 4, 1 cycles. The pointer is at
// PE (c mod 4) in cycle c; a FIFO entry is served at the earliest one cycle after capture;
// refresh_latency 1.
//   c0: PE0..3 start tasks 0..3 (ending at 3, 5, 2, 7)
//   c2: PE2 done; pointer = 2 -> captured
//   c3: PE0 done; GRTS pops PE2 -> task 4 (4 cycles) starts at c4; pointer 3: PE3 busy
//   c4: PE2 starts (until c8); pointer 0 -> PE0 captured
//   c5: PE1 done; pop PE0 -> task 5 (1 cycle) at c6; pointer 1 -> PE1 captured
//   c6: PE0 starts (until c7); pop PE1 -> no task left, idle
//   c7: PE0 and PE3 done; pointer 3 -> PE3 captured
//   c8: PE2 done (task 4, c4 + 4): the last task, total 8 cycles; GRTS pops PE3 (no task
//       left: idle); pointer 0 -> PE0 captured
TEST_P(BothLevels, HandWorkedGrtsOrderAndTiming) {
  const Workload w = compute_workload({3, 5, 2, 7, 4, 1});
  ArrayConfig c = small(2, 2, GetParam());
  c.sched.gmac = false;
  const ArrayResult r = simulate_array(c, w);
  EXPECT_EQ(r.total_cycles, 8u);
  const std::vector<LogEvent> want = {
      {0, 0, EventKind::TaskStart},
      {0, 1, EventKind::TaskStart},
      {0, 2, EventKind::TaskStart},
      {0, 3, EventKind::TaskStart},
      {2, 2, EventKind::TaskDone},
      {2, 2, EventKind::RttcCapture},
      {3, 0, EventKind::TaskDone},
      {3, 2, EventKind::FifoPop},
      {4, 2, EventKind::TaskStart},
      {4, 0, EventKind::RttcCapture},
      {5, 1, EventKind::TaskDone},
      {5, 0, EventKind::FifoPop},
      {5, 1, EventKind::RttcCapture},
      {6, 0, EventKind::TaskStart},
      {6, 1, EventKind::FifoPop},
      {7, 0, EventKind::TaskDone},
      {7, 3, EventKind::TaskDone},
      {7, 3, EventKind::RttcCapture},
      // c8: PE2 done; GRTS pops PE3 (nothing left: idle); pointer 0 -> PE0 captured.
      {8, 2, EventKind::TaskDone},
      {8, 3, EventKind::FifoPop},
      {8, 0, EventKind::RttcCapture},
  };
  EXPECT_EQ(r.log, want);
  EXPECT_EQ(r.tasks, 6u);
  EXPECT_EQ(r.rounds, 1u);
}

// 4 PEs, FIFO depth 1, GMAC and GRTS on, write_latency 10. Four tasks, each
// [compute 1, write bank 0, compute 1].
//   c1: all four issue their write; pointer 1 -> PE1 captured (FIFO full)
//   c2: GMAC grants PE1 (port busy until c12); pointer 2 -> PE2 captured
//   c3, c7, c11, c15, c19: pointer at PE3, FIFO full -> dropped, PE3 keeps its token
//   c4, c8: the same for PE0
//   c12: PE1's write done; GMAC grants PE2 (until c22); pointer 0 -> PE0 captured
//   c22: grants PE0 (until c32); c23: pointer 3 -> PE3 captured at last
//   c32: grants PE3 (until c42); c43: PE3's task ends, the last one.
TEST_P(BothLevels, FifoFullDropsAndRetriesNextRotation) {
  Workload w;
  for (int i = 0; i < 4; ++i)
    w.tasks.push_back(RayTask{{{K::Compute, 1, 0, 0}, {K::Write, 0, 0, 7}, {K::Compute, 1, 0, 0}}});
  ArrayConfig c = small(2, 2, GetParam());
  c.fifo_depth = 1;
  c.banks = 1;
  c.sched.write_latency = 10;
  const ArrayResult r = simulate_array(c, w);
  EXPECT_EQ(r.total_cycles, 43u);
  EXPECT_EQ(r.write_conflicts, 0u);
  std::vector<std::uint64_t> grants, drops_pe3, drops_pe0;
  for (const auto& e : events_of(r, EventKind::MemGrant)) grants.push_back(e.cycle);
  for (const auto& e : events_of(r, EventKind::RttcFull)) {
    if (e.pe == 3) drops_pe3.push_back(e.cycle);
    if (e.pe == 0) drops_pe0.push_back(e.cycle);
  }
  EXPECT_EQ(grants, (std::vector<std::uint64_t>{2, 12, 22, 32}));
  EXPECT_EQ(drops_pe3, (std::vector<std::uint64_t>{3, 7, 11, 15, 19}));
  EXPECT_EQ(drops_pe0, (std::vector<std::uint64_t>{4, 8}));
  std::vector<std::uint32_t> grant_order;
  for (const auto& e : events_of(r, EventKind::MemGrant)) grant_order.push_back(e.pe);
  EXPECT_EQ(grant_order, (std::vector<std::uint32_t>{1, 2, 0, 3}));
  EXPECT_EQ(r.fifo_max, 1u);
  EXPECT_GT(r.rttc_full_drops, 7u);
}

TEST_P(BothLevels, EmptyWorkloadRunsNothing) {
  const ArrayResult r = simulate_array(small(8, 6, GetParam()), Workload{});
  EXPECT_EQ(r.total_cycles, 0u);
  EXPECT_EQ(r.tasks, 0u);
}

INSTANTIATE_TEST_SUITE_P(Levels, BothLevels, ::testing::Values("cycle", "at"));

TEST(RttcFifo, BoundedRing) {
  RttcFifo f(2);
  EXPECT_TRUE(f.empty());
  f.push({1, RttcKind::Done, 0});
  f.push({2, RttcKind::Write, 1});
  EXPECT_TRUE(f.full());
  EXPECT_THROW(f.push({3, RttcKind::Done, 2}), std::logic_error);
  EXPECT_EQ(f.front().pe, 1u);
  f.pop();
  f.push({3, RttcKind::Done, 2});
  EXPECT_EQ(f.front().pe, 2u);
  f.pop();
  EXPECT_EQ(f.front().pe, 3u);
  f.pop();
  EXPECT_THROW(f.pop(), std::logic_error);
  EXPECT_EQ(f.max_size(), 2u);
  EXPECT_THROW(RttcFifo(0), std::invalid_argument);
}

TEST(Rttc, FidelityLadderNames) {
  EXPECT_STREQ(make_rttc(Fidelity::Cycle, 4, 4)->level(), "cycle");
  EXPECT_STREQ(make_rttc(Fidelity::At, 4, 4)->level(), "at");
  EXPECT_THROW((void)make_rttc(Fidelity::Lt, 4, 4), tlm::ConfigError);
}

TEST(Rttc, UnknownLevelNamesTheChoices) {
  try {
    (void)make_rttc("fast", 4, 4);
    FAIL();
  } catch (const tlm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cycle, at"), std::string::npos);
  }
}

// A random small configuration and workload from one seed.
struct RandomCase {
  ArrayConfig cfg;
  Workload wl;
};

RandomCase random_case(std::uint64_t seed, bool full_array) {
  SplitMix64 rng(seed * 7919 + 13);
  RandomCase rc;
  rc.cfg.rows = full_array ? 8 : static_cast<std::uint32_t>(rng.uniform(1, 3));
  rc.cfg.cols = full_array ? 6 : static_cast<std::uint32_t>(rng.uniform(1, 4));
  rc.cfg.fifo_depth = static_cast<std::uint32_t>(rng.uniform(0, 3)) == 0
                          ? static_cast<std::uint32_t>(rng.uniform(1, 3))
                          : 0;
  rc.cfg.banks = static_cast<std::uint32_t>(rng.uniform(1, 4));
  rc.cfg.record_log = true;
  rc.cfg.sched.grts = rng.uniform(0, 1) == 1;
  rc.cfg.sched.gmac = rng.uniform(0, 1) == 1;
  rc.cfg.sched.refresh_latency = static_cast<std::uint32_t>(rng.uniform(1, 3));
  rc.cfg.sched.read_latency = static_cast<std::uint32_t>(rng.uniform(1, 4));
  rc.cfg.sched.write_latency = static_cast<std::uint32_t>(rng.uniform(1, 6));
  rc.cfg.sched.conflict_penalty = static_cast<std::uint32_t>(rng.uniform(1, 9));
  WorkloadSpec s;
  s.shape = static_cast<TaskShape>(rng.uniform(0, 2));
  s.tasks = static_cast<std::uint32_t>(full_array ? rng.uniform(100, 300) : rng.uniform(1, 40));
  s.min_cycles = static_cast<std::uint32_t>(rng.uniform(1, 30));
  s.max_cycles = s.min_cycles + static_cast<std::uint32_t>(rng.uniform(0, 300));
  s.mem_per_kcycle = static_cast<double>(rng.uniform(0, 100));
  s.write_fraction = rng.unit();
  s.banks = static_cast<std::uint32_t>(rng.uniform(1, 4));
  s.aligned_requests = rng.uniform(0, 1) == 1;
  s.seed = seed;
  rc.wl = make_workload(s);
  return rc;
}

void expect_identical(const ArrayResult& a, const ArrayResult& b, std::uint64_t seed) {
  ASSERT_EQ(a.log.size(), b.log.size()) << "seed " << seed;
  for (std::size_t i = 0; i < a.log.size(); ++i)
    ASSERT_EQ(a.log[i], b.log[i]) << "seed " << seed << " event " << i << ": cycle "
                                  << a.log[i].cycle << " pe " << a.log[i].pe << " "
                                  << to_string(a.log[i].kind) << " vs cycle " << b.log[i].cycle
                                  << " pe " << b.log[i].pe << " " << to_string(b.log[i].kind);
  EXPECT_EQ(a.total_cycles, b.total_cycles) << "seed " << seed;
  EXPECT_EQ(a.mem_access_cycles, b.mem_access_cycles) << "seed " << seed;
  EXPECT_EQ(a.read_conflicts, b.read_conflicts) << "seed " << seed;
  EXPECT_EQ(a.write_conflicts, b.write_conflicts) << "seed " << seed;
  EXPECT_EQ(a.rttc_full_drops, b.rttc_full_drops) << "seed " << seed;
  EXPECT_EQ(a.fifo_max, b.fifo_max) << "seed " << seed;
  EXPECT_EQ(a.pe_busy, b.pe_busy) << "seed " << seed;
  EXPECT_EQ(a.rounds, b.rounds) << "seed " << seed;
}

TEST(RttcEquality, SkippingEqualsCycleOnSmallRandomArrays) {
  std::uint64_t skipped = 0, stepped = 0;
  for (std::uint64_t seed = 1; seed <= 400; ++seed) {
    RandomCase rc = random_case(seed, false);
    rc.cfg.rttc = "cycle";
    const ArrayResult a = simulate_array(rc.cfg, rc.wl);
    rc.cfg.rttc = "at";
    const ArrayResult b = simulate_array(rc.cfg, rc.wl);
    expect_identical(a, b, seed);
    if (::testing::Test::HasFatalFailure()) return;
    stepped += a.visited_cycles;
    skipped += b.visited_cycles;
  }
  EXPECT_LT(skipped, stepped);  // it does skip
}

TEST(RttcEquality, SkippingEqualsCycleOnFull8x6Arrays) {
  for (std::uint64_t seed = 1001; seed <= 1006; ++seed) {
    RandomCase rc = random_case(seed, true);
    rc.cfg.rttc = "cycle";
    const ArrayResult a = simulate_array(rc.cfg, rc.wl);
    rc.cfg.rttc = "at";
    const ArrayResult b = simulate_array(rc.cfg, rc.wl);
    EXPECT_EQ(a.tasks, rc.wl.tasks.size());
    expect_identical(a, b, seed);
    if (::testing::Test::HasFatalFailure()) return;
  }
}

// PEs busy for hundreds of cycles per task: the skipping level evaluates only the cycles where
// PEs meet -- an RTTC capture, a direct request's arbitration -- not a PE's own phase changes
// (the host-time ratio is measured by bench_mpbr).
TEST(RttcEquality, SkippingVisitsFewCyclesOnLongTasks) {
  WorkloadSpec s;
  s.tasks = 480;
  s.min_cycles = 300;
  s.max_cycles = 900;
  s.mem_per_kcycle = 2;
  ArrayConfig c;
  c.rttc = "cycle";
  const ArrayResult a = simulate_array(c, make_workload(s));
  c.rttc = "at";
  const ArrayResult b = simulate_array(c, make_workload(s));
  EXPECT_EQ(a.total_cycles, b.total_cycles);
  EXPECT_EQ(a.visited_cycles, a.total_cycles + 1);
  EXPECT_LT(b.visited_cycles * 4, a.visited_cycles);
  // Without memory requests: one evaluated cycle per capture (a task's end; those at the
  // very end are never captured: the run is over), plus the first and the last cycle.
  s.mem_per_kcycle = 0;
  const ArrayResult d = simulate_array(c, make_workload(s));
  EXPECT_GE(d.rttc_captures, 480u - 48);
  EXPECT_LE(d.visited_cycles, d.rttc_captures + 2);
}

// The event-skipping level runs PEs ahead only without observers; with one (a trace) it
// steps from event to event in time order. Both equal the cycle-stepped reference.
TEST(RttcEquality, RunAheadAndSteppingSkippersAgree) {
  for (std::uint64_t seed = 2001; seed <= 2060; ++seed) {
    RandomCase rc = random_case(seed, seed % 10 == 0);
    rc.cfg.rttc = "cycle";
    const ArrayResult ref = simulate_array(rc.cfg, rc.wl);
    rc.cfg.rttc = "at";
    const ArrayResult ahead = simulate_array(rc.cfg, rc.wl);
    tlm::Simulation sim;
    tlm::ParamRegistry reg;
    tlm::StatGroup st;
    ModelContext ctx{sim, reg, st, nullptr, nullptr, {}};
    ArraySim a(ctx, rc.cfg, rc.wl);
    std::uint64_t slices = 0;
    a.state().on_task = [&](std::uint32_t, std::int64_t, std::uint64_t, std::uint64_t) { ++slices; };
    sim.run();
    EXPECT_FALSE(a.state().runs_ahead());
    const ArrayResult stepped = a.result();
    EXPECT_EQ(slices, rc.wl.tasks.size());
    expect_identical(ref, ahead, seed);
    expect_identical(ref, stepped, seed);
    if (::testing::Test::HasFatalFailure()) return;
    EXPECT_LE(ahead.visited_cycles, stepped.visited_cycles) << "seed " << seed;
  }
}

// Tasks the generators never make: empty tasks, tasks that start or end with a memory request,
// back-to-back requests, long runs of compute phases.
TEST(RttcEquality, SkippingEqualsCycleOnIrregularTasks) {
  for (std::uint64_t seed = 1; seed <= 150; ++seed) {
    SplitMix64 rng(seed * 104729 + 3);
    Workload w;
    const auto ntasks = rng.uniform(1, 40);
    for (std::uint64_t t = 0; t < ntasks; ++t) {
      RayTask task;
      const auto nphases = rng.uniform(0, 7);
      for (std::uint64_t k = 0; k < nphases; ++k) {
        TaskPhase ph;
        const auto kind = rng.uniform(0, 2);
        ph.kind = kind == 0 ? K::Compute : kind == 1 ? K::Read : K::Write;
        ph.cycles = static_cast<std::uint32_t>(rng.uniform(0, 40));  // 0 counts as 1
        ph.bank = static_cast<std::uint16_t>(rng.uniform(0, 3));
        task.phases.push_back(ph);
      }
      w.tasks.push_back(task);
    }
    ArrayConfig c;
    c.rows = static_cast<std::uint32_t>(rng.uniform(1, 3));
    c.cols = static_cast<std::uint32_t>(rng.uniform(1, 3));
    c.fifo_depth = static_cast<std::uint32_t>(rng.uniform(0, 2));
    c.banks = static_cast<std::uint32_t>(rng.uniform(1, 3));
    c.sched.grts = rng.uniform(0, 1) == 1;
    c.sched.gmac = rng.uniform(0, 1) == 1;
    c.sched.refresh_latency = static_cast<std::uint32_t>(rng.uniform(1, 3));
    c.sched.write_latency = static_cast<std::uint32_t>(rng.uniform(1, 4));
    c.sched.conflict_penalty = static_cast<std::uint32_t>(rng.uniform(1, 5));
    c.record_log = true;
    c.rttc = "cycle";
    const ArrayResult a = simulate_array(c, w);
    c.rttc = "at";
    const ArrayResult b = simulate_array(c, w);
    EXPECT_EQ(a.tasks, w.tasks.size());
    expect_identical(a, b, seed);
    if (::testing::Test::HasFatalFailure()) return;
  }
}

TEST(RttcEquality, Deterministic) {
  RandomCase rc = random_case(77, true);
  const ArrayResult a = simulate_array(rc.cfg, rc.wl);
  const ArrayResult c = simulate_array(rc.cfg, random_case(77, true).wl);
  EXPECT_EQ(a.log, c.log);
  EXPECT_EQ(a.total_cycles, c.total_cycles);
}

}  // namespace
}  // namespace rtlm::mpbr
