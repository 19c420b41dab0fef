// scenes/mpbr/placement.hpp: the canonical placement of an object on the background's floor.
#include "scenes/mpbr/placement.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include <glm/geometric.hpp>

namespace rtlm::scenes::mpbr {

glm::dvec2 project(const glm::dvec3& p, const CameraIntrinsics& camera, int width, int height) {
  const double f = camera.focal_px(height);
  return {0.5 * width + f * p.x / -p.z, 0.5 * height - f * p.y / -p.z};
}

std::size_t covered_pixels(const Mesh& mesh, const glm::dmat4& m, const CameraIntrinsics& camera,
                           int width, int height) {
  std::vector<std::uint8_t> hit(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0);
  std::vector<glm::dvec2> px(mesh.positions.size());
  std::vector<std::uint8_t> front(mesh.positions.size(), 0);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const glm::dvec3 q(m * glm::dvec4(glm::dvec3(mesh.positions[i]), 1.0));
    front[i] = q.z < -1e-9 ? 1 : 0;
    if (front[i]) px[i] = project(q, camera, width, height);
  }
  std::size_t n = 0;
  for (const auto& t : mesh.triangles) {
    if (!front[t[0]] || !front[t[1]] || !front[t[2]]) continue;
    const glm::dvec2 a = px[t[0]], b = px[t[1]], c = px[t[2]];
    const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    if (area == 0.0) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x, b.x, c.x}))));
    const int x1 = std::min(width - 1, static_cast<int>(std::ceil(std::max({a.x, b.x, c.x}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y, b.y, c.y}))));
    const int y1 = std::min(height - 1, static_cast<int>(std::ceil(std::max({a.y, b.y, c.y}))));
    const double sg = area > 0 ? 1.0 : -1.0;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const glm::dvec2 q(x + 0.5, y + 0.5);
        auto edge = [&](glm::dvec2 u, glm::dvec2 v) { return sg * ((v.x - u.x) * (q.y - u.y) - (v.y - u.y) * (q.x - u.x)); };
        if (edge(a, b) < 0 || edge(b, c) < 0 || edge(c, a) < 0) continue;
        std::uint8_t& h = hit[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)];
        if (!h) {
          h = 1;
          ++n;
        }
      }
  }
  return n;
}

Placement place_object(const Mesh& mesh, const Plane& floor_in, const CameraIntrinsics& camera,
                       int width, int height, const PlacementParams& p) {
  if (!(p.view_share > 0.0 && p.view_share <= 1.0))
    throw std::invalid_argument(
        fmt::format("placement view_share = {} outside (0, 1]", p.view_share));
  if (!(p.anchor_row > 0.0 && p.anchor_row < 1.0))
    throw std::invalid_argument(
        fmt::format("placement anchor_row = {} outside (0, 1)", p.anchor_row));
  if (width < 1 || height < 1)
    throw std::invalid_argument(fmt::format("placement: view {}x{} is empty", width, height));
  const Bounds b = mesh.bounds();
  if (b.empty) throw std::invalid_argument("placement: the mesh has no triangles");
  const glm::dvec3 lo(b.lo), hi(b.hi), size = hi - lo;
  if (std::max({size.x, size.y, size.z}) <= 0.0)
    throw std::invalid_argument("placement: the mesh's bounding box is a point");
  if (std::abs(glm::length(floor_in.normal) - 1.0) > 1e-6)
    throw std::invalid_argument("placement: the floor normal is not unit length");

  // The camera (the origin) above the floor: n . 0 - offset > 0.
  Plane floor = floor_in;
  if (-floor.offset < 0.0) floor.normal = -floor.normal, floor.offset = -floor.offset;
  if (floor.offset == 0.0)
    throw std::runtime_error("placement: the camera lies on the floor plane");

  const glm::dvec3 d = camera.ray(0.5 * width - 0.5, p.anchor_row * height - 0.5, width, height);
  const double nd = glm::dot(floor.normal, d);
  const double t = nd != 0.0 ? floor.offset / nd : -1.0;
  if (!(t > 0.0))
    throw std::runtime_error(fmt::format(
        "placement: the view ray through row {:.0f} does not meet the floor in front of the "
        "camera (lower anchor_row or check the floor plane)",
        p.anchor_row * height));
  const glm::dvec3 anchor = t * d;

  const glm::dvec3 up = floor.normal;
  const glm::dvec3 to_cam = -anchor;
  glm::dvec3 front = to_cam - glm::dot(to_cam, up) * up;
  if (glm::length(front) < 1e-9)
    throw std::runtime_error("placement: the camera looks straight down the floor normal");
  front = glm::normalize(front);
  const glm::dvec3 right = glm::cross(up, front);
  glm::dmat4 rot(1.0);
  rot[0] = glm::dvec4(right, 0.0);
  rot[1] = glm::dvec4(up, 0.0);
  rot[2] = glm::dvec4(front, 0.0);
  const glm::dvec3 base(0.5 * (lo.x + hi.x), lo.y, 0.5 * (lo.z + hi.z));

  auto make = [&](double s) {
    glm::dmat4 m = rot;
    for (int c = 0; c < 3; ++c) m[c] *= s;
    m[3] = glm::dvec4(anchor - glm::dvec3(m * glm::dvec4(base, 0.0)), 1.0);
    return m;
  };
  struct Screen {
    glm::dvec2 lo{std::numeric_limits<double>::infinity()},
        hi{-std::numeric_limits<double>::infinity()};
    bool in_front = true;
    double share = 0.0;
  };
  auto screen = [&](const glm::dmat4& m) {
    Screen s;
    for (int k = 0; k < 8; ++k) {
      const glm::dvec3 c((k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z);
      const glm::dvec3 q(m * glm::dvec4(c, 1.0));
      if (q.z >= -1e-9) {
        s.in_front = false;
        continue;
      }
      const glm::dvec2 px = project(q, camera, width, height);
      s.lo = glm::min(s.lo, px);
      s.hi = glm::max(s.hi, px);
    }
    s.share = std::max((s.hi.y - s.lo.y) / height, (s.hi.x - s.lo.x) / width);
    return s;
  };

  // Start from the share at the anchor's distance, then correct for perspective.
  const double view_h =
      2.0 * std::tan(0.5 * camera.vfov_deg * 3.14159265358979323846 / 180.0) * -anchor.z;
  double s = p.view_share * view_h / std::max({size.x, size.y, size.z});
  for (int it = 0; it < 12; ++it) {
    const Screen sc = screen(make(s));
    if (!sc.in_front || sc.share <= 0.0) {
      s *= 0.5;
      continue;
    }
    s *= p.view_share / sc.share;
  }
  if (p.share_of == PlacementParams::ShareOf::Pixels) {
    // The silhouette's area grows as the scale squared (nearly: perspective): a few steps.
    const double target = p.view_share * static_cast<double>(width) * static_cast<double>(height);
    for (int it = 0; it < 8; ++it) {
      const double cov = static_cast<double>(covered_pixels(mesh, make(s), camera, width, height));
      if (cov <= 0.0) {
        s *= 2.0;
        continue;
      }
      const double f = std::sqrt(target / cov);
      s *= f;
      if (std::abs(f - 1.0) < 1e-3) break;
    }
  }
  auto inside = [&](const Screen& sc) {
    return sc.in_front && sc.lo.x >= 0.0 && sc.lo.y >= 0.0 && sc.hi.x <= width && sc.hi.y <= height;
  };
  int shrink = 0;
  while (!inside(screen(make(s)))) {
    if (++shrink > 60)
      throw std::runtime_error(
          "placement: the object cannot be fitted in the view from this anchor");
    s *= 0.95;
  }

  Placement out;
  out.transform = make(s);
  out.scale = s;
  out.anchor = anchor;
  const Screen sc = screen(out.transform);
  out.screen_lo = sc.lo;
  out.screen_hi = sc.hi;
  out.share = sc.share;
  out.pixel_share = static_cast<double>(covered_pixels(mesh, out.transform, camera, width, height)) /
                    (static_cast<double>(width) * static_cast<double>(height));
  out.mesh = mesh;
  for (auto& v : out.mesh.positions) {
    const glm::dvec3 q(out.transform * glm::dvec4(glm::dvec3(v), 1.0));
    v = glm::vec3(q);
  }
  return out;
}

}  // namespace rtlm::scenes::mpbr
