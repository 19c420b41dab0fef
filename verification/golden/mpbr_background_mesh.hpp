#pragma once
// The golden reference for Mobile-PBR's secondary rays against the background: the depth map
// (scenes/mpbr/background.hpp) as an Embree 3 triangle mesh, and a per-ray comparison of the
// rays the PE kernel resolved by its screen-space march (mpbr::BackgroundRayRecord,
// firmware/mpbr/ray_record.hpp) against it. docs/mpbr-intersection.md, "Secondary rays against
// the background", explains the counts.
//
// The mesh: one vertex per pixel centre, at BackgroundMaps::point(x, y); each 2x2 block of
// pixel centres (a "quad", named by its top-left pixel) is two triangles, split along the
// diagonal from its top-right to its bottom-left centre, wound to face the camera. A quad whose
// largest corner depth exceeds its smallest by more than max_depth_ratio straddles a
// silhouette and is left out, so the mesh holds no wall the camera never saw. The mesh ends at
// the outermost pixel centres: it covers the view (less half a pixel at each border) and
// nothing outside it.
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "firmware/mpbr/ray_record.hpp"
#include "scenes/mpbr/background.hpp"
#include "verification/golden/embree_device.hpp"
#include "verification/golden/mpbr_embree.hpp"

namespace rtlm::golden {

struct DepthMeshOptions {
  // A quad is skipped when max / min of its four corner depths exceeds this. 1.05: on the
  // synthetic room no quad lying on one plane, however grazing the view, exceeds 1.028 (seeds
  // 1-8; test_mpbr_background_mesh KeepsPlanes), while the table's front edge against the
  // floor behind it jumps by 23 % (seed 1). A silhouette whose jump is under 5 % (an edge against a
  // surface just behind it) is bridged: a wall at most 5 % of the depth deep.
  double max_depth_ratio = 1.05;
};

struct DepthMeshStats {
  std::size_t vertices = 0;   // pixel centres used by a kept quad
  std::size_t triangles = 0;  // 2 per kept quad
  std::size_t quads = 0;      // (width - 1) x (height - 1)
  std::size_t quads_skipped = 0;
  double max_depth_ratio = 0;
};

// The background's depth map as triangles in Embree (an Embree device of its own).
class DepthMesh {
 public:
  // std::invalid_argument for a map smaller than 2 x 2, a depth map of the wrong size, a depth
  // that is not finite and > 0 (naming the pixel), max_depth_ratio not finite or below 1, or a
  // map whose every quad is skipped.
  DepthMesh(const scenes::mpbr::BackgroundMaps& maps, const DepthMeshOptions& opt);

  int width() const { return width_; }
  int height() const { return height_; }
  const scenes::mpbr::CameraIntrinsics& camera() const { return camera_; }
  const DepthMeshStats& stats() const { return stats_; }
  // Whether the quad whose top-left pixel is (qx, qy), 0 <= qx < width - 1, 0 <= qy < height - 1,
  // was skipped (false outside that range: no quad there).
  bool quad_skipped(int qx, int qy) const;
  // Continuous pixel coordinates of camera-frame point p (p.z < 0): pixel (x, y)'s centre is at
  // (x, y), the inverse of CameraIntrinsics::ray.
  glm::dvec2 pixel_of(glm::dvec3 p) const;
  struct Hit {
    glm::dvec3 point;
    bool tilted = false;  // found by the pinhole retry, not by the ray itself
  };
  // The closest point of the mesh along org + t dir, t >= tmin (dir non-zero, not necessarily unit;
  // t is in units of |dir|), or nullopt. Thread-safe.
  // Embree 3's robust mode is watertight along shared edges but not always at a shared vertex:
  // a ray exactly through a pixel centre can fall through (47 of 6 309 camera rays through
  // every 7th pixel centre of the synthetic room, on flat walls). So a miss is retried with
  // the direction tilted by kPinholeTilt toward each of four sides and the nearest of their
  // hits is taken; a ray that misses the mesh by more than that misses all five.
  static constexpr double kPinholeTilt = 1e-6;  // rad: 4e-4 px at the 640x480 focal length
  std::optional<Hit> intersect(glm::dvec3 org, glm::dvec3 dir, double tmin) const;
  const EmbreeTriangles& triangles() const { return *mesh_; }

 private:
  int width_ = 0, height_ = 0;
  scenes::mpbr::CameraIntrinsics camera_;
  DepthMeshStats stats_;
  std::vector<std::uint8_t> skipped_;  // (width - 1) x (height - 1), row-major
  std::unique_ptr<EmbreeDevice> device_;
  std::unique_ptr<EmbreeTriangles> mesh_;
};

DepthMesh build_depth_mesh(const scenes::mpbr::BackgroundMaps& maps,
                           const DepthMeshOptions& opt = {});

struct BackgroundVerifyOptions {
  // Embree's ray starts this far (m) along the unit direction: the record's origin lies on the
  // object, not on the background, so only a self-hit at a background vertex is kept out.
  double tmin = 1e-4;
  // A kernel Hit agrees when its pixel lies within this many pixels of the pixel of Embree's
  // hit: the march steps and stops in whole pixels and shades the pixel where it crossed, so a
  // correct march is off by up to about one pixel, and two allows for the step that straddles
  // the crossing.
  double pixel_tolerance = 2.0;
  int max_examples = 12;
};

// Nearest-rank percentiles of a set of distances.
struct DistanceStats {
  std::size_t count = 0;
  double median = 0, p90 = 0, max = 0;
};

struct BackgroundKindCounts {
  std::size_t rays = 0, hit = 0, left_view = 0, behind = 0;
  std::size_t hit_agree = 0;
};

struct BackgroundVerifyExample {
  std::size_t index = 0;
  // "hit_far" (Embree hit beyond the pixel tolerance), "kernel_hit_embree_miss",
  // "left_view_embree_hit"
  std::string cls;
  mpbr::BackgroundRayRecord kernel{};
  std::optional<glm::dvec3> embree;  // Embree's hit point
  glm::dvec2 embree_pixel{0.0};      // its continuous pixel coordinates, when it hit
  double pixel_distance = 0, metres = 0;  // Hit records that Embree also hit
};

struct BackgroundVerifyResult {
  DepthMeshStats mesh;
  BackgroundVerifyOptions options;
  std::size_t rays = 0;
  // By the kernel's outcome.
  std::size_t hit = 0, left_view = 0, behind = 0;
  std::size_t tilted = 0;  // rays Embree found only on the pinhole retry (DepthMesh::intersect)
  // Hit records: hit_agree + hit_far + kernel_hit_embree_miss = hit.
  std::size_t hit_agree = 0, hit_far = 0, kernel_hit_embree_miss = 0;
  double agreement = 1.0;               // hit_agree / hit (1 without Hit records)
  DistanceStats hit_metres, hit_pixels;  // Hit records Embree hit too
  // LeftView records: the mesh ends at the view, so Embree usually misses too; a hit means the
  // ray crossed a surface in view that the march stepped over.
  std::size_t left_view_embree_miss = 0, left_view_embree_hit = 0;
  // Behind records: a hit is where the mesh continues behind the occluder the march passed
  // (distances from the kernel's pixel and point); a miss is a ray into the unseen.
  std::size_t behind_embree_miss = 0, behind_embree_hit = 0;
  DistanceStats behind_metres, behind_pixels;
  double unanswered = 0;  // (left_view + behind) / rays: the share the map cannot answer
  std::map<std::string, BackgroundKindCounts> by_kind;  // every RayKind, zero counts included
  std::vector<BackgroundVerifyExample> examples;        // first max_examples disagreements
};

// std::invalid_argument naming the record's index for a non-finite origin, a non-finite or zero
// direction, an unknown outcome, or a Hit or Behind record whose point is not finite or whose
// pixel lies outside the map; also for options with a tmin or tolerance not finite and >= 0.
BackgroundVerifyResult verify_background_rays(const DepthMesh& mesh,
                                              std::span<const mpbr::BackgroundRayRecord> rays,
                                              const BackgroundVerifyOptions& opt = {});

nlohmann::json to_json(const DepthMeshStats& s);
nlohmann::json to_json(const BackgroundVerifyResult& r);

}  // namespace rtlm::golden
