// The `mpbr` platform's traces (models/platforms/mpbr_platform.cpp, models/mpbr/array_sim.cpp):
// the VCD parses and carries the rotating pointer, the FIFO depth, each PE's state (idle /
// BBOX / triangle / shade / memory wait / access / done) and the bank-conflict count; the
// Perfetto trace has one slice per ray task on its PE's track. Also: splitting compute into
// stages changes no timing.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/mpbr/array_sim.hpp"
#include "models/platforms/platform.hpp"

namespace rtlm {
namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Enough of a VCD reader for these files; throws on anything it does not expect.
struct Vcd {
  std::map<std::string, std::vector<std::pair<std::uint64_t, std::uint64_t>>> changes;
  std::set<std::string> names;
};

Vcd parse_vcd(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> tok;
  for (std::string w; in >> w;) tok.push_back(w);
  Vcd v;
  std::map<std::string, std::string> name_of;
  std::vector<std::string> scope;
  std::size_t i = 0;
  auto next = [&]() -> const std::string& {
    if (i >= tok.size()) throw std::runtime_error("VCD ends early");
    return tok[i++];
  };
  for (bool defs = true; defs;) {
    const std::string w = next();
    if (w == "$date" || w == "$version" || w == "$timescale" || w == "$comment") {
      while (next() != "$end") {
      }
    } else if (w == "$scope") {
      next();
      scope.push_back(next());
      if (next() != "$end") throw std::runtime_error("bad $scope");
    } else if (w == "$upscope") {
      if (scope.empty() || next() != "$end") throw std::runtime_error("bad $upscope");
      scope.pop_back();
    } else if (w == "$var") {
      next();
      next();
      const std::string id = next();
      std::string full;
      for (const auto& s : scope) full += s + ".";
      full += next();
      while (next() != "$end") {
      }
      if (!v.names.insert(full).second) throw std::runtime_error("duplicate " + full);
      name_of[id] = full;
    } else if (w == "$enddefinitions") {
      if (next() != "$end" || !scope.empty()) throw std::runtime_error("bad $enddefinitions");
      defs = false;
    } else {
      throw std::runtime_error("header token " + w);
    }
  }
  std::uint64_t now = 0;
  bool have_time = false;
  while (i < tok.size()) {
    const std::string w = next();
    if (w[0] == '#') {
      const std::uint64_t t = std::stoull(w.substr(1));
      if (have_time && t < now) throw std::runtime_error("time goes backwards");
      now = t;
      have_time = true;
    } else if (w == "$dumpvars" || w == "$end") {
    } else if (w[0] == 'b') {
      const std::string id = next();
      if (!have_time || !name_of.contains(id)) throw std::runtime_error("bad change " + w);
      const std::string bits = w.substr(1);
      std::uint64_t val = bits.find_first_of("xz") == std::string::npos ? std::stoull(bits, nullptr, 2) : ~0ull;
      v.changes[name_of[id]].emplace_back(now, val);
    } else {
      throw std::runtime_error("body token " + w);
    }
  }
  return v;
}

struct PlatformRun {
  nlohmann::json summary;
  std::string vcd_path, json_path;
};

// Runs `frames` frames of the mpbr platform with both traces.
PlatformRun run_platform(const std::string& name, std::vector<std::pair<std::string, nlohmann::json>> set,
                 int frames) {
  PlatformRun out;
  out.vcd_path = std::string(RTLM_BINARY_DIR) + "/mpbr_platform_" + name + ".vcd";
  out.json_path = std::string(RTLM_BINARY_DIR) + "/mpbr_platform_" + name + ".json";
  tlm::Config config;
  for (auto& [k, v] : set) config.set(k, v);
  tlm::Simulation sim("test");
  tlm::ParamRegistry params(config);
  tlm::StatGroup stats;
  tlm::trace::VcdWriter vcd(out.vcd_path);
  tlm::trace::PerfettoWriter pf(out.json_path);
  ModelContext ctx{sim, params, stats, &vcd, &pf, {}};
  auto plat = find_platform("mpbr").build(ctx, "auto");
  params.check_unused();
  sim.spawn("frames", [&]() -> tlm::Co<void> {
    for (int f = 0; f < frames; ++f) co_await plat->frame(f);
  });
  sim.run();
  vcd.close(sim.now());
  pf.close();
  out.summary = plat->summary();
  return out;
}

TEST(MpbrTraces, VcdHasPointerFifoPeStatesAndConflicts) {
  const PlatformRun r = run_platform("vcd", {{"mpbr.workload.tasks", 240}}, 2);
  Vcd v;
  ASSERT_NO_THROW(v = parse_vcd(slurp(r.vcd_path)));
  for (const char* s : {"mpbr.rttc.pointer", "mpbr.rttc.fifo_depth", "mpbr.mem.conflicts",
                        "mpbr.pe0.state", "mpbr.pe47.state"})
    EXPECT_TRUE(v.names.contains(s)) << s;
  // The pointer visits PE c mod 48 in cycle c, from each frame's cycle 0.
  const tlm::Clock clk(148'000'000);
  const auto& ptr = v.changes["mpbr.rttc.pointer"];
  ASSERT_GT(ptr.size(), 1000u);
  for (std::uint64_t c = 0; c < 1000; ++c) {
    ASSERT_EQ(ptr[c].first, clk.cycle_start(c).value()) << c;
    ASSERT_EQ(ptr[c].second, c % 48) << c;
  }
  // Every state appears: 0 idle, 1 BBOX, 2 triangle, 3 shade, 4 memory wait, 5 access, 6 done;
  // within a task the evaluators come in order BBOX -> triangle -> shade.
  std::set<std::uint64_t> seen;
  std::size_t changes = 0;
  // Frame 1 starts at the instant frame 0 ends; a PE that finished in frame 0's last cycle
  // starts its frame-1 task at that same time stamp (one VCD change: shade -> BBOX).
  const std::uint64_t frame1 = clk.cycle_start(r.summary["frames"][0]["cycles"].get<std::uint64_t>()).value();
  for (int pe = 0; pe < 48; ++pe) {
    const auto& ch = v.changes["mpbr.pe" + std::to_string(pe) + ".state"];
    changes += ch.size();
    std::uint64_t stage = 0;
    for (const auto& [t, val] : ch) {
      ASSERT_LE(val, 6u) << "pe" << pe << " at " << t;
      seen.insert(val);
      if (val == 0 || val == 6 || t == frame1) stage = 0;
      if (val >= 1 && val <= 3) {
        EXPECT_GE(val, stage) << "pe" << pe << " at " << t << ": stage went backwards";
        stage = val;
      }
    }
  }
  EXPECT_EQ(seen, (std::set<std::uint64_t>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_GT(changes, 480u * 4);  // at least idle, three stages per task
  std::uint64_t depth_max = 0;
  for (const auto& [t, val] : v.changes["mpbr.rttc.fifo_depth"]) depth_max = std::max(depth_max, val);
  EXPECT_EQ(depth_max, r.summary["fifo"]["max_occupancy"].get<std::uint64_t>());
  EXPECT_GE(depth_max, 1u);
  // The conflict count runs on across frames and ends at the summary's total.
  const auto& conf = v.changes["mpbr.mem.conflicts"];
  ASSERT_FALSE(conf.empty());
  EXPECT_EQ(conf.back().second, r.summary["bank_conflicts"]["total"].get<std::uint64_t>());
  for (std::size_t k = 1; k < conf.size(); ++k) EXPECT_GT(conf[k].second, conf[k - 1].second);
}

TEST(MpbrTraces, BaselineConflictsAreTraced) {
  const PlatformRun r = run_platform("base", {{"mpbr.workload.tasks", 240},
                                      {"mpbr.sched.grts", false},
                                      {"mpbr.sched.gmac", false},
                                      {"mpbr.workload.aligned", true},
                                      {"mpbr.workload.mem_per_kcycle", 40}},
                             1);
  const Vcd v = parse_vcd(slurp(r.vcd_path));
  const std::uint64_t total = r.summary["bank_conflicts"]["total"].get<std::uint64_t>();
  EXPECT_GT(r.summary["bank_conflicts"]["write"].get<std::uint64_t>(), 0u);
  ASSERT_TRUE(v.changes.contains("mpbr.mem.conflicts"));
  EXPECT_EQ(v.changes.at("mpbr.mem.conflicts").back().second, total);
}

TEST(MpbrTraces, PerfettoHasOneSlicePerTaskOnItsPeTrack) {
  const int tasks = 240, frames = 2;
  const PlatformRun r = run_platform("pf", {{"mpbr.workload.tasks", tasks}}, frames);
  nlohmann::json doc;
  ASSERT_NO_THROW(doc = nlohmann::json::parse(slurp(r.json_path)));
  std::map<int, std::string> track;
  std::map<int, std::vector<std::pair<double, double>>> slices;
  std::set<std::pair<std::int64_t, std::int64_t>> task_ids;  // (run, task)
  double end_run0 = 0, start_run1 = 1e300;
  std::uint64_t busy[2] = {0, 0};
  for (const auto& e : doc["traceEvents"]) {
    if (e["ph"] == "M" && e["name"] == "thread_name") track[e["tid"].get<int>()] = e["args"]["name"];
    if (e["ph"] != "X") continue;
    const double ts = e["ts"].get<double>(), dur = e["dur"].get<double>();
    const std::int64_t run = e["args"]["run"], task = e["args"]["task"];
    EXPECT_EQ(e["name"], "task " + std::to_string(task));
    EXPECT_GT(dur, 0.0);
    EXPECT_TRUE(task_ids.insert({run, task}).second) << "task " << task << " twice";
    slices[e["tid"].get<int>()].emplace_back(ts, ts + dur);
    busy[run] += e["args"]["cycles"].get<std::uint64_t>();
    if (run == 0) end_run0 = std::max(end_run0, ts + dur);
    if (run == 1) start_run1 = std::min(start_run1, ts);
  }
  EXPECT_EQ(task_ids.size(), static_cast<std::size_t>(tasks * frames));
  EXPECT_LE(end_run0, start_run1 + 1e-9);  // frame 1 follows frame 0 on the time axis
  EXPECT_EQ(slices.size(), 48u);
  for (auto& [tid, v] : slices) {
    EXPECT_EQ(track[tid].rfind("mpbr.pe", 0), 0u) << track[tid];
    std::sort(v.begin(), v.end());
    for (std::size_t k = 1; k < v.size(); ++k)
      EXPECT_LE(v[k - 1].second, v[k].first + 1e-9) << track[tid] << ": slices overlap";
  }
  // The slices' cycles are the PEs' busy time: utilisation x cycles x PEs, per frame.
  for (int f = 0; f < frames; ++f) {
    const auto& fr = r.summary["frames"][f];
    const double want = fr["pe_utilisation"].get<double>() * fr["cycles"].get<double>() * 48;
    EXPECT_NEAR(static_cast<double>(busy[f]), want, 1e-6 * want) << "frame " << f;
  }
}

// Cutting compute phases into BBOX / triangle / shade stages adds no cycles: the schedule is
// identical, event for event, at both RTTC levels; the stage lengths follow the shares.
TEST(MpbrStages, SplitChangesNoTiming) {
  using namespace mpbr;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    WorkloadSpec s;
    s.shape = static_cast<TaskShape>(seed % 3);
    s.tasks = 200;
    s.min_cycles = 20;
    s.max_cycles = 400;
    s.mem_per_kcycle = 30;
    s.aligned_requests = seed % 2 == 0;
    s.seed = seed;
    const Workload plain = make_workload(s);
    s.bbox_share = 0.2;
    s.triangle_share = 0.5;
    const Workload split = make_workload(s);
    ASSERT_EQ(plain.compute_cycles(), split.compute_cycles());
    for (std::size_t t = 0; t < split.tasks.size(); ++t) {
      const RayTask& task = split.tasks[t];
      const std::uint64_t len = task.compute_cycles();
      std::uint64_t per[4] = {0, 0, 0, 0};
      int last = 0;
      for (const auto& ph : task.phases)
        if (ph.kind == TaskPhase::Kind::Compute) {
          const int st = static_cast<int>(ph.stage);
          ASSERT_GE(st, last) << "task " << t;
          ASSERT_NE(st, 0);
          last = st;
          per[st] += ph.cycles;
        }
      EXPECT_EQ(per[1], static_cast<std::uint64_t>(std::llround(len * 0.2))) << "task " << t;
      EXPECT_EQ(per[1] + per[2], static_cast<std::uint64_t>(std::llround(len * 0.7))) << "task " << t;
    }
    for (const char* level : {"cycle", "at"}) {
      ArrayConfig c;
      c.rows = 2;
      c.cols = 3;
      c.rttc = level;
      c.record_log = true;
      c.sched.grts = seed % 4 < 2;
      c.sched.gmac = seed % 3 != 0;
      const ArrayResult a = simulate_array(c, plain);
      const ArrayResult b = simulate_array(c, split);
      EXPECT_EQ(a.log, b.log) << "seed " << seed << " " << level;
      EXPECT_EQ(a.total_cycles, b.total_cycles);
    }
  }
}

}  // namespace
}  // namespace rtlm
