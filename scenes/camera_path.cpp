#include "scenes/camera_path.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "tlm/config.hpp"

namespace rtlm::scenes {

namespace {

constexpr int kChannels = 6;  // x, y, z, yaw, pitch, roll

std::array<double, kChannels> channels(const CameraPose& p) {
  return {p.eye.x, p.eye.y, p.eye.z, p.yaw, p.pitch, p.roll};
}

double sign(double v) {
  return static_cast<double>((v > 0.0) - (v < 0.0));
}

// splitmix64 (Steele, Lea, Flood 2014): a small, seedable, portable generator.
struct Rng {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double symmetric() { return 2.0 * uniform() - 1.0; }                        // [-1, 1)
};

void check(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("random camera path: " + what);
}

// The checks random_smooth and RandomFlight share, and the box the path stays in.
struct FlightBox {
  double x0, x1, y0, y1, radius;
};
FlightBox check_random(const TerrainInfo& info, const Texel* texels, std::size_t pitch, const RandomPathParams& rp) {
  const int W = info.width, H = info.height;
  check(W >= 4 && H >= 4 && texels != nullptr && pitch >= static_cast<std::size_t>(W),
        fmt::format("terrain is {}x{} (need at least 4x4 texels)", W, H));
  auto positive = [](const char* name, double v) {
    check(std::isfinite(v) && v > 0.0, fmt::format("{} = {} must be finite and > 0", name, v));
  };
  positive("duration_s", rp.duration_s);
  positive("speed", rp.speed);
  positive("clearance", rp.clearance);
  positive("key_interval_s", rp.key_interval_s);
  positive("max_turn_rate", rp.max_turn_rate);
  check(std::isfinite(rp.margin) && rp.margin >= 0.0,
        fmt::format("margin = {} must be finite and >= 0", rp.margin));
  check(std::isfinite(rp.max_climb) && rp.max_climb >= 0.0 && rp.max_climb <= 1.0,
        fmt::format("max_climb = {} is outside [0, 1]", rp.max_climb));
  check(std::isfinite(rp.max_pitch) && rp.max_pitch >= 0.0 && rp.max_pitch <= 0.5,
        fmt::format("max_pitch = {} rad is outside [0, 0.5]", rp.max_pitch));
  check(std::isfinite(rp.pitch) && rp.pitch >= 0.0 && rp.pitch <= rp.max_pitch,
        fmt::format("pitch = {} rad is outside [0, max_pitch = {}]", rp.pitch, rp.max_pitch));
  check(
      rp.key_interval_s <= rp.duration_s,
      fmt::format("key_interval_s = {} exceeds duration_s = {}", rp.key_interval_s, rp.duration_s));
  check(rp.max_turn_rate * rp.key_interval_s <= 0.5,
        fmt::format("max_turn_rate * key_interval_s = {} rad exceeds 0.5 rad per key (not smooth)",
                    rp.max_turn_rate * rp.key_interval_s));

  // The box the path stays in, and room to turn around in it: a circle of the turn radius
  // R = speed / max_turn_rate needs 2R; steering starts 2R ahead of an edge, so ask for 4R.
  const double x0 = rp.margin, x1 = W - 1 - rp.margin, y0 = rp.margin, y1 = H - 1 - rp.margin;
  const double radius = rp.speed / rp.max_turn_rate;
  check(x1 - x0 >= 4.0 * radius && y1 - y0 >= 4.0 * radius,
        fmt::format("the {}x{} map less a margin of {} leaves {}x{} map units, less than 4 turn "
                    "radii (speed / max_turn_rate = {}) each way; use a bigger map, a slower "
                    "speed or a faster turn rate",
                    W, H, rp.margin, x1 - x0, y1 - y0, radius));

  return {x0, x1, y0, y1, radius};
}

// Hermite tangents of the six channels at key `i` of `n`, from its neighbours (either may be
// absent at the ends): what from_keyframes computes, shared so RandomFlight matches it exactly.
std::array<double, kChannels> key_tangent(Interpolation interp, const Keyframe* prev, const Keyframe& cur,
                                          const Keyframe* next) {
  std::array<double, kChannels> m{};
  const auto c = channels(cur.pose);
  for (std::size_t k = 0; k < kChannels; ++k) {
    if (!prev) {
      m[k] = (channels(next->pose)[k] - c[k]) / (next->time - cur.time);
    } else if (!next) {
      m[k] = (c[k] - channels(prev->pose)[k]) / (cur.time - prev->time);
    } else {
      const double vp = channels(prev->pose)[k], vn = channels(next->pose)[k];
      if (interp == Interpolation::catmull_rom) {
        m[k] = (vn - vp) / (next->time - prev->time);
      } else {
        // Steffen (1990), eq. 11: the parabola's slope, limited by twice the smaller secant.
        const double h0 = cur.time - prev->time, h1 = next->time - cur.time;
        const double s0 = (c[k] - vp) / (cur.time - prev->time), s1 = (vn - c[k]) / (next->time - cur.time);
        const double par = (s0 * h1 + s1 * h0) / (h0 + h1);
        m[k] = (sign(s0) + sign(s1)) * std::min({std::fabs(s0), std::fabs(s1), 0.5 * std::fabs(par)});
      }
    }
  }
  return m;
}

// The cubic Hermite segment from key a to key b (tangents ma, mb) at `time`.
CameraPose hermite(const Keyframe& ka, const Keyframe& kb, const double* ma, const double* mb, double time) {
  const double t0 = ka.time, dt = kb.time - t0;
  const double s = (time - t0) / dt, s2 = s * s, s3 = s2 * s;
  const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2,
               h11 = s3 - s2;
  const auto a = channels(ka.pose), b = channels(kb.pose);
  std::array<double, kChannels> v{};
  for (std::size_t k = 0; k < kChannels; ++k) v[k] = h00 * a[k] + h10 * dt * ma[k] + h01 * b[k] + h11 * dt * mb[k];
  CameraPose p;
  p.eye = {v[0], v[1], v[2]};
  p.yaw = v[3];
  p.pitch = v[4];
  p.roll = v[5];
  return p;
}

// The highest terrain within `clearance` of the box between (ax, ay) and (bx, by), in map units.
double highest_near(const TerrainInfo& info, const Texel* texels, std::size_t pitch, double clearance, double ax,
                    double ay, double bx, double by) {
  const int W = info.width, H = info.height;
  const int ix0 = std::max(0, static_cast<int>(std::floor(std::min(ax, bx) - clearance)));
  const int ix1 = std::min(W - 1, static_cast<int>(std::ceil(std::max(ax, bx) + clearance)));
  const int iy0 = std::max(0, static_cast<int>(std::floor(std::min(ay, by) - clearance)));
  const int iy1 = std::min(H - 1, static_cast<int>(std::ceil(std::max(ay, by) + clearance)));
  std::uint16_t top = 0;
  for (int yy = iy0; yy <= iy1; ++yy)
    for (int xx = ix0; xx <= ix1; ++xx)
      top = std::max(top, texel_height(texels[static_cast<std::size_t>(yy) * pitch + static_cast<std::size_t>(xx)]));
  return top * info.units_per_height();
}


}  // namespace

CameraPath CameraPath::from_keyframes(std::vector<Keyframe> keys, Interpolation interp) {
  if (keys.size() < 2)
    throw std::invalid_argument(
        fmt::format("camera path: needs at least 2 keyframes, got {}", keys.size()));
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const auto c = channels(keys[i].pose);
    static constexpr const char* kNames[kChannels] = {"x", "y", "z", "yaw", "pitch", "roll"};
    if (!std::isfinite(keys[i].time))
      throw std::invalid_argument(fmt::format("camera path: keyframe {}: time is not finite", i));
    for (int k = 0; k < kChannels; ++k)
      if (!std::isfinite(c[static_cast<std::size_t>(k)]))
        throw std::invalid_argument(
            fmt::format("camera path: keyframe {}: {} is not finite", i, kNames[k]));
    if (i > 0 && !(keys[i].time > keys[i - 1].time))
      throw std::invalid_argument(fmt::format(
          "camera path: keyframe {}: time {} s is not after keyframe {}'s {} s (times must "
          "increase strictly)",
          i, keys[i].time, i - 1, keys[i - 1].time));
  }
  // Shortest turn: each yaw within pi of the previous one.
  for (std::size_t i = 1; i < keys.size(); ++i) {
    const double prev = keys[i - 1].pose.yaw;
    keys[i].pose.yaw = prev + std::remainder(keys[i].pose.yaw - prev, 2.0 * std::numbers::pi);
  }

  CameraPath path;
  path.interp_ = interp;
  const std::size_t n = keys.size();
  path.tangents_.assign(n * kChannels, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto m = key_tangent(interp, i > 0 ? &keys[i - 1] : nullptr, keys[i], i + 1 < n ? &keys[i + 1] : nullptr);
    std::copy(m.begin(), m.end(), path.tangents_.begin() + static_cast<std::ptrdiff_t>(i * kChannels));
  }
  path.keys_ = std::move(keys);
  return path;
}

CameraPose CameraPath::at(double time) const {
  if (!std::isfinite(time))
    throw std::invalid_argument(fmt::format("camera path: time {} is not finite", time));
  if (time <= keys_.front().time) return keys_.front().pose;
  if (time >= keys_.back().time) return keys_.back().pose;
  const auto it = std::upper_bound(keys_.begin(), keys_.end(), time,
                                   [](double t, const Keyframe& k) { return t < k.time; });
  const auto i = static_cast<std::size_t>(it - keys_.begin()) - 1;
  return hermite(keys_[i], keys_[i + 1], &tangents_[i * kChannels], &tangents_[(i + 1) * kChannels], time);
}

CameraPath CameraPath::random_smooth(std::uint64_t seed, const Terrain& terrain,
                                     const RandomPathParams& rp) {
  check(terrain.texels.size() == static_cast<std::size_t>(terrain.info.width) *
                                     static_cast<std::size_t>(terrain.info.height),
        fmt::format("terrain is {}x{} with {} texels (need width*height texels)", terrain.info.width,
                    terrain.info.height, terrain.texels.size()));
  return random_smooth(seed, terrain.info, terrain.texels.data(), static_cast<std::size_t>(terrain.info.width), rp);
}

CameraPath CameraPath::random_smooth(std::uint64_t seed, const TerrainInfo& info, const Texel* texels,
                                     std::size_t pitch, const RandomPathParams& rp) {
  // Not a structured binding: clang before 16 cannot capture one in a lambda (fuzz build).
  const FlightBox box = check_random(info, texels, pitch, rp);
  const double x0 = box.x0, x1 = box.x1, y0 = box.y0, y1 = box.y1, radius = box.radius;
  Rng rng{seed};
  const int n = static_cast<int>(std::ceil(rp.duration_s / rp.key_interval_s - 1e-9)) + 1;
  const double dt = rp.duration_s / (n - 1);
  const double lookahead = 2.0 * radius;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  auto inside = [&](double x, double y, double pad) {
    return x >= x0 + pad && x <= x1 - pad && y >= y0 + pad && y <= y1 - pad;
  };

  std::vector<Keyframe> keys(static_cast<std::size_t>(n));
  double x = x0 + radius + rng.uniform() * (x1 - x0 - 2.0 * radius);
  double y = y0 + radius + rng.uniform() * (y1 - y0 - 2.0 * radius);
  double heading = rng.uniform() * 2.0 * std::numbers::pi;
  double rate = 0.0, target = rng.symmetric() * rp.max_turn_rate;
  for (int i = 0; i < n; ++i) {
    keys[static_cast<std::size_t>(i)].time = i * dt;
    keys[static_cast<std::size_t>(i)].pose.eye = {x, y, 0.0};
    keys[static_cast<std::size_t>(i)].pose.yaw = heading;
    if (i == n - 1) break;
    // The turn rate relaxes towards a target that is redrawn now and then (on average every
    // 6 s), so the path meanders in long curves; or it steers towards the centre when the point
    // `lookahead` ahead would leave the box.
    if (rng.uniform() < dt / 6.0) target = rng.symmetric() * rp.max_turn_rate;
    double want = rate + std::min(1.0, dt / 2.0) * (target - rate);
    const double ax = x + lookahead * std::cos(heading), ay = y + lookahead * std::sin(heading);
    if (!inside(ax, ay, 0.0)) {
      const double to_centre = std::atan2(cy - y, cx - x);
      want = sign(std::remainder(to_centre - heading, 2.0 * std::numbers::pi)) * rp.max_turn_rate;
    }
    rate = std::clamp(want, -rp.max_turn_rate, rp.max_turn_rate);
    // Fly the arc in small steps.
    constexpr int kSub = 8;
    for (int s = 0; s < kSub; ++s) {
      heading += rate * dt / (2 * kSub);
      x += rp.speed * dt / kSub * std::cos(heading);
      y += rp.speed * dt / kSub * std::sin(heading);
      heading += rate * dt / (2 * kSub);
    }
    // Never leave the box, even if steering could not turn in time (it can, given 4R).
    x = std::clamp(x, x0, x1);
    y = std::clamp(y, y0, y1);
  }

  // Heights: every vertex within `clearance` of the box between neighbouring keys (which holds
  // the monotone spline between them) stays `clearance` below the key.
  auto highest = [&](const glm::dvec3& a, const glm::dvec3& b) {
    return highest_near(info, texels, pitch, rp.clearance, a.x, a.y, b.x, b.y);
  };
  std::vector<double> z(static_cast<std::size_t>(n), 0.0);
  for (std::size_t i = 0; i + 1 < keys.size(); ++i) {
    const double h = highest(keys[i].pose.eye, keys[i + 1].pose.eye) + rp.clearance;
    z[i] = std::max(z[i], h);
    z[i + 1] = std::max(z[i + 1], h);
  }
  // Limit climbs and descents by raising keys only (forward, then backward).
  const double dz = rp.max_climb * rp.speed * dt;
  for (std::size_t i = 1; i < z.size(); ++i) z[i] = std::max(z[i], z[i - 1] - dz);
  for (std::size_t i = z.size() - 1; i-- > 0;) z[i] = std::max(z[i], z[i + 1] - dz);

  for (std::size_t i = 0; i < keys.size(); ++i) {
    keys[i].pose.eye.z = z[i];
    // Look a little up when climbing, down when descending, within [-max_pitch, 0].
    const std::size_t a = i == 0 ? 0 : i - 1, b = std::min(keys.size() - 1, i + 1);
    const double climb = (z[b] - z[a]) / (rp.speed * (keys[b].time - keys[a].time));
    keys[i].pose.pitch = std::clamp(-rp.pitch + 0.5 * std::atan(climb), -rp.max_pitch, 0.0);
    keys[i].pose.roll = 0.0;
  }
  return from_keyframes(std::move(keys), Interpolation::monotone);
}

RandomFlight::RandomFlight(std::uint64_t seed, const TerrainInfo& info, const Texel* texels, std::size_t pitch,
                           const RandomPathParams& rp)
    : info_(info), texels_(texels), pitch_(pitch), rp_(rp), seed_(seed) {
  const FlightBox box = check_random(info, texels, pitch, rp);
  x0_ = box.x0, x1_ = box.x1, y0_ = box.y0, y1_ = box.y1, radius_ = box.radius;
  // As random_smooth, in 64 bits: a flight of 2^31 frames has more keys than an int counts.
  n_ = static_cast<std::int64_t>(std::ceil(rp.duration_s / rp.key_interval_s - 1e-9)) + 1;
  dt_ = rp.duration_s / static_cast<double>(n_ - 1);
  last_time_ = static_cast<double>(n_ - 1) * dt_;
  dz_ = rp.max_climb * rp.speed * dt_;
  // The look-ahead (see the header): a key k steps later raises this one only if its height,
  // at most zmax, less k climbs of dz (each rounded by at most zmax * 2^-53) stays above this
  // key's, at least the clearance.
  std::uint16_t top = 0;
  for (int y = 0; y < info.height; ++y)
    for (int x = 0; x < info.width; ++x)
      top = std::max(top, texel_height(texels[static_cast<std::size_t>(y) * pitch + static_cast<std::size_t>(x)]));
  const double zmax = top * info.units_per_height() + rp.clearance;
  const double step = dz_ - zmax * 1e-15;
  const double keys = step > 0 ? (zmax - rp.clearance) / step + 2.0 : static_cast<double>(n_);
  window_ = keys >= static_cast<double>(n_) ? n_ : static_cast<std::int64_t>(keys);
  restart();
}

void RandomFlight::restart() {
  raw_.clear();
  fin_.clear();
  raw_base_ = fin_base_ = cursor_ = 0;
  Rng rng{seed_};
  x_ = x0_ + radius_ + rng.uniform() * (x1_ - x0_ - 2.0 * radius_);
  y_ = y0_ + radius_ + rng.uniform() * (y1_ - y0_ - 2.0 * radius_);
  heading_ = rng.uniform() * 2.0 * std::numbers::pi;
  rate_ = 0.0;
  target_ = rng.symmetric() * rp_.max_turn_rate;
  rng_ = rng.state;
  h_prev_ = 0.0;
}

// One step of random_smooth's flight loop, then its heights as far as they are known.
void RandomFlight::fly_next() {
  const std::int64_t i = raw_base_ + static_cast<std::int64_t>(raw_.size());
  Raw r;
  r.time = static_cast<double>(i) * dt_;
  r.x = x_;
  r.y = y_;
  r.heading = heading_;
  raw_.push_back(r);
  if (i > 0) {
    Raw& prev = raw_[raw_.size() - 2];
    Raw& cur = raw_.back();
    const double h = highest_near(info_, texels_, pitch_, rp_.clearance, prev.x, prev.y, cur.x, cur.y) + rp_.clearance;
    prev.z_init = std::max(prev.z_init, h);
    cur.z_init = std::max(cur.z_init, h);
    // prev's heights are complete: both its segments are in.
    prev.z_fwd = i - 1 == 0 ? prev.z_init : std::max(prev.z_init, raw_[raw_.size() - 3].z_fwd - dz_);
    if (i == n_ - 1) cur.z_fwd = i == 0 ? cur.z_init : std::max(cur.z_init, prev.z_fwd - dz_);
  } else if (n_ == 1) {
    raw_.back().z_fwd = raw_.back().z_init;
  }
  if (i == n_ - 1) return;
  Rng rng{rng_};
  const double dt = dt_;
  const double lookahead = 2.0 * radius_;
  const double cx = 0.5 * (x0_ + x1_), cy = 0.5 * (y0_ + y1_);
  if (rng.uniform() < dt / 6.0) target_ = rng.symmetric() * rp_.max_turn_rate;
  double want = rate_ + std::min(1.0, dt / 2.0) * (target_ - rate_);
  const double ax = x_ + lookahead * std::cos(heading_), ay = y_ + lookahead * std::sin(heading_);
  if (!(ax >= x0_ && ax <= x1_ && ay >= y0_ && ay <= y1_)) {
    const double to_centre = std::atan2(cy - y_, cx - x_);
    want = sign(std::remainder(to_centre - heading_, 2.0 * std::numbers::pi)) * rp_.max_turn_rate;
  }
  rate_ = std::clamp(want, -rp_.max_turn_rate, rp_.max_turn_rate);
  constexpr int kSub = 8;
  for (int s = 0; s < kSub; ++s) {
    heading_ += rate_ * dt / (2 * kSub);
    x_ += rp_.speed * dt / kSub * std::cos(heading_);
    y_ += rp_.speed * dt / kSub * std::sin(heading_);
    heading_ += rate_ * dt / (2 * kSub);
  }
  x_ = std::clamp(x_, x0_, x1_);
  y_ = std::clamp(y_, y0_, y1_);
  rng_ = rng.state;
}

RandomFlight::Raw& RandomFlight::raw(std::int64_t i) {
  if (i < raw_base_) throw std::logic_error("random flight: key " + std::to_string(i) + " was dropped");
  // Key i's heights are complete once key i + 1 is flown (or i is the last).
  const std::int64_t need = std::min(i + 1, n_ - 1);
  while (raw_base_ + static_cast<std::int64_t>(raw_.size()) <= need) fly_next();
  return raw_[static_cast<std::size_t>(i - raw_base_)];
}

// random_smooth's backward pass, z[i] = max(z[i], z[i+1] - dz), run from the end of key i's
// window instead of the flight's end: the same value (see the header).
double RandomFlight::z_final(std::int64_t i) {
  Raw& r = raw(i);
  if (r.has_z) return r.z;
  const std::int64_t e = std::min(n_ - 1, i + window_);
  double v = raw(e).z_fwd;
  for (std::int64_t m = e - 1; m >= i; --m) v = std::max(raw(m).z_fwd, v - dz_);
  Raw& ri = raw(i);  // raw(e) may have flown further; references into a deque stay valid
  ri.z = v;
  ri.has_z = true;
  return v;
}

RandomFlight::Fin& RandomFlight::fin(std::int64_t i) {
  if (i < fin_base_) throw std::logic_error("random flight: key " + std::to_string(i) + " was dropped");
  while (fin_base_ + static_cast<std::int64_t>(fin_.size()) <= i) {
    const std::int64_t j = fin_base_ + static_cast<std::int64_t>(fin_.size());
    const std::int64_t a = j == 0 ? 0 : j - 1, b = std::min(n_ - 1, j + 1);
    const double za = z_final(a), zj = z_final(j), zb = z_final(b);
    const Raw& r = raw(j);
    Fin f;
    f.key.time = r.time;
    f.key.pose.eye = {r.x, r.y, zj};
    const double climb = (zb - za) / (rp_.speed * (raw(b).time - raw(a).time));
    f.key.pose.pitch = std::clamp(-rp_.pitch + 0.5 * std::atan(climb), -rp_.max_pitch, 0.0);
    f.key.pose.roll = 0.0;
    // from_keyframes' shortest turn.
    if (j == 0) {
      f.key.pose.yaw = r.heading;
    } else {
      const double prev = fin_.back().key.pose.yaw;
      f.key.pose.yaw = prev + std::remainder(r.heading - prev, 2.0 * std::numbers::pi);
    }
    fin_.push_back(f);
  }
  return fin_[static_cast<std::size_t>(i - fin_base_)];
}

const std::array<double, 6>& RandomFlight::tangent(std::int64_t i) {
  Fin& f = fin(i);
  if (!f.has_m) {
    const Keyframe* next = i + 1 < n_ ? &fin(i + 1).key : nullptr;
    const Keyframe* prev = i > 0 ? &fin(i - 1).key : nullptr;
    Fin& g = fin(i);
    g.m = key_tangent(Interpolation::monotone, prev, g.key, next);
    g.has_m = true;
  }
  return fin(i).m;
}

void RandomFlight::drop_before(std::int64_t i) {
  while (fin_base_ < i && fin_.size() > 1) {
    fin_.pop_front();
    ++fin_base_;
  }
  while (raw_base_ < i && raw_.size() > 1) {
    raw_.pop_front();
    ++raw_base_;
  }
}

CameraPose RandomFlight::at(double time) {
  if (!std::isfinite(time))
    throw std::invalid_argument(fmt::format("camera path: time {} is not finite", time));
  if (cursor_ < fin_base_ || (cursor_ > 0 && time < fin(cursor_).key.time)) restart();
  if (time <= 0.0) return fin(0).key.pose;  // the first key's time, 0 * dt
  const std::int64_t last = time >= last_time_ ? n_ - 1 : -1;
  // The segment [key i, key i+1) holding `time` (upper_bound over the keys, as CameraPath::at),
  // dropping keys behind it.
  while (cursor_ + 1 < n_ && (last >= 0 || fin(cursor_ + 1).key.time <= time)) {
    ++cursor_;
    drop_before(cursor_ - 1);
  }
  if (last >= 0) return fin(n_ - 1).key.pose;
  const std::array<double, 6> ma = tangent(cursor_), mb = tangent(cursor_ + 1);
  return hermite(fin(cursor_).key, fin(cursor_ + 1).key, ma.data(), mb.data(), time);
}

std::vector<Keyframe> parse_keyframes(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array())
    throw tlm::ConfigError(
        fmt::format("{}: keyframes must be an array of objects, got {}", where, j.type_name()));
  if (j.size() < 2)
    throw tlm::ConfigError(fmt::format("{}: needs at least 2 keyframes, got {}", where, j.size()));
  static const char* const kKeys[] = {"t", "x", "y", "z", "yaw_deg", "pitch_deg", "roll_deg"};
  std::vector<Keyframe> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const auto& k = j[i];
    if (!k.is_object())
      throw tlm::ConfigError(
          fmt::format("{}[{}]: a keyframe must be an object with keys t, x, "
                      "y, z, yaw_deg, pitch_deg, roll_deg; got {}",
                      where, i, k.type_name()));
    // Not a structured binding: clang before 16 cannot capture one in the lambda (fuzz build).
    for (const auto& item : k.items())
      if (const std::string& key = item.key();
          std::find_if(std::begin(kKeys), std::end(kKeys),
                       [&](const char* n) { return key == n; }) == std::end(kKeys))
        throw tlm::ConfigError(
            fmt::format("{}[{}]: unknown key '{}'; valid keys: t, x, y, z, "
                        "yaw_deg, pitch_deg, roll_deg",
                        where, i, key));
    auto num = [&](const char* key, bool required) {
      if (!k.contains(key)) {
        if (required)
          throw tlm::ConfigError(fmt::format("{}[{}]: missing key '{}'", where, i, key));
        return 0.0;
      }
      const auto& v = k[key];
      if (!v.is_number())
        throw tlm::ConfigError(
            fmt::format("{}[{}].{}: must be a number, got {}", where, i, key, v.dump()));
      const double d = v.get<double>();
      if (!std::isfinite(d))
        throw tlm::ConfigError(fmt::format("{}[{}].{}: must be finite, got {}", where, i, key, d));
      return d;
    };
    constexpr double kDeg = std::numbers::pi / 180.0;
    Keyframe kf;
    kf.time = num("t", true);
    kf.pose.eye = {num("x", true), num("y", true), num("z", true)};
    kf.pose.yaw = num("yaw_deg", true) * kDeg;
    kf.pose.pitch = num("pitch_deg", false) * kDeg;
    kf.pose.roll = num("roll_deg", false) * kDeg;
    if (!out.empty() && !(kf.time > out.back().time))
      throw tlm::ConfigError(
          fmt::format("{}[{}].t: {} s is not after keyframe {}'s {} s (times "
                      "must increase strictly)",
                      where, i, kf.time, i - 1, out.back().time));
    out.push_back(kf);
  }
  return out;
}

}  // namespace rtlm::scenes
