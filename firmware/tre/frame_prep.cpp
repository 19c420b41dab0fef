#include "firmware/tre/frame_prep.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "firmware/tre/march.hpp"

namespace rtlm::tre {

namespace {

constexpr double kPi = 3.14159265358979323846;
// V must be at least this far outside the screen (pixels): nearer, the cuts converge so much
// that the rays of a cut are all close to vertical and the footprint degenerates.
constexpr double kVpMargin = 2.0;

// Liang-Barsky clip of o + t d, t in [t0, t1], to [0, w] x [0, h]; false when it misses.
bool clip(glm::dvec2 o, glm::dvec2 d, double w, double h, double& t0, double& t1) {
  const double p[4] = {-d.x, d.x, -d.y, d.y};
  const double q[4] = {o.x, w - o.x, o.y, h - o.y};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;
      continue;
    }
    const double r = q[i] / p[i];
    if (p[i] < 0.0) t0 = std::max(t0, r);
    else t1 = std::min(t1, r);
  }
  return t1 > t0;
}

glm::dvec2 to2(const float* v) { return {v[0], v[1]}; }

}  // namespace

double surface_height(const MapView& map, double x, double y) {
  const int w = map.info.width, h = map.info.height;
  const int cx = std::clamp(static_cast<int>(std::floor(x)), 0, w - 2);
  const int cy = std::clamp(static_cast<int>(std::floor(y)), 0, h - 2);
  const double fx = x - cx, fy = y - cy;
  const double h00 = map.height_units(cx, cy), h10 = map.height_units(cx + 1, cy);
  const double h01 = map.height_units(cx, cy + 1), h11 = map.height_units(cx + 1, cy + 1);
  if (fx + fy <= 1.0) return h00 + fx * (h10 - h00) + fy * (h01 - h00);
  return h11 + (1.0 - fx) * (h01 - h11) + (1.0 - fy) * (h10 - h11);
}

FrameHeader make_header(const View& view, const RenderSettings& rs, const scenes::TerrainInfo& map, int regions) {
  FrameHeader fh{};
  const glm::dvec3& e = view.eye();
  fh.eye[0] = static_cast<float>(e.x);
  fh.eye[1] = static_cast<float>(e.y);
  fh.eye[2] = static_cast<float>(e.z);
  for (int i = 0; i < 3; ++i) {
    fh.fwd[i] = static_cast<float>(view.forward()[i]);
    fh.right[i] = static_cast<float>(view.right()[i]);
    fh.up[i] = static_cast<float>(view.up()[i]);
  }
  fh.tan_half = static_cast<float>(std::tan(rs.fov_y_deg * kPi / 360.0));
  fh.half_h = static_cast<float>(rs.height / 2.0);
  fh.width = rs.width;
  fh.height = rs.height;
  fh.map_w = map.width;
  fh.map_h = map.height;
  fh.map_pitch = (map.width + 3) / 4 * 4;
  fh.vis = static_cast<float>(rs.visibility_steps);
  fh.ms_min = static_cast<float>(rs.ms_min);
  fh.ms_max = static_cast<float>(rs.ms_max);
  fh.units_per_height = static_cast<float>(map.units_per_height());
  // Sample spacing ladder: 1/ms_min, halved down to no finer than 1/ms_max.
  int levels = 0;
  while ((1.0 / rs.ms_min) / std::pow(2.0, levels + 1) >= 1.0 / rs.ms_max - 1e-12) ++levels;
  fh.coarse_units = 1 << levels;
  fh.sample_unit = static_cast<float>((1.0 / rs.ms_min) / fh.coarse_units);
  fh.regions = regions;

  const double W = rs.width, H = rs.height;
  const glm::dvec2 corners[4] = {{0, 0}, {W, 0}, {0, H}, {W, H}};
  const double sp = view.forward().z;  // sin(pitch)
  const double spacing = 1.0 / rs.ms_horizontal;
  double kmin = std::numeric_limits<double>::infinity(), kmax = -kmin;
  if (std::abs(sp) > 1e-9) {
    // V is the image of the vertical direction that lies in front of the camera.
    const glm::dvec3 vert{0.0, 0.0, sp < 0 ? -1.0 : 1.0};
    const auto v = view.project(vert);
    fh.finite_vp = 1;
    fh.vp_is_zenith = sp > 0 ? 1 : 0;
    fh.vp[0] = static_cast<float>(v->x);
    fh.vp[1] = static_cast<float>(v->y);
    const glm::dvec2 V{fh.vp[0], fh.vp[1]};
    glm::dvec2 axis = glm::dvec2{W / 2, H / 2} - V;
    axis /= glm::length(axis);
    fh.axis[0] = static_cast<float>(axis.x);
    fh.axis[1] = static_cast<float>(axis.y);
    double rmax = 0;
    for (const auto& c : corners) {
      const glm::dvec2 d = c - V;
      const double psi = std::atan2(axis.x * d.y - axis.y * d.x, glm::dot(axis, d));
      kmin = std::min(kmin, psi);
      kmax = std::max(kmax, psi);
      rmax = std::max(rmax, glm::length(d));
    }
    fh.dk = static_cast<float>(spacing / rmax);
  } else {
    fh.finite_vp = 0;
    // Screen direction in which the rays' elevation grows: the gradient of d.z over (u, v).
    glm::dvec2 g{view.right().z, -view.up().z};
    g /= glm::length(g);
    fh.axis[0] = static_cast<float>(g.x);
    fh.axis[1] = static_cast<float>(g.y);
    const glm::dvec2 n{-g.y, g.x};
    for (const auto& c : corners) {
      kmin = std::min(kmin, glm::dot(c, n));
      kmax = std::max(kmax, glm::dot(c, n));
    }
    fh.dk = static_cast<float>(spacing);
  }
  fh.k0 = static_cast<float>(kmin);
  const int cuts = static_cast<int>(std::ceil((kmax - kmin) / fh.dk)) + 1;
  fh.cuts_per_region = (cuts + regions - 1) / regions;
  fh.cuts = fh.cuts_per_region * regions;
  return fh;
}

double cut_coordinate(const FrameHeader& fh, float px, float py) {
  if (fh.finite_vp) {
    const float dx = px - fh.vp[0], dy = py - fh.vp[1];
    const float psi = std::atan2(fh.axis[0] * dy - fh.axis[1] * dx, fh.axis[0] * dx + fh.axis[1] * dy);
    return (psi - fh.k0) / fh.dk;
  }
  const float k = -fh.axis[1] * px + fh.axis[0] * py;
  return (k - fh.k0) / fh.dk;
}

int region_of_pixel(const FrameHeader& fh, int x, int y) {
  const double k = cut_coordinate(fh, static_cast<float>(x) + 0.5f, static_cast<float>(y) + 0.5f);
  const int cut = std::clamp(static_cast<int>(std::lround(k)), 0, fh.cuts - 1);
  return cut / fh.cuts_per_region;
}

std::vector<PixelRun> block_pixels(const FrameHeader& fh, const WorkBlock& b) {
  std::vector<PixelRun> runs;
  if (b.length <= 0.0f) return runs;
  // Every sample position the kernel can take: (j + 1/2) sample units along the segment.
  std::map<int, std::vector<int>> cols;
  int lx = std::numeric_limits<int>::min(), ly = 0;
  for (std::int64_t j = 0;; ++j) {
    const float sigma = (static_cast<float>(j) + 0.5f) * fh.sample_unit;
    if (sigma >= b.length) break;
    const int x = static_cast<int>(std::floor(b.p0[0] + sigma * b.dir[0]));
    const int y = static_cast<int>(std::floor(b.p0[1] + sigma * b.dir[1]));
    if (x == lx && y == ly) continue;
    lx = x;
    ly = y;
    if (x < 0 || y < 0 || x >= fh.width || y >= fh.height) continue;
    if (region_of_pixel(fh, x, y) != b.region) continue;
    cols[x].push_back(y);
  }
  for (auto& [x, ys] : cols) {
    std::sort(ys.begin(), ys.end());
    ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
    for (std::size_t i = 0; i < ys.size();) {
      std::size_t k = i + 1;
      while (k < ys.size() && ys[k] == ys[k - 1] + 1) ++k;
      runs.push_back({x, ys[i], ys[k - 1] + 1});
      i = k;
    }
  }
  return runs;
}

std::vector<FootprintRow> block_footprint(const FrameHeader& fh, const WorkBlock& b) {
  std::vector<FootprintRow> rows;
  if (b.length <= 0.0f || b.ground <= 0.0f) return rows;
  const int y_lo = std::max(0, b.foot_y0), y_hi = std::min(fh.map_h - 1, b.foot_y1);
  std::vector<int> lo(static_cast<std::size_t>(y_hi - y_lo + 1), std::numeric_limits<int>::max());
  std::vector<int> hi(lo.size(), std::numeric_limits<int>::min());
  CutWalker w(fh.eye[0], fh.eye[1], b.h[0], b.h[1], b.ground);
  int lcx = std::numeric_limits<int>::min(), lcy = 0;
  for (; !w.done(); w.next()) {
    if (w.cx() == lcx && w.cy() == lcy) continue;
    lcx = w.cx();
    lcy = w.cy();
    // The shader's 4x4 neighbourhood of the cell (clamped to the map), which contains the
    // march's 2x2 corners.
    const int x0 = std::max(0, lcx - 1), x1 = std::min(fh.map_w - 1, lcx + 2);
    for (int y = std::max(y_lo, lcy - 1); y <= std::min(y_hi, lcy + 2); ++y) {
      auto& l = lo[static_cast<std::size_t>(y - y_lo)];
      auto& h = hi[static_cast<std::size_t>(y - y_lo)];
      l = std::min(l, x0);
      h = std::max(h, x1);
    }
  }
  for (int y = y_lo; y <= y_hi; ++y) {
    const auto i = static_cast<std::size_t>(y - y_lo);
    if (lo[i] > hi[i]) rows.push_back({y, 0, 0});  // a row the walk never needs
    else rows.push_back({y, lo[i] / 4 * 4, (hi[i] + 1 + 3) / 4 * 4});
  }
  return rows;
}

std::uint32_t footprint_bytes(const std::vector<FootprintRow>& rows) {
  std::uint32_t n = 0;
  for (const auto& r : rows) n += static_cast<std::uint32_t>(r.x1 - r.x0) * 4u;
  return n;
}

FramePlan plan_frame(const View& view, const RenderSettings& rs, const MapView& map, int ray_spes, int frame,
                     const PrepCosts& costs) {
  if (ray_spes < 1) throw ViewError("the TRE needs at least one ray-kernel SPE");
  if (!(rs.visibility_steps >= 1.0))
    throw ViewError(fmt::format("visibility of {} map steps: it must be at least 1 (zero visibility renders nothing)",
                                rs.visibility_steps));
  const auto& mi = map.info;
  const glm::dvec3& e = view.eye();
  if (!(e.x >= 0 && e.y >= 0 && e.x <= mi.width - 1 && e.y <= mi.height - 1))
    throw ViewError(fmt::format("eye at map ({:.2f}, {:.2f}) is outside the {}x{} map (0..{}, 0..{})", e.x, e.y,
                                mi.width, mi.height, mi.width - 1, mi.height - 1));
  const double ground = surface_height(map, e.x, e.y);
  if (!(e.z > ground))
    throw ViewError(fmt::format("eye at height {:.3f} map units is below the surface ({:.3f}) at ({:.2f}, {:.2f})", e.z,
                                ground, e.x, e.y));
  const int regions = 4 * ray_spes;
  FramePlan plan;
  FrameHeader& fh = plan.header;
  fh = make_header(view, rs, mi, regions);
  fh.frame = frame;
  if (fh.finite_vp) {
    const double vx = fh.vp[0], vy = fh.vp[1];
    if (vx > -kVpMargin && vx < rs.width + kVpMargin && vy > -kVpMargin && vy < rs.height + kVpMargin) {
      const double limit = 90.0 - rs.fov_y_deg / 2.0;
      throw ViewError(fmt::format(
          "camera pitch {:.1f} deg puts the vanishing point of the vertical at screen ({:.1f}, {:.1f}), inside the "
          "{}x{} image: vertical ray coherence needs it outside (|pitch| < about {:.1f} deg for a {:.1f} deg field of view "
          "without roll)",
          view.pose().pitch * 180.0 / kPi, vx, vy, rs.width, rs.height, limit, rs.fov_y_deg));
    }
  }

  const double W = rs.width, H = rs.height;
  plan.blocks.resize(static_cast<std::size_t>(fh.cuts));
  std::vector<int> order(static_cast<std::size_t>(fh.cuts));
  // Main-memory order: SPE s's i-th block (region s + (i % 4) * S, its (i / 4)-th cut) at
  // index i * S + s.
  const int S = ray_spes;
  const int per_spe = fh.cuts / S;
  for (int s = 0; s < S; ++s)
    for (int i = 0; i < per_spe; ++i) {
      const int region = s + (i % 4) * S;
      const int cut = region * fh.cuts_per_region + i / 4;
      order[static_cast<std::size_t>(i * S + s)] = cut;
    }
  for (std::size_t slot = 0; slot < order.size(); ++slot) {
    const int k = order[slot];
    WorkBlock b{};
    b.cut = k;
    b.region = k / fh.cuts_per_region;
    const double kv = fh.k0 + static_cast<double>(k) * fh.dk;
    glm::dvec2 o, d;
    double t0, t1 = std::numeric_limits<double>::infinity();
    if (fh.finite_vp) {
      const glm::dvec2 axis = to2(fh.axis);
      const double c = std::cos(kv), s = std::sin(kv);
      d = {axis.x * c - axis.y * s, axis.x * s + axis.y * c};
      o = to2(fh.vp);
      t0 = 0.0;
    } else {
      d = to2(fh.axis);
      o = glm::dvec2{-d.y, d.x} * kv;
      t0 = -std::numeric_limits<double>::infinity();
    }
    if (clip(o, d, W, H, t0, t1)) {
      glm::dvec2 p0 = o + t0 * d, dir = d;
      if (fh.finite_vp && fh.vp_is_zenith) {
        p0 = o + t1 * d;
        dir = -d;
      }
      b.p0[0] = static_cast<float>(p0.x);
      b.p0[1] = static_cast<float>(p0.y);
      b.dir[0] = static_cast<float>(dir.x);
      b.dir[1] = static_cast<float>(dir.y);
      b.length = static_cast<float>(t1 - t0);
      const glm::dvec2 mid = p0 + dir * ((t1 - t0) / 2);
      const glm::dvec3 ray = view.ray(mid.x, mid.y);
      glm::dvec2 h{ray.x, ray.y};
      h /= glm::length(h);
      b.h[0] = static_cast<float>(h.x);
      b.h[1] = static_cast<float>(h.y);
      // Ground line: visibility, or up to the map edge (just inside it, so the last cell's
      // far corners exist).
      double exit = rs.visibility_steps;
      if (h.x > 0) exit = std::min(exit, (mi.width - 1 - e.x) / h.x);
      if (h.x < 0) exit = std::min(exit, -e.x / h.x);
      if (h.y > 0) exit = std::min(exit, (mi.height - 1 - e.y) / h.y);
      if (h.y < 0) exit = std::min(exit, -e.y / h.y);
      b.ground = static_cast<float>(std::max(0.0, exit - 1e-3));
      const double yend = e.y + h.y * b.ground;
      b.foot_y0 = std::max(0, static_cast<int>(std::floor(std::min(e.y, yend))) - 1);
      b.foot_y1 = std::min(mi.height - 1, static_cast<int>(std::floor(std::max(e.y, yend))) + 2);
      const auto rows = block_footprint(fh, b);
      const auto pix = block_pixels(fh, b);
      b.foot_bytes = static_cast<std::int32_t>(footprint_bytes(rows));
      int npix = 0;
      for (const auto& r : pix) npix += r.y1 - r.y0;
      b.accum_pixels = npix;
      fh.max_footprint_bytes = std::max(fh.max_footprint_bytes, b.foot_bytes);
      fh.max_footprint_rows = std::max(fh.max_footprint_rows, static_cast<std::int32_t>(rows.size()));
      fh.max_accum_pixels = std::max(fh.max_accum_pixels, npix);
      fh.max_accum_runs = std::max(fh.max_accum_runs, static_cast<std::int32_t>(pix.size()));
      if (npix > 0) ++plan.blocks_in_view;
    }
    plan.blocks[slot] = b;
  }
  plan.ranges.resize(static_cast<std::size_t>(S));
  for (int s = 0; s < S; ++s)
    plan.ranges[static_cast<std::size_t>(s)] = {static_cast<std::uint64_t>(s) * sizeof(WorkBlock),
                                                static_cast<std::uint32_t>(per_spe),
                                                static_cast<std::uint32_t>(S * sizeof(WorkBlock))};
  plan.prep_cycles = static_cast<std::uint64_t>(costs.per_frame_cycles + costs.per_block_cycles * fh.cuts);
  return plan;
}

}  // namespace rtlm::tre
