// Golden tier for the TRE: Embree's grid geometry as the height field (the diagonal convention,
// agreement with an exact brute-force intersector), the sample-by-sample verification and its
// disagreement classes, the shader's contract and properties, and the reference renderer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>

#include "firmware/tre/shader.hpp"
#include "firmware/tre/view.hpp"
#include "tlm/config.hpp"
#include "verification/golden/heightfield_bruteforce.hpp"
#include "verification/golden/tre_embree.hpp"
#include "verification/golden/tre_reference.hpp"
#include "verification/golden/tre_verify.hpp"

namespace rtlm::golden {
namespace {

using scenes::Terrain;
using scenes::Texel;

// A terrain of w x h texels with heights from f (16-bit units) and a colour from the height.
Terrain make_terrain(int w, int h, const std::function<double(int, int)>& f) {
  Terrain t;
  t.info.width = w;
  t.info.height = h;
  t.info.source_width = w;
  t.info.source_height = h;
  t.info.source = "test";
  t.texels.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double v = std::clamp(f(x, y), 0.0, 65535.0);
      const auto hv = static_cast<std::uint16_t>(std::lround(v));
      const float g = static_cast<float>(v / 65535.0);
      t.texels[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
               static_cast<std::size_t>(x)] =
          scenes::make_texel(hv,
                             scenes::pack565(0.3f + 0.5f * g, 0.6f - 0.3f * g, 0.2f + 0.2f * g));
    }
  }
  return t;
}

// Smooth random hills plus per-texel roughness.
Terrain random_terrain(int w, int h, std::uint32_t seed, double rough_units = 300.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ph(0.0, 6.283185307179586),
      rough(-rough_units, rough_units);
  const double p1 = ph(rng), p2 = ph(rng), p3 = ph(rng);
  std::vector<double> noise(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (auto& n : noise) n = rough(rng);
  return make_terrain(w, h, [&](int x, int y) {
    return 1500.0 + 700.0 * std::sin(0.31 * x + p1) * std::cos(0.23 * y + p2) +
           400.0 * std::sin(0.11 * (x + y) + p3) +
           noise[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
                 static_cast<std::size_t>(x)];
  });
}

// The surface height the convention gives inside cell (cx, cy) at cell-local (fx, fy).
double convention_height(const Terrain& t, int cx, int cy, double fx, double fy) {
  const double h00 = t.height_units(cx, cy), h10 = t.height_units(cx + 1, cy),
               h01 = t.height_units(cx, cy + 1), h11 = t.height_units(cx + 1, cy + 1);
  if (fx + fy <= 1.0) return h00 + fx * (h10 - h00) + fy * (h01 - h00);
  return h11 + (1.0 - fx) * (h01 - h11) + (1.0 - fy) * (h10 - h11);
}

tre::SampleRecord make_record(glm::vec3 org, glm::vec3 dir, float t, int cx, int cy, int tri) {
  tre::SampleRecord r{};
  for (int k = 0; k < 3; ++k) {
    r.org[k] = org[k];
    r.dir[k] = dir[k];
  }
  r.t = t;
  r.cell_x = cx;
  r.cell_y = cy;
  r.tri = static_cast<std::int8_t>(tri);
  return r;
}

// ---------------------------------------------------------------------------------------------
// Embree's grid convention

TEST(TreEmbree, DiagonalRunsFromXPlus1YToXYPlus1) {
  // One cell: the two vertices on the diagonal (x+1, y) and (x, y+1) high, the others low. With
  // the stated diagonal the cell's centre is on a ridge at 10 map units; with the other diagonal
  // ((x, y)-(x+1, y+1)) it would be in a valley at 0.
  EmbreeDevice dev;
  const Terrain t = make_terrain(2, 2, [](int x, int y) { return (x + y == 1) ? 1000.0 : 0.0; });
  ASSERT_DOUBLE_EQ(t.info.units_per_height() * 1000.0, 10.0);
  EmbreeHeightfield hf(dev, t.info, t.texels.data());
  const auto centre = hf.intersect({0.5f, 0.5f, 100.0f}, {0, 0, -1}, 1000.0f);
  ASSERT_TRUE(centre);
  EXPECT_NEAR(100.0f - centre->t, 10.0f, 1e-4f);
  // Vertical rays over the cell land on the convention's surface, in the right triangle.
  for (int a = 0; a <= 20; ++a) {
    for (int b = 0; b <= 20; ++b) {
      const double fx = 0.025 + 0.0475 * a, fy = 0.025 + 0.0475 * b;
      if (std::fabs(fx + fy - 1.0) < 1e-3) continue;  // on the diagonal either triangle is right
      const auto hit = hf.intersect({static_cast<float>(fx), static_cast<float>(fy), 100.0f},
                                    {0, 0, -1}, 1000.0f);
      ASSERT_TRUE(hit) << fx << " " << fy;
      EXPECT_NEAR(100.0 - hit->t, convention_height(t, 0, 0, fx, fy), 2e-4) << fx << " " << fy;
      EXPECT_EQ(hit->cell_x, 0);
      EXPECT_EQ(hit->cell_y, 0);
      EXPECT_EQ(hit->tri, fx + fy < 1.0 ? 0 : 1) << fx << " " << fy;
      EXPECT_NEAR(hit->u, fx, 1e-5);
      EXPECT_NEAR(hit->v, fy, 1e-5);
      // The normal of tri 0 faces away from (x+1, y) and (x, y+1) (both high): -x and -y.
      const glm::vec3 n = hit->normal;
      EXPECT_NEAR(glm::length(n), 1.0f, 1e-5f);
      EXPECT_GT(n.z, 0.0f);
      if (hit->tri == 0) {
        EXPECT_LT(n.x, 0.0f);
      } else {
        EXPECT_GT(n.x, 0.0f);
      }
    }
  }
  // The opposite heights: the diagonal is low, the centre at 0, corners (0,0) and (1,1) high.
  const Terrain t2 = make_terrain(2, 2, [](int x, int y) { return (x == y) ? 1000.0 : 0.0; });
  EmbreeHeightfield hf2(dev, t2.info, t2.texels.data());
  const auto c2 = hf2.intersect({0.5f, 0.5f, 100.0f}, {0, 0, -1}, 1000.0f);
  ASSERT_TRUE(c2);
  EXPECT_NEAR(100.0f - c2->t, 0.0f, 1e-4f);
}

TEST(TreEmbree, GridTilesMapPrimIdAndUvToCells) {
  // 11 x 8 texels, random heights, tiles of 1, 3 and 256 cells: vertical rays through random
  // points land in floor(x, y) at the convention's height whichever tile holds the cell.
  EmbreeDevice dev;
  const Terrain t = random_terrain(11, 8, 7, 2000.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(0.0, 10.0), uy(0.0, 7.0);
  for (int tile : {1, 3, 256}) {
    EmbreeHeightfield hf(dev, t.info, t.texels.data(), tile);
    EXPECT_EQ(hf.grids(), ((10 + tile - 1) / tile) * ((7 + tile - 1) / tile));
    for (int k = 0; k < 400; ++k) {
      const double x = ux(rng), y = uy(rng);
      const int cx = static_cast<int>(x), cy = static_cast<int>(y);
      const double fx = x - cx, fy = y - cy;
      if (std::min({fx, fy, 1 - fx, 1 - fy, std::fabs(fx + fy - 1)}) < 1e-3) continue;
      const auto hit =
          hf.intersect({static_cast<float>(x), static_cast<float>(y), 200.0f}, {0, 0, -1}, 1000.0f);
      ASSERT_TRUE(hit);
      EXPECT_EQ(hit->cell_x, cx) << "tile " << tile;
      EXPECT_EQ(hit->cell_y, cy) << "tile " << tile;
      EXPECT_EQ(hit->tri, fx + fy < 1 ? 0 : 1);
      EXPECT_NEAR(200.0 - hit->t, convention_height(t, cx, cy, fx, fy), 1e-3);
    }
  }
}

TEST(TreEmbree, RejectsBadInput) {
  EmbreeDevice dev;
  const Terrain t = make_terrain(1, 5, [](int, int) { return 0.0; });
  EXPECT_THROW(EmbreeHeightfield(dev, t.info, t.texels.data()), std::invalid_argument);
  const Terrain t2 = make_terrain(3, 3, [](int, int) { return 0.0; });
  EXPECT_THROW(EmbreeHeightfield(dev, t2.info, nullptr), std::invalid_argument);
  EXPECT_THROW(EmbreeHeightfield(dev, t2.info, t2.texels.data(), 0), std::invalid_argument);
  EXPECT_THROW(EmbreeHeightfield(dev, t2.info, t2.texels.data(), 40000), std::invalid_argument);
}

struct RandomRays {
  std::vector<glm::vec3> org, dir;
};

RandomRays random_rays(const Terrain& t, int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(-2.0f, static_cast<float>(t.info.width) + 2.0f),
      uy(-2.0f, static_cast<float>(t.info.height) + 2.0f), uz(5.0f, 30.0f), ang(0.0f, 6.2831853f),
      down(-0.95f, 0.05f);
  RandomRays r;
  for (int k = 0; k < n; ++k) {
    const float a = ang(rng), dz = down(rng);
    const float hz = std::sqrt(1.0f - dz * dz);
    r.org.push_back({ux(rng), uy(rng), uz(rng)});
    r.dir.push_back(glm::normalize(glm::vec3(hz * std::cos(a), hz * std::sin(a), dz)));
  }
  return r;
}

TEST(TreEmbree, AgreesWithBruteForceOnRandomRays) {
  EmbreeDevice dev;
  int rays = 0, hit_agree = 0, cell_agree = 0, hits = 0;
  double max_dt = 0.0;
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    const Terrain t = random_terrain(48, 40, seed);
    for (int tile : {5, 256}) {
      EmbreeHeightfield hf(dev, t.info, t.texels.data(), tile);
      const RandomRays rr = random_rays(t, 700, seed * 10 + static_cast<std::uint32_t>(tile));
      for (std::size_t k = 0; k < rr.org.size(); ++k) {
        const auto e = hf.intersect(rr.org[k], rr.dir[k], 80.0f);
        const auto b = intersect_bruteforce(t.info, t.texels.data(), glm::dvec3(rr.org[k]),
                                            glm::dvec3(rr.dir[k]), 80.0);
        ++rays;
        if (e.has_value() == b.has_value()) ++hit_agree;
        if (e && b) {
          ++hits;
          if (e->cell_x == b->cell_x && e->cell_y == b->cell_y) {
            ++cell_agree;
            max_dt = std::max(max_dt, std::fabs(e->t - b->t));
          }
        }
      }
    }
  }
  ASSERT_GT(hits, rays / 4);  // the rays do hit the terrain mostly (random directions, some up)
  EXPECT_GE(static_cast<double>(hit_agree) / rays, 0.999) << hit_agree << "/" << rays;
  EXPECT_GE(static_cast<double>(cell_agree) / hits, 0.999) << cell_agree << "/" << hits;
  EXPECT_LT(max_dt, 1e-3);  // float Embree against double brute force, t up to 80 map units
  std::printf(
      "embree vs brute force: %d rays, %d hits, hit/miss agree %d, same cell %d, max |dt| %.3g\n",
      rays, hits, hit_agree, cell_agree, max_dt);
}

// ---------------------------------------------------------------------------------------------
// verify_samples

TEST(TreVerify, BruteForceRecordsAgree) {
  EmbreeDevice dev;
  const Terrain t = random_terrain(32, 32, 5);
  EmbreeHeightfield hf(dev, t.info, t.texels.data());
  const RandomRays rr = random_rays(t, 3000, 99);
  const float limit = 60.0f;
  std::vector<tre::SampleRecord> recs;
  for (std::size_t k = 0; k < rr.org.size(); ++k) {
    const auto b = intersect_bruteforce(t.info, t.texels.data(), glm::dvec3(rr.org[k]),
                                        glm::dvec3(rr.dir[k]), limit);
    recs.push_back(b ? make_record(rr.org[k], rr.dir[k], static_cast<float>(b->t), b->cell_x,
                                   b->cell_y, b->tri)
                     : make_record(rr.org[k], rr.dir[k], limit, 0, 0, -1));
  }
  VerifyOptions opt;
  opt.march_limit = limit;
  const VerifyResult r = verify_samples(hf, recs, opt);
  EXPECT_EQ(r.rays, recs.size());
  EXPECT_GE(r.agreement, 0.999);
  EXPECT_GT(r.both_hit, r.rays / 4);
  EXPECT_GT(r.both_miss, 0u);
  EXPECT_GE(r.tri_agree, r.both_hit * 99 / 100);
  EXPECT_LT(r.t_error.max_abs, 1e-3);
  EXPECT_LE(r.t_error.median_abs, r.t_error.p99_abs);
  EXPECT_LE(r.t_error.p99_abs, r.t_error.max_abs);
  // Whatever disagrees is numerical, never an error class.
  EXPECT_EQ(r.disagreements.at("overshoot"), 0u);
  EXPECT_EQ(r.disagreements.at("phantom"), 0u);
  std::size_t total = 0;
  for (const auto& [k, v] : r.disagreements) total += v;
  EXPECT_EQ(total + r.agree, r.rays);
  const auto j = to_json(r);
  for (const char* key : {"rays", "agree", "agreement", "disagreements", "t_error", "examples"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["rays"].get<std::size_t>(), recs.size());
  std::printf("verify (brute-force records): agreement %.6f, max |dt| %.3g, p99 %.3g\n",
              r.agreement, r.t_error.max_abs, r.t_error.p99_abs);
}

// Steep rays over a gentle terrain: |n.d| is large, so no perturbation reads as grazing.
struct SteepCase {
  Terrain t = make_terrain(
      64, 64, [](int x, int y) { return 1500.0 + 300.0 * std::sin(0.1 * x) * std::cos(0.13 * y); });
  std::vector<glm::vec3> org, dir;
  std::vector<EmbreeHeightfield::Hit> hit;
};

TEST(TreVerify, PerturbedRecordsAreClassified) {
  EmbreeDevice dev;
  SteepCase sc;
  EmbreeHeightfield hf(dev, sc.t.info, sc.t.texels.data());
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> ux(24.0f, 40.0f), ang(0.0f, 6.2831853f);
  while (sc.org.size() < 40) {
    const float a = ang(rng);
    const glm::vec3 o{ux(rng), ux(rng), 60.0f};
    const glm::vec3 d = glm::normalize(glm::vec3(0.6f * std::cos(a), 0.6f * std::sin(a), -0.8f));
    const auto h = hf.intersect(o, d, 1000.0f);
    if (!h || h->u < 0.2f || h->u > 0.8f || h->v < 0.2f || h->v > 0.8f)
      continue;  // away from edges
    sc.org.push_back(o);
    sc.dir.push_back(d);
    sc.hit.push_back(*h);
  }
  const float limit = 1000.0f;
  VerifyOptions opt;
  opt.march_limit = limit;
  const auto run = [&](const std::function<tre::SampleRecord(std::size_t)>& make) {
    std::vector<tre::SampleRecord> recs;
    for (std::size_t k = 0; k < sc.org.size(); ++k) recs.push_back(make(k));
    return verify_samples(hf, recs, opt);
  };
  const auto only = [](const VerifyResult& r, const std::string& cls) {
    for (const auto& [k, v] : r.disagreements) {
      if (k == cls) {
        EXPECT_EQ(v, r.rays) << cls;
      } else {
        EXPECT_EQ(v, 0u) << k << " (expected all " << cls << ")";
      }
    }
    EXPECT_EQ(r.agree, 0u);
  };
  // Exact records agree.
  const auto exact = run([&](std::size_t k) {
    const auto& h = sc.hit[k];
    return make_record(sc.org[k], sc.dir[k], h.t, h.cell_x, h.cell_y, h.tri);
  });
  EXPECT_EQ(exact.agree, exact.rays);
  EXPECT_EQ(exact.tri_agree, exact.rays);
  // The right point, the neighbouring cell.
  only(run([&](std::size_t k) {
         const auto& h = sc.hit[k];
         return make_record(sc.org[k], sc.dir[k], h.t + 0.001f, h.cell_x + 1, h.cell_y, h.tri);
       }),
       "neighbour_cell");
  // Far behind the first hit: the kernel stepped over it.
  only(run([&](std::size_t k) {
         const auto& h = sc.hit[k];
         const glm::vec3 p = sc.org[k] + (h.t + 8.0f) * sc.dir[k];
         return make_record(sc.org[k], sc.dir[k], h.t + 8.0f, static_cast<int>(p.x),
                            static_cast<int>(p.y), 0);
       }),
       "overshoot");
  // A miss where Embree hits mid-range: also the kernel stepping over the surface.
  only(run([&](std::size_t k) { return make_record(sc.org[k], sc.dir[k], limit, 0, 0, -1); }),
       "overshoot");
  // A hit in mid-air, half-way: the kernel's surface is not Embree's.
  only(run([&](std::size_t k) {
         const auto& h = sc.hit[k];
         const glm::vec3 p = sc.org[k] + (0.5f * h.t) * sc.dir[k];
         return make_record(sc.org[k], sc.dir[k], 0.5f * h.t, static_cast<int>(p.x),
                            static_cast<int>(p.y), 1);
       }),
       "phantom");
  // A miss whose limit ends a hair behind Embree's hit.
  {
    std::vector<tre::SampleRecord> recs;
    for (std::size_t k = 0; k < sc.org.size(); ++k)
      recs.push_back(make_record(sc.org[k], sc.dir[k], sc.hit[k].t * 1.0002f, 0, 0, -1));
    only(verify_samples(hf, recs, opt), "near_limit");
  }
  const auto j = to_json(
      run([&](std::size_t k) { return make_record(sc.org[k], sc.dir[k], limit, 0, 0, -1); }));
  ASSERT_EQ(j["examples"].size(), static_cast<std::size_t>(opt.max_examples));
  EXPECT_EQ(j["examples"][0]["class"], "overshoot");
  EXPECT_TRUE(j["examples"][0]["kernel"].is_null());
  EXPECT_FALSE(j["examples"][0]["embree"].is_null());
}

TEST(TreVerify, SilhouetteAndGrazing) {
  EmbreeDevice dev;
  // Flat ground at 0 with a ridge of vertices at x = 10 (10 map units high).
  const Terrain t = make_terrain(40, 8, [](int x, int) { return x == 10 ? 1000.0 : 0.0; });
  EmbreeHeightfield hf(dev, t.info, t.texels.data());
  VerifyOptions opt;
  opt.march_limit = 200.0f;
  const glm::vec3 d = glm::normalize(glm::vec3(1.0f, 0.0f, -1.0f));
  // Passes 0.005 above the ridge top: Embree hits the ground at x = 20.
  const glm::vec3 over{2.0f, 4.3f, 18.005f};
  const auto e_over = hf.intersect(over, d, opt.march_limit);
  ASSERT_TRUE(e_over);
  EXPECT_EQ(e_over->cell_x, 20);
  // Passes 0.005 below the ridge top: Embree hits the ridge's face in cell 9.
  const glm::vec3 under{2.0f, 4.3f, 17.995f};
  const auto e_under = hf.intersect(under, d, opt.march_limit);
  ASSERT_TRUE(e_under);
  EXPECT_EQ(e_under->cell_x, 9);
  const float t_ridge = 8.0f * std::sqrt(2.0f);
  // A shallower ray 0.005 above the ridge top leaves the map: Embree misses.
  const glm::vec3 ds = glm::normalize(glm::vec3(1.0f, 0.0f, -0.05f));
  const glm::vec3 shallow{2.0f, 4.3f, 10.405f};
  EXPECT_FALSE(hf.intersect(shallow, ds, opt.march_limit));
  std::vector<tre::SampleRecord> recs{
      make_record(over, d, t_ridge, 9, 4, 1),  // kernel caught the ridge Embree cleared
      make_record(under, d, 18.0f * std::sqrt(2.0f), 20, 4,
                  0),                                    // kernel cleared the ridge Embree caught
      make_record(under, d, 20.0f, 0, 0, -1),            // ... with nothing else within 20
      make_record(shallow, ds, 8.0f, 9, 4, 1),           // kernel caught a ridge, Embree nothing
      make_record(under, d, opt.march_limit, 0, 0, -1),  // cleared the ridge, missed the ground
  };
  // A ray at 0.57 degrees to the flat ground, hitting at x = 11; the kernel claims x = 16.
  const glm::vec3 g = glm::normalize(glm::vec3(1.0f, 0.0f, -0.01f));
  const glm::vec3 go{21.0f, 2.5f, 0.105f};
  const auto e_g = hf.intersect(go, g, opt.march_limit);
  ASSERT_TRUE(e_g);
  EXPECT_EQ(e_g->cell_x, 31);
  recs.push_back(make_record(go, g, e_g->t + 5.0f, 36, 2, 0));
  const VerifyResult r = verify_samples(hf, recs, opt);
  EXPECT_EQ(r.disagreements.at("silhouette"), 4u);
  EXPECT_EQ(r.disagreements.at("overshoot"), 1u);
  EXPECT_EQ(r.disagreements.at("grazing"), 1u);
  EXPECT_EQ(r.agree, 0u);
  ASSERT_EQ(r.examples.size(), 6u);
  EXPECT_EQ(r.examples[4].cls, "overshoot");
  EXPECT_EQ(r.examples[5].cls, "grazing");
}

TEST(TreVerify, RejectsMalformedSamples) {
  EmbreeDevice dev;
  const Terrain t = random_terrain(8, 8, 1);
  EmbreeHeightfield hf(dev, t.info, t.texels.data());
  std::vector<tre::SampleRecord> recs{make_record({1, 1, 50}, {0, 0, -2}, 10, 1, 1, 0)};
  EXPECT_THROW(verify_samples(hf, recs, {}), std::invalid_argument);
  recs[0] = make_record({1, 1, 50}, {0, 0, -1}, std::numeric_limits<float>::quiet_NaN(), 1, 1, 0);
  EXPECT_THROW(verify_samples(hf, recs, {}), std::invalid_argument);
  recs[0] = make_record({1, 1, 50}, {0, 0, -1}, 10, 1, 1, 3);
  EXPECT_THROW(verify_samples(hf, recs, {}), std::invalid_argument);
  EXPECT_EQ(verify_samples(hf, {}, {}).agreement, 1.0);
}

// ---------------------------------------------------------------------------------------------
// The shader

TEST(TreShader, FetchStaysInTheWindowIncludingMapEdges) {
  const tre::ShadeParams p;
  for (auto [w, h] : {std::pair{1, 1}, std::pair{2, 3}, std::pair{17, 9}}) {
    const Terrain t = random_terrain(w, h, 4);
    std::vector<glm::vec3> hits;
    const float fw = static_cast<float>(w), fh = static_cast<float>(h);
    for (float x : {-3.0f, -0.001f, 0.0f, 0.5f, 1.0f, fw - 1.5f, fw - 1.0f, fw - 0.999f, fw + 5.0f})
      for (float y : {-7.0f, 0.0f, 0.25f, fh - 2.0f, fh - 1.0f, fh + 0.5f})
        hits.push_back({x, y, 5.0f});
    hits.push_back({std::numeric_limits<float>::quiet_NaN(), 1.0f, 5.0f});
    hits.push_back(
        {std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(), 5.0f});
    for (const glm::vec3& hit : hits) {
      const int cx =
          std::isfinite(hit.x) ? std::clamp(static_cast<int>(std::floor(hit.x)), 0, w - 1) : 0;
      const int cy =
          std::isfinite(hit.y) ? std::clamp(static_cast<int>(std::floor(hit.y)), 0, h - 1) : 0;
      std::set<std::pair<int, int>> seen;
      int calls = 0;
      const auto fetch = [&](int x, int y) {
        ++calls;
        EXPECT_GE(x, 0);
        EXPECT_LT(x, w);
        EXPECT_GE(y, 0);
        EXPECT_LT(y, h);
        EXPECT_GE(x, cx - 1) << hit.x;
        EXPECT_LE(x, cx + 2) << hit.x;
        EXPECT_GE(y, cy - 1) << hit.y;
        EXPECT_LE(y, cy + 2) << hit.y;
        seen.insert({x, y});
        return t.at(std::clamp(x, 0, w - 1), std::clamp(y, 0, h - 1));
      };
      const tre::Rgb c = tre::shade_terrain(p, t.info, fetch, {{0, 0, 50}, {0, 0, -1}, 45.0f, hit});
      EXPECT_EQ(calls, 16);
      EXPECT_TRUE(std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b));
      if (w >= 4 && hit.x >= 1 && hit.x < fw - 3 && hit.y >= 1 && hit.y < fh - 3) {
        EXPECT_EQ(seen.size(), 16u);
      }
    }
  }
}

TEST(TreShader, RejectsAnEmptyMap) {
  scenes::TerrainInfo info;  // 0 x 0
  EXPECT_THROW(tre::shade_terrain(tre::ShadeParams{}, info, [](int, int) { return Texel{0}; },
                                  {{0, 0, 1}, {0, 0, -1}, 1.0f, {0, 0, 0}}),
               std::invalid_argument);
}

// A plane z = a*x + b*y (map units) of one colour, shaded at its centre.
tre::Rgb shade_plane(const tre::ShadeParams& p, float a, float b, float t_dist = 10.0f) {
  const Terrain t = make_terrain(
      16, 16, [&](int x, int y) { return 20000.0 + 100.0 * (a * (x - 8) + b * (y - 8)); });
  const glm::vec3 hit{8.3f, 8.6f, static_cast<float>(t.height_units(8, 8))};
  const glm::vec3 dir = glm::normalize(glm::vec3(0.6f, 0.0f, -0.8f));
  const glm::vec3 eye = hit - t_dist * dir;
  return tre::shade_terrain(p, t.info, [&](int x, int y) { return t.at(x, y); },
                            {eye, dir, t_dist, hit});
}

float luminance(tre::Rgb c) {
  return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b;
}

TEST(TreShader, SlopeFacingTheSunIsBrighter) {
  tre::ShadeParams p;
  p.sun_azimuth_deg = 0.0f;  // the sun in the east (+x)
  p.sun_elevation_deg = 30.0f;
  p.fog_density = 0.0f;
  // Rising towards +x faces west (away from the sun); falling towards +x faces east.
  const float facing = luminance(shade_plane(p, -0.8f, 0.0f)),
              away = luminance(shade_plane(p, 0.8f, 0.0f));
  const float flat = luminance(shade_plane(p, 0.0f, 0.0f));
  EXPECT_GT(facing, flat);
  EXPECT_GT(flat, away);
  // Turning the sun to the west swaps them.
  p.sun_azimuth_deg = 180.0f;
  EXPECT_LT(luminance(shade_plane(p, -0.8f, 0.0f)), luminance(shade_plane(p, 0.8f, 0.0f)));
  // Only the ambient term is left when the sun is below the horizon.
  p.sun_elevation_deg = -10.0f;
  EXPECT_NEAR(luminance(shade_plane(p, -0.8f, 0.0f)), luminance(shade_plane(p, 0.8f, 0.0f)), 0.02f);
}

TEST(TreShader, HazeReachesTheHazeColourAtHazeSteps) {
  tre::ShadeParams p;
  for (float t : {p.haze_steps, 1.5f * p.haze_steps}) {
    const tre::Rgb c = shade_plane(p, 0.2f, 0.1f, t);
    EXPECT_EQ(c.r, p.haze_color.r);
    EXPECT_EQ(c.g, p.haze_color.g);
    EXPECT_EQ(c.b, p.haze_color.b);
  }
  EXPECT_EQ(tre::haze_fraction(p, 0.0f), 0.0f);
  EXPECT_EQ(tre::haze_fraction(p, p.haze_steps), 1.0f);
  // Non-linear and increasing: more than linear half-way (exponent 2: 0.75).
  EXPECT_NEAR(tre::haze_fraction(p, 0.5f * p.haze_steps), 0.75f, 1e-6f);
  float prev = 0.0f;
  for (int k = 1; k <= 64; ++k) {
    const float h = tre::haze_fraction(p, p.haze_steps * static_cast<float>(k) / 64.0f);
    EXPECT_GT(h, prev);
    prev = h;
  }
  const tre::Rgb near = shade_plane(p, 0.2f, 0.1f, 10.0f);
  EXPECT_GT(std::fabs(near.r - p.haze_color.r) + std::fabs(near.g - p.haze_color.g), 0.05f);
}

TEST(TreShader, GroundFogThickensDownwardsAndWithDistance) {
  tre::ShadeParams p;
  const glm::vec3 d{1, 0, 0};
  const float low = tre::fog_fraction(p, {0, 0, p.fog_base + 1.0f}, d, 100.0f);
  const float high = tre::fog_fraction(p, {0, 0, p.fog_base + 30.0f}, d, 100.0f);
  EXPECT_GT(low, high);
  EXPECT_GT(low, 0.0f);
  EXPECT_LT(tre::fog_fraction(p, {0, 0, 5}, d, 50.0f), tre::fog_fraction(p, {0, 0, 5}, d, 100.0f));
  // The analytic integral against a numerical one along a slanted ray.
  const glm::vec3 eye{0, 0, 20}, dir = glm::normalize(glm::vec3(1, 0, -0.1f));
  const float t = 150.0f;
  double depth = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double z = eye.z + (k + 0.5) * t / n * dir.z;
    depth += p.fog_density * std::exp(-(z - p.fog_base) / p.fog_falloff) * t / n;
  }
  EXPECT_NEAR(tre::fog_fraction(p, eye, dir, t), 1.0 - std::exp(-depth), 1e-4);
  // Extreme heights stay finite.
  EXPECT_TRUE(std::isfinite(tre::fog_fraction(p, {0, 0, -1e5f}, {0, 0, 1}, 1e5f)));
  EXPECT_EQ(tre::fog_fraction(p, {0, 0, 1e5f}, {0, 0, -1}, 1e3f), 0.0f);
  p.fog_density = 0.0f;
  EXPECT_EQ(tre::fog_fraction(p, {0, 0, 1}, d, 100.0f), 0.0f);
}

TEST(TreShader, SunIsVisibleInTheSky) {
  tre::ShadeParams p;
  p.cloud_coverage = 0.0f;  // no cloud in front of it
  const glm::vec3 eye{0, 0, 10}, L = p.sun_dir();
  const tre::Rgb sun = tre::shade_sky(p, eye, L);
  // The disc adds the sun's colour to the sky: at least the sun's colour in every channel.
  EXPECT_GE(sun.r, p.sun_color.r);
  EXPECT_GE(sun.g, p.sun_color.g);
  EXPECT_GE(sun.b, p.sun_color.b);
  // The halo: brighter near the sun than 30 degrees away at the same elevation, which is
  // brighter than the sky opposite.
  const auto at = [&](float az_deg) {
    const float az = (p.sun_azimuth_deg + az_deg) * 3.14159265f / 180.0f,
                el = p.sun_elevation_deg * 3.14159265f / 180.0f;
    return luminance(tre::shade_sky(
        p, eye, {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)}));
  };
  EXPECT_GT(luminance(sun), at(3.0f) + 0.05f);
  EXPECT_GT(luminance(sun), at(-1.2f) + 0.05f);  // just outside the disc (0.8 degrees)
  EXPECT_GT(at(3.0f), at(30.0f));
  EXPECT_GT(at(30.0f) + 1e-6f, at(180.0f));
  // Below the horizon: the haze colour (where full-haze terrain meets it).
  const tre::Rgb below = tre::shade_sky(p, eye, glm::normalize(glm::vec3(-1, 0.3f, -0.2f)));
  EXPECT_FLOAT_EQ(below.r, p.haze_color.r);
  EXPECT_FLOAT_EQ(below.b, p.haze_color.b);
}

TEST(TreShader, CloudsFromNoiseOctaves) {
  tre::ShadeParams p;
  // The analytic noise gradient matches finite differences.
  for (float x : {0.3f, 7.77f, -12.1f}) {
    for (float y : {0.9f, 3.2f, -0.4f}) {
      const tre::Noise2 n = tre::gradient_noise_grad(x, y, 5);
      const float e = 1e-3f;
      EXPECT_NEAR(n.v, tre::gradient_noise(x, y, 5), 1e-6f);
      EXPECT_NEAR(n.dx,
                  (tre::gradient_noise(x + e, y, 5) - tre::gradient_noise(x - e, y, 5)) / (2 * e),
                  2e-2f);
      EXPECT_NEAR(n.dy,
                  (tre::gradient_noise(x, y + e, 5) - tre::gradient_noise(x, y - e, 5)) / (2 * e),
                  2e-2f);
      EXPECT_LE(std::fabs(n.v), 1.0f);
    }
  }
  // Coverage: 0 is a clear sky, 1 overcast, in between a fraction that grows with it.
  const auto covered = [&](float coverage) {
    tre::ShadeParams q = p;
    q.cloud_coverage = coverage;
    int c = 0;
    for (int i = 0; i < 60; ++i)
      for (int j = 0; j < 60; ++j) c += tre::cloud_density(q, i * 53.0f, j * 47.0f) > 0.0f;
    return c / 3600.0;
  };
  EXPECT_EQ(covered(0.0f), 0.0);
  EXPECT_EQ(covered(1.0f), 1.0);
  const double half = covered(0.5f);
  EXPECT_GT(half, 0.2);
  EXPECT_LT(half, 0.8);
  EXPECT_LT(covered(0.3f), half);
  // The density is the coverage map of the normalised sum of the octaves: recomputed here from
  // gradient_noise with the documented per-octave frequency, offset and seed.
  {
    tre::ShadeParams q = p;
    q.cloud_coverage = 0.7f;
    for (int octaves : {1, 3, 6}) {
      q.cloud_octaves = octaves;
      for (int i = 0; i < 50; ++i) {
        const float x = 13.0f + 97.0f * i, y = 5.0f + 61.0f * i;
        double sum = 0.0, norm = 0.0, amp = 1.0;
        float freq = 1.0f / q.cloud_scale;
        for (int k = 0; k < octaves; ++k) {
          const float o = static_cast<float>(k) * 0.371f;
          sum +=
              amp * tre::gradient_noise(x * freq + o, y * freq - o,
                                        q.seed + static_cast<std::uint32_t>(k + 1) * 0x9e3779b9u);
          norm += amp;
          amp *= q.cloud_gain;
          freq *= q.cloud_lacunarity;
        }
        const double want = std::clamp(
            (sum / norm * 0.5 + 0.5 + q.cloud_coverage - 1.0) * q.cloud_sharpness, 0.0, 1.0);
        EXPECT_NEAR(tre::cloud_density(q, x, y), want, 1e-5)
            << octaves << " octaves at " << x << "," << y;
      }
    }
  }
  // Seen in the sky: overcast differs from clear; a different seed gives different clouds.
  tre::ShadeParams clear = p, overcast = p;
  clear.cloud_coverage = 0.0f;
  overcast.cloud_coverage = 1.0f;
  const glm::vec3 eye{100, 100, 10}, up = glm::normalize(glm::vec3(0.3f, 0.2f, 1.0f));
  EXPECT_GT(std::fabs(tre::shade_sky(clear, eye, up).b - tre::shade_sky(overcast, eye, up).b),
            0.1f);
  tre::ShadeParams one = p, other = p;
  one.cloud_coverage = other.cloud_coverage = 1.0f;
  one.cloud_sharpness = other.cloud_sharpness = 0.5f;  // never saturates: every point differs
  other.seed = 2;
  int differ = 0;
  for (int i = 0; i < 100; ++i)
    differ +=
        tre::cloud_density(one, i * 91.0f, 3.0f) != tre::cloud_density(other, i * 91.0f, 3.0f);
  EXPECT_GT(differ, 90);
  // Cloud shadow (when enabled): a sample under an overcast sky gets less sun.
  tre::ShadeParams shadowless = overcast;
  overcast.cloud_shadow = 0.5f;
  ASSERT_EQ(shadowless.cloud_shadow, 0.0f);  // off by default
  EXPECT_LT(luminance(shade_plane(overcast, -0.5f, 0.0f)),
            luminance(shade_plane(shadowless, -0.5f, 0.0f)));
}

TEST(TreShader, DeterministicBitForBit) {
  const tre::ShadeParams p;
  const Terrain t = random_terrain(20, 20, 9);
  const auto fetch = [&](int x, int y) { return t.at(x, y); };
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0.0f, 19.0f);
  for (int k = 0; k < 200; ++k) {
    const glm::vec3 hit{u(rng), u(rng), 12.0f}, eye{-5.0f, -5.0f, 40.0f};
    const glm::vec3 dir = glm::normalize(hit - eye);
    const tre::ShadeInput in{eye, dir, glm::length(hit - eye), hit};
    const tre::Rgb a = tre::shade_terrain(p, t.info, fetch, in),
                   b = tre::shade_terrain(p, t.info, fetch, in);
    EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0);
    const tre::Rgb s1 = tre::shade_sky(p, eye, -dir), s2 = tre::shade_sky(p, eye, -dir);
    EXPECT_EQ(std::memcmp(&s1, &s2, sizeof s1), 0);
    for (float v : {a.r, a.g, a.b, s1.r, s1.g, s1.b}) {
      EXPECT_GE(v, 0.0f);
      EXPECT_LE(v, 1.0f);
    }
  }
}

TEST(TreShader, ParametersAreDeclaredAndChecked) {
  tlm::Config cfg;
  cfg.set("tre.shade.haze_steps", 1024.0);
  cfg.set("tre.shade.cloud_octaves", 3);
  tlm::ParamRegistry reg(cfg);
  const tre::ShadeParams p = tre::ShadeParams::declare(reg);
  EXPECT_EQ(p.haze_steps, 1024.0f);
  EXPECT_EQ(p.cloud_octaves, 3);
  EXPECT_GE(reg.size(), 40u);
  for (const auto& info : reg.params()) EXPECT_FALSE(info.description.empty()) << info.name;
  EXPECT_NO_THROW(reg.check_unused());
  const tlm::ParamInfo* hs = reg.find("tre.shade.haze_steps");
  ASSERT_NE(hs, nullptr);
  EXPECT_EQ(hs->unit, "map steps");
  EXPECT_NE(hs->description.find("2048"), std::string::npos);

  tlm::Config bad;
  bad.set("tre.shade.cloud_coverage", 1.5);
  tlm::ParamRegistry reg2(bad);
  EXPECT_THROW(tre::ShadeParams::declare(reg2), tlm::ConfigError);
  tre::ShadeParams q;
  q.fog_falloff = 0.0f;
  try {
    q.check();
    ADD_FAILURE() << "check() accepted fog_falloff = 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fog_falloff"), std::string::npos);
  }
}

tre::ShadeParams more_noshadow(tre::ShadeParams p) {
  p.cloud_octaves += 3;  // clouds the terrain does not evaluate cost it nothing
  return p;
}

TEST(TreShader, CostsFollowTheArithmetic) {
  tre::ShadeParams p;
  p.cloud_shadow = 0.5f;  // the terrain evaluates the clouds too
  const tre::ShadeCost base = tre::shade_terrain_cost(p), sky = tre::shade_sky_cost(p);
  EXPECT_GT(base.sp_float, 100.0);
  EXPECT_GT(base.fixed_simple, 10.0);
  EXPECT_EQ(base.load_store, 32.0);  // 4 rows x 2 quadwords for each of 4 samples
  EXPECT_GT(base.shuffle, 32.0);
  EXPECT_EQ(base.branch_miss, 0.0);
  EXPECT_EQ(sky.load_store, 0.0);
  // More octaves cost more, in proportion; fog off and clouds off cost less.
  tre::ShadeParams more = p;
  more.cloud_octaves = p.cloud_octaves + 2;
  const double per_octave = (tre::shade_terrain_cost(more).total() - base.total()) / 2.0;
  EXPECT_GT(per_octave, 50.0);
  EXPECT_NEAR(tre::shade_sky_cost(more).total() - sky.total(), 2.0 * per_octave, 1e-9);
  tre::ShadeParams nofog = p;
  nofog.fog_density = 0.0f;
  EXPECT_LT(tre::shade_terrain_cost(nofog).total(), base.total());
  tre::ShadeParams clear = p;
  clear.cloud_coverage = 0.0f;
  EXPECT_LT(tre::shade_sky_cost(clear).total(), sky.total() - 5.0 * per_octave);
  EXPECT_GT(tre::shade_terrain_cost(p, true).total(), base.total() + 5.0 * per_octave);
  tre::ShadeParams noshadow = p;
  noshadow.cloud_shadow = 0.0f;
  EXPECT_LT(tre::shade_terrain_cost(noshadow).total(), base.total() - 5.0 * per_octave);
  EXPECT_EQ(tre::shade_terrain_cost(noshadow).total(),
            tre::shade_terrain_cost(more_noshadow(noshadow)).total());
  std::printf(
      "shade cost per 4 samples: terrain F %.0f X %.0f L %.0f S %.0f (total %.0f); sky total "
      "%.0f\n",
      base.sp_float, base.fixed_simple, base.load_store, base.shuffle, base.total(), sky.total());
}

// ---------------------------------------------------------------------------------------------
// The reference renderer

TEST(TreReference, RendersSkyAndTerrainWithTheSameShader) {
  EmbreeDevice dev;
  const Terrain t = random_terrain(96, 96, 12, 100.0);
  EmbreeHeightfield hf(dev, t.info, t.texels.data());
  scenes::CameraPose pose;
  pose.eye = {10.0, 48.0, 35.0};
  pose.yaw = 0.0;
  pose.pitch = -0.15;
  const tre::View view(pose, 48, 32, 0.9);
  const tre::ShadeParams p;
  const float limit = 300.0f;
  const scenes::Image img = render_reference(hf, t, view, p, limit);
  ASSERT_EQ(img.width, 48);
  ASSERT_EQ(img.height, 32);
  ASSERT_EQ(img.rgb.size(), 48u * 32u * 3u);
  int sky = 0, ground = 0;
  for (int j = 0; j < img.height; ++j) {
    for (int i = 0; i < img.width; ++i) {
      const glm::vec3 eye(view.eye()), dir(view.pixel_ray(i, j));
      const auto hit = hf.intersect(eye, dir, limit);
      const tre::Rgb want =
          hit ? tre::shade_terrain(p, t.info, [&](int x, int y) { return t.at(x, y); },
                                   {eye, dir, hit->t, eye + hit->t * dir})
              : tre::shade_sky(p, eye, dir);
      const float* px =
          &img.rgb[(static_cast<std::size_t>(j) * 48 + static_cast<std::size_t>(i)) * 3];
      EXPECT_EQ(px[0], want.r);
      EXPECT_EQ(px[1], want.g);
      EXPECT_EQ(px[2], want.b);
      (hit ? ground : sky)++;
    }
  }
  EXPECT_GT(sky, 48);     // the top rows see the sky
  EXPECT_GT(ground, 48);  // the bottom rows the terrain
  const scenes::Image again = render_reference(hf, t, view, p, limit);
  EXPECT_EQ(std::memcmp(img.rgb.data(), again.rgb.data(), img.rgb.size() * sizeof(float)), 0);
  EXPECT_THROW(render_reference(hf, t, view, p, 0.0f), std::invalid_argument);
  const Terrain other = random_terrain(20, 20, 1);
  EXPECT_THROW(render_reference(hf, other, view, p, limit), std::invalid_argument);
}

}  // namespace
}  // namespace rtlm::golden
