#pragma once
// TEMPORARY stand-in with the agreed interface; replaced by the real TRE shader (merge).
#include <cmath>
#include <string>

#include <glm/vec3.hpp>

#include "scenes/terrain/terrain.hpp"
#include "tlm/config.hpp"

namespace rtlm::tre {

struct Rgb {
  float r, g, b;
};
struct ShadeInput {
  glm::vec3 eye;
  glm::vec3 dir;
  float t;
  glm::vec3 hit;
};
struct ShadeParams {
  float haze_steps = 512;
  static ShadeParams declare(tlm::ParamRegistry& reg, const std::string& prefix = "tre.shade") {
    ShadeParams p;
    p.haze_steps = static_cast<float>(reg.get_double(prefix + ".haze_steps", 512, 1, 1e6, "map steps", "haze"));
    return p;
  }
};
struct ShadeCost {
  static constexpr unsigned terrain_sp_float = 60, terrain_fixed = 20, terrain_load_store = 24, terrain_shuffle = 16;
  static constexpr unsigned sky_sp_float = 30, sky_fixed = 10, sky_load_store = 4, sky_shuffle = 6;
};

template <class Fetch>
Rgb shade_terrain(const ShadeParams& p, const scenes::TerrainInfo& ti, const Fetch& fetch, const ShadeInput& in) {
  const int cx = std::clamp(static_cast<int>(std::floor(in.hit.x)), 0, ti.width - 1);
  const int cy = std::clamp(static_cast<int>(std::floor(in.hit.y)), 0, ti.height - 1);
  float c[3];
  scenes::unpack565(scenes::texel_color(fetch(cx, cy)), c);
  const float haze = std::min(1.0f, in.t / p.haze_steps);
  return {c[0] * (1 - haze) + 0.7f * haze, c[1] * (1 - haze) + 0.75f * haze, c[2] * (1 - haze) + 0.85f * haze};
}
inline Rgb shade_sky(const ShadeParams&, glm::vec3, glm::vec3 dir) {
  return {0.5f, 0.6f + 0.3f * std::max(0.0f, dir.z), 0.9f};
}

}  // namespace rtlm::tre
