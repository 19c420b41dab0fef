#pragma once
// The canonical placement of a virtual object in a background (the paper does not publish its
// placements: Table II's note, "FPS varies with the object's placement and shape"). The
// object, in its own frame with +y up and +z its front (the OBJ/glTF convention the Table II
// meshes follow), is
//   1. turned so its up is the floor's normal and its front faces the camera (the front is the
//      floor-plane direction from the object towards the camera),
//   2. scaled so its bounding box, seen from the camera, fills `view_share` of the image in the
//      tighter of the two directions (the projected box's height / image height or its width /
//      image width, whichever is larger, equals view_share),
//   3. stood with the centre of its bounding box's bottom face on the floor point seen through
//      pixel (width/2, anchor_row * height).
// With share_of = Pixels, step 2 scales it instead until its silhouette covers view_share of
// the image's pixel centres.
// Steps 2-3 are iterated (perspective makes the share depend on the scale); if the box leaves
// the image the scale is reduced until it fits. All in the camera frame of background.hpp.
#include <cstddef>
#include <cstdint>

#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>

#include "scenes/mpbr/background.hpp"
#include "scenes/mpbr/mesh.hpp"

namespace rtlm::scenes::mpbr {

struct PlacementParams {
  // Share of the view the object's bounding box fills (assumed 0.4: the paper's Fig. 19
  // renders show objects about 40 % of the image tall).
  double view_share = 0.4;
  // Image row (fraction of the height from the top) whose centre pixel sees the floor point the
  // object stands on (assumed 0.75: the lower part of the view, where the floor is).
  double anchor_row = 0.75;
  // What view_share measures. Box: the projected bounding box's height or width (above).
  // Pixels: the share of the image's pixels whose centres the object covers (its silhouette),
  // so objects of every shape cover the same number of pixels.
  enum class ShareOf : std::uint8_t { Box, Pixels };
  ShareOf share_of = ShareOf::Box;
};

struct Placement {
  glm::dmat4 transform{1.0};  // object frame -> camera frame
  double scale = 1.0;         // uniform scale applied to the object
  glm::dvec3 anchor{0.0};     // floor point under the object (camera frame)
  // The projected bounding box of the placed vertices in pixels, and the share it fills.
  glm::dvec2 screen_lo{0.0}, screen_hi{0.0};
  double share = 0.0;
  double pixel_share = 0.0;   // share of the image's pixel centres the silhouette covers
  Mesh mesh;  // the placed mesh (positions in the camera frame)
};

// std::invalid_argument naming the parameter for a share outside (0, 1], an anchor row
// outside (0, 1), an empty or flat-in-every-direction mesh; std::runtime_error when the anchor
// ray does not meet the floor in front of the camera or the object cannot be fitted in view.
Placement place_object(const Mesh& mesh, const Plane& floor, const CameraIntrinsics& camera,
                       int width, int height, const PlacementParams& p = {});

// The pixels of a width x height image whose centres the mesh, transformed by `m` into the
// camera frame, covers (triangles with a vertex behind the camera are left out).
std::size_t covered_pixels(const Mesh& mesh, const glm::dmat4& m, const CameraIntrinsics& camera,
                           int width, int height);

// Pixel coordinates (x right, y down, continuous: pixel (i, j)'s centre is (i + 0.5, j + 0.5))
// of a camera-frame point in front of the camera (z < 0).
glm::dvec2 project(const glm::dvec3& p, const CameraIntrinsics& camera, int width, int height);

}  // namespace rtlm::scenes::mpbr
