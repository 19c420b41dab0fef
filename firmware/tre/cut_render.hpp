#pragma once
// The ray kernel's inner work on one work block (vertical cut), shared by the SPE kernel (texels
// from its local-store footprint, samples into its gathered accumulation pixels) and the G5
// baseline (texels and accumulation buffer in main memory through its caches).
//
// Samples go bottom to top along the cut's screen segment at positions (j + 1/2) * unit pixels
// (unit = the finest spacing, 1/ms_max; the step is a power-of-two multiple of it, so every
// position the kernel can take is on that lattice and the accumulation pixels can be gathered
// before the samples are computed). Four rays at a time (the SPU's SIMD width): the four lanes
// march in lockstep from the segment of the previous group's last hit until all four have hit,
// so a group costs as many iterations as its slowest lane. Dynamic multisampling (Cohen-Or et
// al. 1996 as the TRE paper cites it): after each group, if the hits of the four rays were more
// than a map step apart on the ground the spacing halves (down to 1/ms_max), if less than a
// quarter step it doubles (up to 1/ms_min). Once a ray misses, every later ray of the cut is
// sky and is shaded without marching.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "firmware/tre/frame_prep.hpp"
#include "firmware/tre/layout.hpp"
#include "firmware/tre/march.hpp"
#include "firmware/tre/shader.hpp"

namespace rtlm::tre {

struct CutCounters {
  std::uint64_t blocks = 0;
  std::uint64_t groups = 0;    // SIMD groups of four rays that marched
  std::uint64_t lockstep = 0;  // march iterations of those groups (slowest lane)
  std::uint64_t segments = 0;  // segments the rays examined one by one (host work)
  std::uint64_t terrain = 0;   // samples shaded as terrain
  std::uint64_t sky = 0;       // samples shaded as sky
  std::uint64_t splats = 0;    // samples accumulated
  std::uint64_t dropped = 0;   // samples whose pixel belongs to another region
  std::uint64_t finer = 0, coarser = 0;  // multisampling adjustments

  CutCounters& operator+=(const CutCounters& o) {
    blocks += o.blocks;
    groups += o.groups;
    lockstep += o.lockstep;
    segments += o.segments;
    terrain += o.terrain;
    sky += o.sky;
    splats += o.splats;
    dropped += o.dropped;
    finer += o.finer;
    coarser += o.coarser;
    return *this;
  }
};

// `fetch(x, y)` returns texel (x, y) (only for texels of the block's footprint); `splat(x, y,
// rgb)` accumulates a sample into pixel (x, y) and returns false when the pixel is not the
// block's to write. `records`, when given, receives every sample's ray and hit.
template <class Fetch, class Splat>
void render_cut(const FrameHeader& fh, const WorkBlock& b, const ShadeParams& sp, const scenes::TerrainInfo& ti,
                const Fetch& fetch, Splat&& splat, CutCounters& c, std::vector<SampleRecord>* records) {
  ++c.blocks;
  if (b.length <= 0.0f) return;
  const float uph = fh.units_per_height;
  auto height = [&](int x, int y) { return static_cast<float>(scenes::texel_height(fetch(x, y))) * uph; };
  const float ex = fh.eye[0], ey = fh.eye[1], ez = fh.eye[2];
  CutMarcher<decltype(height)> marcher(height, ex, ey, ez, b.h[0], b.h[1], b.ground);
  const glm::vec3 eye{ex, ey, ez};
  const float W2 = static_cast<float>(fh.width) / 2.0f;
  const int coarse = fh.coarse_units;
  int units = coarse;
  std::int64_t j = 0;
  bool sky = false;
  for (;;) {
    int lanes = 0, hits = 0;
    float first_s = 0, last_s = 0;
    const std::uint64_t seg_start = marcher.segment_index();
    bool marched = false;
    for (; lanes < 4; ++lanes) {
      const float sigma = (static_cast<float>(j) + 0.5f) * fh.sample_unit;
      if (sigma >= b.length) break;
      const float px = b.p0[0] + sigma * b.dir[0], py = b.p0[1] + sigma * b.dir[1];
      const float a = (px - W2) / fh.half_h * fh.tan_half;
      const float bb = (fh.half_h - py) / fh.half_h * fh.tan_half;
      const float dx = fh.fwd[0] + a * fh.right[0] + bb * fh.up[0];
      const float dy = fh.fwd[1] + a * fh.right[1] + bb * fh.up[1];
      const float dz = fh.fwd[2] + a * fh.right[2] + bb * fh.up[2];
      const float m = dz / std::sqrt(dx * dx + dy * dy);
      const float norm = std::sqrt(1.0f + m * m);
      const glm::vec3 dir{b.h[0] / norm, b.h[1] / norm, m / norm};
      MarchHit hit;
      if (!sky) {
        marched = true;
        hit = marcher.march(m, c.segments);
        if (!hit.hit) sky = true;
      }
      Rgb rgb;
      float t;
      if (hit.hit) {
        t = hit.s * norm;
        // The hit point, kept inside its cell (rounding may put it a hair across an edge, and
        // the shader's 4x4 window is the cell's).
        const float cxf = static_cast<float>(hit.cx), cyf = static_cast<float>(hit.cy);
        const float hxp = std::clamp(ex + hit.s * b.h[0], cxf, std::nextafter(cxf + 1.0f, cxf));
        const float hyp = std::clamp(ey + hit.s * b.h[1], cyf, std::nextafter(cyf + 1.0f, cyf));
        const ShadeInput in{eye, dir, t, glm::vec3{hxp, hyp, hit.z}};
        rgb = shade_terrain(sp, ti, fetch, in);
        ++c.terrain;
        if (hits == 0) first_s = hit.s;
        last_s = hit.s;
        ++hits;
      } else {
        t = b.ground * norm;
        rgb = shade_sky(sp, eye, dir);
        ++c.sky;
      }
      if (splat(static_cast<int>(std::floor(px)), static_cast<int>(std::floor(py)), rgb)) ++c.splats;
      else ++c.dropped;
      if (records) {
        SampleRecord r{};
        r.org[0] = ex;
        r.org[1] = ey;
        r.org[2] = ez;
        r.dir[0] = dir.x;
        r.dir[1] = dir.y;
        r.dir[2] = dir.z;
        r.t = t;
        r.cell_x = hit.hit ? hit.cx : -1;
        r.cell_y = hit.hit ? hit.cy : -1;
        r.tri = static_cast<std::int8_t>(hit.hit ? hit.tri : -1);
        records->push_back(r);
      }
      j += units;
    }
    if (marched) {
      ++c.groups;
      c.lockstep += marcher.segment_index() - seg_start + 1;
    }
    if (lanes < 4) break;
    // Dynamic multisampling from the spacing of the group's hits on the ground.
    if (sky) {
      units = coarse;
    } else if (hits >= 2) {
      const float gap = (last_s - first_s) / static_cast<float>(hits - 1);
      if (gap > 1.0f && units > 1) {
        units /= 2;
        ++c.finer;
      } else if (gap < 0.25f && units < coarse) {
        units *= 2;
        ++c.coarser;
      }
    }
  }
}

}  // namespace rtlm::tre
