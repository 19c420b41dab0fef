// Mobile-PBR scheduling microbenchmarks (scripts/bench-mpbr, docs/mpbr-scheduling.md):
//   1. speedups of GRTS over the barrier baseline, GMAC over the conflicting baseline, and
//      both, on uniform / heavy-tailed / bimodal ray-task workloads with varied memory rates,
//      beside the paper's 42.8x (GRTS, total compute time) and 16x (GMAC, memory access time);
//   2. the event-skipping RTTC against the cycle-stepped one: equality verdict over random
//      workloads (every event at the same cycle) and the host-time speed ratio;
//   3. FIFO depth and array size sweeps.
//   bench_mpbr [--quick] [--json FILE]
// Exit status 1 when the RTTC levels disagree (the quick run is the CTest bench_mpbr.quick).
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "models/mpbr/array_sim.hpp"

using namespace rtlm::mpbr;

namespace {

struct Row {
  std::string benchmark, metric;
  double value;
  std::optional<double> published;
  std::string unit;
  double host_s;
};
std::vector<Row> rows;

void row(const std::string& b, const std::string& m, double v, std::optional<double> pub,
         const std::string& unit, double host) {
  rows.push_back({b, m, v, pub, unit, host});
  if (pub)
    std::printf("  %-44s %-26s %12.2f %-8s (paper %.1f)  host %.3f s\n", b.c_str(), m.c_str(), v,
                unit.c_str(), *pub, host);
  else
    std::printf("  %-44s %-26s %12.2f %-8s host %.3f s\n", b.c_str(), m.c_str(), v, unit.c_str(),
                host);
}

double ratio(std::uint64_t a, std::uint64_t b) {
  return b == 0 ? 0.0 : static_cast<double>(a) / static_cast<double>(b);
}

struct Case {
  std::string name;
  WorkloadSpec spec;
  std::uint32_t banks = 8;
  std::uint32_t penalty = 8;
};

ArrayResult run(const Workload& w, const Case& c, bool grts, bool gmac,
                const std::string& level = "at") {
  ArrayConfig a;
  a.rttc = level;
  a.banks = c.banks;
  a.sched.grts = grts;
  a.sched.gmac = gmac;
  a.sched.conflict_penalty = c.penalty;
  return simulate_array(a, w);
}

void speedups(bool quick) {
  std::printf("\n1. Scheduler speedups (8x6 array, event-skipping RTTC)\n");
  const std::uint32_t scale = quick ? 1 : 4;
  std::vector<Case> cases;
  auto add = [&](std::string name, TaskShape shape, std::uint32_t tasks, std::uint32_t lo,
                 std::uint32_t hi, double mem, double writes, bool aligned, std::uint32_t banks,
                 std::uint32_t penalty, double p_long = 0.05, double alpha = 1.2) {
    Case c;
    c.name = std::move(name);
    c.spec.shape = shape;
    c.spec.tasks = tasks * scale;
    c.spec.min_cycles = lo;
    c.spec.max_cycles = hi;
    c.spec.mem_per_kcycle = mem;
    c.spec.write_fraction = writes;
    c.spec.aligned_requests = aligned;
    c.spec.banks = banks;
    c.spec.long_fraction = p_long;
    c.spec.alpha = alpha;
    c.spec.seed = 42;
    c.banks = banks;
    c.penalty = penalty;
    cases.push_back(c);
  };
  using S = TaskShape;
  add("uniform 100-500 mem10", S::Uniform, 960, 100, 500, 10, 0.5, false, 8, 8);
  add("uniform 100-500 mem50 aligned 1bank", S::Uniform, 960, 100, 500, 50, 0.5, true, 1, 8);
  add("heavy a1.5 100-20k mem10", S::HeavyTailed, 960, 100, 20000, 10, 0.5, false, 8, 8, 0, 1.5);
  add("heavy a1.1 100-100k mem10", S::HeavyTailed, 960, 100, 100000, 10, 0.5, false, 8, 8, 0, 1.1);
  add("bimodal 5% 100/10k mem10", S::Bimodal, 960, 100, 10000, 10, 0.5, false, 8, 8, 0.05);
  add("bimodal 0.5% 100/100k mem2", S::Bimodal, 4800, 100, 100000, 2, 0.5, false, 8, 8, 0.005);
  add("bimodal 0.5% 20/100k mem2", S::Bimodal, 4800, 20, 100000, 2, 0.5, false, 8, 8, 0.005);
  add("bimodal 0.3% 20/300k mem0 (x10 tasks)", S::Bimodal, 48000, 20, 300000, 0, 0.5, false, 8, 8,
      0.003);
  add("lockstep 250 wr20 aligned 1bank p8", S::Uniform, 480, 250, 250, 20, 1.0, true, 1, 8);
  add("lockstep 250 wr20 aligned 1bank p32", S::Uniform, 480, 250, 250, 20, 1.0, true, 1, 32);
  add("lockstep 250 wr20 aligned 2bank p32", S::Uniform, 480, 250, 250, 20, 1.0, true, 2, 32);
  add("uniform 200-300 wr100 aligned 1bank p8", S::Uniform, 480, 200, 300, 100, 1.0, true, 1, 8);
  add("uniform 200-300 wr100 aligned 1bank p32", S::Uniform, 480, 200, 300, 100, 1.0, true, 1, 32);
  add("uniform 200-300 wr100 aligned 4bank p32", S::Uniform, 480, 200, 300, 100, 1.0, true, 4, 32);
  add("uniform 200-300 wr20 random 8bank p8", S::Uniform, 480, 200, 300, 20, 1.0, false, 8, 8);
  for (const Case& c : cases) {
    const auto t0 = std::chrono::steady_clock::now();
    const Workload w = make_workload(c.spec);
    const ArrayResult base = run(w, c, false, false);
    const ArrayResult grts = run(w, c, true, false);
    const ArrayResult gmac = run(w, c, false, true);
    const ArrayResult both = run(w, c, true, true);
    const double host =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string b = "speedup/" + c.name;
    row(b, "grts_total_compute_time", ratio(base.total_cycles, grts.total_cycles), 42.8, "x", host);
    if (base.mem_requests > 0) {
      row(b, "gmac_memory_access_time", ratio(base.mem_access_cycles, gmac.mem_access_cycles), 16,
          "x", host);
      row(b, "gmac_write_access_time", ratio(base.write_access_cycles, gmac.write_access_cycles),
          std::nullopt, "x", host);
      row(b, "baseline_conflicts", static_cast<double>(base.read_conflicts + base.write_conflicts),
          std::nullopt, "conflicts", host);
    }
    row(b, "both_total_time", ratio(base.total_cycles, both.total_cycles), std::nullopt, "x", host);
    row(b, "baseline_utilisation", 100 * base.utilisation(), std::nullopt, "%", host);
    row(b, "both_utilisation", 100 * both.utilisation(), std::nullopt, "%", host);
  }
}

// The cycle-stepped and event-skipping RTTCs on the same runs.
bool equality(bool quick) {
  std::printf("\n2. Event-skipping RTTC vs cycle-stepped\n");
  const auto t0 = std::chrono::steady_clock::now();
  const int seeds = quick ? 100 : 500;
  int mismatches = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    SplitMix64 rng(static_cast<std::uint64_t>(seed) * 31 + 7);
    ArrayConfig a;
    const bool full = seed % 10 == 0;
    a.rows = full ? 8 : static_cast<std::uint32_t>(rng.uniform(1, 4));
    a.cols = full ? 6 : static_cast<std::uint32_t>(rng.uniform(1, 4));
    a.fifo_depth = static_cast<std::uint32_t>(rng.uniform(0, 4));
    a.banks = static_cast<std::uint32_t>(rng.uniform(1, 4));
    a.sched.grts = rng.uniform(0, 1) == 1;
    a.sched.gmac = rng.uniform(0, 1) == 1;
    a.sched.write_latency = static_cast<std::uint32_t>(rng.uniform(1, 5));
    a.sched.conflict_penalty = static_cast<std::uint32_t>(rng.uniform(1, 12));
    a.record_log = true;
    WorkloadSpec s;
    s.shape = static_cast<TaskShape>(rng.uniform(0, 2));
    s.tasks = static_cast<std::uint32_t>(rng.uniform(1, full ? 300 : 60));
    s.min_cycles = static_cast<std::uint32_t>(rng.uniform(1, 50));
    s.max_cycles = s.min_cycles + static_cast<std::uint32_t>(rng.uniform(0, 500));
    s.mem_per_kcycle = static_cast<double>(rng.uniform(0, 80));
    s.write_fraction = rng.unit();
    s.banks = a.banks;
    s.aligned_requests = rng.uniform(0, 1) == 1;
    s.seed = static_cast<std::uint64_t>(seed);
    const Workload w = make_workload(s);
    a.rttc = "cycle";
    const ArrayResult x = simulate_array(a, w);
    a.rttc = "at";
    const ArrayResult y = simulate_array(a, w);
    if (x.log != y.log || x.total_cycles != y.total_cycles || x.pe_busy != y.pe_busy) {
      ++mismatches;
      std::printf("  MISMATCH seed %d\n", seed);
    }
  }
  const double host = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row("rttc/equality", "random_workloads", seeds, std::nullopt, "runs", host);
  row("rttc/equality", "identical", mismatches == 0 ? 1 : 0, std::nullopt, "bool", host);

  // Speed: PEs busy for hundreds of cycles per task.
  struct Speed {
    std::string name;
    std::uint32_t rows, cols, lo, hi;
    double mem;
  };
  const std::vector<Speed> speeds = {
      {"8x6 uniform 300-900 mem0", 8, 6, 300, 900, 0},
      {"8x6 uniform 300-900 mem2", 8, 6, 300, 900, 2},
      {"8x6 uniform 300-900 mem10", 8, 6, 300, 900, 10},
      {"8x6 uniform 1000-3000 mem2", 8, 6, 1000, 3000, 2},
      {"8x6 uniform 3000-9000 mem0", 8, 6, 3000, 9000, 0},
      {"4x3 uniform 300-900 mem2", 4, 3, 300, 900, 2},
      {"2x2 uniform 300-900 mem2", 2, 2, 300, 900, 2},
  };
  for (const Speed& sp : speeds) {
    WorkloadSpec s;
    s.tasks = (quick ? 480 : 48000) * sp.rows * sp.cols / 48;
    s.min_cycles = sp.lo;
    s.max_cycles = sp.hi;
    s.mem_per_kcycle = sp.mem;
    const Workload w = make_workload(s);
    ArrayConfig a;
    a.rows = sp.rows;
    a.cols = sp.cols;
    // Host time per run, averaged over at least ~0.1 s of runs of each level, the two levels
    // alternating, so both see the same load on the shared cores (a single run of the
    // skipping level lasts milliseconds: one descheduling would double it).
    a.rttc = "cycle";
    ArrayResult x = simulate_array(a, w);
    a.rttc = "at";
    ArrayResult y = simulate_array(a, w);
    double tx = x.host_seconds, ty = y.host_seconds;
    int nx = 1, ny = 1;
    const double budget = quick ? 0.0 : 0.1;
    while (tx < budget || ty < budget) {
      if (tx < budget) {
        a.rttc = "cycle";
        tx += simulate_array(a, w).host_seconds;
        ++nx;
      }
      a.rttc = "at";
      for (int k = 0; k < 4 && ty < budget; ++k, ++ny) ty += simulate_array(a, w).host_seconds;
    }
    x.host_seconds = tx / nx;
    y.host_seconds = ty / ny;
    const bool same = x.total_cycles == y.total_cycles && x.pe_busy == y.pe_busy &&
                      x.mem_access_cycles == y.mem_access_cycles;
    if (!same) ++mismatches;
    const std::string b = "rttc/speed/" + sp.name;
    row(b, "host_ratio_cycle_over_at", x.host_seconds / y.host_seconds, std::nullopt, "x",
        x.host_seconds + y.host_seconds);
    row(b, "visited_ratio", ratio(x.visited_cycles, y.visited_cycles), std::nullopt, "x",
        x.host_seconds + y.host_seconds);
    row(b, "cycle_mcycles_per_s", static_cast<double>(x.total_cycles) / x.host_seconds / 1e6,
        std::nullopt, "Mcyc/s", x.host_seconds);
    row(b, "at_mcycles_per_s", static_cast<double>(y.total_cycles) / y.host_seconds / 1e6,
        std::nullopt, "Mcyc/s", y.host_seconds);
    row(b, "identical", same ? 1 : 0, std::nullopt, "bool", 0);
  }
  return mismatches == 0;
}

void sweeps(bool quick) {
  std::printf("\n3. Sweeps (GRTS + GMAC)\n");
  WorkloadSpec s;
  s.tasks = quick ? 960 : 4800;
  s.min_cycles = 50;
  s.max_cycles = 250;
  s.mem_per_kcycle = 40;
  s.write_fraction = 1.0;
  s.banks = 2;
  const Workload w = make_workload(s);
  for (std::uint32_t depth : {1u, 2u, 4u, 8u, 16u, 32u, 48u, 64u}) {
    ArrayConfig a;
    a.fifo_depth = depth;
    a.banks = 2;
    a.sched.write_latency = 2;
    const ArrayResult r = simulate_array(a, w);
    const std::string b = "sweep/fifo_depth/" + std::to_string(depth);
    row(b, "tasks_per_kcycle", 1000.0 * ratio(r.tasks, r.total_cycles), std::nullopt, "tasks/kc",
        r.host_seconds);
    row(b, "fifo_full_drops", static_cast<double>(r.rttc_full_drops), std::nullopt, "drops",
        r.host_seconds);
  }
  struct Size {
    std::uint32_t rows, cols;
  };
  WorkloadSpec t;
  t.shape = TaskShape::HeavyTailed;
  t.min_cycles = 100;
  t.max_cycles = 20000;
  t.alpha = 1.5;
  t.mem_per_kcycle = 10;
  for (Size z : {Size{2, 2}, Size{4, 3}, Size{8, 6}, Size{12, 8}, Size{16, 12}}) {
    const std::uint32_t n = z.rows * z.cols;
    t.tasks = (quick ? 20 : 60) * n;
    const Workload wl = make_workload(t);
    const std::string b = "sweep/array/" + std::to_string(z.rows) + "x" + std::to_string(z.cols);
    double host = 0;
    for (bool on : {false, true}) {
      ArrayConfig a;
      a.rows = z.rows;
      a.cols = z.cols;
      a.sched.grts = on;
      a.sched.gmac = on;
      const ArrayResult r = simulate_array(a, wl);
      host += r.host_seconds;
      row(b, on ? "grts_gmac_tasks_per_kcycle" : "baseline_tasks_per_kcycle",
          1000.0 * ratio(r.tasks, r.total_cycles), std::nullopt, "tasks/kc", r.host_seconds);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::string json_path;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      quick = true;
    } else if (std::strcmp(argv[i], "--json") == 0 && i + 1 < argc) {
      json_path = argv[++i];
    } else {
      std::fprintf(stderr, "usage: bench_mpbr [--quick] [--json FILE]\n");
      return 2;
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  speedups(quick);
  const bool equal = equality(quick);
  sweeps(quick);
  std::printf("\ntotal host time %.1f s; RTTC levels %s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              equal ? "identical" : "DIFFER");
  if (!json_path.empty()) {
    nlohmann::json out = nlohmann::json::array();
    for (const Row& r : rows)
      out.push_back({{"name", r.benchmark},
                     {"metric", r.metric},
                     {"value", r.value},
                     {"published", r.published ? nlohmann::json(*r.published) : nlohmann::json()},
                     {"unit", r.unit},
                     {"host_s", r.host_s}});
    // The bench schema (docs/performance.md); scripts/bench-mpbr adds machine, commit, date.
    const nlohmann::json doc = {{"schema", "rtlm-bench/1"},
                                {"bench", "mpbr"},
                                {"command", nullptr},
                                {"date", nullptr},
                                {"commit", nullptr},
                                {"machine", nlohmann::json::object()},
                                {"params", {{"quick", quick}}},
                                {"rows", out}};
    std::ofstream(json_path) << doc.dump(1) << "\n";
  }
  return equal ? 0 : 1;
}
