#pragma once
// Sample-by-sample verification of the TRE ray kernel against Embree: every recorded sample's
// ray is intersected with the golden height field up to the same march limit; the two agree
// when both miss or both hit the same cell. Disagreements are put into geometric classes
// (docs/tre-golden.md):
//   neighbour_cell  both hit, the cells touch (share an edge or corner) and the two hit points
//                   are within neighbour_eps of each other: the hit is on or next to a cell
//                   boundary and rounding picked the other side;
//   near_limit      one of the hits lies within limit_eps of the march limit (the other side
//                   stopped just short or went just beyond);
//   silhouette      the ray passes within silhouette_eps of the surface: lowering the ray by
//                   silhouette_eps makes it hit where the kernel hit (kernel saw a ridge
//                   Embree's ray just cleared), or raising it makes Embree's hit go away or move
//                   next to the kernel's (Embree caught a ridge the kernel's ray just cleared);
//   grazing         |dot(normal, dir)| < grazing_cos at the hit(s): the ray runs almost in the
//                   surface, where a tiny error in t moves the hit by many cells;
//   overshoot       neither of the above and the kernel's hit is farther than Embree's (the
//                   kernel stepped over the first intersection) or it missed a hit Embree found;
//   phantom         neither of the above and the kernel's hit is nearer than Embree's first
//                   hit, or the kernel hit where Embree finds nothing: the kernel's surface is
//                   not Embree's.
// overshoot and phantom are real errors; the other classes are numerical.
#include <cstddef>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "firmware/tre/layout.hpp"
#include "verification/golden/t_error_stats.hpp"
#include "verification/golden/tre_embree.hpp"

namespace rtlm::golden {

struct VerifyOptions {
  // Limit for samples that hit (misses carry theirs in SampleRecord::t); infinity: none.
  float march_limit = std::numeric_limits<float>::infinity();
  float neighbour_eps = 0.02f;   // map units
  float limit_eps = 1e-3f;       // fraction of the limit
  float silhouette_eps = 0.02f;  // map units
  float grazing_cos = 0.02f;     // |cos| between the ray and the surface normal
  int max_examples = 12;         // disagreements kept as examples (the first ones)
};

// The names of the disagreement classes, in the order they are tested.
inline const std::vector<std::string>& disagreement_classes() {
  static const std::vector<std::string> names{"neighbour_cell", "near_limit", "silhouette",
                                              "grazing",        "overshoot",  "phantom"};
  return names;
}

struct VerifyExample {
  std::size_t index = 0;  // into the samples
  std::string cls;
  tre::SampleRecord kernel{};
  std::optional<EmbreeHeightfield::Hit> embree;
  float limit = 0;
};

struct VerifyResult {
  std::size_t rays = 0;
  std::size_t agree = 0;   // both miss, or both hit the same cell
  double agreement = 1.0;  // agree / rays (1 for no rays)
  std::size_t both_miss = 0;
  std::size_t both_hit = 0;                          // same cell
  std::size_t tri_agree = 0;                         // same cell and same triangle
  std::map<std::string, std::size_t> disagreements;  // every class, zero counts included
  TErrorStats t_error;                               // over the agreeing hits, map units
  std::vector<VerifyExample> examples;
};

// std::invalid_argument for a sample with a non-finite ray or a non-unit direction (|1 - |dir||
// > 1e-3), naming its index.
VerifyResult verify_samples(const EmbreeHeightfield& hf, std::span<const tre::SampleRecord> samples,
                            const VerifyOptions& opt);

nlohmann::json to_json(const VerifyResult& r);

}  // namespace rtlm::golden
