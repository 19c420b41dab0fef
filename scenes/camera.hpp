#pragma once
// A camera pose over a map and the paths that move it (the TRE client's "smooth path
// generation, both user directed and random": Minor et al. 2005).
//
// Frame: map x east, map y south, z up, all in map units (texel spacings; heights converted
// with TerrainInfo::units_per_height()). yaw is the compass heading of the view direction
// measured from +x towards +y (radians), pitch is up from the horizontal (radians, + looks up),
// roll turns the image clockwise as seen by the viewer (radians).
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace rtlm::scenes {

struct CameraPose {
  glm::dvec3 eye{0.0, 0.0, 0.0};
  double yaw = 0.0, pitch = 0.0, roll = 0.0;
};

struct Keyframe {
  double time = 0.0;  // seconds of the flythrough
  CameraPose pose;
};

}  // namespace rtlm::scenes
