// GRTS / GMAC / baseline (models/mpbr/scheduler.hpp) and the synthetic workloads: the
// baseline's round structure, GMAC never letting two writes collide (checked every cycle),
// GRTS against the barrier, determinism, parameters.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "models/mpbr/array_sim.hpp"

namespace rtlm::mpbr {
namespace {

using K = TaskPhase::Kind;

Workload compute_workload(std::initializer_list<std::uint32_t> lengths) {
  Workload w;
  for (auto n : lengths) w.tasks.push_back(RayTask{{{K::Compute, n, 0, 0}}});
  return w;
}

std::vector<std::uint64_t> cycles_of(const ArrayResult& r, EventKind k) {
  std::vector<std::uint64_t> out;
  for (const auto& e : r.log)
    if (e.kind == k) out.push_back(e.cycle);
  return out;
}

// 2 PEs, barrier baseline, tasks of 3, 10, 4, 2, 5 cycles (refresh_latency 1):
//   round 1: c0 PE0 t0 (ends c3), PE1 t1 (ends c10) -> the slowest ends at c10
//   round 2: starts c11: PE0 t2 (ends c15), PE1 t3 (ends c13) -> ends c15
//   round 3: starts c16: PE0 t4 (ends c21), PE1 idle (no task left). Total 21 cycles.
TEST(Baseline, HandWorkedRounds) {
  for (const char* level : {"cycle", "at"}) {
    ArrayConfig c;
    c.rows = 1;
    c.cols = 2;
    c.rttc = level;
    c.record_log = true;
    c.sched.grts = false;
    c.sched.gmac = false;
    const ArrayResult r = simulate_array(c, compute_workload({3, 10, 4, 2, 5}));
    EXPECT_EQ(r.total_cycles, 21u) << level;
    EXPECT_EQ(r.rounds, 3u) << level;
    EXPECT_EQ(cycles_of(r, EventKind::RoundStart), (std::vector<std::uint64_t>{10, 15}));
    EXPECT_EQ(cycles_of(r, EventKind::TaskStart), (std::vector<std::uint64_t>{0, 0, 11, 11, 16}));
    EXPECT_EQ(r.pe_busy, (std::vector<std::uint64_t>{3 + 4 + 5, 10 + 2}));
    EXPECT_EQ(r.rttc_captures, 0u);  // nothing for the RTTC to report in the baseline
  }
}

// With GRTS the same tasks (pointer at PE c mod 2): PE0's t0 ends c3 (pointer at 1), is
// captured c4, popped c5: t2 starts c6 and ends c10. PE1's t1 also ends c10. c10: pointer 0
// captures PE0; c11: pointer 1 captures PE1, GRTS pops PE0 -> t3 starts c12 (ends c14);
// c12: pops PE1 -> t4 starts c13 (ends c18). Total 18 instead of the baseline's 21.
TEST(Grts, HandWorkedRefresh) {
  ArrayConfig c;
  c.rows = 1;
  c.cols = 2;
  c.record_log = true;
  c.sched.gmac = false;
  const ArrayResult r = simulate_array(c, compute_workload({3, 10, 4, 2, 5}));
  EXPECT_EQ(cycles_of(r, EventKind::TaskStart), (std::vector<std::uint64_t>{0, 0, 6, 12, 13}));
  EXPECT_EQ(r.total_cycles, 18u);
}

// Property over random workloads: every baseline round starts (RoundStart) at the cycle the
// round's slowest task finished, and its tasks start refresh_latency later.
TEST(Baseline, EachRoundStartsWhenTheSlowestFinishes) {
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    WorkloadSpec s;
    s.shape = static_cast<TaskShape>(seed % 3);
    s.tasks = 100;
    s.min_cycles = 5;
    s.max_cycles = 200;
    s.mem_per_kcycle = 30;
    s.seed = seed;
    ArrayConfig c;
    c.rows = 2;
    c.cols = 3;
    c.record_log = true;
    c.sched.grts = false;
    c.sched.gmac = seed % 2 == 0;
    c.sched.refresh_latency = 2;
    const ArrayResult r = simulate_array(c, make_workload(s));
    std::uint64_t last_done = 0;
    std::uint64_t round_start = 0;
    int starts_in_round = 0;
    for (const auto& e : r.log) {
      if (e.kind == EventKind::TaskDone) {
        EXPECT_GE(e.cycle, round_start);
        last_done = std::max(last_done, e.cycle);
      } else if (e.kind == EventKind::RoundStart) {
        EXPECT_EQ(e.cycle, last_done) << "seed " << seed;
        EXPECT_EQ(starts_in_round, 6) << "seed " << seed;  // a full round before
        round_start = e.cycle + 2;
        starts_in_round = 0;
      } else if (e.kind == EventKind::TaskStart) {
        if (round_start > 0) {
          EXPECT_EQ(e.cycle, round_start) << "seed " << seed;
        }
        ++starts_in_round;
      }
    }
    EXPECT_EQ(r.rounds, (100 + 5) / 6);
  }
}

// Wraps the array so that after every cycle's step the test checks each bank's write port.
class CollisionChecker final : public RttcTarget {
 public:
  CollisionChecker(ArrayState& a, std::uint32_t banks) : a_(a), banks_(banks) {}
  std::uint32_t pe_count() const override { return a_.pe_count(); }
  void step(std::uint64_t c, RttcFifo& f) override {
    a_.step(c, f);
    ++cycles;
    for (std::uint32_t b = 0; b < banks_; ++b) {
      const auto n = a_.writes_in_flight(b);
      if (n > 1) ++collisions;
      busiest = std::max(busiest, n);
    }
  }
  bool has_report(std::uint32_t pe, RttcKind* k) const override { return a_.has_report(pe, k); }
  void captured(std::uint32_t pe, RttcKind k, std::uint64_t c) override { a_.captured(pe, k, c); }
  void dropped_full(std::uint32_t pe, RttcKind k, std::uint64_t c) override {
    a_.dropped_full(pe, k, c);
  }
  std::uint64_t next_activity(std::uint64_t c, const RttcFifo& f) const override {
    return a_.next_activity(c, f);
  }
  bool finished() const override { return a_.finished(); }
  std::uint64_t cycles = 0, collisions = 0;
  std::uint32_t busiest = 0;

 private:
  ArrayState& a_;
  std::uint32_t banks_;
};

TEST(Gmac, NoTwoWritesEverCollide) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    WorkloadSpec s;
    s.tasks = 200;
    s.min_cycles = 20;
    s.max_cycles = 60;
    s.mem_per_kcycle = 100;
    s.write_fraction = 1.0;
    s.banks = 2;
    s.aligned_requests = true;  // PEs request together: the worst case
    s.seed = seed;
    const Workload w = make_workload(s);
    for (bool gmac : {true, false}) {
      SchedulerConfig sc;
      sc.gmac = gmac;
      sc.grts = seed % 2 == 0;
      sc.write_latency = 3;
      ArrayState a(48, sc, w, 2, true);
      CollisionChecker chk(a, 2);
      tlm::Simulation sim;
      tlm::Clock clk(148'000'000);
      auto rttc = make_rttc("cycle", 48, 48);
      sim.spawn("rttc", [&]() { return rttc->run(sim, clk, chk); });
      sim.run();
      EXPECT_EQ(chk.collisions, 0u);
      EXPECT_LE(chk.busiest, 1u);
      EXPECT_EQ(a.counters().tasks_done, w.tasks.size());
      if (gmac) {
        EXPECT_EQ(a.counters().write_conflicts, 0u) << "seed " << seed;
        // Grants follow RTTC capture order exactly.
        std::vector<std::uint32_t> captured, popped;
        for (const auto& e : a.log()) {
          if (e.kind == EventKind::RttcCapture) captured.push_back(e.pe);
          if (e.kind == EventKind::FifoPop) popped.push_back(e.pe);
        }
        popped.resize(std::min(popped.size(), captured.size()));
        EXPECT_TRUE(std::equal(popped.begin(), popped.end(), captured.begin()));
      } else {
        // The baseline's simultaneous writes do conflict (and stall).
        EXPECT_GT(a.counters().write_conflicts, 0u) << "seed " << seed;
      }
    }
  }
}

TEST(Grts, BeatsTheBarrierOnHeavyTails) {
  WorkloadSpec s;
  s.shape = TaskShape::Bimodal;
  s.tasks = 960;
  s.min_cycles = 100;
  s.max_cycles = 10000;
  s.long_fraction = 0.02;
  s.mem_per_kcycle = 0;
  const Workload w = make_workload(s);
  ArrayConfig c;
  c.sched.gmac = false;
  const ArrayResult grts = simulate_array(c, w);
  c.sched.grts = false;
  const ArrayResult base = simulate_array(c, w);
  EXPECT_EQ(grts.compute_cycles, base.compute_cycles);
  EXPECT_GT(base.total_cycles, 3 * grts.total_cycles);
  EXPECT_GT(grts.utilisation(), base.utilisation());
}

TEST(Workload, DeterministicAndShaped) {
  for (auto shape : {TaskShape::Uniform, TaskShape::HeavyTailed, TaskShape::Bimodal}) {
    WorkloadSpec s;
    s.shape = shape;
    s.tasks = 2000;
    s.min_cycles = 100;
    s.max_cycles = 1000;
    s.mem_per_kcycle = 20;
    s.seed = 9;
    const Workload a = make_workload(s), b = make_workload(s);
    ASSERT_EQ(a.tasks.size(), 2000u);
    EXPECT_EQ(a.compute_cycles(), b.compute_cycles());
    EXPECT_EQ(a.memory_requests(), b.memory_requests());
    for (const auto& t : a.tasks) {
      const auto n = t.compute_cycles();
      if (shape == TaskShape::Bimodal) {
        EXPECT_GE(n, 90u);
        EXPECT_LE(n, 1101u);
      } else {
        EXPECT_GE(n, 100u);
        EXPECT_LE(n, 1000u);
      }
      // Alternating compute / request, starting and ending with compute.
      for (std::size_t i = 0; i < t.phases.size(); ++i)
        EXPECT_EQ(t.phases[i].kind == K::Compute, i % 2 == 0);
    }
    // ~20 requests per 1000 compute cycles.
    const double rate =
        1000.0 * static_cast<double>(a.memory_requests()) / static_cast<double>(a.compute_cycles());
    EXPECT_NEAR(rate, 20.0, 1.0) << to_string(shape);
    s.seed = 10;
    EXPECT_NE(make_workload(s).compute_cycles(), a.compute_cycles());
  }
  EXPECT_THROW(parse_task_shape("gaussian"), std::invalid_argument);
  EXPECT_EQ(parse_task_shape("heavy"), TaskShape::HeavyTailed);
}

TEST(Params, DeclaredWithDefaults) {
  tlm::Config cfg;
  cfg.set("mpbr.sched.grts", false);
  cfg.set("mpbr.rttc.fifo_depth", 16);
  tlm::ParamRegistry reg(cfg);
  const ArrayConfig c = declare_array_params(reg);
  EXPECT_FALSE(c.sched.grts);
  EXPECT_TRUE(c.sched.gmac);
  EXPECT_EQ(c.fifo_depth, 16u);
  EXPECT_EQ(c.pes(), 48u);
  EXPECT_EQ(c.rttc, "at");
  EXPECT_NO_THROW(reg.check_unused());
  for (const char* k : {"mpbr.array.rows", "mpbr.array.cols", "mpbr.rttc.fidelity",
                        "mpbr.sched.conflict_penalty", "mpbr.sched.refresh_latency"})
    EXPECT_NE(reg.find(k), nullptr) << k;
}

TEST(Traces, VcdAndPerfettoWritten) {
  const std::string dir = RTLM_BINARY_DIR;
  WorkloadSpec s;
  s.tasks = 20;
  s.min_cycles = 5;
  s.max_cycles = 30;
  s.mem_per_kcycle = 50;
  const Workload w = make_workload(s);
  std::string vcd_text[2];
  int i = 0;
  for (const char* level : {"cycle", "at"}) {
    const std::string vpath = dir + "/mpbr_sched_" + level + ".vcd";
    const std::string ppath = dir + "/mpbr_sched_" + level + ".json";
    {
      tlm::Simulation sim;
      tlm::ParamRegistry reg;
      tlm::StatGroup st;
      tlm::trace::VcdWriter vcd(vpath);
      tlm::trace::PerfettoWriter pf(ppath);
      ModelContext ctx{sim, reg, st, &vcd, &pf, {}};
      ArrayConfig c;
      c.rows = 2;
      c.cols = 2;
      c.rttc = level;
      ArraySim a(ctx, c, w);
      sim.run();
      EXPECT_EQ(a.result().tasks, 20u);
      const auto* done = st.find("mpbr.array.tasks_done");
      ASSERT_NE(done, nullptr);
      EXPECT_EQ(st.to_json()["mpbr"]["array"]["tasks_done"]["value"], 20.0);
    }
    std::FILE* f = std::fopen(vpath.c_str(), "rb");
    ASSERT_NE(f, nullptr);
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) vcd_text[i].append(buf, n);
    std::fclose(f);
    EXPECT_NE(vcd_text[i].find("pointer"), std::string::npos);
    EXPECT_NE(vcd_text[i].find("pe3"), std::string::npos);
    ++i;
  }
  EXPECT_EQ(vcd_text[0], vcd_text[1]);  // the skipping level's trace is the same file
}

}  // namespace
}  // namespace rtlm::mpbr
