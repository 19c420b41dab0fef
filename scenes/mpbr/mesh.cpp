// scenes/mpbr/mesh.hpp: OBJ (own parser) and glTF (tinygltf) loaders.
#include "scenes/mpbr/mesh.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include <fmt/format.h>
#include <tiny_gltf.h>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>

namespace rtlm::scenes::mpbr {

namespace fs = std::filesystem;

glm::vec4 Material::albedo() const {
  return {(1.0f - reflectivity) * (1.0f - transmission), 1.0f, reflectivity, transmission};
}

Bounds Mesh::bounds() const {
  Bounds b;
  for (const auto& t : triangles)
    for (std::uint32_t i : t) {
      const glm::vec3& p = positions[i];
      if (b.empty) {
        b.lo = b.hi = p;
        b.empty = false;
      } else {
        b.lo = glm::min(b.lo, p);
        b.hi = glm::max(b.hi, p);
      }
    }
  return b;
}

namespace {

// ---------------------------------------------------------------- OBJ / MTL tokenising

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

// Splits a line into whitespace-separated tokens (views into the line).
void tokenize(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    if (i >= line.size()) break;
    std::size_t j = i;
    while (j < line.size() && !is_space(line[j])) ++j;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
}

struct Where {
  const fs::path* file;
  std::size_t line;
  std::string str() const { return fmt::format("{}:{}", file->string(), line); }
};

[[noreturn]] void fail(const Where& w, const std::string& what) {
  throw std::runtime_error(fmt::format("{}: {}", w.str(), what));
}

float parse_float(std::string_view s, const Where& w, const char* what) {
  float v = 0.0f;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (!s.empty() && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || p != e || !std::isfinite(v))
    fail(w, fmt::format("{}: '{}' is not a finite number", what, s));
  return v;
}

long parse_int(std::string_view s, const Where& w, const char* what) {
  long v = 0;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (!s.empty() && *b == '+') ++b;
  auto [p, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || p != e) fail(w, fmt::format("{}: '{}' is not an integer", what, s));
  return v;
}

// Reads a whole file; std::runtime_error naming it when it cannot be read.
std::string slurp(const fs::path& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(fmt::format("{} '{}': cannot open", what, path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw std::runtime_error(fmt::format("{} '{}': read error", what, path.string()));
  return ss.str();
}

template <typename F>
void for_each_line(const std::string& text, F&& f) {
  std::size_t line = 0, at = 0;
  std::vector<std::string_view> tok;
  while (at <= text.size()) {
    std::size_t nl = text.find('\n', at);
    if (nl == std::string::npos) nl = text.size();
    std::string_view l(text.data() + at, nl - at);
    ++line;
    if (const auto hash = l.find('#'); hash != std::string_view::npos) l = l.substr(0, hash);
    tokenize(l, tok);
    if (!tok.empty()) f(line, tok);
    at = nl + 1;
  }
}

glm::vec3 parse_rgb(const std::vector<std::string_view>& tok, const Where& w) {
  if (tok.size() < 2) fail(w, fmt::format("'{}' needs a colour", tok[0]));
  if (tok[1] == "spectral" || tok[1] == "xyz")
    fail(w, fmt::format("'{} {}' colours are not supported (use r g b)", tok[0], tok[1]));
  const float r = parse_float(tok[1], w, "colour");
  // "Kd r" alone means grey r (MTL specification).
  const float g = tok.size() > 2 ? parse_float(tok[2], w, "colour") : r;
  const float b = tok.size() > 3 ? parse_float(tok[3], w, "colour") : r;
  return {r, g, b};
}

float unit_interval(float v, const Where& w, std::string_view key) {
  if (v < 0.0f || v > 1.0f) fail(w, fmt::format("'{}' = {} outside [0, 1]", key, v));
  return v;
}

// Minimal .mtl reader: appends the file's materials (by name) to `out`.
void read_mtl(const fs::path& path, std::vector<Material>& mats,
              std::map<std::string, std::uint16_t, std::less<>>& by_name) {
  const std::string text = slurp(path, "mtl");
  Material* cur = nullptr;
  int illum = -1;
  auto finish = [&] {
    // Ray-traced reflection models (illum 3-7, MTL specification) reflect with Ks's strength.
    if (cur && illum >= 3 && illum <= 7)
      cur->reflectivity =
          std::clamp(std::max({cur->specular.r, cur->specular.g, cur->specular.b}), 0.0f, 1.0f);
  };
  for_each_line(text, [&](std::size_t line, const std::vector<std::string_view>& tok) {
    const Where w{&path, line};
    const std::string_view k = tok[0];
    if (k == "newmtl") {
      finish();
      if (tok.size() < 2) fail(w, "newmtl without a name");
      if (mats.size() >= 65536) fail(w, "more than 65536 materials");
      Material m;
      m.name = std::string(tok[1]);
      mats.push_back(m);
      cur = &mats.back();
      illum = -1;
      by_name[cur->name] = static_cast<std::uint16_t>(mats.size() - 1);
      return;
    }
    if (k != "Kd" && k != "Ks" && k != "Ns" && k != "Ni" && k != "d" && k != "Tr" && k != "illum")
      return;  // Ka, Ke, maps, ...: not used by the PE's shading
    if (!cur) fail(w, fmt::format("'{}' before any newmtl", k));
    if (k != "Kd" && k != "Ks" && tok.size() < 2) fail(w, fmt::format("'{}' needs a value", k));
    if (k == "Kd") {
      cur->diffuse = parse_rgb(tok, w);
    } else if (k == "Ks") {
      cur->specular = parse_rgb(tok, w);
    } else if (k == "Ns") {
      const float v = parse_float(tok[1], w, "Ns");
      if (v < 0.0f) fail(w, fmt::format("'Ns' = {} is negative", v));
      cur->specular_exponent = std::max(1.0f, v);
    } else if (k == "Ni") {
      const float v = parse_float(tok[1], w, "Ni");
      if (v <= 0.0f) fail(w, fmt::format("'Ni' = {} must be positive", v));
      cur->refractive_index = v;
    } else if (k == "d") {
      // "d -halo f" is the only option form; the factor is the last token.
      cur->opacity = unit_interval(parse_float(tok.back(), w, "d"), w, "d");
      cur->transmission = 1.0f - cur->opacity;
    } else if (k == "Tr") {
      cur->opacity = 1.0f - unit_interval(parse_float(tok[1], w, "Tr"), w, "Tr");
      cur->transmission = 1.0f - cur->opacity;
    } else {
      illum = static_cast<int>(parse_int(tok[1], w, "illum"));
    }
  });
  finish();
}

// One OBJ face vertex "i", "i/t", "i//n" or "i/t/n" -> 0-based position index.
std::uint32_t face_vertex(std::string_view s, std::size_t nv, std::size_t nt, std::size_t nn,
                          const Where& w) {
  std::array<std::string_view, 3> part{};
  int np = 0;
  std::size_t at = 0;
  while (np < 3) {
    const std::size_t sl = s.find('/', at);
    part[static_cast<std::size_t>(np++)] =
        s.substr(at, sl == std::string_view::npos ? std::string_view::npos : sl - at);
    if (sl == std::string_view::npos) break;
    at = sl + 1;
  }
  const std::array<std::size_t, 3> count{nv, nt, nn};
  const std::array<const char*, 3> what{"vertex", "texture coordinate", "normal"};
  std::uint32_t vi = 0;
  for (int k = 0; k < np; ++k) {
    const std::string_view p = part[static_cast<std::size_t>(k)];
    if (p.empty()) {
      if (k == 0) fail(w, fmt::format("face vertex '{}' has no position index", s));
      continue;  // "i//n"
    }
    const long i = parse_int(p, w, "face index");
    const long n = static_cast<long>(count[static_cast<std::size_t>(k)]);
    if (i == 0)
      fail(w, fmt::format("face vertex '{}': {} index 0 (OBJ counts from 1)", s, what[k]));
    const long r = i > 0 ? i - 1 : n + i;
    if (r < 0 || r >= n)
      fail(w, fmt::format("face vertex '{}': {} index {} out of range (1..{} or -1..-{} here)", s,
                          what[static_cast<std::size_t>(k)], i, n, n));
    if (k == 0) vi = static_cast<std::uint32_t>(r);
  }
  return vi;
}

}  // namespace

Mesh load_obj(const fs::path& path, const ObjOptions& opt) {
  const std::string text = slurp(path, "obj");
  Mesh m;
  std::map<std::string, std::uint16_t, std::less<>> by_name;
  by_name[m.materials[0].name] = 0;
  std::size_t nt = 0, nn = 0;
  std::uint16_t cur_mat = 0;
  std::vector<std::uint32_t> poly;
  for_each_line(text, [&](std::size_t line, const std::vector<std::string_view>& tok) {
    const Where w{&path, line};
    const std::string_view k = tok[0];
    if (k == "v") {
      if (tok.size() < 4) fail(w, "'v' needs x y z");
      m.positions.emplace_back(parse_float(tok[1], w, "v x"), parse_float(tok[2], w, "v y"),
                               parse_float(tok[3], w, "v z"));
      if (tok.size() > 4) {
        const float h = parse_float(tok[4], w, "v w");
        if (h == 0.0f) fail(w, "'v' with w = 0");
        m.positions.back() /= h;
      }
    } else if (k == "vt") {
      ++nt;
    } else if (k == "vn") {
      ++nn;
    } else if (k == "f") {
      if (tok.size() < 4)
        fail(w, fmt::format("face with {} vertices; at least 3 needed", tok.size() - 1));
      poly.clear();
      for (std::size_t i = 1; i < tok.size(); ++i)
        poly.push_back(face_vertex(tok[i], m.positions.size(), nt, nn, w));
      for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
        m.triangles.push_back({poly[0], poly[i], poly[i + 1]});
        m.material_of.push_back(cur_mat);
      }
    } else if (k == "mtllib") {
      if (tok.size() < 2) fail(w, "mtllib without a file name");
      for (std::size_t i = 1; i < tok.size(); ++i) {
        const fs::path mp = path.parent_path() / std::string(tok[i]);
        if (!fs::exists(mp)) {
          const std::string msg = fmt::format("{}: mtllib '{}' not found (looked for '{}')",
                                              w.str(), tok[i], mp.string());
          if (opt.strict_materials) throw std::runtime_error(msg);
          m.warnings.push_back(msg + "; its materials get the default material");
          continue;
        }
        read_mtl(mp, m.materials, by_name);
      }
    } else if (k == "usemtl") {
      if (tok.size() < 2) fail(w, "usemtl without a name");
      const auto it = by_name.find(tok[1]);
      if (it == by_name.end()) {
        const std::string msg =
            fmt::format("{}: usemtl '{}' names no material read", w.str(), tok[1]);
        if (opt.strict_materials) throw std::runtime_error(msg);
        m.warnings.push_back(msg + "; the default material is used");
        cur_mat = 0;
      } else {
        cur_mat = it->second;
      }
    }
  });
  return m;
}

// ---------------------------------------------------------------- glTF

namespace {

// A number in a material extension: `def` when the extension or the key is absent (the glTF
// default), an error naming the key when it is present but not a number.
double ext_number(const tinygltf::Material& mat, const char* ext, const char* key, double def,
                  const fs::path& path) {
  const auto it = mat.extensions.find(ext);
  if (it == mat.extensions.end() || !it->second.IsObject() || !it->second.Has(key)) return def;
  const tinygltf::Value& v = it->second.Get(key);
  if (!v.IsNumber() && !v.IsInt())
    throw std::runtime_error(fmt::format("gltf '{}': material '{}' {}.{} is not a number",
                                         path.string(), mat.name, ext, key));
  return v.GetNumberAsDouble();
}

Material from_gltf(const tinygltf::Material& g, const fs::path& path) {
  const auto& pbr = g.pbrMetallicRoughness;
  if (pbr.baseColorFactor.size() != 4)
    throw std::runtime_error(fmt::format("gltf '{}': material '{}' baseColorFactor needs 4 values",
                                         path.string(), g.name));
  const glm::vec3 base(static_cast<float>(pbr.baseColorFactor[0]),
                       static_cast<float>(pbr.baseColorFactor[1]),
                       static_cast<float>(pbr.baseColorFactor[2]));
  const float metal = std::clamp(static_cast<float>(pbr.metallicFactor), 0.0f, 1.0f);
  const float rough = std::clamp(static_cast<float>(pbr.roughnessFactor), 0.0f, 1.0f);
  Material m;
  m.name = g.name.empty() ? "gltf" : g.name;
  // glTF 2.0 KHR_materials_ior: default 1.5; KHR_materials_transmission: default 0.
  m.refractive_index = static_cast<float>(ext_number(g, "KHR_materials_ior", "ior", 1.5, path));
  if (m.refractive_index < 1.0f)
    throw std::runtime_error(fmt::format("gltf '{}': material '{}' ior {} below 1", path.string(),
                                         m.name, m.refractive_index));
  m.transmission = std::clamp(static_cast<float>(ext_number(g, "KHR_materials_transmission",
                                                            "transmissionFactor", 0.0, path)),
                              0.0f, 1.0f) *
                   (1.0f - metal);
  // Dielectric reflectance at normal incidence from the ior, ((n-1)/(n+1))^2 (0.04 at 1.5, the
  // glTF specification's value); metals reflect with their base colour.
  const float f = (m.refractive_index - 1.0f) / (m.refractive_index + 1.0f);
  const glm::vec3 f0 = glm::mix(glm::vec3(f * f), base, metal);
  m.diffuse = base * (1.0f - metal) * (1.0f - m.transmission);
  m.specular = f0;
  // Roughness to a Phong exponent through the Beckmann/Blinn-Phong equivalence
  // n = 2 / alpha^2 - 2 with alpha = roughness^2 (Walter et al. 2007; glTF's alpha).
  const float alpha = std::max(rough * rough, 1e-2f);
  m.specular_exponent = std::clamp(2.0f / (alpha * alpha) - 2.0f, 1.0f, 10000.0f);
  // Mirror reflection for smooth surfaces: F0's strength fading out with roughness.
  m.reflectivity =
      std::clamp(std::max({f0.r, f0.g, f0.b}) * (1.0f - rough) * (1.0f - rough), 0.0f, 1.0f);
  m.opacity = g.alphaMode == "OPAQUE"
                  ? 1.0f
                  : std::clamp(static_cast<float>(pbr.baseColorFactor[3]), 0.0f, 1.0f);
  return m;
}

glm::dmat4 local_matrix(const tinygltf::Node& n) {
  if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());  // column-major
  glm::dmat4 t(1.0), r(1.0), s(1.0);
  if (n.translation.size() == 3)
    t = glm::translate(glm::dmat4(1.0),
                       glm::dvec3(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4)  // glTF quaternion order x, y, z, w
    r = glm::mat4_cast(glm::dquat(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]));
  if (n.scale.size() == 3)
    s = glm::scale(glm::dmat4(1.0), glm::dvec3(n.scale[0], n.scale[1], n.scale[2]));
  return t * r * s;
}

// Element i of an accessor as up to 4 doubles (normalised integers are not used for
// positions/indices, so integers are taken as they are).
struct AccessorReader {
  const tinygltf::Model& model;
  const tinygltf::Accessor& acc;
  const unsigned char* base = nullptr;
  std::size_t stride = 0;
  int comp_size = 0;

  AccessorReader(const tinygltf::Model& m, int index, const fs::path& path, const char* what)
      : model(m), acc(checked(m, index, path, what)) {
    if (acc.sparse.isSparse)
      throw std::runtime_error(fmt::format("gltf '{}': sparse {} accessor {} not supported",
                                           path.string(), what, index));
    if (acc.bufferView < 0 || acc.bufferView >= static_cast<int>(m.bufferViews.size()))
      throw std::runtime_error(
          fmt::format("gltf '{}': {} accessor {} has no buffer view", path.string(), what, index));
    const auto& bv = m.bufferViews[static_cast<std::size_t>(acc.bufferView)];
    if (bv.buffer < 0 || bv.buffer >= static_cast<int>(m.buffers.size()))
      throw std::runtime_error(
          fmt::format("gltf '{}': buffer view {} has no buffer", path.string(), acc.bufferView));
    const auto& buf = m.buffers[static_cast<std::size_t>(bv.buffer)];
    comp_size = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(acc.componentType));
    const int nc = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(acc.type));
    const int s = acc.ByteStride(bv);
    if (comp_size <= 0 || nc <= 0 || s <= 0)
      throw std::runtime_error(
          fmt::format("gltf '{}': {} accessor {} has a bad type", path.string(), what, index));
    stride = static_cast<std::size_t>(s);
    const std::size_t start = bv.byteOffset + acc.byteOffset;
    const std::size_t need =
        acc.count == 0 ? 0
                       : start + stride * (acc.count - 1) +
                             static_cast<std::size_t>(comp_size) * static_cast<std::size_t>(nc);
    if (need > buf.data.size() ||
        (acc.count > 0 && acc.byteOffset + (need - start) > bv.byteLength))
      throw std::runtime_error(
          fmt::format("gltf '{}': {} accessor {} reads {} bytes past its buffer ({} bytes)",
                      path.string(), what, index, need, buf.data.size()));
    base = buf.data.data() + start;
  }
  static const tinygltf::Accessor& checked(const tinygltf::Model& m, int index,
                                           const fs::path& path, const char* what) {
    if (index < 0 || index >= static_cast<int>(m.accessors.size()))
      throw std::runtime_error(
          fmt::format("gltf '{}': {} accessor {} does not exist", path.string(), what, index));
    return m.accessors[static_cast<std::size_t>(index)];
  }
  double component(std::size_t i, int c) const {
    const unsigned char* p = base + i * stride + static_cast<std::size_t>(c * comp_size);
    switch (acc.componentType) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return *p;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        std::uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      default:
        return 0.0;
    }
  }
};

void add_primitive(const tinygltf::Model& model, const tinygltf::Primitive& prim,
                   const glm::dmat4& xf, const fs::path& path, Mesh& out, std::size_t mesh_index,
                   std::size_t prim_index) {
  const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
      mode != TINYGLTF_MODE_TRIANGLE_FAN) {
    out.warnings.push_back(
        fmt::format("gltf '{}': mesh {} primitive {} has mode {} (not triangles);"
                    " skipped",
                    path.string(), mesh_index, prim_index, mode));
    return;
  }
  const auto pos_it = prim.attributes.find("POSITION");
  if (pos_it == prim.attributes.end())
    throw std::runtime_error(fmt::format("gltf '{}': mesh {} primitive {} has no POSITION",
                                         path.string(), mesh_index, prim_index));
  AccessorReader pos(model, pos_it->second, path, "POSITION");
  if (pos.acc.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT || pos.acc.type != TINYGLTF_TYPE_VEC3)
    throw std::runtime_error(
        fmt::format("gltf '{}': mesh {} primitive {} POSITION is not float VEC3", path.string(),
                    mesh_index, prim_index));
  const auto first = static_cast<std::uint32_t>(out.positions.size());
  for (std::size_t i = 0; i < pos.acc.count; ++i) {
    const glm::dvec4 p =
        xf * glm::dvec4(pos.component(i, 0), pos.component(i, 1), pos.component(i, 2), 1.0);
    out.positions.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y),
                               static_cast<float>(p.z));
  }
  std::vector<std::uint32_t> idx;
  if (prim.indices >= 0) {
    AccessorReader ind(model, prim.indices, path, "indices");
    if (ind.acc.type != TINYGLTF_TYPE_SCALAR ||
        (ind.acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
         ind.acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
         ind.acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
      throw std::runtime_error(
          fmt::format("gltf '{}': mesh {} primitive {} indices are not unsigned scalars",
                      path.string(), mesh_index, prim_index));
    for (std::size_t i = 0; i < ind.acc.count; ++i) {
      const auto v = static_cast<std::uint64_t>(ind.component(i, 0));
      if (v >= pos.acc.count)
        throw std::runtime_error(
            fmt::format("gltf '{}': mesh {} primitive {} index {} = {} out of range (0..{})",
                        path.string(), mesh_index, prim_index, i, v, pos.acc.count - 1));
      idx.push_back(static_cast<std::uint32_t>(v));
    }
  } else {
    for (std::size_t i = 0; i < pos.acc.count; ++i) idx.push_back(static_cast<std::uint32_t>(i));
  }
  std::uint16_t mat = 0;
  if (prim.material >= 0) {
    if (prim.material >= static_cast<int>(model.materials.size()))
      throw std::runtime_error(
          fmt::format("gltf '{}': mesh {} primitive {} material {} does not "
                      "exist",
                      path.string(), mesh_index, prim_index, prim.material));
    mat = static_cast<std::uint16_t>(prim.material + 1);  // 0 is the default material
  }
  // A mirroring transform flips the winding; keep triangles front-facing as authored.
  const bool flip = glm::determinant(glm::dmat3(xf)) < 0.0;
  auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    if (flip) std::swap(b, c);
    out.triangles.push_back({first + a, first + b, first + c});
    out.material_of.push_back(mat);
  };
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    if (idx.size() % 3 != 0)
      throw std::runtime_error(
          fmt::format("gltf '{}': mesh {} primitive {} has {} indices, not a "
                      "multiple of 3",
                      path.string(), mesh_index, prim_index, idx.size()));
    for (std::size_t i = 0; i + 2 < idx.size(); i += 3) emit(idx[i], idx[i + 1], idx[i + 2]);
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (std::size_t i = 0; i + 2 < idx.size(); ++i)
      if (i % 2 == 0)
        emit(idx[i], idx[i + 1], idx[i + 2]);
      else
        emit(idx[i + 1], idx[i], idx[i + 2]);
  } else {
    for (std::size_t i = 1; i + 1 < idx.size(); ++i) emit(idx[0], idx[i], idx[i + 1]);
  }
}

void add_node(const tinygltf::Model& model, int node, const glm::dmat4& parent,
              const fs::path& path, Mesh& out, int depth) {
  if (node < 0 || node >= static_cast<int>(model.nodes.size()))
    throw std::runtime_error(fmt::format("gltf '{}': node {} does not exist", path.string(), node));
  if (depth > 256)
    throw std::runtime_error(
        fmt::format("gltf '{}': node hierarchy deeper than 256 (a cycle?)", path.string()));
  const tinygltf::Node& n = model.nodes[static_cast<std::size_t>(node)];
  const glm::dmat4 xf = parent * local_matrix(n);
  if (n.mesh >= 0) {
    if (n.mesh >= static_cast<int>(model.meshes.size()))
      throw std::runtime_error(
          fmt::format("gltf '{}': node {} mesh {} does not exist", path.string(), node, n.mesh));
    const auto& mesh = model.meshes[static_cast<std::size_t>(n.mesh)];
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
      add_primitive(model, mesh.primitives[p], xf, path, out, static_cast<std::size_t>(n.mesh), p);
  }
  for (int c : n.children) add_node(model, c, xf, path, out, depth + 1);
}

std::string lower_ext(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

}  // namespace

Mesh load_gltf(const fs::path& path) {
  if (!fs::exists(path))
    throw std::runtime_error(fmt::format("gltf '{}': no such file", path.string()));
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  const bool ok = lower_ext(path) == ".glb"
                      ? loader.LoadBinaryFromFile(&model, &err, &warn, path.string())
                      : loader.LoadASCIIFromFile(&model, &err, &warn, path.string());
  if (!ok)
    throw std::runtime_error(fmt::format("gltf '{}': {}", path.string(), err.empty() ? warn : err));
  Mesh out;
  if (model.materials.size() >= 65535)
    throw std::runtime_error(fmt::format("gltf '{}': {} materials, at most 65534", path.string(),
                                         model.materials.size()));
  for (const auto& gm : model.materials) out.materials.push_back(from_gltf(gm, path));
  if (!warn.empty()) out.warnings.push_back(fmt::format("gltf '{}': {}", path.string(), warn));
  std::vector<int> roots;
  if (!model.scenes.empty()) {
    const int s = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (s >= static_cast<int>(model.scenes.size()))
      throw std::runtime_error(
          fmt::format("gltf '{}': default scene {} does not exist", path.string(), s));
    roots = model.scenes[static_cast<std::size_t>(s)].nodes;
  } else {
    // No scene: every node that is nobody's child is a root.
    std::vector<bool> child(model.nodes.size(), false);
    for (const auto& n : model.nodes)
      for (int c : n.children)
        if (c >= 0 && c < static_cast<int>(child.size())) child[static_cast<std::size_t>(c)] = true;
    for (std::size_t i = 0; i < model.nodes.size(); ++i)
      if (!child[i]) roots.push_back(static_cast<int>(i));
  }
  for (int r : roots) add_node(model, r, glm::dmat4(1.0), path, out, 0);
  if (out.triangles.empty())
    throw std::runtime_error(fmt::format("gltf '{}': no triangles in the scene", path.string()));
  return out;
}

Mesh load_mesh(const fs::path& path) {
  const std::string e = lower_ext(path);
  if (e == ".obj") return load_obj(path);
  if (e == ".gltf" || e == ".glb") return load_gltf(path);
  throw std::runtime_error(fmt::format(
      "mesh '{}': unknown extension '{}' (known: .obj, .gltf, .glb)", path.string(), e));
}

fs::path find_asset(const std::string& name, const std::vector<fs::path>& search) {
  if (name.empty()) throw std::runtime_error("find_asset: empty asset name");
  const fs::path p(name);
  if (p.is_absolute()) {
    if (fs::exists(p)) return p;
    throw std::runtime_error(fmt::format("asset '{}': no such file", name));
  }
  std::string tried;
  for (const auto& dir : search) {
    const fs::path c = dir / p;
    if (fs::exists(c)) return c;
    tried += fmt::format("\n  {}", c.string());
  }
  if (search.empty()) tried = " (no search folders given: pass --assets DIR)";
  throw std::runtime_error(fmt::format("asset '{}' not found; looked in:{}", name, tried));
}

}  // namespace rtlm::scenes::mpbr
