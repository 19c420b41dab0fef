#pragma once
// The golden reference for Mobile-PBR's ray-triangle intersections: the object's triangles as
// an Embree 3 triangle mesh in robust mode (watertight, no accuracy shortcuts), and a per-ray
// comparison of the rays the PE kernel recorded (firmware/mpbr/ray_record.hpp) against it.
//
// Two results agree when both miss or both hit the same triangle; for an any-hit record (a
// shadow ray, which stops at the first triangle it finds) when both hit or both miss, whichever
// triangle and t. A disagreement is put into the first class that explains it
// (docs/mpbr-intersection.md); distances are fractions of the mesh's bounding-box diagonal D:
//   near_threshold  a hit lies within near_eps D of the ray's tmin or tmax: the near-threshold
//                   (or the interval's end) decided it;
//   vertex          a hit point (either side's, on its own triangle) lies within vertex_eps D
//                   of a vertex of that triangle;
//   edge            ... within edge_eps D of an edge of that triangle;
//   grazing         |cos| between the ray and a hit triangle's normal is below grazing_cos;
//   coincident      both hit different triangles at t within coincident_eps D of each other,
//                   away from edges (overlapping or duplicated triangles in the mesh);
//   other           none of these: a real error.
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "firmware/mpbr/ray_record.hpp"
#include "verification/golden/embree_device.hpp"
#include "verification/golden/t_error_stats.hpp"

namespace rtlm::golden {

class EmbreeTriangles {
 public:
  // Copies the mesh (single precision, as Embree holds it) and builds the BVH.
  // std::invalid_argument for no triangles, an index out of range (naming the triangle) or a
  // non-finite position.
  EmbreeTriangles(const EmbreeDevice& dev, std::span<const glm::vec3> positions,
                  std::span<const std::array<std::uint32_t, 3>> triangles);
  ~EmbreeTriangles();
  EmbreeTriangles(const EmbreeTriangles&) = delete;
  EmbreeTriangles& operator=(const EmbreeTriangles&) = delete;

  struct Hit {
    double t;
    std::uint32_t prim;
    float u, v;  // barycentrics of vertices 1 and 2
  };
  // The closest hit with tmin <= t <= tmax (Embree's interval), or nullopt. Thread-safe.
  std::optional<Hit> intersect(glm::dvec3 org, glm::dvec3 dir, double tmin, double tmax) const;

  const std::vector<glm::vec3>& positions() const { return pos_; }
  const std::vector<std::array<std::uint32_t, 3>>& triangles() const { return tri_; }
  double diagonal() const { return diag_; }  // of the bounding box

 private:
  RTCScene scene_ = nullptr;
  std::vector<glm::vec3> pos_;
  std::vector<std::array<std::uint32_t, 3>> tri_;
  double diag_ = 0;
};

struct MpbrVerifyOptions {
  double near_eps = 1e-6;        // fraction of D
  double vertex_eps = 1e-5;      // fraction of D
  double edge_eps = 1e-5;        // fraction of D
  double grazing_cos = 1e-3;     // |cos(ray, normal)|
  double coincident_eps = 1e-6;  // fraction of D
  int max_examples = 12;
};

inline const std::vector<std::string>& mpbr_disagreement_classes() {
  static const std::vector<std::string> names{"near_threshold", "vertex",     "edge",
                                              "grazing",        "coincident", "other"};
  return names;
}

struct MpbrVerifyExample {
  std::size_t index = 0;
  std::string cls;
  mpbr::RayRecord kernel{};
  std::optional<EmbreeTriangles::Hit> embree;
};

struct MpbrKindAgreement {
  std::size_t rays = 0, agree = 0;
  double agreement = 1.0;  // agree / rays
};

struct MpbrVerifyResult {
  std::size_t rays = 0;
  std::size_t agree = 0;  // both_miss + same_triangle + occlusion_agree
  double agreement = 1.0;
  std::size_t both_miss = 0, same_triangle = 0;       // of the closest-hit rays
  std::size_t any_hit_rays = 0, occlusion_agree = 0;  // occlusion_agree: both hit or both miss
  std::size_t kernel_hits = 0, embree_hits = 0;
  std::map<std::string, std::size_t> disagreements;  // every class, zero counts included
  std::map<std::string, MpbrKindAgreement> by_kind;  // by mpbr::to_string(RayKind), kinds seen
  TErrorStats t_error;  // over the closest-hit same-triangle hits, world units
  std::vector<MpbrVerifyExample> examples;
};

// Classifies why kernel record `k` and Embree's closest hit `e` differ (they must differ; for an
// any-hit record one of them misses).
std::string classify_disagreement(const EmbreeTriangles& mesh, const MpbrVerifyOptions& opt,
                                  const mpbr::RayRecord& k,
                                  const std::optional<EmbreeTriangles::Hit>& e);

// std::invalid_argument for a record with a non-finite or zero direction, a non-finite origin,
// NaN or inverted [tmin, tmax], or a hit whose prim is out of range or t not finite, naming
// its index.
MpbrVerifyResult verify_rays(const EmbreeTriangles& mesh, std::span<const mpbr::RayRecord> rays,
                             const MpbrVerifyOptions& opt = {});

nlohmann::json to_json(const MpbrVerifyResult& r);

}  // namespace rtlm::golden
