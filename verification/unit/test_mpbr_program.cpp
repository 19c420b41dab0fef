// The RT kernel as the program the array runs (firmware/mpbr/rt_kernel.hpp, RtProgram): tasks
// computed when a PE takes them, children released only when their parent's completion reaches
// GRTS, OBJMEM residency per PE, per-stage widths, the image independent of the schedule, and
// `cycle` equal to `at` on the program.
#include <gtest/gtest.h>

#include <map>
#include <vector>

#include "firmware/mpbr/rt_kernel.hpp"
#include "models/mpbr/array_sim.hpp"
#include "models/mpbr/lt_schedule.hpp"
#include "scenes/mpbr/procedural.hpp"
#include "verification/support/mpbr_small_scene.hpp"

namespace {

using namespace rtlm::mpbr;
namespace sm = rtlm::scenes::mpbr;

using Small = rtlm::testing::SmallRtScene;

const Small& knot() {
  static const Small s(sm::builtin_object("builtin:torus-knot"), 0.06);
  return s;
}
const Small& spheres() {
  static const Small s(sm::builtin_object("builtin:spheres"), 0.1);
  return s;
}

std::size_t differing_pixels(const rtlm::scenes::Image& a, const rtlm::scenes::Image& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < 3 * a.pixels(); ++i)
    if (a.rgb[i] != b.rgb[i]) ++n;
  return n;
}

struct FrameRun {
  ArrayResult r;
  RtFrame f;
  std::vector<RtProgram::Ran> ran;
};

// One frame of the program on the array at `level` ("cycle", "at", "lt", "functional").
FrameRun run_on(const RtKernel& k, const std::string& level, ArrayConfig cfg, ArrayObjmem* mem = nullptr,
           bool record = true) {
  ArrayObjmem own;
  RtProgram prog(k, mem ? *mem : own, record);
  FrameRun out;
  if (level == "lt") {
    out.r = lt_schedule(cfg, prog);
  } else if (level == "functional") {
    out.r = functional_schedule(cfg, prog);
  } else {
    cfg.rttc = level;
    cfg.record_log = record;
    out.r = simulate_array(cfg, prog);
  }
  out.ran = prog.ran();
  out.f = prog.finish();
  return out;
}

ArrayConfig baseline() {
  ArrayConfig c;
  c.sched.grts = false;
  c.sched.gmac = false;
  return c;
}

TEST(MpbrRtProgram, TheImageDoesNotDependOnTheSchedule) {
  const RtKernel k(spheres().scene, {}, PcuParams{}, PpcdParams{});
  const RtFrame ref = k.render(false);
  ASSERT_GT(ref.stats.reflection_tasks + ref.stats.refraction_tasks, 0u);
  ASSERT_GT(ref.stats.composite_tasks, 0u);
  for (const auto& [level, cfg] : std::vector<std::pair<std::string, ArrayConfig>>{
           {"at", ArrayConfig{}}, {"at", baseline()}, {"lt", ArrayConfig{}}, {"lt", baseline()},
           {"functional", ArrayConfig{}}}) {
    SCOPED_TRACE(level + (cfg.sched.grts ? " grts" : " barrier"));
    const FrameRun r = run_on(k, level, cfg, nullptr, false);
    EXPECT_EQ(differing_pixels(ref.image, r.f.image), 0u);
    EXPECT_EQ(r.r.tasks, ref.workload.tasks.size());
    EXPECT_EQ(r.f.stats.tie, ref.stats.tie);  // the same rays, whichever PE traced them
    EXPECT_EQ(r.f.stats.shadow_tasks, ref.stats.shadow_tasks);
  }
}

// Each task's (start, done) cycles from the array's log: the k-th TaskStart/TaskDone of a PE is
// the k-th task that PE took.
std::map<std::uint64_t, std::pair<std::uint64_t, std::uint64_t>> task_cycles(const FrameRun& r) {
  std::map<std::uint32_t, std::vector<std::uint64_t>> by_pe;  // task ids in take order
  for (const auto& t : r.ran) by_pe[t.pe].push_back(t.id);
  std::map<std::uint32_t, std::size_t> starts, dones;
  std::map<std::uint64_t, std::pair<std::uint64_t, std::uint64_t>> out;
  for (const LogEvent& e : r.r.log) {
    if (e.kind == EventKind::TaskStart) out[by_pe[e.pe].at(starts[e.pe]++)].first = e.cycle;
    if (e.kind == EventKind::TaskDone) out[by_pe[e.pe].at(dones[e.pe]++)].second = e.cycle;
  }
  return out;
}

TEST(MpbrRtProgram, AChildNeverStartsBeforeItsParentIsDone) {
  const RtKernel k(spheres().scene, {}, PcuParams{}, PpcdParams{});
  for (const ArrayConfig& cfg : {ArrayConfig{}, baseline()}) {
    SCOPED_TRACE(cfg.sched.grts ? "grts" : "barrier");
    const FrameRun r = run_on(k, "at", cfg);
    const auto cyc = task_cycles(r);
    ASSERT_EQ(cyc.size(), r.ran.size());
    std::size_t children = 0;
    std::map<TaskKind, std::size_t> kinds;
    for (const auto& t : r.ran) {
      if (t.parent < 0) continue;
      ++children;
      ++kinds[t.kind];
      const auto& parent = r.ran[static_cast<std::size_t>(t.parent)];
      const auto pc = cyc.at(parent.id), cc = cyc.at(t.id);
      ASSERT_LT(pc.first, pc.second);
      // Released when GRTS learned the parent was done; taken after that; started later still.
      ASSERT_GE(parent.released, pc.second) << "task " << t.id;
      ASSERT_GE(t.cycle, parent.released) << "task " << t.id;
      ASSERT_GT(cc.first, pc.second) << "task " << t.id << " starts before its parent " << parent.id;
    }
    EXPECT_GT(children, 100u);
    EXPECT_GT(kinds[TaskKind::Shadow], 0u);
    EXPECT_GT(kinds[TaskKind::Reflection], 0u);
    EXPECT_GT(kinds[TaskKind::Refraction], 0u);
    EXPECT_GT(kinds[TaskKind::BackgroundShadow], 0u);  // after primaries that missed the object
    EXPECT_GT(kinds[TaskKind::Composite], 0u);
  }
}

TEST(MpbrRtProgram, CycleAndAtAreEqualOnTheProgram) {
  const RtKernel k(knot().scene, {}, PcuParams{}, PpcdParams{});
  for (const ArrayConfig& cfg : {ArrayConfig{}, baseline()}) {
    SCOPED_TRACE(cfg.sched.grts ? "grts" : "barrier");
    const FrameRun a = run_on(k, "at", cfg), c = run_on(k, "cycle", cfg);
    EXPECT_EQ(a.r.total_cycles, c.r.total_cycles);
    EXPECT_EQ(a.r.read_conflicts + a.r.write_conflicts, c.r.read_conflicts + c.r.write_conflicts);
    EXPECT_EQ(a.r.pe_busy, c.r.pe_busy);
    EXPECT_TRUE(a.r.log == c.r.log);
    EXPECT_EQ(a.f.stats.segment_loads, c.f.stats.segment_loads);
    EXPECT_EQ(differing_pixels(a.f.image, c.f.image), 0u);
    ASSERT_EQ(a.ran.size(), c.ran.size());
    for (std::size_t i = 0; i < a.ran.size(); ++i) {
      ASSERT_EQ(a.ran[i].pe, c.ran[i].pe) << i;
      ASSERT_EQ(a.ran[i].cycle, c.ran[i].cycle) << i;
    }
  }
}

TEST(MpbrRtProgram, AResidentSegmentIsNotReloaded) {
  RtKernelParams chain_p;
  chain_p.segment_load = SegmentLoad::Chain;
  const RtKernel resident(knot().scene, {}, PcuParams{}, PpcdParams{});
  const RtKernel chain(knot().scene, chain_p, PcuParams{}, PpcdParams{});
  ArrayObjmem mem;
  const FrameRun r1 = run_on(resident, "at", ArrayConfig{}, &mem, false);
  const FrameRun ch = run_on(chain, "at", ArrayConfig{}, nullptr, false);
  // Every leaf visit either finds its segment or loads it; chain loads on every visit.
  EXPECT_EQ(ch.f.stats.segment_hits, 0u);
  EXPECT_GT(r1.f.stats.segment_hits, 0u);
  EXPECT_EQ(r1.f.stats.segment_hits + r1.f.stats.segment_loads, ch.f.stats.segment_loads);
  EXPECT_LT(r1.f.stats.segment_loads, ch.f.stats.segment_loads);
  EXPECT_EQ(r1.f.stats.tie, ch.f.stats.tie);
  // Fewer loads: fewer segment requests and cycles.
  const auto item = static_cast<std::size_t>(CostItem::SegmentLoad);
  std::uint64_t l1 = 0, lc = 0;
  for (std::size_t kk = 0; kk < kTaskKinds; ++kk) {
    l1 += r1.f.stats.ledger[kk].compute[item];
    lc += ch.f.stats.ledger[kk].compute[item];
  }
  EXPECT_LT(l1, lc);
  EXPECT_LT(r1.r.total_cycles, ch.r.total_cycles);
  // The OBJMEMs keep their segments into the next frame: its first tasks find them.
  const FrameRun r2 = run_on(resident, "at", ArrayConfig{}, &mem, false);
  EXPECT_EQ(r2.f.stats.segment_hits + r2.f.stats.segment_loads,
            r1.f.stats.segment_hits + r1.f.stats.segment_loads);
  EXPECT_GE(r2.f.stats.segment_hits, r1.f.stats.segment_hits);
  // One PE running everything in queue order finds far more of them than 48 sharing the rays.
  const RtFrame one = resident.render(false);
  EXPECT_GT(one.stats.segment_hits, r1.f.stats.segment_hits);
  // No segment exceeds the OBJMEM, and each PE holds at most its capacity.
  for (const PeObjmem& m : mem) EXPECT_LE(m.used, knot().scene.partition_params.objmem_bytes);
}

TEST(MpbrRtProgram, StageWidthsAreChargedAsConfigured) {
  RtKernelParams wide;  // every stage at the PE's width (64 bits)
  wide.setup_bits = wide.shade_bits = wide.march_bits = 0;
  const RtFrame b = RtKernel(knot().scene, wide, PcuParams{}, PpcdParams{}).render(false);
  auto item_cycles = [](const RtFrame& f, CostItem c) {
    std::uint64_t n = 0;
    for (const auto& l : f.stats.ledger) n += l.compute[static_cast<std::size_t>(c)];
    return n;
  };
  for (CostItem which : {CostItem::RaySetup, CostItem::Shading}) {
    SCOPED_TRACE(to_string(which));
    RtKernelParams p = wide;
    (which == CostItem::RaySetup ? p.setup_bits : p.shade_bits) = 32;
    const RtFrame f = RtKernel(knot().scene, p, PcuParams{}, PpcdParams{}).render(false);
    EXPECT_EQ(differing_pixels(b.image, f.image), 0u);  // costs only
    EXPECT_LT(item_cycles(f, which), item_cycles(b, which));
    for (CostItem other : {CostItem::RaySetup, CostItem::Bbie, CostItem::Tie, CostItem::Shading,
                           CostItem::PamemAddress, CostItem::SegmentLoad})
      if (other != which) {
        EXPECT_EQ(item_cycles(f, other), item_cycles(b, other)) << to_string(other);
      }
  }
  // 64 set by hand charges what the PE's width does; the default is 32 bits.
  RtKernelParams same;
  same.setup_bits = same.shade_bits = same.march_bits = 64;
  const RtFrame s = RtKernel(knot().scene, same, PcuParams{}, PpcdParams{}).render(false);
  for (std::size_t i = 0; i < kCostItems; ++i)
    EXPECT_EQ(item_cycles(s, static_cast<CostItem>(i)), item_cycles(b, static_cast<CostItem>(i)));
  EXPECT_EQ(RtKernelParams{}.shade_bits, 32);
  // A composite is one lighting read, its address, and kComposite (3 add, 3 mul, 3 div, 3 cmp)
  // at the stage's width, with the divisions on the 64-bit divider: 32-bit MACs save exactly
  // 3 x (16 - 4) cycles on each of its multiplies.
  RtKernelParams narrow = wide;
  narrow.shade_bits = 32;
  const RtFrame n = RtKernel(knot().scene, narrow, PcuParams{}, PpcdParams{}).render(false);
  const auto comp = static_cast<std::size_t>(TaskKind::Composite);
  const auto shading = static_cast<std::size_t>(CostItem::Shading);
  ASSERT_GT(b.stats.composite_tasks, 0u);
  EXPECT_EQ(b.stats.ledger[comp].compute[shading] - n.stats.ledger[comp].compute[shading],
            b.stats.composite_tasks * (3 * (16 - 4) + 3 * (4 - 2)));
  RtKernelParams bad;
  bad.march_bits = 7;
  EXPECT_THROW(RtKernel(knot().scene, bad, PcuParams{}, PpcdParams{}), std::invalid_argument);
}

TEST(MpbrRtProgram, AProgramIsUsedOnceAndInOrder) {
  const RtKernel k(knot().scene, {}, PcuParams{}, PpcdParams{});
  ArrayObjmem mem;
  RtProgram p(k, mem, false);
  EXPECT_FALSE(p.drained());
  EXPECT_THROW(p.release(0, 0), std::logic_error);  // nothing taken
  ASSERT_NE(p.take(0, 0), nullptr);
  EXPECT_THROW(p.take(0, 1), std::logic_error);  // the last one not released
  EXPECT_THROW(p.finish(), std::logic_error);    // not drained
}

}  // namespace
