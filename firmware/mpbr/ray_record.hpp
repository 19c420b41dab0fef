#pragma once
// What the Mobile-PBR PE kernel (firmware/mpbr/rt_kernel.hpp) records of the rays it traces, for
// the golden comparisons:
//   RayRecord            one ray against the object's triangles (primary or secondary), checked
//                        against Embree over the same triangles (verification/golden/mpbr_embree.hpp);
//   BackgroundRayRecord  one secondary ray (reflection, refraction exit) that left the object and
//                        was resolved against the background maps, checked against an Embree mesh
//                        built from the depth map (verification/golden/mpbr_background_mesh.hpp).
// World coordinates are the camera frame of scenes/mpbr/background.hpp.
#include <cstdint>

#include <glm/vec3.hpp>

namespace rtlm::mpbr {

// Which kind of ray a record is (reports break agreement down by it).
enum class RayKind : std::uint8_t { Primary, Reflection, Refraction, Shadow };
inline const char* to_string(RayKind k) {
  switch (k) {
    case RayKind::Primary: return "primary";
    case RayKind::Reflection: return "reflection";
    case RayKind::Refraction: return "refraction";
    case RayKind::Shadow: return "shadow";
  }
  return "?";
}

struct RayRecord {
  glm::dvec3 org{0.0}, dir{0.0};
  double tmin = 0, tmax = 0;  // the interval the kernel searched (tmax may be infinity)
  bool hit = false;
  std::uint32_t prim = 0;  // triangle index into the mesh, when hit
  double t = 0;            // world t of the hit, when hit
  // Shadow rays stop at the first triangle they find (any hit): only hit/miss is comparable,
  // `prim` and `t` are that first triangle's, not necessarily the closest.
  bool any_hit = false;
  RayKind kind = RayKind::Primary;
};

// A secondary ray resolved against the background maps by the kernel's screen-space march over
// the depth map.
struct BackgroundRayRecord {
  enum class Outcome : std::uint8_t {
    Hit,        // crossed the depth map's surface: `point` is the surface point found
    LeftView,   // left the camera's view (or went behind the camera) before crossing it:
                // the map cannot answer; the kernel takes the lighting map's mean as the
                // environment
    Behind,     // passed behind the surface by more than the thickness and left the view or
                // ran out of steps there: a disoccluded region the map does not hold; the
                // kernel takes the pixel where it went behind
  };
  glm::dvec3 org{0.0}, dir{0.0};  // dir unit length
  Outcome outcome = Outcome::LeftView;
  glm::dvec3 point{0.0};  // Hit / Behind: the surface point whose pixel the kernel shaded with
  int px = -1, py = -1;   // Hit / Behind: that pixel
  RayKind kind = RayKind::Reflection;
};

}  // namespace rtlm::mpbr
