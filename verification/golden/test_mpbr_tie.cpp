// Golden tests of Mobile-PBR's fixed-point intersection engines (firmware/mpbr/intersect.hpp)
// against Embree 3 in robust mode: random rays at the Stanford bunny and the teapot (Table II
// meshes, scenes/data/models), traced through the BBOX hierarchy with BBIE and TIE at 64, 48
// and 32 bits. 64 bits must agree with Embree on >= 99.99 % of the rays with every disagreement
// in a numerical class; 48 and 32 bits are measured ("where the method fails"). Then the
// degenerate cases one by one: degenerate and needle triangles, rays parallel to a slab, rays
// through shared edges and vertices (exactly one triangle), near-zero determinants, the
// near-threshold, the operation counts.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include "firmware/mpbr/bbox_partition.hpp"
#include "firmware/mpbr/intersect.hpp"
#include "firmware/mpbr/ray_record.hpp"
#include "scenes/mpbr/mesh.hpp"
#include "verification/golden/mpbr_embree.hpp"

namespace {

namespace mp = rtlm::mpbr;
namespace gd = rtlm::golden;
using Tri = std::array<std::uint32_t, 3>;
using rtlm::scenes::mpbr::Mesh;

std::filesystem::path models_dir() {
  return std::filesystem::path(RTLM_SOURCE_DIR) / "scenes" / "data" / "models";
}

mp::Pcu make_pcu(int width, mp::Rounding r = mp::Rounding::NearestEven) {
  mp::PcuParams p;
  p.format.width = width;
  p.format.rounding = r;
  return mp::Pcu(mp::intersection_pcu_params(p));
}

// The object quantised for one width, and a closest-hit trace through its BBOX hierarchy (the
// test's own traversal, standing in for the kernel's).
class FixedObject {
 public:
  FixedObject(const Mesh& m, const mp::Partition& part, const mp::CoordFrame& f)
      : part_(part), frame_(f) {
    const auto& p = m.positions;
    for (const Tri& t : m.triangles)
      tris_.push_back(mp::quantize_triangle(f, p[t[0]], p[t[1]], p[t[2]]));
    for (const auto& n : part.nodes) boxes_.push_back(mp::quantize_box(f, n.box.lo, n.box.hi));
  }

  mutable std::uint64_t tie_saturated = 0;  // saturations inside TIE (BBIE's are by design)
  mutable std::uint64_t bbie_calls = 0, tie_calls = 0;

  mp::RayRecord trace(mp::Pcu& pcu, glm::dvec3 org, glm::dvec3 dir, mp::OpCounts* ops) const {
    mp::RayRecord rec{org, dir, 0.0, INFINITY, false, 0, 0.0};
    mp::FixedRay ray = mp::prepare_ray(pcu, frame_, org, dir, rec.tmin, rec.tmax);
    *ops += ray.setup;
    std::vector<std::int32_t> stack{0};
    while (!stack.empty()) {
      const std::int32_t id = stack.back();
      stack.pop_back();
      const mp::BoxHit bh = mp::bbie(pcu, ray, boxes_[static_cast<std::size_t>(id)]);
      ++bbie_calls;
      *ops += bh.ops;
      if (!bh.hit) continue;
      const mp::BboxNode& n = part_.nodes[static_cast<std::size_t>(id)];
      if (!n.leaf()) {
        for (std::int32_t c : n.children) stack.push_back(c);
        continue;
      }
      const mp::Segment& s = part_.segments[static_cast<std::size_t>(n.segment)];
      for (std::uint32_t i = s.first; i < s.first + s.count; ++i) {
        const std::uint32_t t = part_.tri_order[i];
        const mp::TriHit h = mp::tie(pcu, ray, tris_[t]);
        ++tie_calls;
        *ops += h.ops;
        tie_saturated += h.ops.saturated;
        if (h.hit && (!rec.hit || h.t_raw < ray.t_max || (h.t_raw == ray.t_max && t < rec.prim))) {
          rec.hit = true;
          rec.prim = t;
          rec.t = h.t;
          ray.t_max = h.t_raw;
        }
      }
    }
    return rec;
  }

 private:
  const mp::Partition& part_;
  mp::CoordFrame frame_;
  std::vector<mp::FixedTriangle> tris_;
  std::vector<mp::FixedBox> boxes_;
};

// Double-precision reference over all triangles of the hierarchy's leaves the ray's box hits.
mp::RayRecord trace_reference(const Mesh& m, const mp::Partition& part, glm::dvec3 org,
                              glm::dvec3 dir) {
  mp::RayRecord rec{org, dir, 0.0, INFINITY, false, 0, 0.0};
  std::vector<std::int32_t> stack{0};
  double best = INFINITY;
  while (!stack.empty()) {
    const auto& n = part.nodes[static_cast<std::size_t>(stack.back())];
    stack.pop_back();
    if (!mp::bbie_reference(org, dir, n.box.lo, n.box.hi, 0.0, best).hit) continue;
    if (!n.leaf()) {
      for (std::int32_t c : n.children) stack.push_back(c);
      continue;
    }
    const auto& s = part.segments[static_cast<std::size_t>(n.segment)];
    for (std::uint32_t i = s.first; i < s.first + s.count; ++i) {
      const std::uint32_t t = part.tri_order[i];
      const Tri& v = m.triangles[t];
      const auto h = mp::tie_reference(org, dir, m.positions[v[0]], m.positions[v[1]],
                                       m.positions[v[2]], 0.0, best);
      if (h.hit && (h.t < best || (h.t == best && t < rec.prim))) {
        best = h.t;
        rec.hit = true;
        rec.prim = t;
        rec.t = h.t;
      }
    }
  }
  return rec;
}

struct RaySet {
  std::vector<glm::dvec3> org, dir;
};

// Origins on a sphere 1.5 half-diagonals around the mesh, aimed at a random point of a random
// triangle (80 %) or of the bounding box (20 %, many of them misses).
RaySet random_rays(const Mesh& m, std::size_t n, std::uint64_t seed, glm::dvec3 lo, glm::dvec3 hi) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::uniform_int_distribution<std::size_t> pick(0, m.triangles.size() - 1);
  const glm::dvec3 c = 0.5 * (lo + hi);
  const double r = 0.75 * glm::length(hi - lo);
  RaySet s;
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 2 * u01(rng) - 1, ph = 2 * M_PI * u01(rng);
    const double q = std::sqrt(1 - z * z);
    const glm::dvec3 o = c + r * glm::dvec3(q * std::cos(ph), q * std::sin(ph), z);
    glm::dvec3 target;
    if (u01(rng) < 0.8) {
      const Tri& t = m.triangles[pick(rng)];
      double a = u01(rng), b = u01(rng);
      if (a + b > 1) a = 1 - a, b = 1 - b;
      const glm::dvec3 p0(m.positions[t[0]]), p1(m.positions[t[1]]), p2(m.positions[t[2]]);
      target = p0 + a * (p1 - p0) + b * (p2 - p0);
    } else {
      target = lo + glm::dvec3(u01(rng), u01(rng), u01(rng)) * (hi - lo);
    }
    s.org.push_back(o);
    s.dir.push_back(glm::normalize(target - o));
  }
  return s;
}

struct MeshCase {
  const char* file;
  std::size_t rays64, rays_low;
};

void run_mesh(const MeshCase& mc) {
  const auto path = models_dir() / mc.file;
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is absent";
  const Mesh m = rtlm::scenes::mpbr::load_obj(path);
  ASSERT_FALSE(m.triangles.empty());
  const mp::Partition part =
      mp::partition_mesh(m.positions, m.triangles,
                         mp::PartitionParams::from_objmem(mp::ObjMemParams{}));
  glm::dvec3 lo(INFINITY), hi(-INFINITY);
  for (auto p : m.positions) {
    lo = glm::min(lo, glm::dvec3(p));
    hi = glm::max(hi, glm::dvec3(p));
  }
  const gd::EmbreeDevice dev;
  const gd::EmbreeTriangles emb(dev, m.positions, m.triangles);
  // The frame covers the mesh and the ray origins (the camera sphere).
  const glm::dvec3 c = 0.5 * (lo + hi);
  const double r = 0.75 * glm::length(hi - lo) * 1.001;
  const glm::dvec3 flo = c - glm::dvec3(r), fhi = c + glm::dvec3(r);
  const RaySet rays = random_rays(m, mc.rays64, 0x5eed0000 + m.triangles.size(), lo, hi);

  // Double reference first: the algorithm itself against Embree.
  std::vector<mp::RayRecord> ref;
  for (std::size_t i = 0; i < rays.org.size(); ++i)
    ref.push_back(trace_reference(m, part, rays.org[i], rays.dir[i]));
  {
    const auto v = gd::verify_rays(emb, ref);
    nlohmann::json j = gd::to_json(v);
    j.erase("examples");
    fmt::print("{} double: {}\n", mc.file, j.dump());
    EXPECT_GE(v.agreement, 0.9999);
    EXPECT_EQ(v.disagreements.at("other"), 0u) << gd::to_json(v)["examples"].dump();
  }
  for (int width : {64, 48, 32}) {
    mp::Pcu pcu = make_pcu(width);
    const mp::CoordFrame f = mp::CoordFrame::from_bounds(flo, fhi, pcu.format());
    const FixedObject obj(m, part, f);
    const std::size_t n = width == 64 ? mc.rays64 : mc.rays_low;
    std::vector<mp::RayRecord> rec;
    mp::OpCounts ops;
    for (std::size_t i = 0; i < n; ++i)
      rec.push_back(obj.trace(pcu, rays.org[i], rays.dir[i], &ops));
    const auto v = gd::verify_rays(emb, rec);
    nlohmann::json j = gd::to_json(v);
    j.erase("examples");
    fmt::print("{} {}-bit (frac {}): {}\n", mc.file, width, f.format.frac, j.dump());
    const std::uint64_t tie_saturated = obj.tie_saturated;
    fmt::print("  per ray: {:.1f} PCU ops, {:.0f} cycles, {:.2f} saturated (BBIE, by design)\n",
               static_cast<double>(ops.ops()) / static_cast<double>(n),
               static_cast<double>(ops.cycles) / static_cast<double>(n),
               static_cast<double>(ops.saturated) / static_cast<double>(n));
    EXPECT_EQ(ops.cycles, pcu.activity().cycles);
    const double tie_per_ray = static_cast<double>(obj.tie_calls) / static_cast<double>(n);
    fmt::print("  per ray: {:.1f} BBIE, {:.1f} TIE calls (of {} triangles: {:.0f}x fewer than "
               "testing all)\n",
               static_cast<double>(obj.bbie_calls) / static_cast<double>(n), tie_per_ray,
               m.triangles.size(), static_cast<double>(m.triangles.size()) / tie_per_ray);
    EXPECT_LT(tie_per_ray, 0.05 * static_cast<double>(m.triangles.size()));
    // Against the double reference (same algorithm): how much the width itself costs.
    std::size_t same = 0;
    double max_rel = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (rec[i].hit != ref[i].hit || (rec[i].hit && rec[i].prim != ref[i].prim)) continue;
      ++same;
      if (rec[i].hit) max_rel = std::max(max_rel, std::fabs(rec[i].t - ref[i].t) / ref[i].t);
    }
    fmt::print("  vs double reference: {:.5f} agreement, max relative t difference {:.3g}\n",
               static_cast<double>(same) / static_cast<double>(n), max_rel);
    if (width == 64) {
      EXPECT_GE(v.agreement, 0.9999) << j.dump();
      EXPECT_EQ(v.disagreements.at("other"), 0u) << gd::to_json(v)["examples"].dump();
      // Embree's t is single precision; the double reference is the tight check.
      EXPECT_LT(v.t_error.p99_rel, 1e-5);
      EXPECT_LT(v.t_error.max_rel, 1e-3);
      EXPECT_GE(static_cast<double>(same) / static_cast<double>(n), 0.9999);
      EXPECT_LT(max_rel, 1e-6);  // absolute precision: small triangles in a camera-sized frame
      EXPECT_EQ(tie_saturated, 0u) << "a TIE intermediate saturated at 64 bits";
    } else {
      EXPECT_GT(v.agreement, 0.5) << "the fixed-point TIE broke down entirely at " << width;
    }
  }
}

TEST(MpbrTieGolden, Bunny) {
  run_mesh({"stanford-bunny.obj", 20000, 5000});
}

TEST(MpbrTieGolden, Teapot) {
  run_mesh({"teapot.obj", 20000, 5000});
}

// ---- the special cases one by one, in a frame [-1, 1]^3 ----

mp::CoordFrame unit_frame(const mp::Pcu& pcu) {
  return mp::CoordFrame::from_bounds(glm::dvec3(-1), glm::dvec3(1), pcu.format());
}

mp::TriHit hit_fixed(mp::Pcu& pcu, glm::dvec3 o, glm::dvec3 d, glm::dvec3 a, glm::dvec3 b,
                     glm::dvec3 c, double tmin = 0, double tmax = INFINITY) {
  const auto f = unit_frame(pcu);
  const mp::FixedRay r = mp::prepare_ray(pcu, f, o, d, tmin, tmax);
  return mp::tie(pcu, r, mp::quantize_triangle(f, a, b, c));
}

TEST(MpbrTieCases, DegenerateTrianglesMiss) {
  for (int w : {64, 48, 32}) {
    mp::Pcu pcu = make_pcu(w);
    const glm::dvec3 o(0.1, 0.1, 0.9), d(0, 0, -1);
    // repeated vertex, collinear vertices, all three equal
    const glm::dvec3 p(0.1, 0.1, 0), q(0.5, 0.1, 0), s(0.9, 0.1, 0);
    for (auto [a, b, c] : {std::array<glm::dvec3, 3>{p, p, q}, std::array<glm::dvec3, 3>{p, q, s},
                           std::array<glm::dvec3, 3>{p, p, p}}) {
      const auto h = hit_fixed(pcu, o, d, a, b, c);
      EXPECT_FALSE(h.hit) << w;
      EXPECT_EQ(h.ops.saturated, 0u);
      EXPECT_FALSE(mp::tie_reference(o, d, a, b, c, 0, INFINITY).hit);
    }
  }
}

TEST(MpbrTieCases, NeedleTriangle) {
  // 1.6 long, 1e-9 wide: a needle. At 64 bits (LSB 2^-57 of the frame) it is hit through its
  // middle; at 32 bits (LSB 2^-25 ~ 3e-8 frame units) it quantises to a line and is missed.
  const glm::dvec3 a(-0.8, 0, 0), b(0.8, -1e-9, 0), c(0.8, 1e-9, 0);
  const glm::dvec3 o(0.4, 0, 0.5), d(0, 0, -1);
  const auto ref = mp::tie_reference(o, d, a, b, c, 0, INFINITY);
  ASSERT_TRUE(ref.hit);
  EXPECT_NEAR(ref.t, 0.5, 1e-15);
  mp::Pcu p64 = make_pcu(64);
  const auto h = hit_fixed(p64, o, d, a, b, c);
  ASSERT_TRUE(h.hit);
  // Fixed point has absolute, not relative, precision: the needle's det is ~1e8 LSB, so t is
  // good to ~1e-8 (docs/mpbr-intersection.md).
  EXPECT_NEAR(h.t, 0.5, 1e-7);
  EXPECT_NEAR(h.u + h.v, ref.u + ref.v, 1e-6);
  mp::Pcu p32 = make_pcu(32);
  const auto l = hit_fixed(p32, o, d, a, b, c);
  EXPECT_FALSE(l.hit) << "the needle is below 32-bit resolution: expected to vanish";
  EXPECT_EQ(l.ops.saturated, 0u);
}

TEST(MpbrTieCases, RaysParallelToASlab) {
  for (int w : {64, 48, 32}) {
    mp::Pcu pcu = make_pcu(w);
    const auto f = unit_frame(pcu);
    const glm::dvec3 lo(-0.25, -0.25, -0.25), hi(0.25, 0.25, 0.25);
    const mp::FixedBox box = mp::quantize_box(f, lo, hi, 0);
    struct Case {
      glm::dvec3 o, d;
      bool hit;
    };
    const Case cases[] = {
        {{-0.9, 0.0, 0.0}, {1, 0, 0}, true},       // parallel to y and z slabs, inside them
        {{-0.9, 0.3, 0.0}, {1, 0, 0}, false},      // outside the y slab
        {{-0.9, 0.25, 0.0}, {1, 0, 0}, true},      // on the slab's face: inclusive
        {{-0.9, -0.25, 0.25}, {1, 0, 0}, true},    // along an edge of the box
        {{0.0, 0.0, 0.9}, {0, 0, -1}, true},       // straight down the middle
        {{0.9, 0.0, 0.0}, {1, 0, 0}, false},       // pointing away
        {{-0.9, 0.0, 0.0}, {1, 1e-30, 0}, true},   // 1/dy does not fit: per-slab divide
        {{-0.9, 0.3, 0.0}, {1, -1e-30, 0}, false},
    };
    for (const Case& c : cases) {
      const mp::FixedRay r = mp::prepare_ray(pcu, f, c.o, c.d, 0, INFINITY);
      const mp::BoxHit h = mp::bbie(pcu, r, box);
      EXPECT_EQ(h.hit, c.hit) << w << " bits, org " << c.o.x << " " << c.o.y << " " << c.o.z;
      EXPECT_EQ(mp::bbie_reference(c.o, c.d, lo, hi, 0, INFINITY).hit, c.hit);
    }
  }
}

// Counts hits among triangles for one ray.
int count_hits(mp::Pcu& pcu, const mp::CoordFrame& f, glm::dvec3 o, glm::dvec3 d,
               const std::vector<std::array<glm::dvec3, 3>>& tris, bool reference) {
  int n = 0;
  const mp::FixedRay r = mp::prepare_ray(pcu, f, o, d, 0, INFINITY);
  for (const auto& t : tris)
    n += reference ? mp::tie_reference(o, d, t[0], t[1], t[2], 0, INFINITY).hit
                   : mp::tie(pcu, r, mp::quantize_triangle(f, t[0], t[1], t[2])).hit;
  return n;
}

TEST(MpbrTieCases, SharedEdgeHitsExactlyOne) {
  const glm::dvec3 v0(-0.5, -0.5, 0), v1(0.5, -0.5, 0), v2(0.5, 0.5, 0), v3(-0.5, 0.5, 0);
  // Consistent winding, and the second triangle flipped: both must give exactly one hit.
  const std::vector<std::array<glm::dvec3, 3>> quad{{v0, v1, v2}, {v0, v2, v3}};
  const std::vector<std::array<glm::dvec3, 3>> flipped{{v0, v1, v2}, {v0, v3, v2}};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.45, 0.45), j(-1e-12, 1e-12);
  // Every width, and at 32 bits every rounding mode (the negation is exact under any).
  const std::pair<int, mp::Rounding> configs[] = {{64, mp::Rounding::NearestEven},
                                                  {48, mp::Rounding::NearestEven},
                                                  {32, mp::Rounding::NearestEven},
                                                  {32, mp::Rounding::TowardZero},
                                                  {32, mp::Rounding::Floor}};
  for (auto [w, rnd] : configs) {
    mp::Pcu pcu = make_pcu(w, rnd);
    const auto f = unit_frame(pcu);
    for (const auto* mesh : {&quad, &flipped}) {
      for (int i = 0; i < 400; ++i) {
        const double s = u(rng);
        glm::dvec3 o, d;
        if (i % 2 == 0) {  // axis-aligned ray exactly through the diagonal: the tie rule decides
          o = {s, s, 0.7};
          d = {0, 0, -1};
        } else {  // oblique rays at the diagonal, jittered across it by ~1e-12
          o = {u(rng), u(rng), 0.8};
          d = glm::dvec3(s + j(rng), s + j(rng), 0) - o;
        }
        ASSERT_EQ(count_hits(pcu, f, o, d, *mesh, false), 1)
            << w << " bits, " << mp::to_string(rnd) << ", ray " << i
            << (mesh == &quad ? "" : " (flipped)");
        if (w == 64) {
          ASSERT_EQ(count_hits(pcu, f, o, d, *mesh, true), 1) << "reference, ray " << i;
        }
      }
    }
  }
}

TEST(MpbrTieCases, SharedVertexHitsExactlyOne) {
  // A fan of 7 triangles around (0.1, -0.05, 0) with alternating winding.
  const glm::dvec3 c(0.1, -0.05, 0);
  std::vector<std::array<glm::dvec3, 3>> fan;
  const int k = 7;
  for (int i = 0; i < k; ++i) {
    const double a0 = 2 * M_PI * i / k, a1 = 2 * M_PI * (i + 1) / k;
    const glm::dvec3 p = c + 0.4 * glm::dvec3(std::cos(a0), std::sin(a0), 0);
    const glm::dvec3 q = c + 0.4 * glm::dvec3(std::cos(a1), std::sin(a1), 0);
    if (i % 2) fan.push_back({c, p, q});
    else fan.push_back({q, c, p});
  }
  // Exactly through the vertex from several directions (and axis-aligned).
  const glm::dvec3 dirs[] = {{0, 0, -1}, {0.3, 0.1, -1}, {-0.2, 0.45, -1}, {0.01, -0.7, -0.6}};
  for (int w : {64, 48, 32}) {
    mp::Pcu pcu = make_pcu(w);
    const auto f = unit_frame(pcu);
    for (const glm::dvec3& d : dirs) {
      const glm::dvec3 o = c - 0.8 * d / std::max({std::fabs(d.x), std::fabs(d.y), std::fabs(d.z)});
      EXPECT_EQ(count_hits(pcu, f, o, d, fan, false), 1) << w << " bits, dir " << d.x << " " << d.y;
    }
  }
}

TEST(MpbrTieCases, NearZeroDeterminant) {
  // A triangle seen almost edge-on: tilt angle from 1e-3 down to 0 (exactly edge-on: a miss).
  const glm::dvec3 o(-0.9, 0.0, 0.0), d(1, 0, 0);
  for (double tilt : {1e-3, 1e-6, 1e-9, 0.0}) {
    const glm::dvec3 a(0.2, -0.3, -0.3), b(0.2 + tilt * 0.6, 0.3, -0.3),
        c(0.2 + tilt * 0.3, 0.0, 0.4);
    const auto ref = mp::tie_reference(o, d, a, b, c, 0, INFINITY);
    for (int w : {64, 48, 32}) {
      mp::Pcu pcu = make_pcu(w);
      const auto h = hit_fixed(pcu, o, d, a, b, c);
      EXPECT_EQ(h.ops.saturated, 0u);
      EXPECT_EQ(h.hit, ref.hit) << w << " bits, tilt " << tilt;
      if (h.hit && ref.hit) {
        EXPECT_NEAR(h.t, ref.t, w == 64 ? 1e-12 : 1e-5);
      }
    }
  }
  // A ray lying in the triangle's plane: det = 0 in ray space, a miss, never a divide by zero.
  for (int w : {64, 48, 32}) {
    mp::Pcu pcu = make_pcu(w);
    const auto h = hit_fixed(pcu, {-0.9, 0.0, 0.0}, {1, 0, 0}, {-0.5, -0.5, 0}, {0.5, -0.5, 0},
                             {0.0, 0.5, 0});
    EXPECT_FALSE(h.hit) << w;
    EXPECT_EQ(h.ops.div, 0u) << "det == 0 must stop before the divide";
    EXPECT_FALSE(mp::tie_reference({-0.9, 0.0, 0.0}, {1, 0, 0}, {-0.5, -0.5, 0}, {0.5, -0.5, 0},
                                   {0.0, 0.5, 0}, 0, INFINITY)
                     .hit);
  }
}

TEST(MpbrTieCases, NearThreshold) {
  mp::Pcu pcu = make_pcu(64);
  const auto f = unit_frame(pcu);
  const glm::dvec3 a(-0.5, -0.5, 0), b(0.5, -0.5, 0), c(0.0, 0.5, 0), d(0, 0, -1);
  const double lsb_t = f.lsb() / f.scale;  // world t of a frame LSB (|d| max = 1)
  auto at = [&](double z, std::int64_t thr) {
    const mp::FixedRay r = mp::prepare_ray(pcu, f, {0.0, 0.0, z}, d, 0, INFINITY, thr);
    return mp::tie(pcu, r, mp::quantize_triangle(f, a, b, c));
  };
  EXPECT_FALSE(at(0.0, mp::kNearThresholdLsb).hit) << "origin on the surface: t = 0";
  EXPECT_FALSE(at(10 * lsb_t, mp::kNearThresholdLsb).hit) << "t = 10 LSB <= threshold 16";
  EXPECT_TRUE(at(10 * lsb_t, 4).hit) << "t = 10 LSB > threshold 4";
  EXPECT_TRUE(at(64 * lsb_t, mp::kNearThresholdLsb).hit);
  EXPECT_FALSE(at(-0.25, mp::kNearThresholdLsb).hit) << "behind the origin";
  // tmax bounds too.
  const mp::FixedRay r = mp::prepare_ray(pcu, f, {0.0, 0.0, 0.5}, d, 0, 0.4);
  EXPECT_FALSE(mp::tie(pcu, r, mp::quantize_triangle(f, a, b, c)).hit);
  const mp::FixedRay r2 = mp::prepare_ray(pcu, f, {0.0, 0.0, 0.5}, d, 0, 0.5);
  EXPECT_TRUE(mp::tie(pcu, r2, mp::quantize_triangle(f, a, b, c)).hit) << "t == tmax accepted";
}

TEST(MpbrTieCases, OperationCountsAndErrors) {
  const glm::dvec3 a(-0.5, -0.5, 0), b(0.5, -0.5, 0), c(0.0, 0.5, 0);
  std::uint64_t prev = 0;
  for (int w : {32, 48, 64}) {
    mp::Pcu pcu = make_pcu(w);
    const auto before = pcu.activity().cycles;
    const auto hit = hit_fixed(pcu, {0.1, 0.0, 0.5}, {0, 0, -1}, a, b, c);
    const auto miss = hit_fixed(pcu, {0.9, 0.9, 0.5}, {0, 0, -1}, a, b, c);
    ASSERT_TRUE(hit.hit);
    ASSERT_FALSE(miss.hit);
    EXPECT_EQ(hit.ops.div, 3u);  // t, u, v
    EXPECT_EQ(miss.ops.div, 0u);
    EXPECT_EQ(hit.ops.mac, 8u);  // the shear (6) and T (2)
    EXPECT_GE(hit.ops.mul, 10u);
    EXPECT_LT(miss.ops.ops(), hit.ops.ops());
    const std::uint64_t cyc = hit.ops.cycles;
    EXPECT_EQ(cyc, std::uint64_t{hit.ops.add + hit.ops.sub} * pcu.add_cost() +
                       std::uint64_t{hit.ops.mul} * pcu.mul_cost() +
                       std::uint64_t{hit.ops.mac} * pcu.mac_cost() +
                       std::uint64_t{hit.ops.div} * pcu.div_cost() +
                       std::uint64_t{hit.ops.cmp} * pcu.cmp_cost());
    EXPECT_GT(cyc, prev) << "wider datapaths cost more cycles";
    prev = cyc;
    // prepare_ray's divides count too.
    EXPECT_GT(pcu.activity().cycles - before, hit.ops.cycles + miss.ops.cycles);
  }
  mp::Pcu p64 = make_pcu(64);
  mp::PcuParams half;  // frac = width / 2: not the intersection format
  mp::Pcu wrong(half);
  const auto f = unit_frame(p64);
  EXPECT_THROW(mp::prepare_ray(wrong, f, {0, 0, 0.5}, {0, 0, -1}, 0, 1), std::invalid_argument);
  EXPECT_THROW(mp::prepare_ray(p64, f, {0, 0, 5.0}, {0, 0, -1}, 0, 1), std::out_of_range);
  EXPECT_THROW(mp::prepare_ray(p64, f, {0, 0, 0.5}, {0, 0, 0}, 0, 1), std::invalid_argument);
  EXPECT_THROW(mp::prepare_ray(p64, f, {0, 0, 0.5}, {0, 0, -1}, 2, 1), std::invalid_argument);
  EXPECT_THROW(mp::intersection_format(7), std::invalid_argument);
}

TEST(MpbrEmbreeGolden, VerifyClassifiesAndRejects) {
  // A quad; Embree and hand-made kernel records.
  const std::vector<glm::vec3> pos{{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}, {5, 5, 5}};
  const std::vector<Tri> tri{{0, 1, 2}, {0, 2, 3}};
  const gd::EmbreeDevice dev;
  const gd::EmbreeTriangles emb(dev, pos, tri);
  const auto e = emb.intersect({0.5, -0.5, 1}, {0, 0, -1}, 0, INFINITY);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->prim, 0u);
  EXPECT_NEAR(e->t, 1.0, 1e-6);
  EXPECT_FALSE(emb.intersect({3, 3, 1}, {0, 0, -1}, 0, INFINITY));
  std::vector<mp::RayRecord> rec{
      {{0.5, -0.5, 1}, {0, 0, -1}, 0, INFINITY, true, 0, 1.0},        // agree
      {{3, 3, 1}, {0, 0, -1}, 0, INFINITY, false, 0, 0},              // agree (miss)
      {{0.3, 0.3 + 1e-6, 1}, {0, 0, -1}, 0, INFINITY, true, 0, 1.0},  // the other side of the edge
      {{0.5, -0.5, 1}, {0, 0, -1}, 0, INFINITY, false, 0, 0},         // false miss, mid-triangle
      {{0.5, -0.5, 1e-9}, {0, 0, -1}, 0, INFINITY, false, 0, 0},      // near the threshold
      {{-0.999999999, -0.999999999, 1}, {0, 0, -1}, 0, INFINITY, false, 0, 0},  // at a vertex
  };
  const auto v = gd::verify_rays(emb, rec);
  EXPECT_EQ(v.rays, 6u);
  EXPECT_EQ(v.agree, 2u);
  EXPECT_EQ(v.disagreements.at("edge"), 1u);
  EXPECT_EQ(v.disagreements.at("other"), 1u);
  EXPECT_EQ(v.disagreements.at("near_threshold"), 1u);
  EXPECT_EQ(v.disagreements.at("vertex"), 1u);
  const auto j = gd::to_json(v);
  EXPECT_EQ(j["rays"], 6);
  EXPECT_NEAR(j["agreement"].get<double>(), 2.0 / 6.0, 1e-12);
  EXPECT_TRUE(j.contains("same_triangle") && j.contains("t_error") && j.contains("disagreements"));
  rec[0].prim = 9;
  EXPECT_THROW(gd::verify_rays(emb, rec), std::invalid_argument);
  rec[0].prim = 0;
  rec[1].dir = {0, 0, 0};
  EXPECT_THROW(gd::verify_rays(emb, rec), std::invalid_argument);
  const std::vector<Tri> bad{{0, 1, 7}};
  EXPECT_THROW(gd::EmbreeTriangles(dev, pos, bad), std::invalid_argument);
}

TEST(MpbrEmbreeGolden, AnyHitRaysCompareHitOrMiss) {
  // A quad at z = 0 over a triangle at z = -1: a ray down through both has Embree's closest hit
  // on the quad, while a shadow ray may stop at the triangle below.
  const std::vector<glm::vec3> pos{{-1, -1, 0},  {1, -1, 0},  {1, 1, 0}, {-1, 1, 0},
                                   {-1, -1, -1}, {1, -1, -1}, {1, 1, -1}};
  const std::vector<Tri> tri{{0, 1, 2}, {0, 2, 3}, {4, 5, 6}};
  const gd::EmbreeDevice dev;
  const gd::EmbreeTriangles emb(dev, pos, tri);
  const auto e = emb.intersect({0.5, -0.5, 1}, {0, 0, -1}, 0, INFINITY);
  ASSERT_TRUE(e);
  ASSERT_EQ(e->prim, 0u);
  auto shadow = [](glm::dvec3 o, bool hit, std::uint32_t prim, double t) {
    mp::RayRecord r{o, {0, 0, -1}, 0, INFINITY, hit, prim, t};
    r.any_hit = true;
    r.kind = mp::RayKind::Shadow;
    return r;
  };
  auto closest = [](glm::dvec3 o, bool hit, std::uint32_t prim, double t, mp::RayKind kind) {
    mp::RayRecord r{o, {0, 0, -1}, 0, INFINITY, hit, prim, t};
    r.kind = kind;
    return r;
  };
  const std::vector<mp::RayRecord> rec{
      shadow({0.5, -0.5, 1}, true, 2, 2.0),  // agrees: another triangle than Embree's closest
      shadow({0.5, -0.5, 1}, true, 0, 1.0),  // agrees: the closest one
      shadow({3, 3, 1}, false, 0, 0),        // agrees: both miss
      shadow({0.5, -0.5, 1}, false, 0, 0),   // disagrees: misses mid-triangle, Embree hits
      shadow({3, 3, 1}, true, 0, 1.0),       // disagrees: hits where Embree finds nothing
      closest({0.5, -0.5, 1}, true, 0, 1.0, mp::RayKind::Primary),  // agrees
      closest({0.5, -0.5, 1}, true, 2, 2.0, mp::RayKind::Primary),  // disagrees: not the closest
      closest({3, 3, 1}, false, 0, 0, mp::RayKind::Reflection),     // agrees: both miss
  };
  const auto v = gd::verify_rays(emb, rec);
  EXPECT_EQ(v.rays, 8u);
  EXPECT_EQ(v.agree, 5u);
  EXPECT_EQ(v.any_hit_rays, 5u);
  EXPECT_EQ(v.occlusion_agree, 3u);
  EXPECT_EQ(v.same_triangle, 1u) << "only closest-hit rays count";
  EXPECT_EQ(v.both_miss, 1u);
  EXPECT_EQ(v.agree, v.both_miss + v.same_triangle + v.occlusion_agree);
  EXPECT_EQ(v.t_error.count, 1u) << "any-hit rays stay out of the t error";
  EXPECT_EQ(v.t_error.max_abs, std::fabs(1.0 - e->t));
  // The two shadow disagreements are classified like closest-hit misses and false hits: away
  // from every edge, vertex and threshold, face on: real errors.
  EXPECT_EQ(v.disagreements.at("other"), 3u);
  ASSERT_EQ(v.examples.size(), 3u);
  EXPECT_EQ(v.examples[0].index, 3u);
  EXPECT_EQ(v.examples[1].index, 4u);
  EXPECT_EQ(v.examples[2].index, 6u);
  // A shadow false miss at a vertex is classified by where Embree's hit lies.
  const std::vector<mp::RayRecord> at_vertex{
      shadow({-0.999999999, -0.999999999, 1}, false, 0, 0)};
  EXPECT_EQ(gd::verify_rays(emb, at_vertex).disagreements.at("vertex"), 1u);

  ASSERT_EQ(v.by_kind.size(), 3u) << "kinds that occur only";
  EXPECT_FALSE(v.by_kind.contains("refraction"));
  const auto& sh = v.by_kind.at("shadow");
  EXPECT_EQ(sh.rays, 5u);
  EXPECT_EQ(sh.agree, 3u);
  EXPECT_DOUBLE_EQ(sh.agreement, 0.6);
  const auto& pr = v.by_kind.at("primary");
  EXPECT_EQ(pr.rays, 2u);
  EXPECT_EQ(pr.agree, 1u);
  EXPECT_DOUBLE_EQ(pr.agreement, 0.5);
  const auto& rf = v.by_kind.at("reflection");
  EXPECT_EQ(rf.rays, 1u);
  EXPECT_EQ(rf.agree, 1u);
  EXPECT_DOUBLE_EQ(rf.agreement, 1.0);

  const auto j = gd::to_json(v);
  EXPECT_EQ(j["occlusion_agree"], 3);
  EXPECT_EQ(j["any_hit_rays"], 5);
  EXPECT_EQ(j["by_kind"]["shadow"]["rays"], 5);
  EXPECT_EQ(j["by_kind"]["shadow"]["agree"], 3);
  EXPECT_DOUBLE_EQ(j["by_kind"]["primary"]["agreement"].get<double>(), 0.5);
  EXPECT_FALSE(j["by_kind"].contains("refraction"));
  EXPECT_EQ(j["examples"][0]["kind"], "shadow");
  EXPECT_EQ(j["examples"][0]["any_hit"], true);
  EXPECT_EQ(j["examples"][2]["kind"], "primary");
}

}  // namespace
