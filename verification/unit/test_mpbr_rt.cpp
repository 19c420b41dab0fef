// The Mobile-PBR PE ray-tracing kernel (firmware/mpbr/rt_kernel.hpp) on small scenes: the
// built-in objects, what a frame renders, its tasks, determinism, the ablation switches, and the
// platform's fidelity levels on the same tasks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <glm/geometric.hpp>

#include "firmware/mpbr/rt_kernel.hpp"
#include "models/mpbr/array_sim.hpp"
#include "models/mpbr/lt_schedule.hpp"
#include "scenes/mpbr/procedural.hpp"
#include "verification/support/mpbr_small_scene.hpp"

namespace {

using namespace rtlm::mpbr;
namespace sm = rtlm::scenes::mpbr;

// Signed volume (outward winding: positive) and whether every edge has exactly two triangles.
double signed_volume(const sm::Mesh& m) {
  double v = 0;
  for (const auto& t : m.triangles)
    v += glm::dot(glm::dvec3(m.positions[t[0]]),
                  glm::cross(glm::dvec3(m.positions[t[1]]), glm::dvec3(m.positions[t[2]]))) /
         6.0;
  return v;
}
bool closed(const sm::Mesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
  for (const auto& t : m.triangles)
    for (int i = 0; i < 3; ++i) {
      auto a = t[static_cast<std::size_t>(i)], b = t[static_cast<std::size_t>((i + 1) % 3)];
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  return std::all_of(edges.begin(), edges.end(), [](const auto& e) { return e.second == 2; });
}

TEST(MpbrProcedural, ClosedOutwardMeshesRestingOnTheFloor) {
  for (const char* name : {"builtin:torus-knot", "builtin:spheres"}) {
    const sm::Mesh m = sm::builtin_object(name);
    SCOPED_TRACE(name);
    EXPECT_GT(m.triangle_count(), 1000u);
    EXPECT_TRUE(closed(m));
    EXPECT_GT(signed_volume(m), 0.0);
    EXPECT_NEAR(m.bounds().lo.y, 0.0f, 1e-5f);
    EXPECT_EQ(m.material_of.size(), m.triangle_count());
  }
  const sm::Mesh s = sm::four_spheres();
  ASSERT_EQ(s.materials.size(), 4u);
  EXPECT_GT(s.materials[1].reflectivity, 0.5f);
  EXPECT_FLOAT_EQ(s.materials[2].refractive_index, 1.5f);
  EXPECT_GT(s.materials[2].transmission, 0.5f);
  EXPECT_THROW(sm::builtin_object("builtin:teapot"), std::runtime_error);
  EXPECT_TRUE(sm::is_builtin_object("builtin:x"));
  EXPECT_FALSE(sm::is_builtin_object("teapot.obj"));
}

using Small = rtlm::testing::SmallRtScene;

const Small& knot() {
  static const Small s(sm::builtin_object("builtin:torus-knot"));
  return s;
}
const Small& spheres() {
  static const Small s(sm::builtin_object("builtin:spheres"), 0.2);
  return s;
}

RtFrame render(const Small& s, RtKernelParams p = {}, int width = 64, bool record = true) {
  PcuParams pcu;
  pcu.format.width = width;
  const RtKernel k(s.scene, p, pcu, PpcdParams{});
  return k.render(record);
}

std::size_t differing_pixels(const rtlm::scenes::Image& a, const rtlm::scenes::Image& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.pixels(); ++i)
    if (a.rgb[3 * i] != b.rgb[3 * i] || a.rgb[3 * i + 1] != b.rgb[3 * i + 1] || a.rgb[3 * i + 2] != b.rgb[3 * i + 2])
      ++n;
  return n;
}

TEST(MpbrRtKernel, RendersTheObjectIntoTheBackgroundOnlyWhereItCan) {
  const RtFrame f = render(knot());
  const auto& st = f.stats;
  const auto& bg = knot().scene.camera_image;
  ASSERT_EQ(f.image.width, 640);
  ASSERT_EQ(f.image.height, 480);
  EXPECT_GT(st.object_pixels, 500u);
  EXPECT_LT(st.object_pixels, st.primary_tasks);
  EXPECT_EQ(st.primary_tasks, static_cast<std::uint64_t>((st.screen_x1 - st.screen_x0 + 1) *
                                                          (st.screen_y1 - st.screen_y0 + 1)));
  // Outside the object's box and the shadow region every pixel is the camera image, bit for bit.
  std::size_t outside_changed = 0, inside_changed = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const bool in_box = x >= st.screen_x0 && x <= st.screen_x1 && y >= st.screen_y0 && y <= st.screen_y1;
      const bool in_shadow = x >= st.shadow_x0 && x <= st.shadow_x1 && y >= st.shadow_y0 && y <= st.shadow_y1;
      const bool same = f.image.at(x, y, 0) == bg.at(x, y, 0) && f.image.at(x, y, 1) == bg.at(x, y, 1) &&
                        f.image.at(x, y, 2) == bg.at(x, y, 2);
      if (!in_box && !in_shadow && !same) ++outside_changed;
      if (in_box && !same) ++inside_changed;
    }
  EXPECT_EQ(outside_changed, 0u);
  EXPECT_GE(inside_changed, st.object_pixels * 9 / 10);
  // The object casts a shadow on the floor: pixels darker than the camera image.
  EXPECT_GT(st.shadowed_background_pixels, 100u);
  // Every task ends with exactly one write; the task counts add up.
  std::uint64_t writes = 0;
  for (const RayTask& t : f.workload.tasks) {
    ASSERT_FALSE(t.phases.empty());
    EXPECT_EQ(t.phases.back().kind, TaskPhase::Kind::Write);
    for (const TaskPhase& p : t.phases) writes += p.kind == TaskPhase::Kind::Write;
  }
  EXPECT_EQ(writes, f.workload.tasks.size());
  EXPECT_EQ(st.writes, f.workload.tasks.size());
  EXPECT_EQ(f.workload.tasks.size(), st.primary_tasks + st.shadow_tasks + st.background_shadow_tasks +
                                         st.reflection_tasks + st.refraction_tasks + st.composite_tasks);
  EXPECT_EQ(f.workload.compute_cycles(), st.bbox_cycles + st.triangle_cycles + st.shade_cycles);
  // Primaries come first (GRTS hands tasks out in order).
  for (std::size_t i = 0; i < st.primary_tasks; ++i)
    ASSERT_EQ(f.workload.tasks[i].phases.front().stage, Stage::Bbox);
  // The knot reflects (reflectivity 0.15): reflection rays, some of them onto the background.
  EXPECT_GT(st.reflection_tasks, 0u);
  EXPECT_EQ(st.refraction_tasks, 0u);
  EXPECT_GT(st.bg_hit + st.bg_left_view + st.bg_behind, 0u);
  EXPECT_EQ(f.background_rays.size(), st.bg_hit + st.bg_left_view + st.bg_behind);
  // Every ray traced against the object is recorded, of every kind the frame has.
  std::set<RayKind> kinds;
  for (const RayRecord& r : f.rays) kinds.insert(r.kind);
  EXPECT_TRUE(kinds.count(RayKind::Primary) && kinds.count(RayKind::Shadow) && kinds.count(RayKind::Reflection));
}

TEST(MpbrRtKernel, DeterministicAndRecordingChangesNothing) {
  const RtFrame a = render(knot());
  const RtFrame b = render(knot(), {}, 64, false);
  EXPECT_EQ(differing_pixels(a.image, b.image), 0u);
  ASSERT_EQ(a.workload.tasks.size(), b.workload.tasks.size());
  for (std::size_t i = 0; i < a.workload.tasks.size(); ++i) {
    const auto& pa = a.workload.tasks[i].phases;
    const auto& pb = b.workload.tasks[i].phases;
    ASSERT_EQ(pa.size(), pb.size()) << "task " << i;
    for (std::size_t j = 0; j < pa.size(); ++j) {
      ASSERT_EQ(pa[j].kind, pb[j].kind);
      ASSERT_EQ(pa[j].cycles, pb[j].cycles);
      ASSERT_EQ(pa[j].bank, pb[j].bank);
      ASSERT_EQ(pa[j].addr, pb[j].addr);
    }
  }
  EXPECT_TRUE(b.rays.empty());
  EXPECT_TRUE(b.background_rays.empty());
}

TEST(MpbrRtKernel, SpheresReflectRefractAndShadow) {
  const RtFrame f = render(spheres());
  EXPECT_GT(f.stats.reflection_tasks, 0u);
  EXPECT_GT(f.stats.refraction_tasks, 0u);
  EXPECT_GT(f.stats.shadow_tasks, 0u);
  // A refraction ray enters the glass sphere and a later one leaves it: refraction rays that hit
  // the object from inside exist (their origin is on the sphere, the hit farther along).
  std::size_t refr_hits = 0;
  for (const RayRecord& r : f.rays)
    if (r.kind == RayKind::Refraction && r.hit) ++refr_hits;
  EXPECT_GT(refr_hits, 0u);
}

TEST(MpbrRtKernel, AblationSwitchesKeepTheImageAndChangeTheCost) {
  const RtFrame base = render(knot());
  auto isect = [](const RtFrame& f) { return f.stats.bbox_cycles + f.stats.triangle_cycles; };
  // Without partitioning (each reading): the same image, more intersection cycles; testing
  // every triangle costs most (segments vs leaves depends on the mesh's file order: the knot's
  // is spatially coherent along the tube).
  std::map<Unpartitioned, std::uint64_t> cost;
  for (Unpartitioned u : {Unpartitioned::Flat, Unpartitioned::Segments, Unpartitioned::Leaves}) {
    RtKernelParams np;
    np.partitioning = false;
    np.unpartitioned = u;
    const RtFrame nf = render(knot(), np);
    SCOPED_TRACE(to_string(u));
    EXPECT_EQ(differing_pixels(base.image, nf.image), 0u);
    EXPECT_EQ(base.workload.tasks.size(), nf.workload.tasks.size());
    EXPECT_GT(isect(nf), isect(base));
    cost[u] = isect(nf);
  }
  EXPECT_GT(cost[Unpartitioned::Flat], cost[Unpartitioned::Segments]);
  EXPECT_GT(cost[Unpartitioned::Flat], cost[Unpartitioned::Leaves]);
  EXPECT_GT(cost[Unpartitioned::Flat], 10 * isect(base));
  // EBBOX skips and free segment loads change only the cost.
  RtKernelParams noe;
  noe.ebbox = false;
  noe.segment_load = SegmentLoad::Free;
  const RtFrame ne = render(knot(), noe);
  EXPECT_EQ(differing_pixels(base.image, ne.image), 0u);
  EXPECT_EQ(ne.stats.segment_loads, 0u);
  EXPECT_LT(ne.stats.triangle_cycles, base.stats.triangle_cycles);
  // No shadows: no shadow tasks and the background outside the object's box is untouched.
  RtKernelParams ns;
  ns.shadows = false;
  ns.background_shadows = false;
  const RtFrame s = render(knot(), ns);
  EXPECT_EQ(s.stats.shadow_tasks + s.stats.background_shadow_tasks + s.stats.composite_tasks, 0u);
  EXPECT_LT(s.workload.tasks.size(), base.workload.tasks.size());
  // No secondary rays at depth 0.
  RtKernelParams d0;
  d0.max_depth = 0;
  const RtFrame z = render(knot(), d0);
  EXPECT_EQ(z.stats.reflection_tasks + z.stats.refraction_tasks, 0u);
}

TEST(MpbrRtKernel, NarrowDatapathsRenderAlmostTheSameImage) {
  const RtFrame w64 = render(knot());
  const RtFrame w32 = render(knot(), {}, 32);
  const double db = rtlm::scenes::psnr(w64.image, w32.image);
  EXPECT_GT(db, 25.0);  // the object is there; edges and shadows differ
  EXPECT_EQ(w64.stats.primary_tasks, w32.stats.primary_tasks);
  // 32-bit operations cost fewer cycles (4 passes -> 2 on the 16-bit lane per operand).
  EXPECT_LT(w32.stats.triangle_cycles, w64.stats.triangle_cycles);
}

TEST(MpbrRtKernel, RejectsBadParameters) {
  RtKernelParams p;
  p.max_depth = -1;
  EXPECT_THROW(render(knot(), p), std::invalid_argument);
  p = {};
  p.march_stride_px = 0;
  EXPECT_THROW(render(knot(), p), std::invalid_argument);
  p = {};
  p.banks = 0;
  EXPECT_THROW(render(knot(), p), std::invalid_argument);
}

TEST(MpbrSchedules, FunctionalBoundsLtAndLtIsOptimisticAgainstAt) {
  const RtFrame f = render(knot(), {}, 64, false);
  ArrayConfig cfg;
  const ArrayResult fn = functional_schedule(cfg, f.workload);
  const ArrayResult lt = lt_schedule(cfg, f.workload);
  const ArrayResult at = simulate_array(cfg, f.workload);
  // at is exact against cycle on kernel tasks too (a slice keeps the cycle level quick).
  Workload slice;
  slice.tasks.assign(f.workload.tasks.begin(), f.workload.tasks.begin() + 1500);
  ArrayConfig cyc = cfg;
  cyc.rttc = "cycle";
  EXPECT_EQ(simulate_array(cyc, slice).total_cycles, simulate_array(cfg, slice).total_cycles);
  EXPECT_EQ(fn.compute_cycles, lt.compute_cycles);
  EXPECT_EQ(lt.compute_cycles, at.compute_cycles);
  EXPECT_EQ(lt.mem_requests, at.mem_requests);
  EXPECT_LE(fn.total_cycles, lt.total_cycles);
  EXPECT_LE(fn.total_cycles, at.total_cycles);
  // lt ignores conflicts and the RTTC's rotation: within a few per cent of at here.
  const double err = std::fabs(static_cast<double>(lt.total_cycles) - static_cast<double>(at.total_cycles)) /
                     static_cast<double>(at.total_cycles);
  EXPECT_LT(err, 0.1) << "lt " << lt.total_cycles << " at " << at.total_cycles;
  // The baseline's barrier rounds are slower than GRTS at lt too.
  ArrayConfig base;
  base.sched.grts = false;
  base.sched.gmac = false;
  EXPECT_GT(lt_schedule(base, f.workload).total_cycles, lt.total_cycles);
}

}  // namespace
