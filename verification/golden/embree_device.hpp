#pragma once
// An Embree 3 device and scene with RAII and errors turned into exceptions (Embree reports
// errors through a callback; without one they are silently lost).
#include <embree3/rtcore.h>

#include <optional>
#include <stdexcept>
#include <string>

#include <glm/vec3.hpp>

namespace rtlm::golden {

class EmbreeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class EmbreeDevice {
 public:
  EmbreeDevice();
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;
  RTCDevice get() const { return dev_; }
  // Throws EmbreeError if Embree recorded an error since the last check.
  void check(const char* what) const;

 private:
  RTCDevice dev_ = nullptr;
};

// Commits `geom`, then a scene holding it alone, in robust mode (watertight edges: a ray through
// a shared edge or vertex cannot slip between two triangles; no accuracy-reducing shortcuts) at
// high build quality. The scene takes the geometry (and its buffers) over; release the scene.
RTCScene commit_robust_scene(const EmbreeDevice& dev, RTCGeometry geom);

// The closest hit of `scene` with tnear <= t <= tfar (the ray's tfar is then the hit's t), or
// nullopt. Thread-safe.
std::optional<RTCRayHit> intersect1(RTCScene scene, glm::vec3 org, glm::vec3 dir, float tnear,
                                    float tfar);

}  // namespace rtlm::golden
