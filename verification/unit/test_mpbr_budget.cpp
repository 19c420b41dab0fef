// The Mobile-PBR cycle budget's accounting (firmware/mpbr/pe_cycles.hpp; docs/mpbr-budget.md):
// a frame's PE-cycles by task kind and by stage. The identity under test, at every level:
//   by stage: sum of the busy stages + idle between tasks + idle after the last task = PEs x frame
//   by kind:  sum of the task kinds + idle                                            = PEs x frame
// and per kind, busy = compute + requests x latency + waits, against the array's own count.
// Also: the accounting class changes nothing in the schedule, and scripts/mpbr-budget turns a
// run into the document (bad inputs exit 2).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "firmware/mpbr/pe_cycles.hpp"
#include "firmware/mpbr/rt_kernel.hpp"
#include "models/mpbr/array_sim.hpp"
#include "models/mpbr/lt_schedule.hpp"
#include "scenes/mpbr/procedural.hpp"
#include "verification/support/rtlm_cli.hpp"

namespace {

using namespace rtlm::mpbr;
namespace sm = rtlm::scenes::mpbr;
namespace fs = std::filesystem;

// The torus knot at 6 % of the synthetic room's view: every task kind but refraction, ~6 k tasks.
const RtScene& scene() {
  static const RtScene s = [] {
    sm::SyntheticScene sc = sm::synthetic_indoor({});
    sm::PlacementParams pp;
    pp.view_share = 0.06;
    return make_rt_scene(std::move(sc.maps), std::move(sc.camera_image), sc.floor,
                         sm::builtin_object("builtin:torus-knot"), pp, {}, PartitionParams{});
  }();
  return s;
}

RtFrame render(const RtKernelParams& p = {}) {
  return RtKernel(scene(), p, PcuParams{}, PpcdParams{}).render(false);
}

std::uint64_t sum_stages(const PeCycles& p) {
  std::uint64_t n = p.idle_between_tasks + p.idle_after_last_task;
  for (std::size_t s = 0; s < kBudgetStages; ++s) n += p.stage(static_cast<BudgetStage>(s));
  return n;
}

std::uint64_t sum_kinds(const PeCycles& p) {
  std::uint64_t n = p.idle();
  for (std::size_t k = 0; k < kTaskKinds; ++k) n += p.kind(static_cast<TaskKind>(k));
  return n;
}

// The identity, and no category wrapped below zero (unsigned: a negative would be huge).
void expect_identity(const PeCycles& p, const ArrayResult& r, std::uint32_t pes) {
  EXPECT_EQ(p.pes, pes);
  EXPECT_EQ(p.frame_cycles, r.total_cycles);
  EXPECT_EQ(p.total(), std::uint64_t{pes} * r.total_cycles);
  EXPECT_EQ(sum_stages(p), p.total());
  EXPECT_EQ(sum_kinds(p), p.total());
  for (const auto& row : p.kind_stage)
    for (auto v : row) EXPECT_LE(v, p.total());
  EXPECT_LE(p.idle_between_tasks, p.total());
  EXPECT_LE(p.idle_after_last_task, p.total());
  std::uint64_t busy = 0, idle = 0;
  for (std::size_t i = 0; i < r.pe_busy.size(); ++i) {
    busy += r.pe_busy[i];
    idle += r.pe_idle[i];
  }
  EXPECT_EQ(p.busy(), busy);
  EXPECT_EQ(p.idle(), idle);  // the report's per-PE idle, split in two
}

TEST(MpbrBudget, ByStageAndByKindEachSumToThePeCyclesOfTheFrameAtEveryLevel) {
  const RtFrame f = render();
  ArrayConfig cfg;
  const ArrayResult at = simulate_array(cfg, f.workload);
  const ArrayResult lt = lt_schedule(cfg, f.workload);
  const ArrayResult fn = functional_schedule(cfg, f.workload);
  for (const ArrayResult* r : {&at, &lt, &fn}) {
    SCOPED_TRACE(r->rttc_level);
    const PeCycles p = pe_cycles(f.stats, *r, cfg.sched);
    expect_identity(p, *r, cfg.pes());
  }
  // Every kind the frame has got cycles; refraction (none on the knot) got none.
  const PeCycles p = pe_cycles(f.stats, at, cfg.sched);
  EXPECT_GT(p.kind(TaskKind::Primary), 0u);
  EXPECT_GT(p.kind(TaskKind::Shadow), 0u);
  EXPECT_GT(p.kind(TaskKind::Reflection), 0u);
  EXPECT_GT(p.kind(TaskKind::BackgroundShadow), 0u);
  EXPECT_GT(p.kind(TaskKind::Composite), 0u);
  EXPECT_EQ(f.stats.refraction_tasks, 0u);
  EXPECT_EQ(p.kind(TaskKind::Refraction), 0u);
  EXPECT_GT(p.stage(BudgetStage::Tie), 0u);
  EXPECT_GT(p.stage(BudgetStage::March), 0u);
  // GMAC makes writes wait for the RTTC's pointer (at); lt charges latency only.
  EXPECT_GT(p.stage(BudgetStage::WriteStall), 0u);
  const PeCycles pl = pe_cycles(f.stats, lt, cfg.sched);
  EXPECT_EQ(pl.stage(BudgetStage::ReadStall) + pl.stage(BudgetStage::WriteStall), 0u);
  // Same compute and latency on every schedule: only stalls and idle differ.
  for (BudgetStage s : {BudgetStage::RaySetup, BudgetStage::Bbie, BudgetStage::Tie, BudgetStage::ObjmemLoad,
                        BudgetStage::PamemRead, BudgetStage::Shading, BudgetStage::March, BudgetStage::ResultWrite})
    EXPECT_EQ(p.stage(s), pl.stage(s)) << to_string(s);
}

TEST(MpbrBudget, TheLedgerMatchesTheTasksPhases) {
  const RtFrame f = render();
  std::array<std::uint64_t, kTaskKinds> compute{}, requests{}, writes{}, tasks{};
  for (const RayTask& t : f.workload.tasks) {
    ASSERT_LT(t.account, kTaskKinds);
    ++tasks[t.account];
    for (const TaskPhase& ph : t.phases) {
      if (ph.kind == TaskPhase::Kind::Compute) compute[t.account] += ph.cycles;
      else ++requests[t.account];
      if (ph.kind == TaskPhase::Kind::Write) ++writes[t.account];
    }
  }
  std::uint64_t all = 0;
  for (std::size_t k = 0; k < kTaskKinds; ++k) {
    SCOPED_TRACE(to_string(static_cast<TaskKind>(k)));
    const KindLedger& l = f.stats.ledger[k];
    EXPECT_EQ(l.compute_cycles(), compute[k]);
    EXPECT_EQ(l.request_count(), requests[k]);
    EXPECT_EQ(l.requests[static_cast<std::size_t>(Request::Write)], writes[k]);
    EXPECT_EQ(writes[k], tasks[k]);  // one result write per task
    all += l.compute_cycles();
  }
  const auto& st = f.stats;
  EXPECT_EQ(all, st.bbox_cycles + st.triangle_cycles + st.shade_cycles);
  EXPECT_EQ(tasks[static_cast<std::size_t>(TaskKind::Primary)], st.primary_tasks);
  EXPECT_EQ(tasks[static_cast<std::size_t>(TaskKind::Shadow)], st.shadow_tasks);
  EXPECT_EQ(tasks[static_cast<std::size_t>(TaskKind::Reflection)], st.reflection_tasks);
  EXPECT_EQ(tasks[static_cast<std::size_t>(TaskKind::BackgroundShadow)], st.background_shadow_tasks);
  EXPECT_EQ(tasks[static_cast<std::size_t>(TaskKind::Composite)], st.composite_tasks);
  // The requests by type are the kernel's own counts.
  std::uint64_t pamem = 0, segments = 0;
  for (const KindLedger& l : st.ledger) {
    pamem += l.requests[static_cast<std::size_t>(Request::PamemRead)];
    segments += l.requests[static_cast<std::size_t>(Request::SegmentRead)];
  }
  EXPECT_EQ(pamem, st.pamem_reads);
  EXPECT_EQ(segments, st.segment_loads);
}

TEST(MpbrBudget, TheBaselineStallsAndWaitsAndStillAddsUp) {
  const RtFrame f = render();
  ArrayConfig base;
  base.sched.grts = false;
  base.sched.gmac = false;
  const ArrayResult r = simulate_array(base, f.workload);
  ASSERT_GT(r.read_conflicts + r.write_conflicts, 0u);
  const PeCycles p = pe_cycles(f.stats, r, base.sched);
  expect_identity(p, r, base.pes());
  // Conflicts cost conflict_penalty cycles each, counted as stalls.
  EXPECT_GE(p.stage(BudgetStage::ReadStall) + p.stage(BudgetStage::WriteStall),
            (r.read_conflicts + r.write_conflicts) * base.sched.conflict_penalty);
  // Barrier rounds leave PEs idle between their tasks.
  EXPECT_GT(p.idle_between_tasks, 0u);
  // The cycle-stepped reference gives the same split as at, with and without GRTS and GMAC (a
  // slice keeps the cycle level quick).
  Workload slice;
  slice.tasks.assign(f.workload.tasks.begin(), f.workload.tasks.begin() + 1200);
  for (bool on : {false, true}) {
    SCOPED_TRACE(on ? "grts+gmac" : "baseline");
    ArrayConfig at = base;
    at.sched.grts = at.sched.gmac = on;
    ArrayConfig cyc = at;
    cyc.rttc = "cycle";
    const ArrayResult a = simulate_array(at, slice), c = simulate_array(cyc, slice);
    ASSERT_EQ(a.total_cycles, c.total_cycles);
    EXPECT_EQ(a.account_busy, c.account_busy);
    EXPECT_EQ(a.account_read_wait, c.account_read_wait);
    EXPECT_EQ(a.account_write_wait, c.account_write_wait);
    EXPECT_EQ(a.pe_last_end, c.pe_last_end);
    RtFrameStats ledger;  // the slice's own ledger, from its phases
    for (const RayTask& t : slice.tasks)
      for (const TaskPhase& ph : t.phases) {
        KindLedger& l = ledger.ledger[t.account];
        if (ph.kind == TaskPhase::Kind::Compute) l.compute[static_cast<std::size_t>(CostItem::Tie)] += ph.cycles;
        else ++l.requests[static_cast<std::size_t>(ph.kind == TaskPhase::Kind::Write ? Request::Write : Request::PamemRead)];
      }
    expect_identity(pe_cycles(ledger, c, cyc.sched), c, cyc.pes());
  }
}

TEST(MpbrBudget, UnpartitionedTraversalsAreSplitIntoBoxAndTriangleTests) {
  RtKernelParams np;
  np.partitioning = false;
  const RtFrame f = render(np);
  ArrayConfig cfg;
  const ArrayResult r = lt_schedule(cfg, f.workload);
  const PeCycles p = pe_cycles(f.stats, r, cfg.sched);
  expect_identity(p, r, cfg.pes());
  EXPECT_GT(p.stage(BudgetStage::Bbie), 0u);
  EXPECT_GT(p.stage(BudgetStage::Tie), p.stage(BudgetStage::Bbie));
  EXPECT_EQ(p.stage(BudgetStage::Traversal), 0u);  // no hierarchy to walk
}

TEST(MpbrBudget, TheAccountingClassChangesNothingInTheSchedule) {
  const RtFrame f = render();
  Workload plain = f.workload;
  for (RayTask& t : plain.tasks) t.account = 0;
  ArrayConfig cfg;
  cfg.record_log = true;
  for (bool grts : {true, false}) {
    cfg.sched.grts = grts;
    cfg.sched.gmac = grts;
    const ArrayResult a = simulate_array(cfg, f.workload), b = simulate_array(cfg, plain);
    EXPECT_EQ(a.total_cycles, b.total_cycles);
    EXPECT_EQ(a.pe_busy, b.pe_busy);
    EXPECT_EQ(a.mem_access_cycles, b.mem_access_cycles);
    EXPECT_EQ(a.read_conflicts + a.write_conflicts, b.read_conflicts + b.write_conflicts);
    EXPECT_EQ(a.log, b.log);
    // Everything on class 0 instead: the same sums.
    std::uint64_t busy = 0;
    for (auto v : a.account_busy) busy += v;
    EXPECT_EQ(b.account_busy[0], busy);
  }
  // A class past kAccounts is refused, at every level.
  Workload badw = f.workload;
  badw.tasks[0].account = kAccounts;
  EXPECT_THROW(simulate_array(ArrayConfig{}, badw), std::invalid_argument);
  EXPECT_THROW(lt_schedule(ArrayConfig{}, badw), std::invalid_argument);
}

TEST(MpbrBudget, AccountsThatDoNotReconcileAreAnError) {
  const RtFrame f = render();
  ArrayConfig cfg;
  const ArrayResult r = lt_schedule(cfg, f.workload);
  ArrayResult off = r;
  ++off.account_busy[static_cast<std::size_t>(TaskKind::Shadow)];
  EXPECT_THROW(pe_cycles(f.stats, off, cfg.sched), std::logic_error);
  off = r;
  off.account_busy[kTaskKinds] = 1;  // a class the kernel never uses
  EXPECT_THROW(pe_cycles(f.stats, off, cfg.sched), std::logic_error);
  off = r;
  off.pe_last_end[3] = r.total_cycles + 1;  // a task ending after the frame
  EXPECT_THROW(pe_cycles(f.stats, off, cfg.sched), std::logic_error);
  RtFrameStats ledger = f.stats;
  ++ledger.ledger[0].compute[static_cast<std::size_t>(CostItem::Tie)];
  EXPECT_THROW(pe_cycles(ledger, r, cfg.sched), std::logic_error);
}

// ---- the platform and the script ---------------------------------------------------------

// A small closed mesh standing in for a Table II file (the script needs NAME.obj under --assets).
void write_octahedron(const fs::path& p) {
  std::ofstream f(p);
  f << "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n"
       "f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";
}

TEST(MpbrBudget, TheReportCarriesTheSplitAndTheScriptWritesTheDocument) {
  const fs::path d = rtlm::testing::scratch("mpbr-budget");
  const fs::path assets = d / "assets";
  fs::create_directories(assets);
  write_octahedron(assets / "woody.obj");
  // The platform: summary.pe_cycles sums to pes x frame cycles.
  const auto run = rtlm::testing::run_rtlm(
      "run mpbr-woody --assets " + assets.string() + " --frames 1 --set mpbr.object.view_share=0.05 -q --out " +
          (d / "run").string(),
      d);
  ASSERT_EQ(run.code, 0) << run.err;
  const nlohmann::json s = rtlm::testing::read_json(d / "run" / "report.json")["summary"];
  const nlohmann::json& pc = s["pe_cycles"];
  ASSERT_TRUE(pc.is_object()) << s.dump();
  const auto total = pc["total"].get<std::uint64_t>();
  EXPECT_EQ(total, pc["pes"].get<std::uint64_t>() * static_cast<std::uint64_t>(s["frame_cycles"].get<double>()));
  for (const char* split : {"by_stage", "by_kind"}) {
    std::uint64_t n = 0;
    for (const auto& [k, v] : pc[split].items()) n += v.get<std::uint64_t>();
    EXPECT_EQ(n, total) << split;
  }
  EXPECT_EQ(pc["by_kind"].size(), kTaskKinds + 1);
  EXPECT_EQ(pc["by_stage"].size(), kBudgetStages + 2);

  // The script, with the .venv's Python (scripts/setup).
  const fs::path py = fs::path(RTLM_SOURCE_DIR) / ".venv" / "bin" / "python";
  if (!fs::exists(py)) GTEST_SKIP() << "no " << py << " (scripts/setup creates it)";
  // The repository's copy of the rates (the brief's shared file may not be beside a clone).
  const std::string script = py.string() + " " + RTLM_SOURCE_DIR + "/scripts/mpbr-budget --published " +
                             RTLM_SOURCE_DIR + "/verification/calibration/targets.json";
  const std::string rtlm = std::string(RTLM_BINARY_DIR) + "/rtlm";
  auto sh = [&](const std::string& args) {
    return rtlm::testing::exit_code(std::system((script + " " + args + " >" + (d / "out.txt").string() + " 2>" +
                                                 (d / "err.txt").string()).c_str()));
  };
  const std::string doc = (d / "budget.md").string(), img = (d / "img").string();
  // Bad inputs: exit 2 with a message naming what is wrong.
  struct Bad {
    std::string args, says;
  };
  for (const Bad& b : {Bad{"--rtlm " + (d / "no-rtlm").string(), "no rtlm binary"},
                       Bad{"--rtlm " + rtlm + " --assets " + (d / "no-assets").string(), "is not a folder"},
                       Bad{"--rtlm " + rtlm + " --assets " + assets.string() + " --meshes cow", "no published rate"},
                       Bad{"--rtlm " + rtlm + " --assets " + assets.string() + " --meshes beetle", "no beetle.obj"}}) {
    EXPECT_EQ(sh(b.args + " --doc " + doc), 2) << b.args;
    EXPECT_NE(rtlm::testing::slurp(d / "err.txt").find(b.says), std::string::npos)
        << b.args << ": " << rtlm::testing::slurp(d / "err.txt");
  }
  EXPECT_FALSE(fs::exists(doc));
  ASSERT_EQ(sh("--rtlm " + rtlm + " --assets " + assets.string() +
               " --meshes woody --set mpbr.object.view_share=0.05 --doc " + doc + " --img-dir " + img +
               " --json " + (d / "budget.json").string()),
            0)
      << rtlm::testing::slurp(d / "err.txt");
  const std::string md = rtlm::testing::slurp(doc);
  EXPECT_NE(md.find("Generated by `scripts/mpbr-budget`"), std::string::npos);
  EXPECT_TRUE(fs::exists(fs::path(img) / "mpbr-budget.png"));
  EXPECT_TRUE(fs::exists(fs::path(img) / "mpbr-budget-woody.png"));
  // The budget is 48 x 148 MHz / 79 fps (Table II, woody) and the ratio is the model's total over it.
  const nlohmann::json out = rtlm::testing::read_json(d / "budget.json");
  ASSERT_EQ(out["meshes"].size(), 1u);
  const nlohmann::json& m = out["meshes"][0];
  EXPECT_NEAR(m["budget"].get<double>(), 48 * 148e6 / 79, 1e-3);
  EXPECT_EQ(m["total"].get<std::uint64_t>(), total);
  EXPECT_NEAR(m["ratio"].get<double>(), static_cast<double>(total) / (48 * 148e6 / 79), 1e-9);
  EXPECT_NE(md.find("89\u202f924\u202f051"), std::string::npos) << "the budget in the table";
}

}  // namespace
