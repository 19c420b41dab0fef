#pragma once
// Mobile-PBR's background: the four physical-attribute (PA) maps that inverse rendering
// produces from the camera image (Mobile-PBR JSSC 2025 Sec. II-A, Fig. 5(a)): albedo, normal,
// depth and lighting at the IR resolution 480 x 640 (Sec. V-B), loaded from image files or
// rendered from a built-in synthetic indoor scene together with its camera image.
//
// Camera frame (all maps): the camera at the origin looking down -z, +x right, +y up (image
// row 0 is the top). Pixel (x, y) is seen along the ray through its centre,
//   d = ((x + 0.5 - W/2) / f, -(y + 0.5 - H/2) / f, -1),  f = (H/2) / tan(vfov/2).
//   depth   distance along the optical axis (-z of the surface point, > 0), scene units (m)
//   normal  unit surface normal in the camera frame, facing the camera
//   albedo  diffuse reflectance, linear RGB in [0, 1]
//   lighting  shading S (linear RGB, unbounded): the camera sees radiance albedo x S; on a
//           light source albedo is 1 and S its emitted radiance
// So the 3-D point of pixel (x, y) is depth * d.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "scenes/image.hpp"

namespace rtlm::scenes::mpbr {

struct CameraIntrinsics {
  // Vertical field of view (assumed 60 degrees: the paper does not publish its camera).
  double vfov_deg = 60.0;
  // Focal length in pixels for an image `height` pixels tall.
  double focal_px(int height) const;
  // Direction (not normalised, z = -1) through the centre of pixel (x, y).
  glm::dvec3 ray(double x, double y, int width, int height) const;
};

// A plane n . p = offset in the camera frame, n unit.
struct Plane {
  glm::dvec3 normal{0.0, 1.0, 0.0};
  double offset = 0.0;
  double distance(const glm::dvec3& p) const;
};

struct BackgroundMaps {
  int width = 640, height = 480;   // IR resolution 480 x 640 (Mobile-PBR Sec. V-B)
  Image albedo, normal, lighting;  // normal's rgb holds x, y, z
  std::vector<float> depth;        // width * height, row-major
  CameraIntrinsics camera;

  std::size_t pixels() const {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
  float depth_at(int x, int y) const {
    return depth[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                 static_cast<std::size_t>(x)];
  }
  // Camera-frame point of pixel (x, y)'s centre.
  glm::dvec3 point(int x, int y) const;
  // std::invalid_argument naming the map and the problem: a size other than width x height,
  // a non-finite value, depth <= 0, a normal not unit length within 1e-2.
  void validate() const;
};

// Files of a background. Albedo and normal: any format OpenImageIO reads (PNG fine); an 8- or
// 16-bit normal image is decoded as n = 2v - 1, a float one (EXR) taken as it is; normals are
// renormalised. Depth: one channel, float (EXR); lighting: RGB float (EXR, HDR).
struct BackgroundFiles {
  std::filesystem::path albedo, normal, depth, lighting;
};

// Loads and checks the four maps: each must be expected_width x expected_height (default the
// IR resolution), depth single-channel float and lighting float. std::runtime_error naming the
// file and the problem (missing, unreadable, wrong size or channels, integer depth/lighting,
// non-positive depth, zero normal).
BackgroundMaps load_background(const BackgroundFiles& files, const CameraIntrinsics& camera = {},
                               int expected_width = 640, int expected_height = 480);
// Writes albedo and normal as 8-bit PNG (normal encoded 0.5 n + 0.5), depth and lighting as
// float EXR (lossless). std::runtime_error naming the file on failure.
void write_background(const BackgroundFiles& files, const BackgroundMaps& maps);

// ---- The built-in synthetic indoor scene.
struct SyntheticParams {
  std::uint64_t seed = 1;
  int width = 640, height = 480;  // IR resolution (Mobile-PBR Sec. V-B)
  CameraIntrinsics camera;
  int area_light_samples = 4;  // per axis: n x n stratified shadow samples of the ceiling light
};

struct SyntheticLight {
  enum class Kind { Area, Point } kind = Kind::Area;
  glm::dvec3 position{0.0};   // camera frame; the area light's centre
  glm::dvec3 u{0.0}, v{0.0};  // area light: half-edge vectors (camera frame)
  glm::dvec3 radiance{0.0};   // area: emitted radiance; point: intensity (W/sr-like)
};

struct SyntheticScene {
  BackgroundMaps maps;  // exact maps (one ray per pixel centre)
  Image camera_image;   // sRGB display values of clamp(albedo x lighting, 0, 1)
  Plane floor;          // the room's floor in the camera frame
  std::vector<SyntheticLight> lights;
  std::string description;  // room size, furniture, lights
};

// A room (floor, ceiling, four walls) with a table and boxes on the floor, lit by a ceiling
// area light and a point light above the table whose bulb is a small emitting cube; sizes,
// colours and positions drawn from the seed (same seed, same bits). Rendered analytically by a
// ray caster against planes and boxes: direct light with shadows (area light sampled on a
// fixed n x n grid) plus a constant ambient term. std::invalid_argument for a bad size.
SyntheticScene synthetic_indoor(const SyntheticParams& p = {});

// sRGB transfer curve (IEC 61966-2-1) and its inverse.
float srgb_encode(float linear);
float srgb_decode(float encoded);

// The floor under the maps: pixels whose normal is within `max_tilt_deg` of the camera's up
// (+y), back-projected; the lowest height level holding at least a fifth of the most
// populated level's pixels (so a table top is not taken for the floor); the plane's normal is
// the mean of those pixels' normals and its offset the mean of n . p over them.
// std::runtime_error when fewer than `min_pixels` pixels qualify.
Plane floor_from_maps(const BackgroundMaps& maps, double max_tilt_deg = 20.0, int min_pixels = 200);

}  // namespace rtlm::scenes::mpbr
