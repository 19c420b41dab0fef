#pragma once
// Camera paths over a terrain: keyframes joined by a C1 cubic spline, and the TRE client's
// "smooth path generation, both user directed and random" (Minor et al. 2005): a random smooth
// flight from a seed. Frame and angles: scenes/camera.hpp; positions are in the loaded
// terrain's texel coordinates (a crop's own, from its corner).
#include <array>
#include <cstdint>
#include <deque>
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

// The random smooth flight of CameraPath::random_smooth evaluated as it is flown: the same
// poses bit for bit (verification/unit/test_tre_camera_path.cpp), but keys are made on demand
// and dropped once passed, so memory does not grow with the duration (the TRE's --frames).
// Heights look ahead: the climb limit's backward pass lets a key be raised by a higher key at
// most (top - clearance) / (max_climb * speed * key spacing) keys later, `top` being the map's
// highest point; that window is held (about 330 keys for the built-in 10 m maps; the whole
// flight if max_climb = 0). Asking for a time before the held keys replays the flight from its
// seed (cheap for the start, which is what the TRE asks again: frame 0 for the G5 baseline).
class RandomFlight {
 public:
  // The same checks and std::invalid_argument messages as CameraPath::random_smooth. `texels`
  // must outlive the flight.
  RandomFlight(std::uint64_t seed, const TerrainInfo& info, const Texel* texels, std::size_t pitch,
               const RandomPathParams& params = {});
  // The pose at `time` seconds, as CameraPath::at. Not const: it advances the flight.
  CameraPose at(double time);
  double start() const { return 0.0; }
  double duration() const { return last_time_; }
  std::int64_t key_count() const { return n_; }
  // Keys held now (raw and finished): bounded by the look-ahead window, not the duration.
  std::size_t held() const { return raw_.size() + fin_.size(); }
  std::int64_t window() const { return window_; }

 private:
  struct Raw {  // a key as flown: position and heading, then heights as the passes reach it
    double time = 0, x = 0, y = 0, heading = 0, z_init = 0, z_fwd = 0, z = 0;
    bool has_z = false;
  };
  struct Fin {  // a finished key (yaw unwrapped) and its tangents
    Keyframe key;
    std::array<double, 6> m{};
    bool has_m = false;
  };
  void restart();
  void fly_next();  // flies the next key's position (raw_ grows by one)
  Raw& raw(std::int64_t i);  // flies (and sets z_init / z_fwd) as far as needed
  double z_final(std::int64_t i);
  Fin& fin(std::int64_t i);  // finishes keys in order as far as needed
  const std::array<double, 6>& tangent(std::int64_t i);
  void drop_before(std::int64_t i);

  TerrainInfo info_;
  const Texel* texels_ = nullptr;
  std::size_t pitch_ = 0;
  RandomPathParams rp_;
  std::uint64_t seed_ = 0;
  std::int64_t n_ = 0, window_ = 0;
  double dt_ = 0, dz_ = 0, last_time_ = 0;
  double x0_ = 0, x1_ = 0, y0_ = 0, y1_ = 0, radius_ = 0;
  // The flight's state after the last flown key.
  std::uint64_t rng_ = 0;
  double x_ = 0, y_ = 0, heading_ = 0, rate_ = 0, target_ = 0;
  double h_prev_ = 0;  // the clearance height of the segment ending at the last flown key
  std::deque<Raw> raw_;
  std::int64_t raw_base_ = 0;  // index of raw_.front()
  std::deque<Fin> fin_;
  std::int64_t fin_base_ = 0;
  std::int64_t cursor_ = 0;  // the segment the last at() fell in
};

// Keyframes from a JSON config: an array of objects {"t", "x", "y", "z", "yaw_deg",
// "pitch_deg", "roll_deg"}; t, x, y, z and yaw_deg are required, pitch_deg and roll_deg default
// to 0; positions in map units, times in seconds, angles in degrees. `where` names the array
// in messages ("scene.json: camera.keyframes"). Throws tlm::ConfigError naming the index and
// key for a missing, unknown, non-numeric or non-finite value, or times not increasing.
std::vector<Keyframe> parse_keyframes(const nlohmann::json& j, const std::string& where);

}  // namespace rtlm::scenes
