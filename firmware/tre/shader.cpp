#include "firmware/tre/shader.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/geometric.hpp>

namespace rtlm::tre {

namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kSqrt1_2 = 0.70710678f;
constexpr float kSqrt2 = 1.41421356f;

float saturate(float v) {
  return std::min(1.0f, std::max(0.0f, v));
}
// a*(1-t) + b*t rather than a + t*(b-a): exactly b at t = 1 (full haze is exactly the haze colour).
float mix(float a, float b, float t) {
  return a * (1.0f - t) + b * t;
}
Rgb mix(Rgb a, Rgb b, float t) {
  return {mix(a.r, b.r, t), mix(a.g, b.g, t), mix(a.b, b.b, t)};
}
float lerp(float a, float b, float t) {
  return a + t * (b - a);
}

// Integer hash of a lattice corner: odd 32-bit multipliers (any odd constants with well-mixed
// bits serve; these are arbitrary, fixed for determinism) combined by xor, then one
// xorshift-multiply round; the top 3 bits pick one of 8 gradients.
constexpr std::uint32_t kHashX = 0x8da6b343u;
constexpr std::uint32_t kHashY = 0xd8163841u;
constexpr std::uint32_t kHashMix = 0x2c1b3c6du;
constexpr std::uint32_t kOctaveSeed = 0x9e3779b9u;  // golden-ratio increment: decorrelates octaves
constexpr std::uint32_t kBumpSeed = 0xb5297a4du;    // separates the bump field from the clouds

std::uint32_t corner_hash(std::uint32_t a, std::uint32_t c, std::uint32_t seed) {
  std::uint32_t h = a ^ c ^ seed;
  h ^= h >> 16;
  h *= kHashMix;
  return h >> 29;
}

// 8 unit gradients: the axes and the diagonals (Perlin 2002 uses 12 edge directions in 3-D; 8
// is the 2-D analogue and fits one shufb table of 8 floats per component).
constexpr float kGradX[8] = {1, -1, 0, 0, kSqrt1_2, -kSqrt1_2, kSqrt1_2, -kSqrt1_2};
constexpr float kGradY[8] = {0, 0, 1, -1, kSqrt1_2, kSqrt1_2, -kSqrt1_2, -kSqrt1_2};

// Lattice evaluation shared by the two noise functions.
struct Lattice {
  float fx, fy;
  float gx[4], gy[4];  // corners 00, 10, 01, 11
};

Lattice lattice(float x, float y, std::uint32_t seed) {
  // Bounded (and NaN-safe: fmin/fmax drop a NaN) so the int conversion is defined.
  x = std::fmax(std::fmin(x, 1e9f), -1e9f);
  y = std::fmax(std::fmin(y, 1e9f), -1e9f);
  const float x0 = std::floor(x), y0 = std::floor(y);
  Lattice l;
  l.fx = x - x0;
  l.fy = y - y0;
  const auto xi = static_cast<std::uint32_t>(static_cast<std::int32_t>(x0));
  const auto yi = static_cast<std::uint32_t>(static_cast<std::int32_t>(y0));
  const std::uint32_t a = xi * kHashX, a1 = a + kHashX;
  const std::uint32_t c = yi * kHashY, c1 = c + kHashY;
  const std::uint32_t h[4] = {corner_hash(a, c, seed), corner_hash(a1, c, seed),
                              corner_hash(a, c1, seed), corner_hash(a1, c1, seed)};
  for (int k = 0; k < 4; ++k) {
    l.gx[k] = kGradX[h[k]];
    l.gy[k] = kGradY[h[k]];
  }
  return l;
}

// Quintic fade 6t^5 - 15t^4 + 10t^3 (Perlin 2002, "Improving noise") and its derivative.
float fade(float t) {
  return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f);
}
float dfade(float t) {
  return 30.0f * t * t * (t * (t - 2.0f) + 1.0f);
}

// The ray eye + s*dir crosses the cloud layer at s in (0, smax]: the density there, else 0.
// `s_out` receives the crossing distance (smax when there is none).
float cloud_crossing(const ShadeParams& p, glm::vec3 eye, glm::vec3 dir, float smax, float* s_out) {
  *s_out = smax;
  const float dz = p.cloud_height - eye.z;
  if (!(dir.z * dz > 0.0f)) return 0.0f;
  const float s = dz / dir.z;
  if (!(s <= smax)) return 0.0f;
  *s_out = s;
  return cloud_density(p, eye.x + s * dir.x, eye.y + s * dir.y);
}

void check_range(const char* name, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi))
    throw std::invalid_argument(
        fmt::format("tre.shade.{} = {} is out of range [{}, {}]", name, v, lo, hi));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Parameters

namespace {
Rgb declare_rgb(tlm::ParamRegistry& reg, const std::string& name, Rgb d, const std::string& what) {
  Rgb c;
  c.r = static_cast<float>(reg.get_double(name + ".r", d.r, 0.0, 1.0, "", what + ", red"));
  c.g = static_cast<float>(reg.get_double(name + ".g", d.g, 0.0, 1.0, "", what + ", green"));
  c.b = static_cast<float>(reg.get_double(name + ".b", d.b, 0.0, 1.0, "", what + ", blue"));
  return c;
}
}  // namespace

ShadeParams ShadeParams::declare(tlm::ParamRegistry& reg, const std::string& prefix) {
  const ShadeParams d;
  ShadeParams p;
  const auto dbl = [&](const char* name, float def, double lo, double hi, const char* unit,
                       const std::string& desc) {
    return static_cast<float>(reg.get_double(prefix + "." + name, def, lo, hi, unit, desc));
  };
  // The paper gives the feature list and the benchmark's haze distance; every other default is
  // assumed (chosen for a plausible daylight image) and says so.
  p.sun_azimuth_deg = dbl("sun_azimuth_deg", d.sun_azimuth_deg, -360, 360, "deg",
                          "sun compass heading from +x (east) towards +y (south); assumed");
  p.sun_elevation_deg = dbl("sun_elevation_deg", d.sun_elevation_deg, -90, 90, "deg",
                            "sun elevation above the horizon (the client's 'sun angle'); assumed");
  p.sun_intensity =
      dbl("sun_intensity", d.sun_intensity, 0, 10, "", "diffuse light scale; assumed");
  p.ambient = dbl("ambient", d.ambient, 0, 10, "", "ambient light scale (sky colour); assumed");
  p.sun_color = declare_rgb(reg, prefix + ".sun_color", d.sun_color, "sun colour; assumed");
  p.sky_zenith =
      declare_rgb(reg, prefix + ".sky_zenith", d.sky_zenith, "sky colour at the zenith; assumed");
  p.sky_exponent = dbl("sky_exponent", d.sky_exponent, 0.01, 100, "",
                       "sky = mix(haze colour, zenith colour, dir.z^exponent); assumed");
  p.sun_disc_deg =
      dbl("sun_disc_deg", d.sun_disc_deg, 0, 45, "deg",
          "angular radius of the drawn sun (the real sun's is 0.27 deg; enlarged to be "
          "visible at 720p); assumed");
  p.halo_strength =
      dbl("halo_strength", d.halo_strength, 0, 10, "", "sun halo brightness; assumed");
  p.halo_exponent =
      dbl("halo_exponent", d.halo_exponent, 1, 1e5, "",
          "halo = strength * cos(angle to sun)^exponent (narrower when larger); assumed");
  p.bump_amplitude =
      dbl("bump_amplitude", d.bump_amplitude, 0, 100, "map units",
          "height of the procedural bump field (Blinn 1978 normal perturbation); assumed");
  p.bump_frequency =
      dbl("bump_frequency", d.bump_frequency, 1e-4, 100, "1/map step",
          "bump noise cycles per map step (above the texel rate: sub-texel detail); assumed");
  p.bump_fade_steps =
      dbl("bump_fade_steps", d.bump_fade_steps, 1, 1e6, "map steps",
          "distance at which bumps have faded out (limits their aliasing); assumed");
  p.haze_color =
      declare_rgb(reg, prefix + ".haze_color", d.haze_color, "haze (and horizon) colour; assumed");
  p.haze_steps = dbl("haze_steps", d.haze_steps, 1, 1e7, "map steps",
                     "map steps to full haze (Minor et al. 2005 benchmark: 2048 = 20 km at 10 m)");
  p.haze_exponent =
      dbl("haze_exponent", d.haze_exponent, 0.1, 100, "",
          "haze = 1 - (1 - t/haze_steps)^exponent: non-linear, full at haze_steps; assumed");
  p.fog_color = declare_rgb(reg, prefix + ".fog_color", d.fog_color, "ground fog colour; assumed");
  p.fog_density = dbl("fog_density", d.fog_density, 0, 100, "1/map step",
                      "ground-fog extinction per map step at fog_base (0: no fog); assumed");
  p.fog_base =
      dbl("fog_base", d.fog_base, -1e6, 1e6, "map units", "height of fog_density; assumed");
  p.fog_falloff = dbl("fog_falloff", d.fog_falloff, 1e-3, 1e6, "map units",
                      "fog scale height: density * exp(-(z - fog_base) / falloff); assumed");
  p.cloud_height = dbl("cloud_height", d.cloud_height, -1e6, 1e6, "map units",
                       "height of the cloud layer (3.5 km at 10 m map steps); assumed");
  p.cloud_scale = dbl("cloud_scale", d.cloud_scale, 1, 1e7, "map units",
                      "size of the first (largest) cloud octave; assumed");
  p.cloud_octaves =
      static_cast<int>(reg.get_int(prefix + ".cloud_octaves", d.cloud_octaves, 0, 12, "",
                                   "octaves of Perlin noise in the clouds (0: none; the paper: "
                                   "'multiple'); assumed"));
  p.cloud_lacunarity = dbl("cloud_lacunarity", d.cloud_lacunarity, 1, 8, "",
                           "frequency ratio between octaves (Perlin's usual 2); assumed");
  p.cloud_gain = dbl("cloud_gain", d.cloud_gain, 0, 1, "",
                     "amplitude ratio between octaves (usual 0.5); assumed");
  p.cloud_coverage = dbl("cloud_coverage", d.cloud_coverage, 0, 1, "",
                         "fraction of sky covered (0: clear, 1: overcast); assumed");
  p.cloud_sharpness =
      dbl("cloud_sharpness", d.cloud_sharpness, 0.01, 1000, "", "contrast of cloud edges; assumed");
  p.cloud_shadow =
      dbl("cloud_shadow", d.cloud_shadow, 0, 1, "",
          "fraction of sunlight a full cloud takes from the ground; 0 (off): the paper "
          "lists clouds, not their shadows, and a shadow doubles the terrain shading cost");
  p.cloud_visibility = dbl("cloud_visibility", d.cloud_visibility, 1, 1e7, "map steps",
                           "distance at which clouds have faded into the sky (haze law; 4x the "
                           "benchmark's haze_steps, as haze thins with height); assumed");
  p.cloud_color = declare_rgb(reg, prefix + ".cloud_color", d.cloud_color, "cloud colour; assumed");
  p.seed = static_cast<std::uint32_t>(reg.get_int(prefix + ".seed", d.seed, 0, 0xffffffffLL, "",
                                                  "noise seed for bumps and clouds"));
  p.check();
  return p;
}

void ShadeParams::check() const {
  // The same ranges declare() uses (a ShadeParams built in code gets the same checks).
  check_range("sun_azimuth_deg", sun_azimuth_deg, -360, 360);
  check_range("sun_elevation_deg", sun_elevation_deg, -90, 90);
  check_range("sun_intensity", sun_intensity, 0, 10);
  check_range("ambient", ambient, 0, 10);
  for (const auto& [name, c] :
       {std::pair{"sun_color", sun_color}, std::pair{"sky_zenith", sky_zenith},
        std::pair{"haze_color", haze_color}, std::pair{"fog_color", fog_color},
        std::pair{"cloud_color", cloud_color}}) {
    check_range(fmt::format("{}.r", name).c_str(), c.r, 0, 1);
    check_range(fmt::format("{}.g", name).c_str(), c.g, 0, 1);
    check_range(fmt::format("{}.b", name).c_str(), c.b, 0, 1);
  }
  check_range("sky_exponent", sky_exponent, 0.01, 100);
  check_range("sun_disc_deg", sun_disc_deg, 0, 45);
  check_range("halo_strength", halo_strength, 0, 10);
  check_range("halo_exponent", halo_exponent, 1, 1e5);
  check_range("bump_amplitude", bump_amplitude, 0, 100);
  check_range("bump_frequency", bump_frequency, 1e-4, 100);
  check_range("bump_fade_steps", bump_fade_steps, 1, 1e6);
  check_range("haze_steps", haze_steps, 1, 1e7);
  check_range("haze_exponent", haze_exponent, 0.1, 100);
  check_range("fog_density", fog_density, 0, 100);
  check_range("fog_base", fog_base, -1e6, 1e6);
  check_range("fog_falloff", fog_falloff, 1e-3, 1e6);
  check_range("cloud_height", cloud_height, -1e6, 1e6);
  check_range("cloud_scale", cloud_scale, 1, 1e7);
  check_range("cloud_octaves", cloud_octaves, 0, 12);
  check_range("cloud_lacunarity", cloud_lacunarity, 1, 8);
  check_range("cloud_gain", cloud_gain, 0, 1);
  check_range("cloud_coverage", cloud_coverage, 0, 1);
  check_range("cloud_sharpness", cloud_sharpness, 0.01, 1000);
  check_range("cloud_shadow", cloud_shadow, 0, 1);
  check_range("cloud_visibility", cloud_visibility, 1, 1e7);
}

glm::vec3 ShadeParams::sun_dir() const {
  const float az = sun_azimuth_deg * (kPi / 180.0f), el = sun_elevation_deg * (kPi / 180.0f);
  return {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
}

// ---------------------------------------------------------------------------------------------
// Noise and atmosphere

float gradient_noise(float x, float y, std::uint32_t seed) {
  const Lattice l = lattice(x, y, seed);
  const float fx = l.fx, fy = l.fy;
  const float n00 = l.gx[0] * fx + l.gy[0] * fy;
  const float n10 = l.gx[1] * (fx - 1.0f) + l.gy[1] * fy;
  const float n01 = l.gx[2] * fx + l.gy[2] * (fy - 1.0f);
  const float n11 = l.gx[3] * (fx - 1.0f) + l.gy[3] * (fy - 1.0f);
  const float u = fade(fx), v = fade(fy);
  const float k1 = n10 - n00, k2 = n01 - n00, k3 = n00 - n10 - n01 + n11;
  // 2-D gradient noise with unit gradients peaks at sqrt(1/2); scaled to [-1, 1].
  return kSqrt2 * (n00 + u * k1 + v * k2 + u * v * k3);
}

Noise2 gradient_noise_grad(float x, float y, std::uint32_t seed) {
  const Lattice l = lattice(x, y, seed);
  const float fx = l.fx, fy = l.fy;
  const float n00 = l.gx[0] * fx + l.gy[0] * fy;
  const float n10 = l.gx[1] * (fx - 1.0f) + l.gy[1] * fy;
  const float n01 = l.gx[2] * fx + l.gy[2] * (fy - 1.0f);
  const float n11 = l.gx[3] * (fx - 1.0f) + l.gy[3] * (fy - 1.0f);
  const float u = fade(fx), v = fade(fy), du = dfade(fx), dv = dfade(fy);
  const float k1 = n10 - n00, k2 = n01 - n00, k3 = n00 - n10 - n01 + n11;
  const float uv = u * v;
  Noise2 r;
  r.v = kSqrt2 * (n00 + u * k1 + v * k2 + uv * k3);
  // d/dx of the bilinear blend of the corner dot products: the blend of the gradients' x
  // components plus the fade's derivative times the blend's difference across x.
  const float ax = l.gx[1] - l.gx[0], bx = l.gx[2] - l.gx[0],
              cx = l.gx[0] - l.gx[1] - l.gx[2] + l.gx[3];
  const float ay = l.gy[1] - l.gy[0], by = l.gy[2] - l.gy[0],
              cy = l.gy[0] - l.gy[1] - l.gy[2] + l.gy[3];
  r.dx = kSqrt2 * (l.gx[0] + u * ax + v * bx + uv * cx + du * (k1 + v * k3));
  r.dy = kSqrt2 * (l.gy[0] + u * ay + v * by + uv * cy + dv * (k2 + u * k3));
  return r;
}

float cloud_density(const ShadeParams& p, float x, float y) {
  if (p.cloud_octaves <= 0 || p.cloud_coverage <= 0.0f) return 0.0f;
  float sum = 0.0f, norm = 0.0f, amp = 1.0f, freq = 1.0f / p.cloud_scale;
  for (int k = 0; k < p.cloud_octaves; ++k) {
    // A per-octave offset keeps the octaves' lattice zeros from lining up at the origin.
    const float o = static_cast<float>(k) * 0.371f;
    sum += amp * gradient_noise(x * freq + o, y * freq - o,
                                p.seed + static_cast<std::uint32_t>(k + 1) * kOctaveSeed);
    norm += amp;
    amp *= p.cloud_gain;
    freq *= p.cloud_lacunarity;
  }
  const float n = sum / norm;  // in [-1, 1]
  // coverage 0 -> <= 0 everywhere (clear), 1 -> >= 0 everywhere (overcast).
  return saturate((n * 0.5f + 0.5f + p.cloud_coverage - 1.0f) * p.cloud_sharpness);
}

namespace {
// The non-linear fade of haze: 0 at the eye, exactly 1 from `steps` on.
float fade_fraction(float t, float steps, float exponent) {
  const float s = saturate(t / steps);
  return 1.0f - std::pow(1.0f - s, exponent);
}
}  // namespace

float haze_fraction(const ShadeParams& p, float t) {
  return fade_fraction(t, p.haze_steps, p.haze_exponent);
}

float fog_fraction(const ShadeParams& p, glm::vec3 eye, glm::vec3 dir, float t) {
  if (p.fog_density <= 0.0f || !(t > 0.0f)) return 0.0f;
  // Density rho(z) = fog_density * exp(-(z - base) / H); along z(s) = z0 + s*dir.z the optical
  // depth over [0, t] is rho(z0) * t * (1 - exp(-k)) / k with k = t*dir.z/H (k -> 0: rho(z0)*t).
  // Exponents are clamped so that float exp neither overflows nor underflows to a NaN.
  const float inv_h = 1.0f / p.fog_falloff;
  const float e0 = std::exp(std::clamp(-(eye.z - p.fog_base) * inv_h, -80.0f, 30.0f));
  const float k = t * dir.z * inv_h;
  float g;
  if (std::fabs(k) > 1e-3f) {
    const float e1 = std::exp(std::clamp(-k, -80.0f, 30.0f));
    g = (1.0f - e1) / k;
  } else {
    g = 1.0f - 0.5f * k;
  }
  const float depth = p.fog_density * t * e0 * g;
  return 1.0f - std::exp(-depth);
}

// ---------------------------------------------------------------------------------------------
// The shader

Rgb shade_window(const ShadeParams& p, const ShadeWindow& w, const ShadeInput& in) {
  const float fx = saturate(in.hit.x - static_cast<float>(w.cx));
  const float fy = saturate(in.hit.y - static_cast<float>(w.cy));

  // 1. Surface gradient: central differences at the cell's vertices (window indices 1, 2),
  //    bilinearly interpolated at the hit.
  float gx[2][2], gy[2][2];
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 2; ++i) {
      gx[j][i] = (w.h[j + 1][i + 2] - w.h[j + 1][i]) * w.inv_dx[i];
      gy[j][i] = (w.h[j + 2][i + 1] - w.h[j][i + 1]) * w.inv_dy[j];
    }
  }
  float sx = lerp(lerp(gx[0][0], gx[0][1], fx), lerp(gx[1][0], gx[1][1], fx), fy);
  float sy = lerp(lerp(gy[0][0], gy[0][1], fx), lerp(gy[1][0], gy[1][1], fx), fy);

  // 3. Bump mapping: the gradient of bump_amplitude * noise(f * x, f * y) added to the surface
  //    gradient, fading out with distance.
  const float fade_b = saturate(1.0f - in.t / p.bump_fade_steps);
  const float bamp = p.bump_amplitude * p.bump_frequency * fade_b;
  const Noise2 nb = gradient_noise_grad(in.hit.x * p.bump_frequency, in.hit.y * p.bump_frequency,
                                        p.seed ^ kBumpSeed);
  sx += bamp * nb.dx;
  sy += bamp * nb.dy;
  const glm::vec3 n = glm::normalize(glm::vec3(-sx, -sy, 1.0f));

  // 2. Texture: bilinear over the 2x2 colours.
  float albedo[3];
  for (int c = 0; c < 3; ++c)
    albedo[c] = lerp(lerp(w.rgb[0][0][c], w.rgb[0][1][c], fx),
                     lerp(w.rgb[1][0][c], w.rgb[1][1][c], fx), fy);

  // 4. Diffuse + ambient; clouds between the hit and the sun take away cloud_shadow of the sun.
  const glm::vec3 L = p.sun_dir();
  // A sun below the horizon lights nothing directly (a steep slope could face it, but the
  // horizon is in the way); this is a per-frame constant.
  float sun = L.z > 0.0f ? std::max(0.0f, glm::dot(n, L)) * p.sun_intensity : 0.0f;
  if (p.cloud_shadow > 0.0f && p.cloud_coverage > 0.0f && p.cloud_octaves > 0) {
    float s;
    sun *= 1.0f - p.cloud_shadow * cloud_crossing(p, in.hit, L, 1e30f, &s);
  }
  const float amb = 0.5f * p.ambient;  // the ambient sky: half haze colour, half zenith colour
  Rgb col{albedo[0] * (amb * (p.haze_color.r + p.sky_zenith.r) + sun * p.sun_color.r),
          albedo[1] * (amb * (p.haze_color.g + p.sky_zenith.g) + sun * p.sun_color.g),
          albedo[2] * (amb * (p.haze_color.b + p.sky_zenith.b) + sun * p.sun_color.b)};

  // 7. Ground fog along the ray.
  col = mix(col, p.fog_color, fog_fraction(p, in.eye, in.dir, in.t));

  // 8. Clouds between the eye and the hit (the eye above the layer), faded at their distance.
  if (p.cloud_coverage > 0.0f && p.cloud_octaves > 0 && in.eye.z > p.cloud_height) {
    float s;
    const float c = cloud_crossing(p, in.eye, in.dir, in.t, &s);
    col =
        mix(col, p.cloud_color, c * (1.0f - fade_fraction(s, p.cloud_visibility, p.haze_exponent)));
  }

  // 6. Haze: exactly the haze colour from haze_steps on.
  col = mix(col, p.haze_color, haze_fraction(p, in.t));
  return {saturate(col.r), saturate(col.g), saturate(col.b)};
}

Rgb shade_sky(const ShadeParams& p, glm::vec3 eye, glm::vec3 dir) {
  const glm::vec3 L = p.sun_dir();
  // Sky gradient: the haze colour at and below the horizon (where full-haze terrain meets it),
  // the zenith colour overhead.
  const float up = std::pow(saturate(dir.z), p.sky_exponent);
  Rgb col = mix(p.haze_color, p.sky_zenith, up);
  // 5. Sun halo and disc.
  const float ca = glm::dot(dir, L);
  const float halo = p.halo_strength * std::pow(saturate(ca), p.halo_exponent);
  col = {col.r + halo * p.sun_color.r, col.g + halo * p.sun_color.g, col.b + halo * p.sun_color.b};
  // The disc adds the sun's colour on top of sky and halo (saturating, the brightest thing in
  // view).
  if (ca >= std::cos(p.sun_disc_deg * (kPi / 180.0f)))
    col = {col.r + p.sun_color.r, col.g + p.sun_color.g, col.b + p.sun_color.b};
  // 8. Clouds where the ray crosses the layer, fading into the sky with distance by the haze
  //    law over cloud_visibility (haze is thickest near the ground: a ray up to the clouds
  //    sees farther than one along the ground).
  if (p.cloud_coverage > 0.0f && p.cloud_octaves > 0) {
    float s;
    const float c = cloud_crossing(p, eye, dir, p.cloud_visibility, &s);
    col =
        mix(col, p.cloud_color, c * (1.0f - fade_fraction(s, p.cloud_visibility, p.haze_exponent)));
  }
  return {saturate(col.r), saturate(col.g), saturate(col.b)};
}

// ---------------------------------------------------------------------------------------------
// Operation counts: SPU instructions per 4 samples (a 4-wide SIMD instruction per scalar
// operation above), by SpuOp class. Primitive sequences, as an SPU compiler emits them
// (SPU ISA 1.2; the estimate instructions frest/frsqest are counted with the odd-pipe class
// Shuffle, the 16-bit integer multiplies mpy/mpyh/mpyu with SpFloat, whose even-pipe FP unit
// executes them):
//   add/sub/mul/fma/compare            1 F
//   min or max (fcgt + selb)           1 F + 1 X            saturate/clamp: 2 F + 2 X
//   select (compare + selb)            1 F + 1 X
//   floor (cflts, csflt, fcgt, fs)     4 F + 1 X  (and the integer for hashing)
//   reciprocal (frest, fi, 2 Newton)   3 F + 1 S            divide: 4 F + 1 S
//   rsqrt (frsqest, fi, 3 Newton)      4 F + 1 S
//   exp2 (split, degree-5 poly, shl+a) 8 F + 2 X            exp: +1 F
//   log2 (exponent, mantissa, deg 6)   8 F + 5 X            pow = log2 + mul + exp2 + zero select
//   32-bit integer multiply            3 F + 2 X  (mpyh, mpyh, mpyu, a, a)
// F = SpFloat, X = FixedSimple, S = Shuffle, L = LoadStore. Branches on per-frame constants
// (fog on, clouds on, eye above the cloud layer) are predicted and cost nothing per sample;
// per-sample conditions are computed both ways and selected.

namespace {
constexpr ShadeCost C(double f, double x, double l = 0, double s = 0) {
  return {f, x, l, s, 0};
}
constexpr ShadeCost operator+(ShadeCost a, ShadeCost b) {
  return {a.sp_float + b.sp_float, a.fixed_simple + b.fixed_simple, a.load_store + b.load_store,
          a.shuffle + b.shuffle, a.branch_miss + b.branch_miss};
}
constexpr ShadeCost operator*(double k, ShadeCost a) {
  return {k * a.sp_float, k * a.fixed_simple, k * a.load_store, k * a.shuffle, k * a.branch_miss};
}
constexpr ShadeCost kMinMax = C(1, 1);
constexpr ShadeCost kSaturate = C(2, 2);
constexpr ShadeCost kSelect = C(1, 1);
constexpr ShadeCost kFloor = C(4, 1);
constexpr ShadeCost kRecip = C(3, 0, 0, 1);
constexpr ShadeCost kDivide = C(4, 0, 0, 1);
constexpr ShadeCost kRsqrt = C(4, 0, 0, 1);
constexpr ShadeCost kExp = C(9, 2);
constexpr ShadeCost kPow = C(8, 5) + C(1, 0) + C(8, 2) + kSelect;
constexpr ShadeCost kMul32 = C(3, 2);
constexpr ShadeCost kLerp = C(2, 0);  // fs + fma
constexpr ShadeCost kMix = C(3, 0);   // fs (1-t), fm, fma

// lattice(): bound x, y (4 min/max), 2 floors, 2 fractions (fs), 2 hash products and 2 adds,
// per corner: xor, xor, shift, xor, multiply, shift, then the gradient lookup: shl + a for
// the shufb pattern, 2 shufb (x and y tables of 8 floats each fit one shufb's 32 bytes).
constexpr ShadeCost kLattice = 4.0 * kMinMax + 2.0 * kFloor + C(2, 0) + 2.0 * kMul32 + C(0, 2) +
                               4.0 * (C(0, 5) + kMul32 + C(0, 2, 0, 2));
// Corner dot products: 2 fs (fx-1, fy-1), 4 x (fm + fma); fades: 5 F each; k1, k2 (2), k3 (3);
// blend: uv (1), 3 fma; the sqrt(2) scale (1).
constexpr ShadeCost kNoiseValue = kLattice + C(2 + 8 + 10 + 5 + 4 + 1, 0);
// The gradient adds: 2 fade derivatives (4 F each), gradient differences (5 F per axis),
// per axis 3 fma + 2 fma for the fade-derivative term, 2 scales.
constexpr ShadeCost kNoiseGrad = kNoiseValue + C(8 + 10 + 10 + 2, 0);

ShadeCost cloud_cost(const ShadeParams& p) {
  // The crossing: dz (fs), the test (fm + compare + selb), the divide, the limit test (select),
  // the crossing point (2 fma); per octave: 2 fma for the coordinates, the seed add (1 X),
  // the noise, an fma for the sum (amplitudes and frequencies are per-frame constants);
  // the normalisation (fm), the coverage map (fma, fa, fm) and the saturate.
  const double oct = p.cloud_octaves;
  return C(1, 0) + C(2, 1) + kDivide + kSelect + C(2, 0) + oct * (C(2, 1) + kNoiseValue + C(1, 0)) +
         C(4, 0) + kSaturate;
}
// t * (1 / steps) (a per-frame constant), saturate, 1 - s, pow, 1 - pow.
ShadeCost haze_cost() {
  return C(1, 0) + kSaturate + C(1, 0) + kPow + C(1, 0);
}
}  // namespace

ShadeCost shade_terrain_cost(const ShadeParams& p, bool eye_above_clouds) {
  // Fetch. Per row of the window, once per 4 samples (vector over the samples): the clamped row
  // (2 integer min/max: 4 X), row * stride (1 F, mpy) + x (1 X). Per row and sample (scalar
  // addressing): the address to the preferred slot (rotqby, 1 S), an unaligned quadword
  // (2 lqx + 1 shufb). Then one vector per texel position: a 4x4 transpose (8 shufb) per row.
  ShadeCost c = 4.0 * C(1, 5) + 16.0 * C(0, 0, 2, 2) + C(0, 0, 0, 4 * 8);
  // The hit cell: 2 floors, 2 clamps; 16 heights (and, csflt, fm); 4 colours x 3 channels
  // (shift, and, csflt, fm); the 4 central-difference spacings (sub, csflt, reciprocal, select).
  c = c + 2.0 * kFloor + 2.0 * kSaturate + 16.0 * C(2, 1) + 12.0 * C(2, 2) +
      4.0 * (C(1, 1) + kRecip + kSelect);
  // shade_window: fractions (2 csflt, 2 fs, 2 saturate); 8 central differences (fs + fm); 2 x 3
  // lerps; bump fade (fm, fs, saturate), amplitude (fm), coordinates (2 fm), the seed is a
  // constant; noise with gradient; 2 fma; normalise (3 for the dot, rsqrt, 3 fm; the negations fold
  // into fnms); 9 lerps for the texture; the sun dot (3) and max and scale (fm);
  // lighting: 3 x (fm + fma) with the ambient terms per-frame constants.
  c = c + C(4, 0) + 2.0 * kSaturate + C(16, 0) + 6.0 * kLerp + C(2, 0) + kSaturate + C(1, 0) +
      C(2, 0) + kNoiseGrad + C(2, 0) + C(3, 0) + kRsqrt + C(3, 0) + 9.0 * kLerp + C(3, 0) +
      kMinMax + C(1, 0) + C(6, 0);
  if (p.cloud_shadow > 0.0f && p.cloud_coverage > 0.0f && p.cloud_octaves > 0)
    c = c + cloud_cost(p) + C(2, 0);  // 1 - shadow * c (fnms), sun *= (fm)
  if (p.fog_density > 0.0f) {
    // 1/H is a per-frame constant, e0 too (the eye is); k (2 fm), |k| test (select), e1 (clamp +
    // exp), (1 - e1)/k (fs + divide), the series (fnms), the select, depth (2 fm), 1 - exp(-depth).
    c = c + C(2, 0) + kSelect + kSaturate + kExp + C(1, 0) + kDivide + C(1, 0) + kSelect + C(2, 0) +
        kExp + C(1, 0);
  }
  c = c + 3.0 * kMix;  // the fog mix
  if (eye_above_clouds && p.cloud_coverage > 0.0f && p.cloud_octaves > 0)
    c = c + cloud_cost(p) + haze_cost() + C(2, 0) + 3.0 * kMix;  // c * (1 - haze): fs + fm
  c = c + haze_cost() + 3.0 * kMix + 3.0 * kSaturate;
  return c;
}

ShadeCost shade_sky_cost(const ShadeParams& p) {
  // saturate(dir.z), pow, 3 mixes; the sun dot (3), saturate, pow, fm, 3 fma; the disc: compare,
  // 3 fa, 3 selb; the final 3 saturates.
  ShadeCost c = kSaturate + kPow + 3.0 * kMix + C(3, 0) + kSaturate + kPow + C(1, 0) + C(3, 0) +
                C(1, 0) + C(3, 0) + 3.0 * C(0, 1) + 3.0 * kSaturate;
  if (p.cloud_coverage > 0.0f && p.cloud_octaves > 0)
    c = c + cloud_cost(p) + haze_cost() + C(2, 0) + 3.0 * kMix;  // c * (1 - haze): fs + fm
  return c;
}

}  // namespace rtlm::tre
