#pragma once
// One ray the Mobile-PBR PE kernel traced against an object's triangles (primary or
// secondary), as recorded for the golden comparison against Embree
// (verification/golden/mpbr_embree.hpp). World coordinates; a hit is the kernel's closest
// accepted triangle (tmin < t <= tmax after its near-threshold).
#include <cstdint>

#include <glm/vec3.hpp>

namespace rtlm::mpbr {

struct RayRecord {
  glm::dvec3 org{0.0}, dir{0.0};
  double tmin = 0, tmax = 0;  // the interval the kernel searched (tmax may be infinity)
  bool hit = false;
  std::uint32_t prim = 0;  // triangle index into the mesh, when hit
  double t = 0;            // world t of the hit, when hit
};

}  // namespace rtlm::mpbr
