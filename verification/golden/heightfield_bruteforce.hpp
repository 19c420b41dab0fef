#pragma once
// An exact, independent first-hit intersector for small height fields (tests only): every
// cell's two triangles (the convention of scenes/terrain/terrain.hpp) against the ray, in double
// precision (Moller-Trumbore), nearest hit kept. O(cells) per ray.
#include <cmath>
#include <optional>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "scenes/terrain/terrain.hpp"

namespace rtlm::golden {

struct BruteHit {
  double t;
  int cell_x, cell_y, tri;
};

// The nearest hit with 0 <= t <= tmax of org + t * dir; heights in map units.
inline std::optional<BruteHit> intersect_bruteforce(const scenes::TerrainInfo& info,
                                                    const scenes::Texel* texels, glm::dvec3 org,
                                                    glm::dvec3 dir, double tmax) {
  const double unit = info.units_per_height();
  const auto vtx = [&](int x, int y) {
    const scenes::Texel t =
        texels[static_cast<std::size_t>(y) * static_cast<std::size_t>(info.width) +
               static_cast<std::size_t>(x)];
    // Heights as Embree gets them (float), so both see the same vertices.
    const float h = static_cast<float>(scenes::texel_height(t)) * static_cast<float>(unit);
    return glm::dvec3(x, y, static_cast<double>(h));
  };
  const auto tri_hit = [&](glm::dvec3 a, glm::dvec3 b, glm::dvec3 c) -> std::optional<double> {
    const glm::dvec3 e1 = b - a, e2 = c - a;
    const glm::dvec3 p = glm::cross(dir, e2);
    const double det = glm::dot(e1, p);
    if (std::fabs(det) < 1e-300) return std::nullopt;
    const double inv = 1.0 / det;
    const glm::dvec3 s = org - a;
    const double u = glm::dot(s, p) * inv;
    if (u < 0.0 || u > 1.0) return std::nullopt;
    const glm::dvec3 q = glm::cross(s, e1);
    const double v = glm::dot(dir, q) * inv;
    if (v < 0.0 || u + v > 1.0) return std::nullopt;
    const double t = glm::dot(e2, q) * inv;
    if (t < 0.0 || t > tmax) return std::nullopt;
    return t;
  };
  std::optional<BruteHit> best;
  for (int y = 0; y + 1 < info.height; ++y) {
    for (int x = 0; x + 1 < info.width; ++x) {
      const glm::dvec3 v00 = vtx(x, y), v10 = vtx(x + 1, y), v01 = vtx(x, y + 1),
                       v11 = vtx(x + 1, y + 1);
      if (auto t = tri_hit(v00, v10, v01); t && (!best || *t < best->t))
        best = BruteHit{*t, x, y, 0};
      if (auto t = tri_hit(v10, v11, v01); t && (!best || *t < best->t))
        best = BruteHit{*t, x, y, 1};
    }
  }
  return best;
}

}  // namespace rtlm::golden
