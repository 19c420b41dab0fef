// Golden tests of the depth-map mesh (verification/golden/mpbr_background_mesh.hpp) on the
// synthetic indoor scene: the mesh reproduces the depth map (camera rays through pixel
// centres land on the pixels' points), it leaves the table's silhouette open instead of
// bridging it, rays built to end at a known map point verify as agreeing and a wrong point as
// disagreeing, a ray out of the view finds nothing, Behind records are counted by what Embree
// finds, and bad input is rejected naming what is wrong.
#include "verification/golden/mpbr_background_mesh.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "models/mpbr/workload.hpp"
#include "scenes/mpbr/background.hpp"
#include "verification/support/expect_error.hpp"

namespace {

namespace gd = rtlm::golden;
namespace mp = rtlm::mpbr;
using rtlm::scenes::mpbr::BackgroundMaps;
using rtlm::scenes::mpbr::SyntheticLight;
using rtlm::scenes::mpbr::SyntheticScene;
using Outcome = mp::BackgroundRayRecord::Outcome;

using rtlm::testing::expect_error;

const SyntheticScene& scene() {
  static const SyntheticScene s = rtlm::scenes::mpbr::synthetic_indoor();
  return s;
}

const gd::DepthMesh& mesh() {
  static const gd::DepthMesh m = gd::build_depth_mesh(scene().maps);
  return m;
}

// True when a quad having pixel (x, y) as a corner was skipped.
bool touches_skipped(const gd::DepthMesh& m, int x, int y) {
  return m.quad_skipped(x - 1, y - 1) || m.quad_skipped(x, y - 1) || m.quad_skipped(x - 1, y) ||
         m.quad_skipped(x, y);
}

// Uniform draws from the project's splitmix64 (the same on every standard library).
int below(rtlm::mpbr::SplitMix64& rng, int n) {
  return static_cast<int>(rng.uniform(0, static_cast<std::uint64_t>(n) - 1));
}

// Whether the segment from `org` to pixel b's point runs in front of the depth map all the
// way (checked in screen space, independently of the mesh): every sample farther than 5 cm
// from the end is nearer the camera than the map's surface at its pixel by 0.5 %.
bool visible_in_map(const BackgroundMaps& maps, const gd::DepthMesh& m, glm::dvec3 org, int bx,
                    int by) {
  const glm::dvec3 end = maps.point(bx, by);
  const double len = glm::length(end - org);
  const int n = 800;
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / n;
    if ((1.0 - s) * len < 0.05) break;
    const glm::dvec3 q = org + s * (end - org);
    const glm::dvec2 uv = m.pixel_of(q);
    const int x = static_cast<int>(std::lround(uv.x)), y = static_cast<int>(std::lround(uv.y));
    if (x < 0 || y < 0 || x >= maps.width || y >= maps.height) return false;
    if (-q.z > 0.995 * maps.depth_at(x, y)) return false;
  }
  return true;
}

struct ExactRays {
  std::vector<mp::BackgroundRayRecord> rays;
  std::size_t tried = 0;
};

// Rays from points in the room's free space to pixel centres they see: org a fraction of the
// way from the camera to a random pixel's point; the target a random pixel away from skipped
// quads, met at more than 17 degrees from its surface; records as a perfect march would write
// them (Hit, the target's point and pixel).
ExactRays exact_rays(int count, std::uint64_t seed) {
  const BackgroundMaps& maps = scene().maps;
  const gd::DepthMesh& m = mesh();
  rtlm::mpbr::SplitMix64 rng{seed};
  ExactRays out;
  while (static_cast<int>(out.rays.size()) < count && out.tried < 100000) {
    ++out.tried;
    const int ax = below(rng, maps.width), ay = below(rng, maps.height);
    const glm::dvec3 org = (0.3 + 0.5 * rng.unit()) * maps.point(ax, ay);
    const int bx = 3 + below(rng, maps.width - 6), by = 3 + below(rng, maps.height - 6);
    bool near_skip = false;
    for (int dy = -3; dy <= 3 && !near_skip; ++dy)
      for (int dx = -3; dx <= 3 && !near_skip; ++dx) near_skip = m.quad_skipped(bx + dx, by + dy);
    if (near_skip) continue;
    const glm::dvec3 end = maps.point(bx, by);
    const glm::dvec3 dir = glm::normalize(end - org);
    const float* nn = maps.normal.pixel(bx, by);
    if (glm::dot(dir, glm::dvec3(nn[0], nn[1], nn[2])) > -0.3) continue;
    if (!visible_in_map(maps, m, org, bx, by)) continue;
    mp::BackgroundRayRecord r;
    r.org = org;
    r.dir = dir;
    r.outcome = Outcome::Hit;
    r.point = end;
    r.px = bx;
    r.py = by;
    r.kind = out.rays.size() % 2 ? mp::RayKind::Refraction : mp::RayKind::Reflection;
    out.rays.push_back(r);
  }
  return out;
}

// ---- the mesh -------------------------------------------------------------------------------

TEST(MpbrBackgroundMesh, Counts) {
  const gd::DepthMesh& m = mesh();
  const gd::DepthMeshStats& s = m.stats();
  EXPECT_EQ(s.quads, 639u * 479u);
  EXPECT_EQ(s.triangles, 2 * (s.quads - s.quads_skipped));
  EXPECT_EQ(m.triangles().triangles().size(), s.triangles);
  EXPECT_EQ(m.triangles().positions().size(), s.vertices);
  EXPECT_LE(s.vertices, 640u * 480u);
  EXPECT_GT(s.quads_skipped, 0u);
  // Silhouettes are lines: a few hundred to a few thousand quads out of 306 081.
  EXPECT_LT(s.quads_skipped, s.quads / 50) << s.quads_skipped;
  EXPECT_DOUBLE_EQ(s.max_depth_ratio, 1.05);
  std::size_t skipped = 0;
  for (int y = 0; y < 479; ++y)
    for (int x = 0; x < 639; ++x) skipped += m.quad_skipped(x, y);
  EXPECT_EQ(skipped, s.quads_skipped);
  EXPECT_FALSE(m.quad_skipped(-1, 0));
  EXPECT_FALSE(m.quad_skipped(639, 0));
  RecordProperty("quads_skipped", static_cast<int>(s.quads_skipped));
  RecordProperty("vertices", static_cast<int>(s.vertices));
  const auto j = gd::to_json(s);
  EXPECT_EQ(j["quads_skipped"], s.quads_skipped);
  EXPECT_EQ(j["triangles"], s.triangles);
}

TEST(MpbrBackgroundMesh, PixelOfInvertsTheCameraRay) {
  const BackgroundMaps& maps = scene().maps;
  const gd::DepthMesh& m = mesh();
  for (const auto& [x, y] : std::vector<std::pair<int, int>>{{0, 0}, {639, 479}, {320, 17}}) {
    const glm::dvec2 uv = m.pixel_of(maps.point(x, y));
    EXPECT_NEAR(uv.x, x, 1e-9);
    EXPECT_NEAR(uv.y, y, 1e-9);
  }
}

// The 1.05 threshold keeps the planes: no quad whose four corners lie on one plane (equal
// normals, coplanar points) is skipped, however grazing the view (the largest such ratio is
// 1.021 on this scene, at most 1.028 over seeds 1-8).
TEST(MpbrBackgroundMesh, KeepsPlanes) {
  const BackgroundMaps& maps = scene().maps;
  const gd::DepthMesh& m = mesh();
  double planar_max = 0;
  int planar = 0;
  for (int y = 0; y + 1 < maps.height; ++y)
    for (int x = 0; x + 1 < maps.width; ++x) {
      const float* n0 = maps.normal.pixel(x, y);
      const glm::dvec3 n(n0[0], n0[1], n0[2]);
      const double off = glm::dot(n, maps.point(x, y));
      bool flat = true;
      for (const auto& [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}}) {
        const float* ni = maps.normal.pixel(x + dx, y + dy);
        flat = flat && std::fabs(ni[0] - n0[0]) + std::fabs(ni[1] - n0[1]) +
                               std::fabs(ni[2] - n0[2]) <= 1e-4 &&
               std::fabs(glm::dot(n, maps.point(x + dx, y + dy)) - off) <=
                   1e-4 * std::fabs(off) + 1e-5;
      }
      if (!flat) continue;
      ++planar;
      const float d[4] = {maps.depth_at(x, y), maps.depth_at(x + 1, y), maps.depth_at(x, y + 1),
                          maps.depth_at(x + 1, y + 1)};
      planar_max = std::max(planar_max, static_cast<double>(*std::max_element(d, d + 4)) /
                                            static_cast<double>(*std::min_element(d, d + 4)));
      EXPECT_FALSE(m.quad_skipped(x, y)) << "planar quad " << x << " " << y;
    }
  EXPECT_GT(planar, 290000);
  EXPECT_LT(planar_max, 1.03);
  RecordProperty("planar_max_ratio", std::to_string(planar_max));
}

// (a) A camera ray through every 7th pixel centre meets the mesh at that pixel's point.
TEST(MpbrBackgroundMesh, ReproducesTheDepthMap) {
  const BackgroundMaps& maps = scene().maps;
  const gd::DepthMesh& m = mesh();
  int checked = 0, exempt = 0, tilted = 0;
  double worst = 0;
  for (int y = 0; y < maps.height; y += 7)
    for (int x = 0; x < maps.width; x += 7) {
      if (touches_skipped(m, x, y)) {
        ++exempt;
        continue;
      }
      // A border pixel's centre lies on the mesh's edge, where a ray in single precision may
      // fall either side: aim 1e-3 px inside (1e-6 of the distance, far below the bound).
      const double ax = x == 0 ? 1e-3 : x == maps.width - 1 ? x - 1e-3 : x;
      const double ay = y == 0 ? 1e-3 : y == maps.height - 1 ? y - 1e-3 : y;
      const glm::dvec3 p = maps.point(x, y);
      const auto h =
          m.intersect(glm::dvec3(0.0), maps.camera.ray(ax, ay, maps.width, maps.height), 1e-4);
      ASSERT_TRUE(h) << "pixel " << x << " " << y;
      const double rel = glm::length(h->point - p) / glm::length(p);
      tilted += h->tilted;
      worst = std::max(worst, rel);
      EXPECT_LE(rel, 1e-3) << "pixel " << x << " " << y;
      ++checked;
    }
  EXPECT_GT(checked, 6000);
  EXPECT_LT(exempt, checked / 50) << exempt;
  EXPECT_LT(tilted, checked / 20) << tilted;
  RecordProperty("checked", checked);
  RecordProperty("exempt", exempt);
  RecordProperty("tilted", tilted);
  RecordProperty("worst_rel", std::to_string(worst));
}

// Between pixel centres the mesh interpolates: a camera ray through a kept quad's middle lands
// within the depths of its corners.
TEST(MpbrBackgroundMesh, InterpolatesInsideQuads) {
  const BackgroundMaps& maps = scene().maps;
  const gd::DepthMesh& m = mesh();
  for (int y = 2; y + 1 < maps.height; y += 11)
    for (int x = 2; x + 1 < maps.width; x += 11) {
      if (m.quad_skipped(x, y)) continue;
      const auto h = m.intersect(
          glm::dvec3(0.0), maps.camera.ray(x + 0.5, y + 0.5, maps.width, maps.height), 1e-4);
      ASSERT_TRUE(h) << "quad " << x << " " << y;
      const float d[4] = {maps.depth_at(x, y), maps.depth_at(x + 1, y), maps.depth_at(x, y + 1),
                          maps.depth_at(x + 1, y + 1)};
      const double lo = *std::min_element(d, d + 4), hi = *std::max_element(d, d + 4);
      EXPECT_GE(-h->point.z, lo * (1 - 1e-5)) << "quad " << x << " " << y;
      EXPECT_LE(-h->point.z, hi * (1 + 1e-5)) << "quad " << x << " " << y;
    }
}

// The mesh ends at the outermost pixel centres: a camera ray a quarter pixel inside the
// corner pixel's centre hits, a quarter pixel outside (still in the view) misses.
TEST(MpbrBackgroundMesh, EndsAtTheView) {
  const BackgroundMaps& maps = scene().maps;
  const gd::DepthMesh& m = mesh();
  const int W = maps.width, H = maps.height;
  auto hits = [&](double x, double y) {
    return m.intersect(glm::dvec3(0.0), maps.camera.ray(x, y, W, H), 1e-4).has_value();
  };
  EXPECT_TRUE(hits(0.25, 0.25));
  EXPECT_FALSE(hits(-0.25, 100.0));
  EXPECT_FALSE(hits(100.0, -0.25));
  EXPECT_TRUE(hits(W - 1.25, H - 1.25));
  EXPECT_FALSE(hits(W - 0.75, 100.0));
  EXPECT_FALSE(hits(100.0, H - 0.75));
}

// (d) The table's front edge: the quads across it are skipped, a camera ray through one of
// them passes through the hole, and only with the threshold lifted does a wall appear there.
TEST(MpbrBackgroundMesh, SkipsTheTableEdge) {
  const SyntheticScene& s = scene();
  const BackgroundMaps& maps = s.maps;
  const gd::DepthMesh& m = mesh();
  // The point light hangs 0.45 m above the table top's centre (synthetic_indoor).
  const auto light = std::find_if(s.lights.begin(), s.lights.end(), [](const SyntheticLight& l) {
    return l.kind == SyntheticLight::Kind::Point;
  });
  ASSERT_NE(light, s.lights.end());
  const glm::dvec3 top = light->position - 0.45 * s.floor.normal;
  const glm::dvec2 c = m.pixel_of(top);
  const int cx = static_cast<int>(std::lround(c.x)), cy = static_cast<int>(std::lround(c.y));
  ASSERT_TRUE(cx > 0 && cy > 0 && cx < maps.width && cy < maps.height) << cx << " " << cy;
  ASSERT_NEAR(maps.depth_at(cx, cy), -top.z, 0.02 * -top.z) << "table top not seen at its centre";
  // Down the column to the front edge: the first depth jump of more than 5 %.
  int edge = -1;
  for (int y = cy; y + 1 < maps.height; ++y) {
    const double a = maps.depth_at(cx, y), b = maps.depth_at(cx, y + 1);
    if (std::max(a, b) > 1.05 * std::min(a, b)) {
      edge = y;
      break;
    }
  }
  ASSERT_GE(edge, 0);
  ASSERT_LT(edge - cy, 120);
  const double near_d = maps.depth_at(cx, edge), far_d = maps.depth_at(cx, edge + 1);
  ASSERT_GT(far_d, 1.1 * near_d) << "beyond the table's front edge lies the floor, farther";
  RecordProperty("edge_depths", std::to_string(near_d) + " " + std::to_string(far_d));
  EXPECT_TRUE(m.quad_skipped(cx - 1, edge));
  EXPECT_TRUE(m.quad_skipped(cx, edge));
  const glm::dvec3 through = maps.camera.ray(cx + 0.5, edge + 0.5, maps.width, maps.height);
  EXPECT_FALSE(m.intersect(glm::dvec3(0.0), through, 1e-4)) << "a wall across the silhouette";
  // Every quad in a band across the edge whose corners straddle it is skipped.
  for (int x = cx - 20; x <= cx + 20; ++x) {
    const double a = maps.depth_at(x, edge), b = maps.depth_at(x, edge + 1);
    if (std::max(a, b) > 1.05 * std::min(a, b)) {
      EXPECT_TRUE(m.quad_skipped(x, edge)) << x;
    }
  }

  const gd::DepthMesh bridged = gd::build_depth_mesh(maps, {.max_depth_ratio = 1e9});
  EXPECT_EQ(bridged.stats().quads_skipped, 0u);
  EXPECT_EQ(bridged.stats().triangles, 2 * bridged.stats().quads);
  const auto wall = bridged.intersect(glm::dvec3(0.0), through, 1e-4);
  ASSERT_TRUE(wall);
  EXPECT_GT(-wall->point.z, near_d * 1.01);
  EXPECT_LT(-wall->point.z, far_d * 0.99);
}

// A step in a tiny map: exactly the quads across it are skipped.
TEST(MpbrBackgroundMesh, SmallMapStep) {
  BackgroundMaps maps;
  maps.width = 5;
  maps.height = 3;
  // Columns 0-2 at 2 m, 3-4 at 3 m: the quads in column 2 straddle the step.
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x) maps.depth.push_back(x < 3 ? 2.0f : 3.0f);
  const gd::DepthMesh m = gd::build_depth_mesh(maps);
  EXPECT_EQ(m.stats().quads, 8u);
  EXPECT_EQ(m.stats().quads_skipped, 2u);
  EXPECT_EQ(m.stats().triangles, 12u);
  EXPECT_EQ(m.stats().vertices, 15u);  // every pixel is a corner of a kept quad
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(m.quad_skipped(x, y), x == 2) << x << " " << y;
  // The step is within the threshold when the threshold is 1.5.
  EXPECT_EQ(gd::build_depth_mesh(maps, {.max_depth_ratio = 1.5}).stats().quads_skipped, 0u);
  // Each triangle faces the camera.
  const auto& t = m.triangles();
  for (const auto& tri : t.triangles()) {
    const glm::dvec3 a(t.positions()[tri[0]]), b(t.positions()[tri[1]]), c(t.positions()[tri[2]]);
    EXPECT_GT(glm::cross(b - a, c - a).z, 0.0);
  }
}

// ---- verification ---------------------------------------------------------------------------

// (b) Rays that end exactly at a map point the origin sees agree, within a pixel.
TEST(MpbrBackgroundVerify, ExactRaysAgree) {
  const ExactRays ex = exact_rays(300, 7);
  ASSERT_EQ(ex.rays.size(), 300u) << "tried " << ex.tried;
  const gd::BackgroundVerifyResult r = gd::verify_background_rays(mesh(), ex.rays);
  EXPECT_EQ(r.rays, 300u);
  EXPECT_EQ(r.hit, 300u);
  EXPECT_EQ(r.hit_agree, 300u);
  EXPECT_EQ(r.hit_far, 0u);
  EXPECT_EQ(r.kernel_hit_embree_miss, 0u);
  EXPECT_DOUBLE_EQ(r.agreement, 1.0);
  EXPECT_DOUBLE_EQ(r.unanswered, 0.0);
  EXPECT_EQ(r.hit_pixels.count, 300u);
  EXPECT_LE(r.hit_pixels.max, 1.0);
  EXPECT_LE(r.hit_metres.max, 1e-3);
  EXPECT_LE(r.hit_pixels.median, r.hit_pixels.p90);
  EXPECT_LE(r.hit_pixels.p90, r.hit_pixels.max);
  EXPECT_EQ(r.by_kind.at("reflection").hit_agree, 150u);
  EXPECT_EQ(r.by_kind.at("refraction").hit_agree, 150u);
  EXPECT_EQ(r.by_kind.at("primary").rays, 0u);
  EXPECT_EQ(r.by_kind.at("shadow").rays, 0u);
  for (const auto& e : r.examples)
    ADD_FAILURE() << "record " << e.index << " " << e.cls << " kernel pixel " << e.kernel.px
                  << " " << e.kernel.py << " org " << e.kernel.org.x << " " << e.kernel.org.y
                  << " " << e.kernel.org.z << " embree "
                  << (e.embree ? std::to_string(e.embree_pixel.x) + " " +
                                     std::to_string(e.embree_pixel.y)
                               : std::string("miss"));
  RecordProperty("tilted", static_cast<int>(r.tilted));
  RecordProperty("pixels_max", std::to_string(r.hit_pixels.max));
  RecordProperty("metres_max", std::to_string(r.hit_metres.max));
  RecordProperty("tried", static_cast<int>(ex.tried));
}

// A march that stops one pixel off is still within the 2-pixel tolerance; one that names a
// pixel 30 px away, or claims a hit where there is nothing, disagrees.
TEST(MpbrBackgroundVerify, WrongPointsDisagree) {
  const BackgroundMaps& maps = scene().maps;
  std::vector<mp::BackgroundRayRecord> rays = exact_rays(4, 11).rays;
  ASSERT_EQ(rays.size(), 4u);
  rays[1].px += 1;  // off by one: agrees
  rays[1].point = maps.point(rays[1].px, rays[1].py);
  const int far_x = rays[2].px > 320 ? rays[2].px - 30 : rays[2].px + 30;
  rays[2].px = far_x;
  rays[2].point = maps.point(far_x, rays[2].py);
  rays[3].dir = glm::normalize(glm::dvec3(0.02, 0.03, 1.0));  // back past the camera
  const gd::BackgroundVerifyResult r = gd::verify_background_rays(mesh(), rays);
  EXPECT_EQ(r.hit, 4u);
  EXPECT_EQ(r.hit_agree, 2u);
  EXPECT_EQ(r.hit_far, 1u);
  EXPECT_EQ(r.kernel_hit_embree_miss, 1u);
  EXPECT_DOUBLE_EQ(r.agreement, 0.5);
  EXPECT_EQ(r.hit_pixels.count, 3u);
  EXPECT_NEAR(r.hit_pixels.max, 30.0, 1.0);
  ASSERT_EQ(r.examples.size(), 2u);
  EXPECT_EQ(r.examples[0].index, 2u);
  EXPECT_EQ(r.examples[0].cls, "hit_far");
  EXPECT_NEAR(r.examples[0].pixel_distance, 30.0, 1.0);
  EXPECT_GT(r.examples[0].metres, 0.05);
  EXPECT_EQ(r.examples[1].index, 3u);
  EXPECT_EQ(r.examples[1].cls, "kernel_hit_embree_miss");
  EXPECT_FALSE(r.examples[1].embree);

  gd::BackgroundVerifyOptions one;
  one.max_examples = 1;
  EXPECT_EQ(gd::verify_background_rays(mesh(), rays, one).examples.size(), 1u);
  gd::BackgroundVerifyOptions tight;
  tight.pixel_tolerance = 0.5;
  EXPECT_EQ(gd::verify_background_rays(mesh(), rays, tight).hit_agree, 1u);

  const auto j = gd::to_json(r);
  EXPECT_EQ(j["hit"]["agree"], 2);
  EXPECT_EQ(j["hit"]["kernel_hit_embree_miss"], 1);
  EXPECT_EQ(j["examples"].size(), 2u);
  EXPECT_EQ(j["examples"][0]["class"], "hit_far");
  EXPECT_TRUE(j["examples"][1]["embree"].is_null());
  EXPECT_EQ(j["by_kind"].size(), 4u);
  EXPECT_EQ(j["options"]["pixel_tolerance"], 2.0);
}

// (c) Rays that leave the view: back past the camera and out through the ceiling's edge of the
// image. The mesh has nothing there; a LeftView record whose ray does cross a surface in view
// is counted and shown.
TEST(MpbrBackgroundVerify, LeftViewMissesTheMesh) {
  const BackgroundMaps& maps = scene().maps;
  const glm::dvec3 org = 0.5 * maps.point(320, 240);
  std::vector<mp::BackgroundRayRecord> rays(3);
  rays[0].org = org;
  rays[0].dir = glm::normalize(glm::dvec3(0.05, 0.05, 1.0));
  rays[0].outcome = Outcome::LeftView;
  // Up and back: it meets the ceiling above the camera's 60-degree view.
  rays[1].org = org;
  rays[1].dir = glm::normalize(glm::dvec3(0.0, 1.0, 1.0));
  rays[1].outcome = Outcome::LeftView;
  rays[1].kind = mp::RayKind::Refraction;
  // A ray toward the back wall, recorded as having left the view: the march's mistake.
  rays[2].org = org;
  rays[2].dir = glm::normalize(maps.point(300, 200) - org);
  rays[2].outcome = Outcome::LeftView;
  const gd::BackgroundVerifyResult r = gd::verify_background_rays(mesh(), rays);
  EXPECT_EQ(r.left_view, 3u);
  EXPECT_EQ(r.left_view_embree_miss, 2u);
  EXPECT_EQ(r.left_view_embree_hit, 1u);
  EXPECT_DOUBLE_EQ(r.unanswered, 1.0);
  EXPECT_DOUBLE_EQ(r.agreement, 1.0);  // no Hit records
  EXPECT_EQ(r.by_kind.at("reflection").left_view, 2u);
  EXPECT_EQ(r.by_kind.at("refraction").left_view, 1u);
  ASSERT_EQ(r.examples.size(), 1u);
  EXPECT_EQ(r.examples[0].index, 2u);
  EXPECT_EQ(r.examples[0].cls, "left_view_embree_hit");
  ASSERT_TRUE(r.examples[0].embree);
  EXPECT_NEAR(r.examples[0].embree_pixel.x, 300.0, 1.0);
  EXPECT_NEAR(r.examples[0].embree_pixel.y, 200.0, 1.0);
  EXPECT_TRUE(gd::to_json(r)["examples"][0]["kernel"].is_null());
}

// Behind records are counted by what Embree finds: a surface (here 10 px from the pixel where
// the march went behind), or nothing (a ray back past the camera); neither is a disagreement.
TEST(MpbrBackgroundVerify, BehindCounts) {
  const BackgroundMaps& maps = scene().maps;
  const ExactRays ex = exact_rays(1, 3);
  ASSERT_EQ(ex.rays.size(), 1u);
  std::vector<mp::BackgroundRayRecord> rays(2, ex.rays[0]);
  rays[0].outcome = Outcome::Behind;  // the march went behind 10 px before the surface
  rays[0].px = std::max(0, rays[0].px - 10);
  rays[0].point = maps.point(rays[0].px, rays[0].py);
  rays[1].outcome = Outcome::Behind;
  rays[1].dir = glm::normalize(glm::dvec3(0.0, 0.0, 1.0));
  rays[1].kind = mp::RayKind::Shadow;
  const gd::BackgroundVerifyResult r = gd::verify_background_rays(mesh(), rays);
  EXPECT_EQ(r.behind, 2u);
  EXPECT_EQ(r.behind_embree_hit, 1u);
  EXPECT_EQ(r.behind_embree_miss, 1u);
  EXPECT_EQ(r.behind_pixels.count, 1u);
  EXPECT_NEAR(r.behind_pixels.max, 10.0, 1.0);
  EXPECT_GT(r.behind_metres.max, 0.0);
  EXPECT_EQ(r.by_kind.at("shadow").behind, 1u);
  EXPECT_DOUBLE_EQ(r.unanswered, 1.0);
  EXPECT_TRUE(r.examples.empty());  // Behind is the map's limit, not a disagreement
  const auto j = gd::to_json(r);
  EXPECT_EQ(j["behind"]["embree_hit"], 1);
  EXPECT_EQ(j["outcomes"]["behind"], 2);
}

TEST(MpbrBackgroundVerify, EmptyInput) {
  const gd::BackgroundVerifyResult r = gd::verify_background_rays(mesh(), {});
  EXPECT_EQ(r.rays, 0u);
  EXPECT_DOUBLE_EQ(r.agreement, 1.0);
  EXPECT_DOUBLE_EQ(r.unanswered, 0.0);
  EXPECT_EQ(r.hit_pixels.count, 0u);
  EXPECT_EQ(r.mesh.triangles, mesh().stats().triangles);
}

// ---- errors ---------------------------------------------------------------------------------

TEST(MpbrBackgroundErrors, Records) {
  const std::vector<mp::BackgroundRayRecord> good = exact_rays(1, 5).rays;
  ASSERT_EQ(good.size(), 1u);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto with = [&](auto change) {
    std::vector<mp::BackgroundRayRecord> v(3, good[0]);
    change(v[2]);
    return v;
  };
  using R = mp::BackgroundRayRecord;
  const std::vector<std::vector<R>> bad{
      with([&](R& r) { r.org.x = nan; }),   with([&](R& r) { r.org.y = inf; }),
      with([&](R& r) { r.dir.z = nan; }),   with([&](R& r) { r.dir = glm::dvec3(0.0); }),
      with([&](R& r) { r.point.x = nan; }), with([&](R& r) { r.px = 640; }),
      with([&](R& r) { r.py = -1; }),       with([&](R& r) { r.outcome = Outcome{7}; }),
  };
  for (const auto& v : bad)
    expect_error<std::invalid_argument>([&] { gd::verify_background_rays(mesh(), v); },
                                        {"record 2"});
  // A LeftView record carries no point: its pixel is not checked.
  auto lv = with([&](R& r) {
    r.outcome = Outcome::LeftView;
    r.px = -1;
    r.point = glm::dvec3(nan);
  });
  EXPECT_NO_THROW(gd::verify_background_rays(mesh(), lv));

  gd::BackgroundVerifyOptions o;
  o.tmin = -1.0;
  expect_error<std::invalid_argument>([&] { gd::verify_background_rays(mesh(), good, o); },
                                      {"tmin"});
  o = {};
  o.pixel_tolerance = nan;
  expect_error<std::invalid_argument>([&] { gd::verify_background_rays(mesh(), good, o); },
                                      {"pixel_tolerance"});
}

TEST(MpbrBackgroundErrors, Maps) {
  BackgroundMaps maps;
  maps.width = 4;
  maps.height = 3;
  maps.depth.assign(12, 2.0f);
  EXPECT_NO_THROW(gd::build_depth_mesh(maps));
  BackgroundMaps m = maps;
  m.depth.pop_back();
  expect_error<std::invalid_argument>([&] { gd::build_depth_mesh(m); }, {"11 values", "4x3"});
  m = maps;
  m.depth[4 * 2 + 1] = 0.0f;
  expect_error<std::invalid_argument>([&] { gd::build_depth_mesh(m); }, {"(1, 2)"});
  m = maps;
  m.depth[3] = std::numeric_limits<float>::quiet_NaN();
  expect_error<std::invalid_argument>([&] { gd::build_depth_mesh(m); }, {"(3, 0)"});
  m = maps;
  m.width = 1;
  m.depth.assign(3, 2.0f);
  expect_error<std::invalid_argument>([&] { gd::build_depth_mesh(m); }, {"1x3"});
  expect_error<std::invalid_argument>([&] { gd::build_depth_mesh(maps, {.max_depth_ratio = 0.9}); },
                                      {"max_depth_ratio"});
  expect_error<std::invalid_argument>(
      [&] { gd::build_depth_mesh(maps, {.max_depth_ratio = std::nan("")}); }, {"max_depth_ratio"});
  // Every quad straddling a step: nothing left to build.
  m = maps;
  for (int i = 0; i < 12; ++i) m.depth[static_cast<std::size_t>(i)] = (i % 2) ? 2.0f : 3.0f;
  expect_error<std::invalid_argument>([&] { gd::build_depth_mesh(m); }, {"no triangles"});
}

}  // namespace
