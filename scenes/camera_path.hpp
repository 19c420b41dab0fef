#pragma once
// Camera paths over a terrain: keyframes joined by a C1 cubic spline, and the TRE client's
// "smooth path generation, both user directed and random" (Minor et al. 2005): a random smooth
// flight from a seed. Frame and angles: scenes/camera.hpp; positions are in the loaded
// terrain's texel coordinates (a crop's own, from its corner).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "scenes/camera.hpp"
#include "scenes/terrain/terrain.hpp"

namespace rtlm::scenes {

// How the six pose channels (x, y, z, yaw, pitch, roll) are interpolated between keyframes.
enum class Interpolation : std::uint8_t {
  // Cubic Hermite with Catmull-Rom tangents for uneven key spacing,
  // m_i = (p_{i+1} - p_{i-1}) / (t_{i+1} - t_{i-1}), one-sided at the ends. C1; may overshoot.
  catmull_rom,
  // Cubic Hermite with Steffen's tangents (M. Steffen, "A simple method for monotonic
  // interpolation in one dimension", Astron. Astrophys. 239, 1990). C1 and never leaves the
  // range of the two keys of a segment: a path stays in the box of its keys.
  monotone,
};

struct RandomPathParams {
  double duration_s = 60.0;  // length of the flight
  // Design choices for a 10 m map: 10 units/s = 100 m/s, a light aircraft's cruise; 20 units
  // = 200 m above the highest terrain near the path.
  double speed = 10.0;          // map units per second, horizontal
  double clearance = 20.0;      // map units above every terrain vertex near the path
  double margin = 32.0;         // map units from every map edge
  double key_interval_s = 1.0;  // seconds between the spline's keys
  double max_turn_rate = 0.15;  // rad/s of heading change (turn radius speed / rate)
  double max_climb = 0.25;      // |dz/dt| / speed: the steepest climb or descent
  double pitch = 0.15;          // rad the camera looks down in level flight
  // rad: pitch stays in [-max_pitch, 0], at most 0.5. The vertical's vanishing point leaves the
  // screen once |pitch| < pi/2 - fov_y/2 (60 degrees for a 60 degree field); 0.3 keeps it
  // several screen heights away, where vertical ray coherence works best.
  double max_pitch = 0.3;
};

class CameraPath {
 public:
  // Throws std::invalid_argument unless there are >= 2 keys with finite values and strictly
  // increasing times (the message names the key index). Yaw is unwrapped key to key so each
  // turn takes the short way (a key's yaw moves by a multiple of 2 pi to be within pi of the
  // previous key's).
  static CameraPath from_keyframes(std::vector<Keyframe> keys,
                                   Interpolation interp = Interpolation::catmull_rom);

  // A random smooth flight from `seed` over `terrain`: heading changes at most max_turn_rate,
  // steering away from the edges so the path stays inside the map with `margin`; eye height
  // at least `clearance` above every vertex within the box swept between keys (the monotone
  // spline guarantees the box holds the path), with climbs limited to max_climb; pitch in
  // [-max_pitch, 0]; roll 0. Throws std::invalid_argument naming the parameter when a value is
  // out of range or the map is too small for the turn radius and margin.
  static CameraPath random_smooth(std::uint64_t seed, const Terrain& terrain,
                                  const RandomPathParams& params = {});
  // The same over a map held elsewhere (rows `pitch` texels apart), e.g. simulated memory.
  static CameraPath random_smooth(std::uint64_t seed, const TerrainInfo& info, const Texel* texels,
                                  std::size_t pitch, const RandomPathParams& params = {});

  // The pose at `time` seconds; times outside [start, end] clamp to the ends.
  // Throws std::invalid_argument for a non-finite time.
  CameraPose at(double time) const;
  double start() const { return keys_.front().time; }
  double duration() const { return keys_.back().time - keys_.front().time; }
  const std::vector<Keyframe>& keys() const { return keys_; }  // yaw unwrapped
  Interpolation interpolation() const { return interp_; }

 private:
  CameraPath() = default;
  std::vector<Keyframe> keys_;
  std::vector<double> tangents_;  // 6 per key: x, y, z, yaw, pitch, roll per second
  Interpolation interp_ = Interpolation::catmull_rom;
};

// Keyframes from a JSON config: an array of objects {"t", "x", "y", "z", "yaw_deg",
// "pitch_deg", "roll_deg"}; t, x, y, z and yaw_deg are required, pitch_deg and roll_deg default
// to 0; positions in map units, times in seconds, angles in degrees. `where` names the array
// in messages ("scene.json: camera.keyframes"). Throws tlm::ConfigError naming the index and
// key for a missing, unknown, non-numeric or non-finite value, or times not increasing.
std::vector<Keyframe> parse_keyframes(const nlohmann::json& j, const std::string& where);

}  // namespace rtlm::scenes
