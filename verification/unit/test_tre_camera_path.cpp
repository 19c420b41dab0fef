// Unit tests of TRE camera paths: keyframe splines pass through their keys, are C1 (one-sided
// finite differences agree at every key) and exact on uniform straight flight; yaw takes the
// short way round; the monotone spline never leaves a segment's key range; bad keyframes are
// rejected by index. The random smooth path, for several seeds over a fractal map: inside the
// map with its margin, above every nearby terrain vertex by the clearance, pitch in
// [-max_pitch, 0], bounded turn rate, the requested speed, deterministic per seed. JSON
// keyframe parsing and its errors.
#include "scenes/camera_path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scenes/terrain/fractal.hpp"
#include "tlm/config.hpp"
#include "verification/support/expect_error.hpp"

namespace {

using namespace rtlm::scenes;
using rtlm::testing::expect_error;
constexpr double kPi = std::numbers::pi;

Keyframe key(double t, double x, double y, double z, double yaw, double pitch = 0,
             double roll = 0) {
  Keyframe k;
  k.time = t;
  k.pose.eye = {x, y, z};
  k.pose.yaw = yaw;
  k.pose.pitch = pitch;
  k.pose.roll = roll;
  return k;
}

std::vector<double> channels(const CameraPose& p) {
  return {p.eye.x, p.eye.y, p.eye.z, p.yaw, p.pitch, p.roll};
}

// Uneven key spacing and every channel moving.
std::vector<Keyframe> wiggly_keys() {
  return {key(0.0, 10, 20, 30, 0.1, -0.1, 0.0), key(0.7, 25, 18, 35, 0.6, -0.2, 0.05),
          key(2.0, 40, 35, 28, 1.4, -0.05, -0.1), key(2.5, 38, 50, 40, 2.0, -0.3, 0.0),
          key(4.0, 20, 60, 33, 2.2, -0.15, 0.1)};
}

TEST(TreCameraPath, PassesThroughItsKeyframes) {
  for (Interpolation in : {Interpolation::catmull_rom, Interpolation::monotone}) {
    const auto keys = wiggly_keys();
    const CameraPath path = CameraPath::from_keyframes(keys, in);
    EXPECT_DOUBLE_EQ(path.duration(), 4.0);
    EXPECT_DOUBLE_EQ(path.start(), 0.0);
    for (const Keyframe& k : keys) {
      const auto a = channels(path.at(k.time)), b = channels(k.pose);
      for (std::size_t c = 0; c < a.size(); ++c)
        EXPECT_NEAR(a[c], b[c], 1e-12) << k.time << " ch " << c;
    }
    // Before and after: the end poses.
    EXPECT_EQ(channels(path.at(-5.0)), channels(keys.front().pose));
    EXPECT_EQ(channels(path.at(99.0)), channels(keys.back().pose));
  }
}

TEST(TreCameraPath, IsC1AtEveryKey) {
  for (Interpolation in : {Interpolation::catmull_rom, Interpolation::monotone}) {
    const auto keys = wiggly_keys();
    const CameraPath path = CameraPath::from_keyframes(keys, in);
    const double e = 1e-6;
    for (std::size_t i = 1; i + 1 < keys.size(); ++i) {
      const double t = keys[i].time;
      const auto l = channels(path.at(t - e)), m = channels(path.at(t)),
                 r = channels(path.at(t + e));
      for (std::size_t c = 0; c < m.size(); ++c) {
        const double left = (m[c] - l[c]) / e, right = (r[c] - m[c]) / e;
        // One-sided differences differ by O(e * |p''|); a corner would differ by O(1).
        EXPECT_NEAR(left, right, 1e-3 * (1.0 + std::fabs(left))) << "key " << i << " ch " << c;
      }
    }
  }
  // A polyline-like path has a corner: check the test can tell (Catmull-Rom tangents differ
  // from both secants at a turn).
  const CameraPath p =
      CameraPath::from_keyframes({key(0, 0, 0, 0, 0), key(1, 10, 0, 0, 0), key(2, 10, 10, 0, 0)});
  const double e = 1e-6;
  const double vx_left = (p.at(1.0).eye.x - p.at(1.0 - e).eye.x) / e;
  EXPECT_NEAR(vx_left, 5.0, 1e-3);  // (10 - 0) / 2: the central tangent, not the secant 10
}

TEST(TreCameraPath, UniformStraightFlightIsExact) {
  std::vector<Keyframe> keys;
  for (int i = 0; i < 6; ++i)
    keys.push_back(key(i * 0.5, 3.0 + 4.0 * i, 7.0 - 2.0 * i, 50.0 + i, 0.3));
  const CameraPath path = CameraPath::from_keyframes(keys);
  for (double t = 0; t <= 2.5; t += 0.0625) {
    const CameraPose p = path.at(t);
    EXPECT_NEAR(p.eye.x, 3.0 + 8.0 * t, 1e-12);
    EXPECT_NEAR(p.eye.y, 7.0 - 4.0 * t, 1e-12);
    EXPECT_NEAR(p.eye.z, 50.0 + 2.0 * t, 1e-12);
    EXPECT_NEAR(p.yaw, 0.3, 1e-12);
  }
}

TEST(TreCameraPath, YawTakesTheShortWay) {
  const double deg = kPi / 180;
  const CameraPath path =
      CameraPath::from_keyframes({key(0, 0, 0, 0, 350 * deg), key(1, 1, 0, 0, 10 * deg)});
  // Halfway through a 20 degree turn across north, not 340 degrees the long way round.
  EXPECT_NEAR(std::remainder(path.at(0.5).yaw, 2 * kPi), 0.0, 1e-9);
  EXPECT_NEAR(path.keys()[1].pose.yaw, 370 * deg, 1e-12);
  // Several turns in one direction accumulate (no snapping back).
  const CameraPath spin =
      CameraPath::from_keyframes({key(0, 0, 0, 0, 0), key(1, 0, 0, 0, 3.0),
                                  key(2, 0, 0, 0, 6.0 - 2 * kPi), key(3, 0, 0, 0, 9.0 - 2 * kPi)});
  EXPECT_NEAR(spin.keys()[3].pose.yaw, 9.0, 1e-12);
}

TEST(TreCameraPath, MonotoneStaysWithinEachSegment) {
  const auto keys = wiggly_keys();
  const CameraPath mono = CameraPath::from_keyframes(keys, Interpolation::monotone);
  const CameraPath cr = CameraPath::from_keyframes(keys, Interpolation::catmull_rom);
  bool cr_overshoots = false;
  for (std::size_t i = 0; i + 1 < keys.size(); ++i) {
    const auto a = channels(keys[i].pose), b = channels(keys[i + 1].pose);
    for (int s = 0; s <= 100; ++s) {
      const double t = keys[i].time + (keys[i + 1].time - keys[i].time) * s / 100.0;
      const auto m = channels(mono.at(t)), c = channels(cr.at(t));
      for (std::size_t k = 0; k < m.size(); ++k) {
        const double lo = std::min(a[k], b[k]), hi = std::max(a[k], b[k]);
        EXPECT_GE(m[k], lo - 1e-12);
        EXPECT_LE(m[k], hi + 1e-12);
        cr_overshoots |= c[k] < lo - 1e-6 || c[k] > hi + 1e-6;
      }
    }
  }
  EXPECT_TRUE(cr_overshoots);  // so the bound above is a property of the monotone spline
}

TEST(TreCameraPath, RejectsBadKeyframes) {
  expect_error<std::invalid_argument>([] { CameraPath::from_keyframes({key(0, 0, 0, 0, 0)}); },
                                      {"at least 2", "got 1"});
  expect_error<std::invalid_argument>(
      [] {
        CameraPath::from_keyframes({key(0, 0, 0, 0, 0), key(1, 0, 0, 0, 0), key(1, 1, 0, 0, 0)});
      },
      {"keyframe 2", "strictly"});
  expect_error<std::invalid_argument>(
      [] {
        CameraPath::from_keyframes({key(0, 0, 0, 0, 0), key(1, 0, std::nan(""), 0, 0)});
      },
      {"keyframe 1", "y is not finite"});
  expect_error<std::invalid_argument>(
      [] {
        CameraPath::from_keyframes({key(0, 0, 0, 0, 0), key(INFINITY, 0, 0, 0, 0)});
      },
      {"keyframe 1", "time"});
  const CameraPath p = CameraPath::from_keyframes({key(0, 0, 0, 0, 0), key(1, 0, 0, 0, 0)});
  expect_error<std::invalid_argument>([&] { p.at(std::nan("")); }, {"not finite"});
}

// ---- random smooth path --------------------------------------------------------------------

Terrain fractal_map() {
  FractalParams p;
  p.seed = 11;
  p.width = 600;
  p.height = 520;
  return generate_fractal(p);
}

TEST(TreRandomPath, StaysInTheMapAboveTheTerrainGentlyPitched) {
  const Terrain t = fractal_map();
  RandomPathParams rp;
  rp.duration_s = 90;
  for (std::uint64_t seed : {1u, 2u, 3u, 42u, 1234u}) {
    const CameraPath path = CameraPath::random_smooth(seed, t, rp);
    ASSERT_DOUBLE_EQ(path.duration(), 90.0);
    EXPECT_EQ(path.interpolation(), Interpolation::monotone);
    double length = 0, max_turn = 0, min_clear = 1e300;
    CameraPose prev = path.at(0);
    const double dt = 0.05;
    for (double time = dt; time <= 90.0 + 1e-9; time += dt) {
      const CameraPose p = path.at(time);
      ASSERT_GE(p.eye.x, rp.margin - 1e-9) << seed << " t=" << time;
      ASSERT_LE(p.eye.x, t.info.width - 1 - rp.margin + 1e-9);
      ASSERT_GE(p.eye.y, rp.margin - 1e-9);
      ASSERT_LE(p.eye.y, t.info.height - 1 - rp.margin + 1e-9);
      // The surface under the eye is at most its cell's highest vertex.
      const int cx = static_cast<int>(std::floor(p.eye.x)),
                cy = static_cast<int>(std::floor(p.eye.y));
      double top = 0;
      for (int dy = 0; dy <= 1; ++dy)
        for (int dx = 0; dx <= 1; ++dx) top = std::max(top, t.height_units(cx + dx, cy + dy));
      min_clear = std::min(min_clear, p.eye.z - top);
      ASSERT_GE(p.eye.z, top + rp.clearance - 1e-9) << seed << " t=" << time;
      ASSERT_LE(p.pitch, 1e-12);
      ASSERT_GE(p.pitch, -rp.max_pitch - 1e-12);
      ASSERT_EQ(p.roll, 0.0);
      length += std::hypot(p.eye.x - prev.eye.x, p.eye.y - prev.eye.y);
      max_turn = std::max(max_turn, std::fabs(p.yaw - prev.yaw) / dt);
      prev = p;
    }
    // Speed: the spline through the flown arc keeps the horizontal speed near the request.
    EXPECT_NEAR(length / 90.0, rp.speed, 0.1 * rp.speed) << seed;
    // Turns: the keys' heading changes are bounded by max_turn_rate; the spline may exceed it
    // a little between keys, not by multiples.
    EXPECT_LE(max_turn, 1.5 * rp.max_turn_rate) << seed;
    EXPECT_GT(max_turn, 0.0);
    EXPECT_LT(min_clear, rp.clearance + 200.0)
        << "the path should follow the terrain, not fly at the ceiling";
  }
}

TEST(TreRandomPath, DeterministicPerSeedAndSeedsDiffer) {
  const Terrain t = fractal_map();
  const CameraPath a = CameraPath::random_smooth(5, t), b = CameraPath::random_smooth(5, t);
  const CameraPath c = CameraPath::random_smooth(6, t);
  for (double time = 0; time <= 60; time += 1.7) {
    EXPECT_EQ(channels(a.at(time)), channels(b.at(time)));
  }
  EXPECT_GT(std::hypot(a.at(30).eye.x - c.at(30).eye.x, a.at(30).eye.y - c.at(30).eye.y), 1.0);
}

TEST(TreRandomPath, RejectsBadParametersAndSmallMaps) {
  const Terrain t = fractal_map();
  RandomPathParams rp;
  rp.speed = -1;
  expect_error<std::invalid_argument>([&] { CameraPath::random_smooth(1, t, rp); }, {"speed = -1"});
  rp = {};
  rp.max_pitch = 0.8;
  expect_error<std::invalid_argument>([&] { CameraPath::random_smooth(1, t, rp); },
                                      {"max_pitch", "[0, 0.5]"});
  rp = {};
  rp.pitch = 0.4;
  expect_error<std::invalid_argument>([&] { CameraPath::random_smooth(1, t, rp); },
                                      {"pitch = 0.4"});
  rp = {};
  rp.speed = 50;  // turn radius 333 map units: no room to turn in 600x520
  expect_error<std::invalid_argument>([&] { CameraPath::random_smooth(1, t, rp); },
                                      {"600x520", "turn"});
  Terrain empty;
  expect_error<std::invalid_argument>([&] { CameraPath::random_smooth(1, empty, {}); }, {"0x0"});
}

// ---- JSON keyframes ------------------------------------------------------------------------

TEST(TreKeyframesJson, ParsesDegreesAndDefaults) {
  const auto j = nlohmann::json::parse(R"([
    {"t": 0, "x": 10, "y": 20, "z": 30, "yaw_deg": 90, "pitch_deg": -10, "roll_deg": 5},
    {"t": 2.5, "x": 11, "y": 21, "z": 31, "yaw_deg": 180}
  ])");
  const auto keys = parse_keyframes(j, "scene.json: camera.keyframes");
  ASSERT_EQ(keys.size(), 2u);
  EXPECT_DOUBLE_EQ(keys[0].pose.yaw, kPi / 2);
  EXPECT_DOUBLE_EQ(keys[0].pose.pitch, -10 * kPi / 180);
  EXPECT_DOUBLE_EQ(keys[0].pose.roll, 5 * kPi / 180);
  EXPECT_DOUBLE_EQ(keys[1].time, 2.5);
  EXPECT_DOUBLE_EQ(keys[1].pose.eye.z, 31);
  EXPECT_DOUBLE_EQ(keys[1].pose.pitch, 0.0);
  EXPECT_DOUBLE_EQ(CameraPath::from_keyframes(keys).duration(), 2.5);
}

TEST(TreKeyframesJson, ErrorsNameTheIndexAndKey) {
  const std::string w = "scene.json: camera.keyframes";
  auto parse = [&](const char* text) { return parse_keyframes(nlohmann::json::parse(text), w); };
  expect_error<tlm::ConfigError>([&] { parse(R"({"t": 0})"); },
                                 {"scene.json: camera.keyframes", "array"});
  expect_error<tlm::ConfigError>(
      [&] { parse(R"([{"t": 0, "x": 0, "y": 0, "z": 0, "yaw_deg": 0}])"); }, {"at least 2"});
  expect_error<tlm::ConfigError>(
      [&] {
        parse(
            R"([{"t": 0, "x": 0, "y": 0, "z": 0, "yaw_deg": 0}, {"t": 1, "x": 0, "y": 0, "yaw_deg": 0}])");
      },
      {"camera.keyframes[1]", "missing key 'z'"});
  expect_error<tlm::ConfigError>(
      [&] {
        parse(
            R"([{"t": 0, "x": 0, "y": 0, "z": 0, "yaw_deg": 0, "fov": 60}, {"t": 1, "x": 0, "y": 0, "z": 0, "yaw_deg": 0}])");
      },
      {"camera.keyframes[0]", "unknown key 'fov'", "yaw_deg"});
  expect_error<tlm::ConfigError>(
      [&] {
        parse(
            R"([{"t": 0, "x": 0, "y": 0, "z": 0, "yaw_deg": 0}, {"t": 1, "x": "east", "y": 0, "z": 0, "yaw_deg": 0}])");
      },
      {"camera.keyframes[1].x", "number", "\"east\""});
  expect_error<tlm::ConfigError>(
      [&] {
        parse(
            R"([{"t": 0, "x": 0, "y": 0, "z": 0, "yaw_deg": 0}, {"t": 0, "x": 0, "y": 0, "z": 0, "yaw_deg": 0}])");
      },
      {"camera.keyframes[1].t", "strictly"});
  expect_error<tlm::ConfigError>(
      [&] { parse(R"([{"t": 0, "x": 0, "y": 0, "z": 0, "yaw_deg": 0}, 7])"); },
      {"camera.keyframes[1]", "object"});
}

}  // namespace

// RandomFlight is random_smooth's path flown lazily: the same poses, bit for bit, for short and
// long flights, in order or asked again from the start, while holding only its look-ahead window.
TEST(TreRandomFlight, EqualsTheWholePathBitForBit) {
  const Terrain t = fractal_map();
  for (double duration : {2.0, 3.5, 40.0, 700.0}) {
    RandomPathParams rp;
    rp.duration_s = duration;
    for (std::uint64_t seed : {3u, 7u}) {
      const CameraPath whole = CameraPath::random_smooth(seed, t, rp);
      RandomFlight lazy(seed, t.info, t.texels.data(), static_cast<std::size_t>(t.info.width), rp);
      ASSERT_EQ(lazy.duration(), whole.duration());
      for (int pass = 0; pass < 2; ++pass)  // the second pass starts over (a replay)
        for (double time = -0.5; time <= duration + 0.5; time += 1.0 / 30.0)
          ASSERT_EQ(channels(lazy.at(time)), channels(whole.at(time)))
              << "duration " << duration << " seed " << seed << " t " << time << " pass " << pass;
      EXPECT_EQ(channels(lazy.at(duration)), channels(whole.at(duration)));
      EXPECT_EQ(channels(lazy.at(0.0)), channels(whole.at(0.0)));
    }
  }
}

TEST(TreRandomFlight, HoldsOnlyItsWindowOnALongFlight) {
  const Terrain t = fractal_map();
  RandomPathParams rp;
  rp.duration_s = 2e5;  // 200 001 keys
  RandomFlight lazy(11, t.info, t.texels.data(), static_cast<std::size_t>(t.info.width), rp);
  EXPECT_EQ(lazy.key_count(), 200001);
  std::size_t most = 0;
  for (double time = 0; time < 5000; time += 0.5) {
    const CameraPose p = lazy.at(time);
    ASSERT_TRUE(std::isfinite(p.eye.z));
    most = std::max(most, lazy.held());
  }
  EXPECT_LE(most, static_cast<std::size_t>(lazy.window()) + 16);
  EXPECT_LT(lazy.window(), 5000);
}
