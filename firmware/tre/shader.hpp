#pragma once
// The TRE surface shader (Minor et al. 2005, "Ray Kernel": the shader list) in single precision,
// as the SPU computes it: one function for samples that hit the terrain, one for rays that hit
// nothing within the visibility. The SPE ray kernel, the G5 baseline and the golden reference
// renderer all call these, so images differ only where the intersections differ.
//
// Features (the paper's list, in order):
//   1. surface normal from the 4x4 height neighbourhood: central differences at the cell's four
//      vertices, bilinearly interpolated at the hit;
//   2. texture filtering from the 2x2 colour neighbourhood: bilinear over the 5/6/5 colours;
//   3. bump mapping by normal perturbation (Blinn 1978): the gradient of a procedural bump
//      height (gradient noise with analytic derivatives) is added to the surface gradient;
//   4. diffuse + ambient lighting from a sun direction;
//   5. a visible sun with a halo (sky only);
//   6. non-linear atmospheric haze reaching full haze at `haze_steps` map steps;
//   7. non-linear ground fog: density falling exponentially with height, integrated
//      analytically along the ray;
//   8. resolution-independent clouds: fBm of gradient noise (several octaves) evaluated per
//      sample where the ray crosses a cloud layer; optionally they also shadow the ground.
// Formulas, parameters and the operation counts: docs/tre-golden.md.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <glm/vec3.hpp>

#include "scenes/terrain/terrain.hpp"
#include "tlm/config.hpp"

namespace rtlm::tre {

struct Rgb {
  float r = 0, g = 0, b = 0;
};

// The shader's parameters (the TRE client's "rendering parameter modification: sun angle,
// lighting parameters, fog and haze control"). Every field is declared by declare(); the
// defaults' sources are given there.
struct ShadeParams {
  // Sun and lighting.
  float sun_azimuth_deg = 135.0f;   // compass heading of the sun, from +x (east) towards +y (south)
  float sun_elevation_deg = 35.0f;  // above the horizon
  float sun_intensity = 1.0f;       // diffuse scale
  float ambient = 0.3f;             // ambient scale (times the sky's zenith/haze mix)
  Rgb sun_color{1.0f, 0.95f, 0.85f};
  // Sky.
  Rgb sky_zenith{0.22f, 0.42f, 0.80f};
  float sky_exponent = 1.0f;  // sky = mix(haze, zenith, dir.z ^ sky_exponent)
  float sun_disc_deg = 0.8f;  // angular radius of the drawn sun disc
  float halo_strength = 0.35f;
  float halo_exponent = 48.0f;  // halo = strength * cos(angle to sun) ^ exponent
  // Bump mapping.
  float bump_amplitude = 0.08f;    // map units
  float bump_frequency = 1.7f;     // noise cycles per map step
  float bump_fade_steps = 400.0f;  // bumps fade out linearly to zero at this distance
  // Haze.
  Rgb haze_color{0.72f, 0.78f, 0.86f};
  float haze_steps = 2048.0f;  // map steps to full haze
  float haze_exponent = 2.0f;  // haze = 1 - (1 - t / haze_steps) ^ exponent
  // Ground fog.
  Rgb fog_color{0.82f, 0.84f, 0.86f};
  float fog_density = 0.004f;  // extinction per map step at fog_base
  float fog_base = 0.0f;       // map units
  float fog_falloff = 8.0f;    // scale height (map units): density * exp(-(z - base) / falloff)
  // Clouds.
  float cloud_height = 350.0f;  // layer height, map units
  float cloud_scale = 600.0f;   // map units per cycle of the first octave
  int cloud_octaves = 5;
  float cloud_lacunarity = 2.0f;
  float cloud_gain = 0.5f;
  float cloud_coverage = 0.45f;  // 0: clear sky, 1: overcast
  float cloud_sharpness = 4.0f;
  float cloud_shadow = 0.0f;         // fraction of sunlight a full cloud takes away (0: off)
  float cloud_visibility = 8192.0f;  // map steps at which clouds have faded into the sky
  Rgb cloud_color{0.96f, 0.96f, 0.98f};
  std::uint32_t seed = 1;  // noise seed (bumps and clouds)

  // Declares every field under `prefix` with unit, range and source; returns the values.
  static ShadeParams declare(tlm::ParamRegistry& reg, const std::string& prefix = "tre.shade");
  // std::invalid_argument naming the first field out of its declared range.
  void check() const;
  // Unit vector towards the sun.
  glm::vec3 sun_dir() const;
};

// What the shader is given for one sample: the ray (unit direction), the hit distance along it
// (map units) and the hit point.
struct ShadeInput {
  glm::vec3 eye;
  glm::vec3 dir;  // unit
  float t;        // distance along dir, map units
  glm::vec3 hit;
};

// The data the shader reads around a hit: the 4x4 texels of the window x in [cx-1, cx+2],
// y in [cy-1, cy+2] (clamped to the map), already split into heights (map units) and colours.
struct ShadeWindow {
  int cx = 0, cy = 0;       // the hit cell, clamped to the map
  float h[4][4] = {};       // h[j][i]: height of texel (clamp(cx-1+i), clamp(cy-1+j))
  float inv_dx[2] = {};     // 1 / x-distance of the central difference at inner vertices i=1,2
  float inv_dy[2] = {};     // the same in y
  float rgb[2][2][3] = {};  // colour of texel (cx+i, cy+j) (clamped), i, j in {0, 1}
};

// Shades a window (the part of shade_terrain after the fetches).
Rgb shade_window(const ShadeParams& p, const ShadeWindow& w, const ShadeInput& in);

// Shades a terrain hit. `fetch(x, y) -> scenes::Texel` is called only for the 16 texels of the
// 4x4 window around the hit cell (cx, cy) = floor(hit.x, hit.y) clamped to the map, each
// coordinate clamped to [0, width-1] x [0, height-1] before the call. The SPE kernel serves
// them from its local-store copy, the G5 baseline from memory.
template <class Fetch>
Rgb shade_terrain(const ShadeParams& p, const scenes::TerrainInfo& info, const Fetch& fetch,
                  const ShadeInput& in) {
  if (info.width < 1 || info.height < 1)
    throw std::invalid_argument("shade_terrain: the map has no texels (width or height < 1)");
  ShadeWindow w;
  const int wmax = info.width - 1, hmax = info.height - 1;
  // A NaN hit is clamped like any other (std::clamp on a NaN-derived int is not defined, so
  // test it first).
  const float fx = std::isfinite(in.hit.x) ? std::floor(in.hit.x) : 0.0f;
  const float fy = std::isfinite(in.hit.y) ? std::floor(in.hit.y) : 0.0f;
  w.cx = static_cast<int>(std::clamp(fx, 0.0f, static_cast<float>(wmax)));
  w.cy = static_cast<int>(std::clamp(fy, 0.0f, static_cast<float>(hmax)));
  const float unit = static_cast<float>(info.units_per_height());
  int xs[4], ys[4];
  for (int k = 0; k < 4; ++k) {
    xs[k] = std::clamp(w.cx - 1 + k, 0, wmax);
    ys[k] = std::clamp(w.cy - 1 + k, 0, hmax);
  }
  for (int j = 0; j < 4; ++j) {
    for (int i = 0; i < 4; ++i) {
      const scenes::Texel t = fetch(xs[i], ys[j]);
      w.h[j][i] = static_cast<float>(scenes::texel_height(t)) * unit;
      if (i >= 1 && i <= 2 && j >= 1 && j <= 2)
        scenes::unpack565(scenes::texel_color(t), w.rgb[j - 1][i - 1]);
    }
  }
  for (int k = 0; k < 2; ++k) {
    const int dx = xs[k + 2] - xs[k], dy = ys[k + 2] - ys[k];
    w.inv_dx[k] = dx > 0 ? 1.0f / static_cast<float>(dx) : 0.0f;
    w.inv_dy[k] = dy > 0 ? 1.0f / static_cast<float>(dy) : 0.0f;
  }
  return shade_window(p, w, in);
}

// The colour of a ray that hits nothing within the visibility: sky gradient, sun disc and halo,
// clouds (and, with the eye above the cloud layer looking down, the cloud tops).
Rgb shade_sky(const ShadeParams& p, glm::vec3 eye, glm::vec3 dir);

// Gradient noise (Perlin's improved-noise construction with a hashed gradient of 8 directions
// instead of a permutation table), value in about [-1, 1], and its analytic gradient.
struct Noise2 {
  float v, dx, dy;
};
float gradient_noise(float x, float y, std::uint32_t seed);
Noise2 gradient_noise_grad(float x, float y, std::uint32_t seed);
// The cloud density in [0, 1] at map position (x, y) of the cloud layer.
float cloud_density(const ShadeParams& p, float x, float y);
// The haze fraction in [0, 1] at distance t (map steps); exactly 1 from haze_steps on.
float haze_fraction(const ShadeParams& p, float t);
// The ground-fog fraction in [0, 1] along the segment eye + s * dir, s in [0, t].
float fog_fraction(const ShadeParams& p, glm::vec3 eye, glm::vec3 dir, float t);

// SPU instructions per 4 samples (one 4-wide SIMD instruction shades four samples), split into
// the SpuOp classes of models/cell/spu_costs.hpp. Derived from the arithmetic shade_window and
// shade_sky do (see the table in shader.cpp); the SPE kernel charges them per group of four.
struct ShadeCost {
  double sp_float = 0;      // SpuOp::SpFloat: fa/fm/fma/fcgt/conversions, 16-bit integer multiplies
  double fixed_simple = 0;  // SpuOp::FixedSimple: a/and/or/xor/shifts/selb
  double load_store = 0;    // SpuOp::LoadStore: lqd/stqd
  double shuffle = 0;       // SpuOp::Shuffle: shufb/rotqby, frest/frsqest
  double branch_miss = 0;   // SpuOp::BranchMiss: none, the shader is branch-free (selects)
  double total() const { return sp_float + fixed_simple + load_store + shuffle + branch_miss; }
};
// eye_above_clouds: the frame's eye is above cloud_height (terrain samples then composite the
// cloud layer in front of them; a per-frame branch).
ShadeCost shade_terrain_cost(const ShadeParams& p, bool eye_above_clouds = false);
ShadeCost shade_sky_cost(const ShadeParams& p);

}  // namespace rtlm::tre
