#include "scenes/terrain/fractal.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "tlm/interrupt.hpp"

namespace rtlm::scenes {

namespace {

// ---- gradient noise ------------------------------------------------------------------------

// splitmix64's output function (Steele, Lea, Flood 2014): a cheap, well-mixed 64-bit hash.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Sixteen unit gradients, k * 22.5 degrees, written out so that no libm call decides them.
constexpr double kC = 0.92387953251128674, kS = 0.38268343236508978, kR = 0.70710678118654757;
constexpr double kGrad[16][2] = {
    {1, 0},  {kC, kS},   {kR, kR},   {kS, kC},   {0, 1},  {-kS, kC}, {-kR, kR}, {-kC, kS},
    {-1, 0}, {-kC, -kS}, {-kR, -kR}, {-kS, -kC}, {0, -1}, {kS, -kC}, {kR, -kR}, {kC, -kS}};

// The lattice hash of a corner: key ^ ix * C1 ^ iy * C2, then one xorshift-multiply round; the
// gradient comes from the top four bits, which depend on every input bit. Callers pass the
// coordinate products (a neighbour's is the product plus C), which saves multiplies.
constexpr std::uint64_t kHashX = 0x9E3779B97F4A7C15ull, kHashY = 0xC2B2AE3D27D4EB4Full;

inline double grad_dot(std::uint64_t keyed_y, std::uint64_t hx, double dx, double dy) {
  std::uint64_t h = keyed_y ^ hx;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  const double* g = kGrad[h >> 60];
  return g[0] * dx + g[1] * dy;
}

// floor() without a libm call (baseline x86-64 has no SSE4.1 round instruction); exact for
// |x| < 2^62, far beyond any map.
inline std::int64_t ifloor(double x) {
  const auto i = static_cast<std::int64_t>(x);
  return i - static_cast<std::int64_t>(x < static_cast<double>(i));
}

// Perlin's quintic fade 6t^5 - 15t^4 + 10t^3 (Perlin 2002, "Improving noise"): C2 noise.
inline double fade(double t) {
  return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
}

// 2-D gradient noise in [-1, 1]: the unit-gradient maximum, sqrt(2)/2, is scaled to 1.
inline double noise(std::uint64_t key, double x, double y) {
  const std::int64_t ix = ifloor(x), iy = ifloor(y);
  const double dx = x - static_cast<double>(ix), dy = y - static_cast<double>(iy);
  const double u = fade(dx), v = fade(dy);
  const std::uint64_t hx0 = static_cast<std::uint64_t>(ix) * kHashX, hx1 = hx0 + kHashX;
  const std::uint64_t hy0 = key ^ (static_cast<std::uint64_t>(iy) * kHashY);
  const std::uint64_t hy1 = key ^ (static_cast<std::uint64_t>(iy) * kHashY + kHashY);
  const double n00 = grad_dot(hy0, hx0, dx, dy);
  const double n10 = grad_dot(hy0, hx1, dx - 1.0, dy);
  const double n01 = grad_dot(hy1, hx0, dx, dy - 1.0);
  const double n11 = grad_dot(hy1, hx1, dx - 1.0, dy - 1.0);
  const double a = n00 + u * (n10 - n00), b = n01 + u * (n11 - n01);
  return (a + v * (b - a)) * 1.4142135623730951;
}

// Octave step: scale by the lacunarity and rotate by atan(3/4) (exact 0.8 / 0.6) so that the
// octaves' lattices do not line up and the grid axes do not show.
inline void next_octave(double& x, double& y, double lacunarity) {
  const double nx = (0.8 * x - 0.6 * y) * lacunarity, ny = (0.6 * x + 0.8 * y) * lacunarity;
  x = nx;
  y = ny;
}

// Salts separating the noise fields drawn from one seed.
enum Salt : std::uint64_t { kWarpX = 1, kWarpY = 2, kRange = 3, kRidge = 16 };

struct Keys {
  std::uint64_t warp_x, warp_y, range, ridge[32];
};

Keys make_keys(std::uint64_t seed) {
  Keys k{};
  const std::uint64_t s = mix64(seed ^ 0x5DEECE66Dull);
  k.warp_x = mix64(s + kWarpX);
  k.warp_y = mix64(s + kWarpY);
  k.range = mix64(s + kRange);
  for (std::uint64_t i = 0; i < 32; ++i) k.ridge[i] = mix64(s + kRidge + i);
  return k;
}

// Two-octave fBm in about [-1, 1].
inline double fbm2(std::uint64_t key, double x, double y) {
  double s = noise(key, x, y);
  next_octave(x, y, 2.0);
  s += 0.5 * noise(key ^ 0xA5A5A5A5ull, x, y);
  return s / 1.5;
}

// The octave whose noise varies the palette's tones: ~750 m wavelength with the defaults.
constexpr int kVariationOctave = 4;

struct Sample {
  double height_m;
  double variation;
};

// The slowly varying fields (domain warp, mountain-range mask) are evaluated on a coarse lattice
// in map coordinates, every `step` texels, and interpolated bilinearly: they vary over >= 12 km,
// so an ~80 m lattice changes heights by well under 0.1 m and saves 6 of 15 noise evaluations
// per texel. The lattice is fixed in map coordinates, so the result still depends on (x, y) only.
struct Coarse {
  double wx, wy, range;
};

inline std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  return a / b - static_cast<std::int64_t>((a % b != 0) && ((a < 0) != (b < 0)));
}

inline Coarse bilinear(const Coarse& c00, const Coarse& c10, const Coarse& c01, const Coarse& c11,
                       double fx, double fy) {
  auto f = [&](double Coarse::*m) {
    const double a = c00.*m + fx * (c10.*m - c00.*m), b = c01.*m + fx * (c11.*m - c01.*m);
    return a + fy * (b - a);
  };
  return {f(&Coarse::wx), f(&Coarse::wy), f(&Coarse::range)};
}

// Musgrave's ridged multifractal: each octave's ridge (1 - |n|)^2 is weighted by the previous
// octave's signal (times 2, clamped), so detail gathers on the ridges and the valleys stay
// smooth. Normalised by the sum of amplitudes, squared (broad valleys, rarer peaks) and scaled
// between the lowland and the mountain relief by the range mask.
struct Shape {
  const FractalParams& p;
  Keys keys;
  double k_feature, k_range, amp_sum;
  int step;

  explicit Shape(const FractalParams& params)
      : p(params),
        keys(make_keys(params.seed)),
        k_feature(params.spacing_m / params.feature_size_m),
        k_range(params.spacing_m / params.range_size_m),
        step(std::clamp(static_cast<int>(80.0 / params.spacing_m), 1, 16)) {
    amp_sum = 0.0;
    double a = 1.0;
    for (int i = 0; i < p.octaves; ++i, a *= p.gain) amp_sum += a;
  }

  // The coarse fields at lattice node (X, Y), in texels.
  Coarse coarse(std::int64_t X, std::int64_t Y) const {
    const double px = static_cast<double>(X) * k_feature, py = static_cast<double>(Y) * k_feature;
    const double rx = static_cast<double>(X) * k_range, ry = static_cast<double>(Y) * k_range;
    return {p.warp * fbm2(keys.warp_x, 0.5 * px, 0.5 * py),
            p.warp * fbm2(keys.warp_y, 0.5 * px, 0.5 * py), fbm2(keys.range, rx, ry)};
  }

  // Interpolation weight of x between its lattice nodes.
  double frac(std::int64_t x, std::int64_t node) const {
    return static_cast<double>(x - node) / static_cast<double>(step);
  }

  Sample operator()(std::int64_t x, std::int64_t y, const Coarse& c) const {
    double px = static_cast<double>(x) * k_feature + c.wx;
    double py = static_cast<double>(y) * k_feature + c.wy;
    double sum = 0.0, amp = 1.0, weight = 1.0, variation = 0.0;
    for (int i = 0; i < p.octaves; ++i) {
      const double n = noise(keys.ridge[i], px, py);
      if (i == kVariationOctave || (i == p.octaves - 1 && i < kVariationOctave)) variation = n;
      double s = 1.0 - std::fabs(n);
      s *= s * weight;
      weight = std::min(2.0 * s, 1.0);  // s >= 0; min, not clamp: no branch
      sum += s * amp;
      amp *= p.gain;
      next_octave(px, py, p.lacunarity);
    }
    const double ridge = sum / amp_sum;
    const double t = std::clamp((c.range + 0.25) / 0.6, 0.0, 1.0);
    const double mask = t * t * (3.0 - 2.0 * t);
    const double shape = ridge * ridge * (p.lowland_relief + (1.0 - p.lowland_relief) * mask);
    return {p.base_m + p.relief_m * shape, variation};
  }

  // One vertex, computing its four lattice nodes (tools and tests; rows use a cache).
  Sample at(std::int64_t x, std::int64_t y) const {
    const std::int64_t X = floor_div(x, step) * step, Y = floor_div(y, step) * step;
    const Coarse c = bilinear(coarse(X, Y), coarse(X + step, Y), coarse(X, Y + step),
                              coarse(X + step, Y + step), frac(x, X), frac(y, Y));
    return (*this)(x, y, c);
  }
};

// ---- palette -------------------------------------------------------------------------------

inline double smoothstep(double e0, double e1, double v) {
  const double t = std::clamp((v - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

struct Rgb {
  double r, g, b;
};
inline Rgb lerp(const Rgb& a, const Rgb& b, double t) {
  return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t};
}

// Tones: design choices, read off typical natural-colour satellite imagery (lake water,
// dry sand, forest and alpine meadow greens, grey-brown rock, snow).
constexpr Rgb kShallow{0.17, 0.36, 0.47}, kDeep{0.07, 0.17, 0.32};
constexpr Rgb kSand{0.76, 0.69, 0.50};
constexpr Rgb kForest{0.20, 0.34, 0.12}, kMeadow{0.42, 0.46, 0.24};
constexpr Rgb kRock{0.46, 0.42, 0.38};
constexpr Rgb kSnow{0.94, 0.95, 0.98};

// Boundaries (design choices): sand up to 6 m above the water on slopes under ~14 degrees;
// bare rock from slope 0.6 (31 degrees) to 0.9 (42 degrees), steeper near the snow line; snow
// over a 120 m band around the snow line, sliding off slopes over ~45 degrees.
constexpr double kBeachM = 6.0, kSandSlope0 = 0.18, kSandSlope1 = 0.30;
constexpr double kRockSlope0 = 0.6, kRockSlope1 = 0.9;
constexpr double kSnowBandM = 60.0, kSnowSlope0 = 0.9, kSnowSlope1 = 1.2;
constexpr double kWaterDepthM = 40.0;

struct Weights {
  bool water = false;
  double depth = 0, rock = 0, sand = 0, snow = 0, alpine = 0;
};

Weights cover_weights(double h, double slope, double water, double snow, double variation) {
  Weights w;
  if (h <= water) {
    w.water = true;
    w.depth = smoothstep(0.0, kWaterDepthM, water - h);
    return w;
  }
  const bool has_snow = std::isfinite(snow);
  const double near_snow = has_snow ? smoothstep(snow - 400.0, snow, h) : 0.0;
  w.alpine = has_snow ? smoothstep(snow - 700.0, snow - 150.0, h) : 0.0;
  w.rock = smoothstep(kRockSlope0, kRockSlope1, slope + 0.35 * near_snow);
  if (std::isfinite(water))
    w.sand = (1.0 - smoothstep(0.0, kBeachM, h - water)) *
             (1.0 - smoothstep(kSandSlope0, kSandSlope1, slope));
  if (has_snow)
    w.snow = smoothstep(snow - kSnowBandM, snow + kSnowBandM, h + 80.0 * variation) *
             (1.0 - smoothstep(kSnowSlope0, kSnowSlope1, slope));
  return w;
}

void check_map_size(const char* what, int v) {
  if (v < 4 || v > 65536)
    throw std::invalid_argument(
        fmt::format("fractal terrain: {} = {} is outside [4, 65536]", what, v));
}

void check_positive(const char* what, double v) {
  if (!std::isfinite(v) || v <= 0.0)
    throw std::invalid_argument(
        fmt::format("fractal terrain: {} = {} must be finite and > 0", what, v));
}

void check_range(const char* what, double v, double lo, double hi) {
  if (!std::isfinite(v) || v < lo || v > hi)
    throw std::invalid_argument(
        fmt::format("fractal terrain: {} = {} is outside [{}, {}]", what, v, lo, hi));
}

Window resolve_crop(const FractalParams& p, Window crop) {
  if (crop.whole()) return {0, 0, p.width, p.height};
  if (crop.w < 4 || crop.h < 4 || crop.x < 0 || crop.y < 0 ||
      static_cast<long long>(crop.x) + crop.w > p.width ||
      static_cast<long long>(crop.y) + crop.h > p.height)
    throw std::invalid_argument(fmt::format(
        "fractal terrain: crop window x={} y={} w={} h={} is not a window of at least 4x4 "
        "texels inside the {}x{} map",
        crop.x, crop.y, crop.w, crop.h, p.width, p.height));
  return crop;
}

// Rows [row0, row1) of the crop `c`: each texel from the shape at its own vertex and at its
// four neighbours (central differences), so every texel depends on (p, x, y) only.
void generate_rows(const FractalParams& p, const Shape& shape, Window c, int row0, int row1,
                   Texel* out) {
  const int n = c.w + 2;
  const auto sz = static_cast<std::size_t>(n);
  // Rolling rows y-1, y, y+1 of heights (and the middle row's tone variation).
  std::vector<double> h0(sz), h1(sz), h2(sz), v0(sz), v1(sz), v2(sz);
  // Two cached rows of coarse lattice nodes covering columns c.x - 1 .. c.x + c.w.
  const std::int64_t step = shape.step;
  const std::int64_t node0 = floor_div(c.x - 1, step);
  const auto nodes = static_cast<std::size_t>(floor_div(c.x + c.w, step) - node0 + 2);
  std::vector<Coarse> lo(nodes), hi(nodes);
  std::int64_t lo_y = std::numeric_limits<std::int64_t>::min(), hi_y = lo_y;
  auto lattice_row = [&](std::vector<Coarse>& row, std::int64_t Y) {
    for (std::size_t j = 0; j < nodes; ++j)
      row[j] = shape.coarse((node0 + static_cast<std::int64_t>(j)) * step, Y);
  };
  auto fill = [&](std::vector<double>& h, std::vector<double>& v, std::int64_t y) {
    const std::int64_t Y = floor_div(y, step) * step;
    if (lo_y != Y) {
      if (hi_y == Y) {
        std::swap(lo, hi);
        lo_y = Y;
      } else {
        lattice_row(lo, Y);
        lo_y = Y;
      }
      lattice_row(hi, Y + step);
      hi_y = Y + step;
    }
    const double fy = shape.frac(y, Y);
    for (int i = 0; i < n; ++i) {
      const std::int64_t x = c.x + i - 1;
      const std::int64_t X = floor_div(x, step);
      const auto j = static_cast<std::size_t>(X - node0);
      const Coarse cc = bilinear(lo[j], lo[j + 1], hi[j], hi[j + 1], shape.frac(x, X * step), fy);
      const Sample s = shape(x, y, cc);
      h[static_cast<std::size_t>(i)] = s.height_m;
      v[static_cast<std::size_t>(i)] = s.variation;
    }
  };
  fill(h0, v0, c.y + row0 - 1);
  fill(h1, v1, c.y + row0);
  const double inv2s = 1.0 / (2.0 * p.spacing_m);
  for (int r = row0; r < row1; ++r) {
    tlm::checkpoint("generating the terrain",
                    static_cast<double>(r - row0) / static_cast<double>(row1 - row0));
    fill(h2, v2, c.y + r + 1);
    Texel* row = out + static_cast<std::size_t>(r) * static_cast<std::size_t>(c.w);
    for (int i = 1; i <= c.w; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double h = h1[k];
      const double gx = (h1[k + 1] - h1[k - 1]) * inv2s, gy = (h2[k] - h0[k]) * inv2s;
      const double slope = std::sqrt(gx * gx + gy * gy);
      const std::uint16_t colour = terrain_colour(h, slope, p.water_level_m, p.snow_line_m, v1[k]);
      const double flat = std::max(h, p.water_level_m);
      const double units = std::clamp(std::round(flat / p.height_scale_m), 0.0, 65535.0);
      row[i - 1] = make_texel(static_cast<std::uint16_t>(units), colour);
    }
    std::swap(h0, h1);
    std::swap(h1, h2);
    std::swap(v0, v1);
    std::swap(v1, v2);
  }
}

}  // namespace

const char* to_string(Cover c) {
  switch (c) {
    case Cover::water:
      return "water";
    case Cover::sand:
      return "sand";
    case Cover::vegetation:
      return "vegetation";
    case Cover::rock:
      return "rock";
    case Cover::snow:
      return "snow";
  }
  return "?";
}

Cover terrain_cover(double height_m, double slope, double water_level_m, double snow_line_m) {
  const Weights w = cover_weights(height_m, slope, water_level_m, snow_line_m, 0.0);
  if (w.water) return Cover::water;
  // The palette blends vegetation -> rock -> sand -> snow; the final share of each:
  const double snow = w.snow, sand = w.sand * (1.0 - w.snow);
  const double rock = w.rock * (1.0 - w.sand) * (1.0 - w.snow);
  const double veg = (1.0 - w.rock) * (1.0 - w.sand) * (1.0 - w.snow);
  const double best = std::max({snow, sand, rock, veg});
  if (best == snow) return Cover::snow;
  if (best == sand) return Cover::sand;
  if (best == rock) return Cover::rock;
  return Cover::vegetation;
}

std::uint16_t terrain_colour(double height_m, double slope, double water_level_m,
                             double snow_line_m, double variation) {
  const double v = std::clamp(variation, -1.0, 1.0);
  const Weights w = cover_weights(height_m, slope, water_level_m, snow_line_m, v);
  Rgb c;
  if (w.water) {
    c = lerp(kShallow, kDeep, w.depth);
  } else {
    // Forest on gentle ground, drier meadow tones on steeper and higher ground.
    const double dry = 0.45 * smoothstep(0.15, 0.55, slope);
    Rgb veg = lerp(kForest, kMeadow, std::clamp(w.alpine + dry + 0.25 * v, 0.0, 1.0));
    veg = {veg.r * (1.0 + 0.12 * v), veg.g * (1.0 + 0.08 * v), veg.b};
    const Rgb rock{kRock.r + 0.05 * v, kRock.g + 0.04 * v, kRock.b + 0.03 * v};
    c = lerp(veg, rock, w.rock);
    c = lerp(c, kSand, w.sand);
    c = lerp(c, kSnow, w.snow);
  }
  return pack565(static_cast<float>(c.r), static_cast<float>(c.g), static_cast<float>(c.b));
}

double palette_variation(double x_m, double y_m) {
  constexpr std::uint64_t kKey = 0x7E55E11A7EDull;  // any fixed key
  double x = x_m / 800.0, y = y_m / 800.0, sum = 0.0, amp = 1.0;
  for (int i = 0; i < 3; ++i, amp *= 0.5) {
    sum += amp * noise(mix64(kKey + static_cast<std::uint64_t>(i)), x, y);
    next_octave(x, y, 2.0);
  }
  return std::clamp(sum / 1.75, -1.0, 1.0);
}

double fractal_height_m(const FractalParams& p, int x, int y) {
  return Shape(p).at(x, y).height_m;
}

TerrainInfo fractal_info(const FractalParams& p, Window crop) {
  check_map_size("width", p.width);
  check_map_size("height", p.height);
  check_positive("spacing_m", p.spacing_m);
  check_positive("height_scale_m", p.height_scale_m);
  check_positive("relief_m", p.relief_m);
  check_positive("feature_size_m", p.feature_size_m);
  check_positive("range_size_m", p.range_size_m);
  const double top = 65535.0 * p.height_scale_m;
  check_range("base_m", p.base_m, 0.0, top);
  if (p.base_m + p.relief_m > top)
    throw std::invalid_argument(
        fmt::format("fractal terrain: base_m + relief_m = {} m exceeds the 16-bit height range "
                    "65535 * height_scale_m = {} m",
                    p.base_m + p.relief_m, top));
  if (p.octaves < 1 || p.octaves > 32)
    throw std::invalid_argument(
        fmt::format("fractal terrain: octaves = {} is outside [1, 32]", p.octaves));
  check_range("lacunarity", p.lacunarity, 1.1, 4.0);
  check_range("gain", p.gain, 0.05, 0.95);
  check_range("warp", p.warp, 0.0, 4.0);
  check_range("lowland_relief", p.lowland_relief, 0.0, 1.0);
  check_range("water_level_m", p.water_level_m, 0.0, top);
  check_range("snow_line_m", p.snow_line_m, 0.0, top);
  if (p.threads < 1 || p.threads > 64)
    throw std::invalid_argument(
        fmt::format("fractal terrain: threads = {} is outside [1, 64]", p.threads));
  const Window c = resolve_crop(p, crop);
  TerrainInfo info;
  info.width = c.w;
  info.height = c.h;
  info.spacing_m = p.spacing_m;
  info.height_scale_m = p.height_scale_m;
  info.crop = crop.whole() ? Window{} : c;
  info.source_width = p.width;
  info.source_height = p.height;
  info.source = fmt::format("procedural fractal seed={} {}x{}", p.seed, p.width, p.height);
  return info;
}

void generate_fractal(const FractalParams& p, Window crop, Texel* out) {
  const TerrainInfo info = fractal_info(p, crop);
  if (out == nullptr) throw std::invalid_argument("fractal terrain: output buffer is null");
  const Window c = crop.whole() ? Window{0, 0, p.width, p.height} : crop;
  const Shape shape(p);
  const int threads = std::min(p.threads, info.height);
  if (threads <= 1) {
    generate_rows(p, shape, c, 0, c.h, out);
    return;
  }
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(threads));
  for (int t = 0; t < threads; ++t) {
    const int r0 = static_cast<int>(static_cast<long long>(c.h) * t / threads);
    const int r1 = static_cast<int>(static_cast<long long>(c.h) * (t + 1) / threads);
    pool.emplace_back([&, r0, r1, t, work = tlm::HostWork::current()] {
      tlm::HostWork::Join join(work);  // the run's stop request and progress reach the workers
      try {
        generate_rows(p, shape, c, r0, r1, out);
      } catch (...) {
        errors[static_cast<std::size_t>(t)] = std::current_exception();
      }
    });
  }
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

Terrain generate_fractal(const FractalParams& p, Window crop) {
  Terrain t;
  t.info = fractal_info(p, crop);
  t.texels.resize(static_cast<std::size_t>(t.info.width) * static_cast<std::size_t>(t.info.height));
  generate_fractal(p, crop, t.texels.data());
  return t;
}

}  // namespace rtlm::scenes
