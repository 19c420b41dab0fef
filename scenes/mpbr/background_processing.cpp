// scenes/mpbr/background_processing.hpp: threshold, 3-D lighting map, clustering, PAMEM image.
#include "scenes/mpbr/background_processing.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include <glm/geometric.hpp>

#include "tlm/config.hpp"

namespace rtlm::scenes::mpbr {

using rtlm::mpbr::kPaMaps;
using rtlm::mpbr::PaMap;

// ---------------------------------------------------------------- 3-D lighting map

LightingMap3D build_lighting_map(const BackgroundMaps& maps, float t) {
  if (!std::isfinite(t) || t < 0.0f)
    throw std::invalid_argument(
        fmt::format("lighting threshold t = {} must be finite and >= 0", t));
  maps.validate();
  const int w = maps.width, h = maps.height;
  LightingMap3D out;
  out.width = w;
  out.height = h;
  out.threshold = t;
  out.lit.assign(maps.pixels(), 0);
  std::vector<int> sample_of(maps.pixels(), -1);
  const double f = maps.camera.focal_px(h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float* l = maps.lighting.pixel(x, y);
      const std::size_t i =
          static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
      if (std::max({l[0], l[1], l[2]}) < t) {
        ++out.skipped;  // dark: the lighting mapping step is skipped
        continue;
      }
      out.lit[i] = 1;
      LightSample s;
      s.x = x;
      s.y = y;
      const glm::dvec3 d = maps.camera.ray(x, y, w, h);
      const double z = maps.depth_at(x, y);
      s.position = z * d;
      const float* n = maps.normal.pixel(x, y);
      s.normal = glm::normalize(glm::dvec3(n[0], n[1], n[2]));
      s.radiance = glm::dvec3(l[0], l[1], l[2]);
      // Footprint of the pixel on the surface: solid angle cos^3(a) / f^2 at distance
      // z / cos(a), over the surface's slant cos(theta) (clamped at 0.1: grazing views).
      const double cos_a = 1.0 / glm::length(d);
      const double cos_t = std::max(0.1, std::abs(glm::dot(s.normal, glm::normalize(d))));
      s.area = z * z * cos_a / (f * f * cos_t);
      sample_of[i] = static_cast<int>(out.samples.size());
      out.samples.push_back(s);
    }
  // 4-connected groups, seeded in row-major order (deterministic).
  std::vector<std::uint8_t> seen(maps.pixels(), 0);
  std::vector<std::size_t> stack;
  for (std::size_t start = 0; start < maps.pixels(); ++start) {
    if (!out.lit[start] || seen[start]) continue;
    Light3D L;
    L.x0 = L.x1 = static_cast<int>(start % static_cast<std::size_t>(w));
    L.y0 = L.y1 = static_cast<int>(start / static_cast<std::size_t>(w));
    glm::dvec3 psum(0.0), nsum(0.0);
    stack.assign(1, start);
    seen[start] = 1;
    while (!stack.empty()) {
      const std::size_t i = stack.back();
      stack.pop_back();
      const LightSample& s = out.samples[static_cast<std::size_t>(sample_of[i])];
      psum += s.area * s.position;
      nsum += s.area * s.normal;
      L.intensity += s.area * s.radiance;
      L.area += s.area;
      ++L.pixels;
      L.x0 = std::min(L.x0, s.x), L.x1 = std::max(L.x1, s.x);
      L.y0 = std::min(L.y0, s.y), L.y1 = std::max(L.y1, s.y);
      const int x = s.x, y = s.y;
      const std::array<std::array<int, 2>, 4> nb{{{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}}};
      for (const auto& q : nb) {
        if (q[0] < 0 || q[0] >= w || q[1] < 0 || q[1] >= h) continue;
        const std::size_t j = static_cast<std::size_t>(q[1]) * static_cast<std::size_t>(w) +
                              static_cast<std::size_t>(q[0]);
        if (out.lit[j] && !seen[j]) seen[j] = 1, stack.push_back(j);
      }
    }
    L.position = psum / L.area;
    L.normal = glm::length(nsum) > 0.0 ? glm::normalize(nsum) : glm::dvec3(0.0);
    out.lights.push_back(L);
  }
  return out;
}

// ---------------------------------------------------------------- clustering

namespace {

constexpr int kChannels = 10;  // albedo rgb, normal xyz, ln depth, ln lighting rgb
// Channel ranges of each map in the feature vector.
constexpr std::array<std::array<int, 2>, kPaMaps> kGroups{{{0, 3}, {3, 6}, {6, 7}, {7, 10}}};

// Features along one axis: feat[(i * m + j) * kChannels + c], i along the axis (n values),
// j across it (m values), already divided by the tolerances and average-filtered along i.
struct AxisFeatures {
  int n = 0, m = 0;
  std::vector<float> f;
};

AxisFeatures axis_features(const BackgroundMaps& maps, const ProcessingParams& p, bool along_x) {
  const int w = maps.width, h = maps.height;
  AxisFeatures a;
  a.n = along_x ? w : h;
  a.m = along_x ? h : w;
  const std::size_t nm = static_cast<std::size_t>(a.n) * static_cast<std::size_t>(a.m);
  std::vector<float> raw(nm * kChannels);
  const std::array<float, kChannels> inv{1.0f / p.albedo_tol,       1.0f / p.albedo_tol,
                                         1.0f / p.albedo_tol,       1.0f / p.normal_tol,
                                         1.0f / p.normal_tol,       1.0f / p.normal_tol,
                                         1.0f / p.depth_log_tol,    1.0f / p.lighting_log_tol,
                                         1.0f / p.lighting_log_tol, 1.0f / p.lighting_log_tol};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(along_x ? x : y);
      const std::size_t j = static_cast<std::size_t>(along_x ? y : x);
      float* o = raw.data() + (i * static_cast<std::size_t>(a.m) + j) * kChannels;
      const float* al = maps.albedo.pixel(x, y);
      const float* no = maps.normal.pixel(x, y);
      const float* li = maps.lighting.pixel(x, y);
      const float v[kChannels] = {al[0],
                                  al[1],
                                  al[2],
                                  no[0],
                                  no[1],
                                  no[2],
                                  std::log(maps.depth_at(x, y)),
                                  std::log(li[0] + 0.01f),
                                  std::log(li[1] + 0.01f),
                                  std::log(li[2] + 0.01f)};
      for (int c = 0; c < kChannels; ++c) o[c] = v[c] * inv[static_cast<std::size_t>(c)];
    }
  // Average filter along the axis (filter_taps wide, shortened at the borders).
  const int r = p.filter_taps / 2;
  a.f.assign(raw.size(), 0.0f);
  const std::size_t row = static_cast<std::size_t>(a.m) * kChannels;
  for (int i = 0; i < a.n; ++i) {
    const int lo = std::max(0, i - r), hi = std::min(a.n - 1, i + r);
    float* o = a.f.data() + static_cast<std::size_t>(i) * row;
    for (int k = lo; k <= hi; ++k) {
      const float* s = raw.data() + static_cast<std::size_t>(k) * row;
      for (std::size_t q = 0; q < row; ++q) o[q] += s[q];
    }
    const float inv_n = 1.0f / static_cast<float>(hi - lo + 1);
    for (std::size_t q = 0; q < row; ++q) o[q] *= inv_n;
  }
  return a;
}

// The greedy split at tolerance factor `scale`: a new cluster starts at i when, for some map,
// the RMS over the other axis of (filtered line i - the cluster's mean line) exceeds `scale`.
// Returns the offsets, or an empty vector as soon as more than `max_clusters` are needed.
std::vector<std::uint32_t> split(const AxisFeatures& a, double scale, int max_clusters) {
  const std::size_t row = static_cast<std::size_t>(a.m) * kChannels;
  std::vector<double> sum(a.f.begin(), a.f.begin() + static_cast<std::ptrdiff_t>(row));
  double count = 1.0;
  std::vector<std::uint32_t> o{0};
  const double lim2 = scale * scale;
  for (int i = 1; i < a.n; ++i) {
    const float* line = a.f.data() + static_cast<std::size_t>(i) * row;
    std::array<double, kPaMaps> e2{};
    for (std::size_t j = 0; j < static_cast<std::size_t>(a.m); ++j)
      for (std::size_t g = 0; g < kPaMaps; ++g)
        for (int c = kGroups[g][0]; c < kGroups[g][1]; ++c) {
          const std::size_t q = j * kChannels + static_cast<std::size_t>(c);
          const double d = line[q] - sum[q] / count;
          e2[g] += d * d;
        }
    bool cut = false;
    for (std::size_t g = 0; g < kPaMaps; ++g) {
      const double nch = static_cast<double>(a.m) * (kGroups[g][1] - kGroups[g][0]);
      if (e2[g] / nch > lim2) cut = true;
    }
    if (cut) {
      if (static_cast<int>(o.size()) >= max_clusters) return {};
      o.push_back(static_cast<std::uint32_t>(i));
      std::fill(sum.begin(), sum.end(), 0.0);
      count = 0.0;
    }
    for (std::size_t q = 0; q < row; ++q) sum[q] += line[q];
    count += 1.0;
  }
  return o;
}

// The smallest factor >= 1 (to 2^-16 relative, by bisection) whose split fits max_clusters.
std::vector<std::uint32_t> fit_axis(const AxisFeatures& a, int max_clusters, double& scale) {
  std::vector<std::uint32_t> best = split(a, 1.0, max_clusters);
  scale = 1.0;
  if (!best.empty()) return best;
  double lo = 1.0, hi = 2.0;
  for (;;) {
    best = split(a, hi, max_clusters);
    if (!best.empty()) break;
    lo = hi;
    hi *= 2.0;
    if (hi > 1e30) throw std::logic_error("fit_axis: no factor fits");  // 1 cluster always fits
  }
  for (int it = 0; it < 16; ++it) {
    const double mid = 0.5 * (lo + hi);
    auto o = split(a, mid, max_clusters);
    if (o.empty()) {
      lo = mid;
    } else {
      hi = mid;
      best = std::move(o);
    }
  }
  scale = hi;
  return best;
}

void check_params(const BackgroundMaps& maps, const ProcessingParams& p) {
  maps.validate();
  for (float t : {p.albedo_tol, p.normal_tol, p.depth_log_tol, p.lighting_log_tol})
    if (!(t > 0.0f) || !std::isfinite(t))
      throw std::invalid_argument(fmt::format("clustering tolerance {} must be > 0", t));
  if (p.filter_taps < 1 || p.filter_taps % 2 == 0 || p.filter_taps > 63)
    throw std::invalid_argument(fmt::format("filter_taps = {} must be odd, 1..63", p.filter_taps));
  if (p.ppcd.max_clusters < 1)
    throw std::invalid_argument(fmt::format("max_clusters = {} must be >= 1", p.ppcd.max_clusters));
  if (maps.width != p.ppcd.map_width || maps.height != p.ppcd.map_height)
    throw tlm::ConfigError(
        fmt::format("background maps are {}x{}, the PPCD is programmed for {}x{}", maps.width,
                    maps.height, p.ppcd.map_width, p.ppcd.map_height));
  for (std::size_t i = 0; i < maps.lighting.rgb.size(); ++i)
    if (maps.lighting.rgb[i] < 0.0f)
      throw std::invalid_argument(
          fmt::format("lighting map: pixel {} is negative ({})", i / 3, maps.lighting.rgb[i]));
}

}  // namespace

ClusterFit fit_clusters(const BackgroundMaps& maps, const ProcessingParams& p) {
  check_params(maps, p);
  ClusterFit fit;
  fit.program.x_offsets = fit_axis(axis_features(maps, p, true), p.ppcd.max_clusters, fit.x_scale);
  fit.program.y_offsets = fit_axis(axis_features(maps, p, false), p.ppcd.max_clusters, fit.y_scale);
  return fit;
}

// ---------------------------------------------------------------- entries

void encode_entry(PaMap m, const glm::vec3& v, float depth_unit, std::uint8_t* out) {
  switch (m) {
    case PaMap::Albedo:
      for (int c = 0; c < 3; ++c)
        out[c] = static_cast<std::uint8_t>(std::lround(std::clamp(v[c], 0.0f, 1.0f) * 255.0f));
      return;
    case PaMap::Normal: {
      const float len = glm::length(v);
      const glm::vec3 n = len > 0.0f ? v / len : glm::vec3(0.0f);
      for (int c = 0; c < 3; ++c)
        out[c] = static_cast<std::uint8_t>(
            static_cast<std::int8_t>(std::lround(std::clamp(n[c], -1.0f, 1.0f) * 127.0f)));
      return;
    }
    case PaMap::Depth: {
      const long q = std::lround(v.x / depth_unit);
      if (q > 65535)
        throw tlm::ConfigError(
            fmt::format("depth {} m exceeds 65535 units of {} m", v.x, depth_unit));
      const auto d = static_cast<std::uint16_t>(std::max(1L, q));
      out[0] = static_cast<std::uint8_t>(d & 0xff);
      out[1] = static_cast<std::uint8_t>(d >> 8);
      return;
    }
    case PaMap::Lighting: {
      const float mx = std::max({v.r, v.g, v.b});
      if (!(mx > 1e-32f)) {
        out[0] = out[1] = out[2] = out[3] = 0;
        return;
      }
      int e = 0;
      const float mant = std::frexp(mx, &e);  // mx = mant * 2^e, mant in [0.5, 1)
      const float scale = mant * 256.0f / mx;
      for (int c = 0; c < 3; ++c)
        out[c] =
            static_cast<std::uint8_t>(std::min(255.0f, std::floor(std::max(0.0f, v[c]) * scale)));
      out[3] = static_cast<std::uint8_t>(std::clamp(e + 128, 1, 255));
      return;
    }
  }
}

glm::vec3 decode_entry(PaMap m, const std::uint8_t* in, float depth_unit) {
  switch (m) {
    case PaMap::Albedo:
      return glm::vec3(in[0], in[1], in[2]) / 255.0f;
    case PaMap::Normal:
      return glm::vec3(static_cast<std::int8_t>(in[0]), static_cast<std::int8_t>(in[1]),
                       static_cast<std::int8_t>(in[2])) /
             127.0f;
    case PaMap::Depth:
      return {static_cast<float>(in[0] | (in[1] << 8)) * depth_unit, 0.0f, 0.0f};
    case PaMap::Lighting: {
      if (in[3] == 0) return glm::vec3(0.0f);
      const float f = std::ldexp(1.0f, static_cast<int>(in[3]) - 128 - 8);
      return {(in[0] + 0.5f) * f, (in[1] + 0.5f) * f, (in[2] + 0.5f) * f};
    }
  }
  return glm::vec3(0.0f);
}

// ---------------------------------------------------------------- compression

namespace {

std::vector<float> channel(const Image& im, int c) {
  std::vector<float> v(im.pixels());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = im.rgb[3 * i + static_cast<std::size_t>(c)];
  return v;
}

}  // namespace

CompressedMaps compress_background(const BackgroundMaps& maps, const ProcessingParams& p) {
  for (std::size_t m = 0; m < kPaMaps; ++m)
    if (p.ppcd.entry_bytes[m] < kEncodedBytes[m])
      throw tlm::ConfigError(fmt::format(
          "PAMEM entry of the {} map is {} bytes; its encoding needs {}",
          rtlm::mpbr::to_string(static_cast<PaMap>(m)), p.ppcd.entry_bytes[m], kEncodedBytes[m]));
  if (!(p.depth_unit >= 0.0f) || !std::isfinite(p.depth_unit))
    throw std::invalid_argument(fmt::format("depth_unit {} must be >= 0", p.depth_unit));
  const ClusterFit fit = fit_clusters(maps, p);  // validates
  const int w = maps.width, h = maps.height;
  CompressedMaps c;
  c.width = w;
  c.height = h;
  c.program = fit.program;
  const std::uint32_t nx = c.program.nx(), ny = c.program.ny();
  c.layout =
      rtlm::mpbr::Uac::pack(nx, ny, p.ppcd.entry_bytes, std::numeric_limits<std::uint64_t>::max());
  c.pamem.assign(c.layout.total_bytes, 0);
  const float dmax = *std::max_element(maps.depth.begin(), maps.depth.end());
  c.depth_unit = p.depth_unit > 0.0f ? p.depth_unit : dmax / 65535.0f;

  // Cluster means per channel (the model's own averaging: rtlm::mpbr::compress).
  std::array<std::array<std::vector<float>, 3>, kPaMaps> mean;
  for (int k = 0; k < 3; ++k) {
    mean[0][static_cast<std::size_t>(k)] =
        rtlm::mpbr::compress(channel(maps.albedo, k), w, h, c.program);
    mean[1][static_cast<std::size_t>(k)] =
        rtlm::mpbr::compress(channel(maps.normal, k), w, h, c.program);
    mean[3][static_cast<std::size_t>(k)] =
        rtlm::mpbr::compress(channel(maps.lighting, k), w, h, c.program);
  }
  mean[2][0] = rtlm::mpbr::compress(maps.depth, w, h, c.program);
  const std::size_t n = static_cast<std::size_t>(nx) * ny;
  for (std::size_t m = 0; m < kPaMaps; ++m)
    for (std::size_t i = 0; i < n; ++i) {
      const glm::vec3 v = m == 2 ? glm::vec3(mean[m][0][i], 0.0f, 0.0f)
                                 : glm::vec3(mean[m][0][i], mean[m][1][i], mean[m][2][i]);
      encode_entry(static_cast<PaMap>(m), v, c.depth_unit,
                   c.pamem.data() + c.layout.base[m] +
                       i * static_cast<std::size_t>(c.layout.entry_bytes[m]));
    }

  // Storage against PAMEM.
  StorageReport& s = c.storage;
  s.nx = nx;
  s.ny = ny;
  s.clusters = n;
  for (std::size_t m = 0; m < kPaMaps; ++m) {
    s.map_bytes[m] = n * static_cast<std::uint64_t>(p.ppcd.entry_bytes[m]);
    s.raw_bytes += maps.pixels() * static_cast<std::uint64_t>(p.ppcd.entry_bytes[m]);
  }
  s.compressed_bytes = c.layout.total_bytes;
  s.pamem_bytes = p.pamem_bytes;
  s.ratio = static_cast<double>(s.raw_bytes) / static_cast<double>(s.compressed_bytes);
  s.fits = s.compressed_bytes <= p.pamem_bytes;
  s.program_words = nx + ny + kPaMaps;
  s.x_scale = fit.x_scale;
  s.y_scale = fit.y_scale;

  // Quality of the clustered maps.
  const BackgroundMaps e = expand(c, maps.camera);
  std::array<double, kPaMaps> err{};
  Image orig(w, h), clus(w, h);
  for (std::size_t i = 0; i < maps.pixels(); ++i) {
    for (std::size_t k = 0; k < 3; ++k) {
      const std::size_t q = 3 * i + k;
      err[0] += std::abs(e.albedo.rgb[q] - maps.albedo.rgb[q]);
      err[1] += std::abs(e.normal.rgb[q] - maps.normal.rgb[q]);
      err[3] += std::abs(e.lighting.rgb[q] - maps.lighting.rgb[q]) / (maps.lighting.rgb[q] + 0.01);
      orig.rgb[q] = srgb_encode(maps.albedo.rgb[q] * maps.lighting.rgb[q]);
      clus.rgb[q] = srgb_encode(e.albedo.rgb[q] * e.lighting.rgb[q]);
    }
    err[2] += std::abs(e.depth[i] - maps.depth[i]);
  }
  const double px = static_cast<double>(maps.pixels());
  s.mean_abs_error = {err[0] / (3 * px), err[1] / (3 * px), err[2] / px, err[3] / (3 * px)};
  s.shading_psnr_db = psnr(orig, clus);
  return c;
}

BackgroundMaps expand(const CompressedMaps& c, const CameraIntrinsics& camera) {
  BackgroundMaps e;
  e.width = c.width;
  e.height = c.height;
  e.camera = camera;
  e.albedo = Image(c.width, c.height);
  e.normal = Image(c.width, c.height);
  e.lighting = Image(c.width, c.height);
  e.depth.assign(e.pixels(), 0.0f);
  const auto& xo = c.program.x_offsets;
  const auto& yo = c.program.y_offsets;
  const std::uint32_t nx = c.program.nx();
  std::size_t cy = 0;
  for (int y = 0; y < c.height; ++y) {
    while (cy + 1 < yo.size() && static_cast<std::uint32_t>(y) >= yo[cy + 1]) ++cy;
    std::size_t cx = 0;
    for (int x = 0; x < c.width; ++x) {
      while (cx + 1 < xo.size() && static_cast<std::uint32_t>(x) >= xo[cx + 1]) ++cx;
      const std::size_t k = cy * nx + cx;
      auto at = [&](std::size_t m) {
        return decode_entry(static_cast<PaMap>(m),
                            c.pamem.data() + c.layout.base[m] +
                                k * static_cast<std::size_t>(c.layout.entry_bytes[m]),
                            c.depth_unit);
      };
      const glm::vec3 a = at(0), n = at(1), d = at(2), l = at(3);
      e.albedo.set(x, y, a.r, a.g, a.b);
      e.normal.set(x, y, n.x, n.y, n.z);
      e.lighting.set(x, y, l.r, l.g, l.b);
      e.depth[static_cast<std::size_t>(y) * static_cast<std::size_t>(c.width) +
              static_cast<std::size_t>(x)] = d.x;
    }
  }
  return e;
}

ProcessedBackground process_background(const BackgroundMaps& maps, const ProcessingParams& p) {
  ProcessedBackground out;
  out.lighting = build_lighting_map(maps, p.light_threshold);
  out.maps = compress_background(maps, p);
  return out;
}

}  // namespace rtlm::scenes::mpbr
