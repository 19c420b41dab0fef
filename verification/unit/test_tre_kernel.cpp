// The TRE's frame preparation and ray kernel (firmware/tre/): the cut decomposition and its
// rejections, pixel ownership (no pixel skipped, none shared between regions), the march
// against a brute-force triangle intersector, and the SPE kernel on the Cell model against the
// same kernel run on the host, at functional and at `at`.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "firmware/tre/cut_render.hpp"
#include "firmware/tre/frame_prep.hpp"
#include "firmware/tre/march.hpp"
#include "firmware/tre/server.hpp"
#include "models/cell/cell_fault.hpp"
#include "models/cell/cell_system.hpp"
#include "tlm/config.hpp"

namespace {

using namespace rtlm;
using namespace rtlm::tre;
constexpr double kPi = 3.14159265358979323846;

scenes::Terrain make_terrain(int w, int h, std::uint32_t seed) {
  scenes::Terrain t;
  t.info.width = w;
  t.info.height = h;
  t.info.spacing_m = 10;
  t.info.height_scale_m = 0.05;  // 20 units per map step
  t.texels.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ph(0, 2 * kPi);
  const double p1 = ph(rng), p2 = ph(rng), p3 = ph(rng);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double z = 3000 + 1500 * std::sin(x * 0.11 + p1) * std::cos(y * 0.07 + p2) + 700 * std::sin((x + y) * 0.31 + p3) +
                       static_cast<double>(rng() % 200);
      const auto hgt = static_cast<std::uint16_t>(std::clamp(z, 0.0, 65535.0));
      t.texels[static_cast<std::size_t>(y * w + x)] =
          scenes::make_texel(hgt, scenes::pack565(static_cast<float>(x) / w, static_cast<float>(y) / h, 0.5f));
    }
  return t;
}

View view_at(double x, double y, double z, double yaw, double pitch, double roll, int w, int h) {
  scenes::CameraPose p;
  p.eye = {x, y, z};
  p.yaw = yaw;
  p.pitch = pitch;
  p.roll = roll;
  return View(p, w, h, 45.0 * kPi / 180.0);
}

RenderSettings settings(int w, int h, double vis) {
  RenderSettings rs;
  rs.width = w;
  rs.height = h;
  rs.visibility_steps = vis;
  return rs;
}

TEST(TreFramePrep, RejectsViewsVerticalCoherenceCannotRender) {
  const auto t = make_terrain(64, 64, 1);
  const MapView m(t);
  const auto rs = settings(64, 48, 100);
  const double z = 400;  // well above the terrain (max ~ 5400 * 0.005 = 27 units)
  EXPECT_NO_THROW(plan_frame(view_at(30, 30, z, 0.3, -0.3, 0, 64, 48), rs, m, 2, 0, {}));
  try {
    plan_frame(view_at(30, 30, z, 0.3, -85 * kPi / 180, 0, 64, 48), rs, m, 2, 0, {});
    FAIL() << "pitch -85 deg accepted";
  } catch (const ViewError& e) {
    EXPECT_NE(std::string(e.what()).find("vanishing point"), std::string::npos) << e.what();
  }
  EXPECT_THROW(plan_frame(view_at(30, 30, z, 0, 85 * kPi / 180, 0, 64, 48), rs, m, 2, 0, {}), ViewError);
  EXPECT_THROW(plan_frame(view_at(-1, 30, z, 0, -0.2, 0, 64, 48), rs, m, 2, 0, {}), ViewError);
  EXPECT_THROW(plan_frame(view_at(30, 70, z, 0, -0.2, 0, 64, 48), rs, m, 2, 0, {}), ViewError);
  EXPECT_THROW(plan_frame(view_at(30, 30, 0.01, 0, -0.2, 0, 64, 48), rs, m, 2, 0, {}), ViewError);  // below
  EXPECT_THROW(plan_frame(view_at(30, 30, z, 0, -0.2, 0, 64, 48), settings(64, 48, 0), m, 2, 0, {}), ViewError);
}

// Every pixel is reachable by exactly one region's blocks, and only by them.
TEST(TreFramePrep, PixelOwnershipCoversTheScreenWithoutSharing) {
  const auto t = make_terrain(64, 64, 2);
  const MapView m(t);
  const int W = 96, H = 60;
  const auto rs = settings(W, H, 80);
  struct Case {
    double pitch, roll, yaw;
  };
  for (const Case c : {Case{-0.3, 0, 0.4}, Case{0.25, 0, 2.0}, Case{0.0, 0, -1.0}, Case{-0.2, 0.35, 3.0},
                       Case{0.0, 0.3, 1.0}, Case{-0.6, -0.5, 4.0}}) {
    const auto plan = plan_frame(view_at(32, 32, 60, c.yaw, c.pitch, c.roll, W, H), rs, m, 3, 0, {});
    std::vector<int> owner(static_cast<std::size_t>(W * H), -1);
    for (const auto& b : plan.blocks)
      for (const auto& r : block_pixels(plan.header, b))
        for (int y = r.y0; y < r.y1; ++y) {
          int& o = owner[static_cast<std::size_t>(y * W + r.x)];
          EXPECT_TRUE(o == -1 || o == b.region) << "pixel " << r.x << "," << y << " in regions " << o << " and "
                                                << b.region << " (pitch " << c.pitch << " roll " << c.roll << ")";
          o = b.region;
          EXPECT_EQ(region_of_pixel(plan.header, r.x, y), b.region);
        }
    int holes = 0;
    for (int o : owner) holes += o == -1;
    EXPECT_EQ(holes, 0) << "pixels no cut reaches (pitch " << c.pitch << " roll " << c.roll << ")";
    // Each SPE's blocks in flight together (consecutive i) belong to different regions.
    const int S = 3;
    for (int s = 0; s < S; ++s)
      for (std::uint32_t i = 0; i + 1 < plan.ranges[static_cast<std::size_t>(s)].count; ++i)
        EXPECT_NE(plan.blocks[i * S + static_cast<std::uint32_t>(s)].region,
                  plan.blocks[(i + 1) * S + static_cast<std::uint32_t>(s)].region);
  }
}

// Brute force: the nearest hit over every triangle of the height field, in double precision.
struct BruteHit {
  bool hit = false;
  double t = 0;
  int cx = 0, cy = 0, tri = 0;
};
BruteHit brute(const MapView& m, glm::dvec3 o, glm::dvec3 d, double tmax) {
  BruteHit best;
  best.t = tmax;
  auto test = [&](glm::dvec3 a, glm::dvec3 b, glm::dvec3 c, int cx, int cy, int tri) {
    const glm::dvec3 e1 = b - a, e2 = c - a, p = glm::cross(d, e2);
    const double det = glm::dot(e1, p);
    if (std::abs(det) < 1e-14) return;
    const glm::dvec3 s = o - a;
    const double u = glm::dot(s, p) / det;
    if (u < 0 || u > 1) return;
    const glm::dvec3 q = glm::cross(s, e1);
    const double v = glm::dot(d, q) / det;
    if (v < 0 || u + v > 1) return;
    const double t = glm::dot(e2, q) / det;
    if (t > 0 && t < best.t) best = {true, t, cx, cy, tri};
  };
  for (int y = 0; y + 1 < m.info.height; ++y)
    for (int x = 0; x + 1 < m.info.width; ++x) {
      const glm::dvec3 p00{x, y, m.height_units(x, y)}, p10{x + 1, y, m.height_units(x + 1, y)};
      const glm::dvec3 p01{x, y + 1, m.height_units(x, y + 1)}, p11{x + 1, y + 1, m.height_units(x + 1, y + 1)};
      test(p00, p10, p01, x, y, 0);
      test(p10, p11, p01, x, y, 1);
    }
  return best;
}

TEST(TreMarch, MatchesBruteForceTriangleIntersection) {
  const auto t = make_terrain(48, 48, 3);
  const MapView m(t);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  auto height = [&](int x, int y) { return static_cast<float>(m.height_units(x, y)); };
  int rays = 0, agree = 0, hits = 0;
  for (int cut = 0; cut < 60; ++cut) {
    const double ex = 8 + 32 * u(rng), ey = 8 + 32 * u(rng), ez = 32 + 10 * u(rng);
    const double phi = 2 * kPi * u(rng);
    const float hx = static_cast<float>(std::cos(phi)), hy = static_cast<float>(std::sin(phi));
    double exit = 1e9;
    if (hx > 0) exit = std::min(exit, (47 - ex) / hx);
    if (hx < 0) exit = std::min(exit, -ex / hx);
    if (hy > 0) exit = std::min(exit, (47 - ey) / hy);
    if (hy < 0) exit = std::min(exit, -ey / hy);
    const float limit = static_cast<float>(exit - 1e-3);
    CutMarcher<decltype(height)> marcher(height, static_cast<float>(ex), static_cast<float>(ey), static_cast<float>(ez),
                                         hx, hy, limit);
    std::uint64_t segs = 0;
    for (float m_slope = -3.0f; m_slope < 0.3f; m_slope += 0.05f) {
      const MarchHit h = marcher.march(m_slope, segs);
      const glm::dvec3 o{static_cast<float>(ex), static_cast<float>(ey), static_cast<float>(ez)};
      const glm::dvec3 d{hx, hy, m_slope};  // t in horizontal units
      const BruteHit b = brute(m, o, d, limit);
      ++rays;
      if (h.hit != b.hit) continue;
      if (!h.hit) {
        ++agree;
        continue;
      }
      ++hits;
      if (h.cx == b.cx && h.cy == b.cy && h.tri == b.tri && std::abs(h.s - b.t) < 1e-3 * (1 + b.t)) ++agree;
    }
  }
  EXPECT_GT(hits, rays / 2);
  EXPECT_GE(static_cast<double>(agree) / rays, 0.999) << agree << " of " << rays;
}

// A Cell system with the server running `frames` frames of a fixed view; returns the
// accumulation buffers as rendered.
struct Rendered {
  std::vector<std::vector<AccumPixel>> frames;
  std::vector<FrameRecord> records;
  tlm::Time end;
  RayKernelStats total;
};

Rendered run_server(const scenes::Terrain& t, const View& view, const RenderSettings& rs, int spes,
                    const std::string& fidelity, int frames, std::uint32_t buffer_bytes = 212 * 1024) {
  tlm::Config cfg;
  cfg.set_override("cell.spes=" + std::to_string(spes));
  tlm::Simulation sim("tre");
  tlm::ParamRegistry params(cfg);
  tlm::StatGroup stats;
  ModelContext ctx{sim, params, stats, nullptr, nullptr, {}};
  const Layout lay = make_layout(t.info, rs, spes);
  cell::CellSystem cell(ctx, parse_fidelity(fidelity), lay.total);
  auto* mem = cell.all_memory().data();
  for (int y = 0; y < t.info.height; ++y)
    std::memcpy(mem + lay.map_ea + static_cast<std::uint64_t>(y) * lay.map_pitch * 4u,
                t.texels.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(t.info.width),
                static_cast<std::size_t>(t.info.width) * 4u);
  const MapView m(t.info, reinterpret_cast<const scenes::Texel*>(mem + lay.map_ea), lay.map_pitch);
  ServerConfig sc;
  sc.render = rs;
  sc.compress = false;
  sc.kernel.terrain = t.info;
  sc.kernel.buffer_bytes = buffer_bytes;
  TreServer server(ctx, cell, m, lay, sc, [&](int) { return view.pose(); });
  Rendered out;
  server.on_rendered = [&](int, const AccumPixel* a) {
    out.frames.emplace_back(a, a + static_cast<std::size_t>(rs.width) * static_cast<std::size_t>(rs.height));
  };
  server.on_delivered = [&](int, const FrameRecord& r) { out.records.push_back(r); };
  server.start(frames);
  sim.run();
  out.end = sim.now();
  for (const auto& k : server.kernels()) {
    out.total.cuts += k->stats().cuts;
    out.total.instructions += k->stats().instructions;
  }
  return out;
}

// The same kernel on the host, block by block in cut order, straight into an accumulation
// buffer (what the SPEs must reproduce exactly).
std::vector<AccumPixel> host_render(const scenes::Terrain& t, const View& view, const RenderSettings& rs, int spes) {
  const MapView m(t);
  auto plan = plan_frame(view, rs, m, spes, 0, {});
  std::vector<WorkBlock> blocks = plan.blocks;
  std::sort(blocks.begin(), blocks.end(), [](const WorkBlock& a, const WorkBlock& b) { return a.cut < b.cut; });
  std::vector<AccumPixel> acc(static_cast<std::size_t>(rs.width * rs.height));
  ShadeParams sp;
  CutCounters c;
  for (const auto& b : blocks) {
    auto fetch = [&](int x, int y) { return m.at(x, y); };
    auto splat = [&](int x, int y, const Rgb& rgb) {
      if (x < 0 || y < 0 || x >= rs.width || y >= rs.height) return false;
      if (region_of_pixel(plan.header, x, y) != b.region) return false;
      AccumPixel& p = acc[static_cast<std::size_t>(x) * static_cast<std::size_t>(rs.height) + static_cast<std::size_t>(y)];
      p.r += rgb.r;
      p.g += rgb.g;
      p.b += rgb.b;
      p.count += 1;
      return true;
    };
    render_cut(plan.header, b, sp, t.info, fetch, splat, c, nullptr);
  }
  return acc;
}

bool same(const std::vector<AccumPixel>& a, const std::vector<AccumPixel>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(AccumPixel)) == 0;
}

TEST(TreRayKernel, SpesReproduceTheHostKernelExactly) {
  const auto t = make_terrain(128, 96, 4);
  const auto rs = settings(80, 48, 90);
  const View v = view_at(20, 70, 45, -0.6, -0.25, 0.1, 80, 48);
  const auto ref = host_render(t, v, rs, 3);
  const auto fn = run_server(t, v, rs, 3, "functional", 2);
  ASSERT_EQ(fn.frames.size(), 2u);
  EXPECT_TRUE(same(fn.frames[0], ref));
  EXPECT_TRUE(same(fn.frames[1], ref)) << "the second frame (other accumulation buffer, after a clear) differs";
  EXPECT_EQ(fn.records[0].holes, 0u);
  std::uint64_t samples = 0;
  for (const auto& p : ref) samples += static_cast<std::uint64_t>(p.count);
  EXPECT_GT(samples, static_cast<std::uint64_t>(2 * 80 * 48));  // at least ms_min per pixel on average
  EXPECT_EQ(fn.end, tlm::Time::zero());

  const auto at = run_server(t, v, rs, 3, "at", 2);
  ASSERT_EQ(at.frames.size(), 2u);
  EXPECT_TRUE(same(at.frames[0], ref));
  EXPECT_TRUE(same(at.frames[1], ref));
  EXPECT_GT(at.end, tlm::Time::zero());
  // The pipeline: frame 1 is prepared while frame 0 renders.
  EXPECT_LT(at.records[1].prep_begin, at.records[0].render_end);
  const auto lt = run_server(t, v, rs, 3, "lt", 2);
  EXPECT_TRUE(same(lt.frames[0], ref));
  EXPECT_GT(lt.end, tlm::Time::zero());
}

TEST(TreRayKernel, OneSpeAndManySpesRenderTheSameImage) {
  const auto t = make_terrain(96, 96, 5);
  const auto rs = settings(64, 40, 70);
  const View v = view_at(48, 90, 40, -kPi / 2, -0.2, 0, 64, 40);  // looking north
  const auto one = run_server(t, v, rs, 1, "functional", 1);
  const auto six = run_server(t, v, rs, 6, "functional", 1);
  ASSERT_EQ(one.frames.size(), 1u);
  ASSERT_EQ(six.frames.size(), 1u);
  // Different region splits change which samples are taken near region borders, so compare
  // the normalised images, not the sums.
  double err = 0;
  int n = 0;
  for (std::size_t i = 0; i < one.frames[0].size(); ++i) {
    const auto& a = one.frames[0][i];
    const auto& b = six.frames[0][i];
    ASSERT_GT(a.count, 0);
    ASSERT_GT(b.count, 0);
    err += std::abs(a.r / a.count - b.r / b.count) + std::abs(a.g / a.count - b.g / b.count);
    ++n;
  }
  EXPECT_LT(err / n, 0.02);
}

TEST(TreRayKernel, LocalStoreTooSmallIsTheHardwareFault) {
  const auto t = make_terrain(128, 128, 6);
  const auto rs = settings(64, 40, 120);
  const View v = view_at(64, 64, 40, 0.7, -0.2, 0, 64, 40);
  EXPECT_THROW(run_server(t, v, rs, 2, "functional", 1, 8 * 1024), cell::LocalStoreOverflow);
}

}  // namespace
