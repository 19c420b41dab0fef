// scenes/mpbr/background.hpp: PA maps from files, and the synthetic indoor scene.
#include "scenes/mpbr/background.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <cstdint>
#include <stdexcept>

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include <glm/geometric.hpp>

#include "scenes/image_io.hpp"
#include "tlm/input_file.hpp"
#include "tlm/output_file.hpp"

namespace rtlm::scenes::mpbr {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

double CameraIntrinsics::focal_px(int height) const {
  return 0.5 * height / std::tan(0.5 * vfov_deg * kPi / 180.0);
}

glm::dvec3 CameraIntrinsics::ray(double x, double y, int width, int height) const {
  const double f = focal_px(height);
  return {(x + 0.5 - 0.5 * width) / f, -(y + 0.5 - 0.5 * height) / f, -1.0};
}

double Plane::distance(const glm::dvec3& p) const {
  return glm::dot(normal, p) - offset;
}

glm::dvec3 BackgroundMaps::point(int x, int y) const {
  return static_cast<double>(depth_at(x, y)) * camera.ray(x, y, width, height);
}

void BackgroundMaps::validate() const {
  if (width < 1 || height < 1)
    throw std::invalid_argument(fmt::format("background: size {}x{} is empty", width, height));
  if (!(camera.vfov_deg > 0.0 && camera.vfov_deg < 180.0))
    throw std::invalid_argument(
        fmt::format("background: vfov {} degrees outside (0, 180)", camera.vfov_deg));
  auto check_img = [&](const Image& im, const char* name) {
    if (im.width != width || im.height != height || im.rgb.size() != pixels() * 3)
      throw std::invalid_argument(fmt::format("background {} map is {}x{}, expected {}x{}", name,
                                              im.width, im.height, width, height));
    for (std::size_t i = 0; i < im.rgb.size(); ++i)
      if (!std::isfinite(im.rgb[i]))
        throw std::invalid_argument(
            fmt::format("background {} map: pixel {} is not finite", name, i / 3));
  };
  check_img(albedo, "albedo");
  check_img(normal, "normal");
  check_img(lighting, "lighting");
  if (depth.size() != pixels())
    throw std::invalid_argument(fmt::format("background depth map has {} values, expected {}x{}",
                                            depth.size(), width, height));
  for (std::size_t i = 0; i < depth.size(); ++i)
    if (!std::isfinite(depth[i]) || depth[i] <= 0.0f)
      throw std::invalid_argument(fmt::format(
          "background depth map: pixel ({}, {}) depth {} must be finite and > 0",
          i % static_cast<std::size_t>(width), i / static_cast<std::size_t>(width), depth[i]));
  for (std::size_t i = 0; i < pixels(); ++i) {
    const float* n = normal.rgb.data() + 3 * i;
    const double len = std::sqrt(double{n[0]} * n[0] + double{n[1]} * n[1] + double{n[2]} * n[2]);
    if (std::abs(len - 1.0) > 1e-2)
      throw std::invalid_argument(fmt::format(
          "background normal map: pixel ({}, {}) has length {}, not 1",
          i % static_cast<std::size_t>(width), i / static_cast<std::size_t>(width), len));
  }
}

// ---------------------------------------------------------------- files

namespace {

struct Raw {
  int width = 0, height = 0, channels = 0;
  OIIO::TypeDesc format;
  std::vector<float> px;
};

// The header is checked before any pixel is decoded: the size the camera needs (w x h, the
// check_size message) and, for PNG, what the file can hold.
Raw read_raw(const fs::path& path, const char* what, int w, int h) {
  std::uint64_t bytes = 0;
  try {
    bytes = tlm::check_input_file(path, fmt::format("background {}", what));
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what());
  }
  check_image_chunks(path, fmt::format("background {}", what).c_str(), bytes);
  auto in = OIIO::ImageInput::open(path.string());
  if (!in)
    throw std::runtime_error(
        fmt::format("background {} '{}': {}", what, path.string(), OIIO::geterror()));
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width != w || spec.height != h)
    throw std::runtime_error(fmt::format("background {} '{}' is {}x{}, expected {}x{}", what,
                                         path.string(), spec.width, spec.height, w, h));
  check_image_header(path, fmt::format("background {}", what).c_str(), in->format_name(), spec.width,
                     spec.height, spec.nchannels, spec.format.size(), bytes);
  Raw r;
  r.width = spec.width;
  r.height = spec.height;
  r.channels = spec.nchannels;
  r.format = spec.format;
  r.px.resize(static_cast<std::size_t>(r.width) * static_cast<std::size_t>(r.height) *
              static_cast<std::size_t>(r.channels));
  if (!in->read_image(0, 0, 0, r.channels, OIIO::TypeDesc::FLOAT, r.px.data()))
    throw std::runtime_error(
        fmt::format("background {} '{}': cannot read: {}", what, path.string(), in->geterror()));
  in->close();
  return r;
}

bool is_float(const OIIO::TypeDesc& t) {
  return t.basetype == OIIO::TypeDesc::FLOAT || t.basetype == OIIO::TypeDesc::HALF ||
         t.basetype == OIIO::TypeDesc::DOUBLE;
}

void check_size(const Raw& r, const fs::path& path, const char* what, int w, int h) {
  if (r.width != w || r.height != h)
    throw std::runtime_error(fmt::format("background {} '{}' is {}x{}, expected {}x{}", what,
                                         path.string(), r.width, r.height, w, h));
}

Image rgb_of(const Raw& r, const fs::path& path, const char* what) {
  if (r.channels != 3 && r.channels != 4)
    throw std::runtime_error(fmt::format("background {} '{}': {} channels, expected 3 (RGB) or 4",
                                         what, path.string(), r.channels));
  Image im(r.width, r.height);
  const auto nc = static_cast<std::size_t>(r.channels);
  for (std::size_t i = 0; i < im.pixels(); ++i)
    for (std::size_t c = 0; c < 3; ++c) {
      const float v = r.px[i * nc + c];
      if (!std::isfinite(v))
        throw std::runtime_error(fmt::format(
            "background {} '{}': pixel ({}, {}) is not finite", what, path.string(),
            i % static_cast<std::size_t>(r.width), i / static_cast<std::size_t>(r.width)));
      im.rgb[3 * i + c] = v;
    }
  return im;
}

void write_float(const fs::path& path, int w, int h, int nc, const float* data, const char* what) {
  // The format from the final name; written as PATH.tmp and renamed when whole.
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out)
    throw std::runtime_error(
        fmt::format("background {} '{}': {}", what, path.string(), OIIO::geterror()));
  OIIO::ImageSpec spec(w, h, nc, OIIO::TypeDesc::FLOAT);
  if (nc == 1) spec.channelnames = {"Y"};
  spec.attribute("compression", "zip");  // lossless
  const fs::path partial = tlm::partial_name(path);
  if (!out->open(partial.string(), spec) || !out->write_image(OIIO::TypeDesc::FLOAT, data) ||
      !out->close()) {
    std::error_code ec;
    fs::remove(partial, ec);
    throw std::runtime_error(
        fmt::format("background {} '{}': cannot write: {}", what, path.string(), out->geterror()));
  }
  tlm::publish(partial, path);
}

}  // namespace

BackgroundMaps load_background(const BackgroundFiles& f, const CameraIntrinsics& camera,
                               int expected_width, int expected_height) {
  BackgroundMaps m;
  m.width = expected_width;
  m.height = expected_height;
  m.camera = camera;
  const int w = expected_width, h = expected_height;

  Raw a = read_raw(f.albedo, "albedo", w, h);
  check_size(a, f.albedo, "albedo", w, h);
  m.albedo = rgb_of(a, f.albedo, "albedo");

  Raw n = read_raw(f.normal, "normal", w, h);
  check_size(n, f.normal, "normal", w, h);
  m.normal = rgb_of(n, f.normal, "normal");
  const bool nfloat = is_float(n.format);
  for (std::size_t i = 0; i < m.pixels(); ++i) {
    glm::dvec3 v(m.normal.rgb[3 * i], m.normal.rgb[3 * i + 1], m.normal.rgb[3 * i + 2]);
    if (!nfloat) v = 2.0 * v - 1.0;  // integer images store 0.5 n + 0.5
    const double len = glm::length(v);
    if (len < 0.5)
      throw std::runtime_error(fmt::format(
          "background normal '{}': pixel ({}, {}) has length {} (not a normal)", f.normal.string(),
          i % static_cast<std::size_t>(w), i / static_cast<std::size_t>(w), len));
    v /= len;
    for (int c = 0; c < 3; ++c)
      m.normal.rgb[3 * i + static_cast<std::size_t>(c)] = static_cast<float>(v[c]);
  }

  Raw d = read_raw(f.depth, "depth", w, h);
  check_size(d, f.depth, "depth", w, h);
  if (d.channels != 1)
    throw std::runtime_error(fmt::format("background depth '{}': {} channels, expected 1",
                                         f.depth.string(), d.channels));
  if (!is_float(d.format))
    throw std::runtime_error(fmt::format(
        "background depth '{}': pixel type {} is not float (use EXR: depth is in scene units)",
        f.depth.string(), d.format.c_str()));
  m.depth = d.px;

  Raw l = read_raw(f.lighting, "lighting", w, h);
  check_size(l, f.lighting, "lighting", w, h);
  if (!is_float(l.format))
    throw std::runtime_error(fmt::format(
        "background lighting '{}': pixel type {} is not float (use EXR: lighting is HDR)",
        f.lighting.string(), l.format.c_str()));
  m.lighting = rgb_of(l, f.lighting, "lighting");

  try {
    m.validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(fmt::format(
        "{} (files: albedo '{}', normal '{}', depth '{}', "
        "lighting '{}')",
        e.what(), f.albedo.string(), f.normal.string(), f.depth.string(), f.lighting.string()));
  }
  return m;
}

void write_background(const BackgroundFiles& f, const BackgroundMaps& m) {
  m.validate();
  write_png(f.albedo, m.albedo);
  Image enc = m.normal;
  for (float& v : enc.rgb) v = 0.5f * v + 0.5f;
  write_png(f.normal, enc);
  write_float(f.depth, m.width, m.height, 1, m.depth.data(), "depth");
  write_float(f.lighting, m.width, m.height, 3, m.lighting.rgb.data(), "lighting");
}

float srgb_encode(float x) {
  const float c = std::clamp(x, 0.0f, 1.0f);
  if (c >= 1.0f) return 1.0f;  // exactly white (1.055 - 0.055 is not 1 in float)
  return std::min(1.0f, c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f);
}

float srgb_decode(float v) {
  const float c = std::clamp(v, 0.0f, 1.0f);
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// ---------------------------------------------------------------- synthetic indoor scene

namespace {

// splitmix64: a fixed generator so a seed gives the same scene with any standard library.
struct Rng {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(next() >> 11) * 0x1.0p-53;
  }
};

struct Box {
  glm::dvec3 lo, hi;
  glm::dvec3 albedo;
  glm::dvec3 emission{0.0};  // radiance when the box is a light's bulb
  bool casts_shadow = true;
};

struct Hit {
  double t = std::numeric_limits<double>::infinity();
  glm::dvec3 normal{0.0};
  int box = -1;   // -1: the room's shell
  int face = -1;  // shell face: 0 floor, 1 ceiling, 2..5 walls
};

// Slab test; the entering face's outward normal.
bool hit_box(const Box& b, const glm::dvec3& o, const glm::dvec3& d, double tmax, double& t,
             glm::dvec3& n) {
  double t0 = 1e-9, t1 = tmax;
  int axis = -1;
  double sign = 0.0;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < b.lo[a] || o[a] > b.hi[a]) return false;
      continue;
    }
    double ta = (b.lo[a] - o[a]) / d[a], tb = (b.hi[a] - o[a]) / d[a];
    double s = -1.0;
    if (ta > tb) std::swap(ta, tb), s = 1.0;
    if (ta > t0) t0 = ta, axis = a, sign = s;
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // origin inside
  t = t0;
  n = glm::dvec3(0.0);
  n[axis] = sign;
  return true;
}

struct Room {
  glm::dvec3 lo, hi;                 // interior
  std::array<glm::dvec3, 6> albedo;  // floor, ceiling, x-, x+, z-, z+
  double plank = 0.2;
  std::uint64_t seed = 0;
  std::vector<Box> boxes;
  SyntheticLight area, point;  // world frame
  glm::dvec3 ambient{0.0};

  // The shell seen from inside: exit of the interior box.
  Hit shell(const glm::dvec3& o, const glm::dvec3& d) const {
    Hit h;
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0.0) continue;
      const double t = ((d[a] > 0 ? hi[a] : lo[a]) - o[a]) / d[a];
      if (t > 0 && t < h.t) {
        h.t = t;
        h.normal = glm::dvec3(0.0);
        h.normal[a] = d[a] > 0 ? -1.0 : 1.0;
        h.face = a == 1 ? (d[a] > 0 ? 1 : 0) : (a == 0 ? (d[a] > 0 ? 3 : 2) : (d[a] > 0 ? 5 : 4));
      }
    }
    return h;
  }
  Hit cast(const glm::dvec3& o, const glm::dvec3& d) const {
    Hit h = shell(o, d);
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      double t;
      glm::dvec3 n;
      if (hit_box(boxes[i], o, d, h.t, t, n) && t < h.t) {
        h.t = t;
        h.normal = n;
        h.box = static_cast<int>(i);
        h.face = -1;
      }
    }
    return h;
  }
  // True when the segment o -> o + d (0 < t < 1) meets a shadow-casting box. The shell cannot
  // block: every light is inside the room.
  bool blocked(const glm::dvec3& o, const glm::dvec3& d) const {
    for (const Box& b : boxes) {
      if (!b.casts_shadow) continue;
      double t;
      glm::dvec3 n;
      if (hit_box(b, o, d, 1.0 - 1e-9, t, n)) return true;
    }
    return false;
  }
  glm::dvec3 albedo_at(const Hit& h, const glm::dvec3& p) const {
    if (h.box >= 0) return boxes[static_cast<std::size_t>(h.box)].albedo;
    if (h.face == 0) {
      // Floor planks along z, each plank's tone varied by a hash of its index.
      const auto k = static_cast<std::int64_t>(std::floor(p.x / plank));
      Rng r{seed ^ (static_cast<std::uint64_t>(k) * 0x9E3779B97F4A7C15ull)};
      return albedo[0] * r.uniform(0.85, 1.15);
    }
    return albedo[static_cast<std::size_t>(h.face)];
  }
};

}  // namespace

SyntheticScene synthetic_indoor(const SyntheticParams& p) {
  if (p.width < 16 || p.height < 16 || p.width > 8192 || p.height > 8192)
    throw std::invalid_argument(
        fmt::format("synthetic_indoor: size {}x{} outside 16..8192", p.width, p.height));
  if (p.area_light_samples < 1 || p.area_light_samples > 64)
    throw std::invalid_argument(
        fmt::format("synthetic_indoor: area_light_samples {} outside 1..64", p.area_light_samples));
  if (!(p.camera.vfov_deg >= 20.0 && p.camera.vfov_deg <= 120.0))
    throw std::invalid_argument(
        fmt::format("synthetic_indoor: vfov {} outside 20..120 degrees", p.camera.vfov_deg));
  Rng rng{p.seed * 0xD1B54A32D192ED03ull + 0x1234567ull};
  Room room;
  room.seed = p.seed;
  // Room: a living-room scale box (metres), the camera 1 m from the front wall.
  const double W = rng.uniform(4.0, 5.5), D = rng.uniform(6.5, 7.5), H = rng.uniform(2.5, 3.0);
  room.lo = {-0.5 * W, 0.0, -D + 1.0};
  room.hi = {0.5 * W, H, 1.0};
  const glm::dvec3 floor_tone(rng.uniform(0.45, 0.6), rng.uniform(0.3, 0.4),
                              rng.uniform(0.18, 0.26));
  const glm::dvec3 wall(rng.uniform(0.55, 0.8), rng.uniform(0.55, 0.8), rng.uniform(0.55, 0.8));
  const glm::dvec3 accent(rng.uniform(0.3, 0.7), rng.uniform(0.3, 0.7), rng.uniform(0.3, 0.7));
  room.albedo = {floor_tone, glm::dvec3(0.85), wall, wall, accent, wall};
  room.plank = rng.uniform(0.15, 0.25);

  // The furniture keeps clear of where the canonical placement (placement.hpp defaults) puts
  // an object: the view's centre column, 2.5-4.3 m in front of the camera. Table to one side,
  // near the back wall (its front edge beyond 4.4 m), top 0.72-0.78 m.
  const double side = rng.uniform(0.0, 1.0) < 0.5 ? -1.0 : 1.0;
  const double tw = rng.uniform(1.0, 1.3), td = rng.uniform(0.6, 0.8), th = rng.uniform(0.72, 0.78);
  const double tx = side * rng.uniform(1.0, 0.5 * W - 0.5 * tw - 0.2);
  const double tz = room.lo.z + 0.3 + 0.5 * td + rng.uniform(0.0, 0.2);
  const glm::dvec3 wood(rng.uniform(0.35, 0.5), rng.uniform(0.22, 0.3), rng.uniform(0.12, 0.18));
  room.boxes.push_back(
      {{tx - 0.5 * tw, th - 0.04, tz - 0.5 * td}, {tx + 0.5 * tw, th, tz + 0.5 * td}, wood});
  for (int lx = -1; lx <= 1; lx += 2)
    for (int lz = -1; lz <= 1; lz += 2) {
      const double cx = tx + lx * (0.5 * tw - 0.06), cz = tz + lz * (0.5 * td - 0.06);
      room.boxes.push_back(
          {{cx - 0.025, 0.0, cz - 0.025}, {cx + 0.025, th - 0.04, cz + 0.025}, wood});
    }
  // Two boxes on the floor on the other side, at least 1.2 m off the centre line.
  for (int b = 0; b < 2; ++b) {
    const double s = rng.uniform(0.3, 0.55), h = rng.uniform(0.3, 0.6);
    const double bx = -side * rng.uniform(1.2 + 0.5 * s, 0.5 * W - 0.5 * s - 0.1);
    const double bz = room.lo.z + 0.4 + b * rng.uniform(0.8, 1.4);
    const glm::dvec3 c(rng.uniform(0.2, 0.8), rng.uniform(0.2, 0.8), rng.uniform(0.2, 0.8));
    room.boxes.push_back({{bx - 0.5 * s, 0.0, bz - 0.5 * s}, {bx + 0.5 * s, h, bz + 0.5 * s}, c});
  }
  // Ceiling area light (a panel flush with the ceiling, facing down) in the visible back half.
  const double lw = rng.uniform(0.4, 0.6), ld = rng.uniform(0.3, 0.5);
  room.area.kind = SyntheticLight::Kind::Area;
  room.area.position = {rng.uniform(-0.5, 0.5), H - 1e-3,
                        rng.uniform(room.lo.z + 1.2, room.lo.z + 2.0)};
  room.area.u = {0.5 * lw, 0.0, 0.0};
  room.area.v = {0.0, 0.0, 0.5 * ld};
  // Radiance so the floor below gets irradiance ~1-2 (L A / r^2 with A ~ 0.2 m^2, r ~ 2.7 m).
  const double le = rng.uniform(30.0, 45.0);
  room.area.radiance = le * glm::dvec3(1.0, 0.95, 0.85);
  room.boxes.push_back({room.area.position - glm::dvec3(0.5 * lw, 1e-3, 0.5 * ld),
                        room.area.position + glm::dvec3(0.5 * lw, 1e-3, 0.5 * ld), glm::dvec3(1.0),
                        room.area.radiance, false});
  // Point light: a bulb 0.45 m above the table; the bulb is a small cube of side `bs` whose
  // radiance makes its intensity (radiance x projected area ~ bs^2) the light's intensity.
  const double bs = 0.08;
  room.point.kind = SyntheticLight::Kind::Point;
  room.point.position = {tx, th + 0.45, tz};
  room.point.radiance = rng.uniform(1.0, 1.6) * glm::dvec3(1.0, 0.85, 0.6);
  room.boxes.push_back({room.point.position - glm::dvec3(0.5 * bs),
                        room.point.position + glm::dvec3(0.5 * bs), glm::dvec3(1.0),
                        room.point.radiance / (bs * bs), false});
  room.ambient = glm::dvec3(rng.uniform(0.03, 0.06));  // indirect light, one constant

  // Camera: 1.4 m high, 1 m inside the front wall, pitched down.
  const double pitch = rng.uniform(6.0, 10.0) * kPi / 180.0;
  const glm::dvec3 eye(0.0, 1.4, 0.0);
  // Camera-to-world rotation: rotate about x by -pitch (looking down).
  const double cp = std::cos(pitch), sp = std::sin(pitch);
  auto to_world = [&](const glm::dvec3& v) {
    return glm::dvec3(v.x, cp * v.y + sp * v.z, -sp * v.y + cp * v.z);
  };
  auto to_camera = [&](const glm::dvec3& v) {
    return glm::dvec3(v.x, cp * v.y - sp * v.z, sp * v.y + cp * v.z);
  };

  SyntheticScene s;
  BackgroundMaps& m = s.maps;
  m.width = p.width;
  m.height = p.height;
  m.camera = p.camera;
  m.albedo = Image(p.width, p.height);
  m.normal = Image(p.width, p.height);
  m.lighting = Image(p.width, p.height);
  m.depth.assign(m.pixels(), 0.0f);
  s.camera_image = Image(p.width, p.height);

  const int ns = p.area_light_samples;
  const glm::dvec3 area_n(0.0, -1.0, 0.0);
  const double area_a = 4.0 * glm::length(room.area.u) * glm::length(room.area.v);
  for (int y = 0; y < p.height; ++y)
    for (int x = 0; x < p.width; ++x) {
      const glm::dvec3 dc = p.camera.ray(x, y, p.width, p.height);
      const glm::dvec3 d = to_world(dc);
      const Hit h = room.cast(eye, d);
      const glm::dvec3 pt = eye + h.t * d;
      glm::dvec3 n = h.normal;
      glm::dvec3 alb, shade;
      const Box* bx = h.box >= 0 ? &room.boxes[static_cast<std::size_t>(h.box)] : nullptr;
      if (bx && bx->emission != glm::dvec3(0.0)) {
        alb = glm::dvec3(1.0);
        shade = bx->emission;
      } else {
        alb = room.albedo_at(h, pt);
        glm::dvec3 e(0.0);  // irradiance
        const glm::dvec3 o = pt + 1e-6 * n;
        // Area light, n x n stratified grid (fixed: deterministic, no noise between runs).
        for (int i = 0; i < ns; ++i)
          for (int j = 0; j < ns; ++j) {
            const double a = 2.0 * (i + 0.5) / ns - 1.0, b = 2.0 * (j + 0.5) / ns - 1.0;
            const glm::dvec3 lp = room.area.position + a * room.area.u + b * room.area.v;
            const glm::dvec3 l = lp - o;
            const double r2 = glm::dot(l, l);
            const glm::dvec3 w = l / std::sqrt(r2);
            const double cs = glm::dot(n, w), cl = -glm::dot(area_n, w);
            if (cs <= 0.0 || cl <= 0.0 || room.blocked(o, l)) continue;
            e += room.area.radiance * (cs * cl / r2 * area_a / (ns * ns));
          }
        {
          const glm::dvec3 l = room.point.position - o;
          const double r2 = glm::dot(l, l);
          const double cs = glm::dot(n, l) / std::sqrt(r2);
          if (cs > 0.0 && !room.blocked(o, l)) e += room.point.radiance * (cs / r2);
        }
        shade = e / kPi + room.ambient;  // Lambertian: radiance = albedo x E / pi
      }
      const glm::dvec3 pc = to_camera(pt - eye);
      const glm::dvec3 nc = glm::normalize(to_camera(n));
      const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(p.width) +
                            static_cast<std::size_t>(x);
      m.depth[i] = static_cast<float>(-pc.z);
      for (int c = 0; c < 3; ++c) {
        const auto k = 3 * i + static_cast<std::size_t>(c);
        m.albedo.rgb[k] = static_cast<float>(alb[c]);
        m.normal.rgb[k] = static_cast<float>(nc[c]);
        m.lighting.rgb[k] = static_cast<float>(shade[c]);
        s.camera_image.rgb[k] = srgb_encode(m.albedo.rgb[k] * m.lighting.rgb[k]);
      }
    }

  // Floor y = 0 in the world: n_w = (0, 1, 0), n_w . (p_w) = 0 with p_w = eye + R p_c.
  s.floor.normal = to_camera(glm::dvec3(0.0, 1.0, 0.0));
  s.floor.offset = -glm::dot(s.floor.normal, to_camera(eye));
  for (SyntheticLight l : {room.area, room.point}) {
    l.position = to_camera(l.position - eye);
    l.u = to_camera(l.u);
    l.v = to_camera(l.v);
    s.lights.push_back(l);
  }
  s.description = fmt::format(
      "room {:.2f} x {:.2f} x {:.2f} m, camera 1.4 m high pitched {:.1f} deg down; table "
      "{:.2f} x {:.2f} m at ({:.2f}, {:.2f}); 2 boxes; ceiling light {:.2f} x {:.2f} m radiance "
      "{:.1f}; point light of intensity {:.2f}, 0.45 m above the table",
      W, D, H, pitch * 180.0 / kPi, tw, td, tx, tz, lw, ld, le, room.point.radiance.x);
  return s;
}

// ---------------------------------------------------------------- floor from the maps

Plane floor_from_maps(const BackgroundMaps& m, double max_tilt_deg, int min_pixels) {
  const double cos_tilt = std::cos(max_tilt_deg * kPi / 180.0);
  struct Px {
    glm::dvec3 p, n;
  };
  std::vector<Px> cand;
  for (int y = 0; y < m.height; ++y)
    for (int x = 0; x < m.width; ++x) {
      const float* nn = m.normal.pixel(x, y);
      const glm::dvec3 n(nn[0], nn[1], nn[2]);
      if (n.y >= cos_tilt) cand.push_back({m.point(x, y), n});
    }
  if (static_cast<int>(cand.size()) < min_pixels)
    throw std::runtime_error(fmt::format(
        "floor_from_maps: {} pixels face up within {} degrees, at least {} needed (no floor "
        "visible?)",
        cand.size(), max_tilt_deg, min_pixels));
  // Height levels along the mean up-normal, 2 cm bins.
  glm::dvec3 up(0.0);
  for (const Px& c : cand) up += c.n;
  up = glm::normalize(up);
  std::map<long, int> bins;
  for (const Px& c : cand) ++bins[static_cast<long>(std::floor(glm::dot(up, c.p) / 0.02))];
  int most = 0;
  for (const auto& [k, n] : bins) most = std::max(most, n);
  long floor_bin = bins.begin()->first;
  for (const auto& [k, n] : bins)
    if (5 * n >= most) {
      floor_bin = k;
      break;
    }
  glm::dvec3 nsum(0.0);
  std::vector<const Px*> sel;
  for (const Px& c : cand) {
    const long k = static_cast<long>(std::floor(glm::dot(up, c.p) / 0.02));
    if (k >= floor_bin - 1 && k <= floor_bin + 1) sel.push_back(&c), nsum += c.n;
  }
  if (static_cast<int>(sel.size()) < min_pixels)
    throw std::runtime_error(
        fmt::format("floor_from_maps: the lowest level holds {} pixels, at least {} needed",
                    sel.size(), min_pixels));
  Plane pl;
  pl.normal = glm::normalize(nsum);
  double off = 0.0;
  for (const Px* c : sel) off += glm::dot(pl.normal, c->p);
  pl.offset = off / static_cast<double>(sel.size());
  return pl;
}

}  // namespace rtlm::scenes::mpbr
