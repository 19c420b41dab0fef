// scenes/mpbr/procedural.hpp: built-in meshes.
#include "scenes/mpbr/procedural.hpp"

#include <cmath>
#include <stdexcept>

#include <glm/geometric.hpp>

namespace rtlm::scenes::mpbr {

namespace {

constexpr double kPi = 3.14159265358979323846;

// A tube of radius r around a closed curve sampled at n points (a grid of n x sides quads).
void add_tube(Mesh& m, const std::vector<glm::dvec3>& curve, double r, int sides, std::uint16_t mat) {
  const auto n = static_cast<int>(curve.size());
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  for (int i = 0; i < n; ++i) {
    const glm::dvec3 p = curve[static_cast<std::size_t>(i)];
    const glm::dvec3 t = glm::normalize(curve[static_cast<std::size_t>((i + 1) % n)] -
                                        curve[static_cast<std::size_t>((i + n - 1) % n)]);
    // A frame around the tangent: the projection of a fixed axis.
    glm::dvec3 a = std::fabs(t.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
    const glm::dvec3 u = glm::normalize(glm::cross(t, a));
    const glm::dvec3 v = glm::cross(t, u);
    for (int j = 0; j < sides; ++j) {
      const double ang = 2 * kPi * j / sides;
      m.positions.emplace_back(p + r * (std::cos(ang) * u + std::sin(ang) * v));
    }
  }
  auto id = [&](int i, int j) {
    return base + static_cast<std::uint32_t>(((i + n) % n) * sides + ((j + sides) % sides));
  };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < sides; ++j) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      m.material_of.push_back(mat);
      m.material_of.push_back(mat);
    }
}

void add_sphere(Mesh& m, glm::dvec3 c, double r, int rings, std::uint16_t mat) {
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  const int segs = 2 * rings;
  m.positions.emplace_back(c + glm::dvec3(0, r, 0));  // north pole
  for (int i = 1; i < rings; ++i) {
    const double th = kPi * i / rings;
    for (int j = 0; j < segs; ++j) {
      const double ph = 2 * kPi * j / segs;
      m.positions.emplace_back(c + r * glm::dvec3(std::sin(th) * std::cos(ph), std::cos(th),
                                                  std::sin(th) * std::sin(ph)));
    }
  }
  m.positions.emplace_back(c - glm::dvec3(0, r, 0));  // south pole
  const std::uint32_t south = static_cast<std::uint32_t>(m.positions.size() - 1);
  auto ring = [&](int i, int j) {
    return base + 1 + static_cast<std::uint32_t>((i - 1) * segs + (j % segs));
  };
  auto push = [&](std::uint32_t a, std::uint32_t b, std::uint32_t d) {
    m.triangles.push_back({a, b, d});
    m.material_of.push_back(mat);
  };
  for (int j = 0; j < segs; ++j) push(base, ring(1, j + 1), ring(1, j));
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segs; ++j) {
      push(ring(i, j), ring(i, j + 1), ring(i + 1, j + 1));
      push(ring(i, j), ring(i + 1, j + 1), ring(i + 1, j));
    }
  for (int j = 0; j < segs; ++j) push(ring(rings - 1, j), ring(rings - 1, j + 1), south);
}

}  // namespace

Mesh torus_knot(int p, int q, int segments, int sides) {
  if (p < 1 || q < 1 || segments < 8 || sides < 3)
    throw std::invalid_argument("torus_knot: p, q >= 1, segments >= 8, sides >= 3");
  Mesh m;
  m.materials[0].name = "red-plastic";
  m.materials[0].diffuse = {0.70f, 0.08f, 0.06f};
  m.materials[0].specular = {0.5f, 0.5f, 0.5f};
  m.materials[0].specular_exponent = 40.0f;
  m.materials[0].reflectivity = 0.15f;
  std::vector<glm::dvec3> curve;
  for (int i = 0; i < segments; ++i) {
    const double s = 2 * kPi * i / segments;
    const double rr = 2.0 + std::cos(q * s);
    curve.emplace_back(rr * std::cos(p * s), -std::sin(q * s), rr * std::sin(p * s));
  }
  add_tube(m, curve, 0.45, sides, 0);
  // Stand it up (the knot's axis along z toward the camera) and rest it on y = 0.
  float ymin = 1e30f;
  for (auto& v : m.positions) {
    v = glm::vec3(v.x, v.z, v.y);
    ymin = std::min(ymin, v.y);
  }
  for (auto& v : m.positions) v.y -= ymin;
  return m;
}

Mesh four_spheres(int rings) {
  if (rings < 3) throw std::invalid_argument("four_spheres: rings >= 3");
  Mesh m;
  m.materials.clear();
  Material diffuse;
  diffuse.name = "white-diffuse";
  diffuse.diffuse = {0.8f, 0.8f, 0.8f};
  Material mirror;
  mirror.name = "mirror";
  mirror.diffuse = {0.9f, 0.9f, 0.9f};
  mirror.specular = {0.8f, 0.8f, 0.8f};
  mirror.specular_exponent = 200.0f;
  mirror.reflectivity = 0.9f;
  Material glass;
  glass.name = "glass";
  glass.diffuse = {0.9f, 0.95f, 0.95f};
  glass.specular = {0.8f, 0.8f, 0.8f};
  glass.specular_exponent = 200.0f;
  glass.refractive_index = 1.5f;
  glass.reflectivity = 0.08f;
  glass.transmission = 0.9f;
  Material plastic;
  plastic.name = "blue-plastic";
  plastic.diffuse = {0.08f, 0.2f, 0.7f};
  plastic.specular = {0.6f, 0.6f, 0.6f};
  plastic.specular_exponent = 60.0f;
  m.materials = {diffuse, mirror, glass, plastic};
  for (int i = 0; i < 4; ++i)
    add_sphere(m, glm::dvec3(2.2 * (i - 1.5), 1.0, 0.0), 1.0, rings, static_cast<std::uint16_t>(i));
  return m;
}

bool is_builtin_object(const std::string& name) {
  return name.rfind("builtin:", 0) == 0;
}

Mesh builtin_object(const std::string& name) {
  if (name == "builtin:torus-knot") return torus_knot();
  if (name == "builtin:spheres") return four_spheres();
  throw std::runtime_error("unknown built-in object '" + name +
                           "'; built-in objects: builtin:torus-knot, builtin:spheres");
}

}  // namespace rtlm::scenes::mpbr
