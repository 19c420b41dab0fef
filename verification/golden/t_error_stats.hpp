#pragma once
// The distance error of the hits a golden check found agreeing (kernel and Embree hit the same
// cell or triangle): count, max, median and 99th percentile of |t_kernel - t_embree| and of it
// relative to t_embree. Shared by the TRE and Mobile-PBR checks (tre_verify, mpbr_embree).
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace rtlm::golden {

struct TErrorStats {
  std::size_t count = 0;
  double max_abs = 0, median_abs = 0, p99_abs = 0;  // the check's units (map, world)
  double max_rel = 0, median_rel = 0, p99_rel = 0;  // |dt| / t_embree
};

// Collects the agreeing hits' t, then summarises them.
class TErrorSamples {
 public:
  // rel_floor: the smallest t_embree the relative error divides by (a hit at t = 0).
  explicit TErrorSamples(double rel_floor) : rel_floor_(rel_floor) {}
  void add(double t_kernel, double t_embree);
  // Nearest-rank percentiles (no interpolation: deterministic and exact). Sorts the samples.
  TErrorStats stats();

 private:
  double rel_floor_;
  std::vector<double> abs_, rel_;
};

// {"count", "abs": {max, median, p99}, "rel": {...}, "unit": unit}
nlohmann::json t_error_json(const TErrorStats& s, std::string_view unit);

}  // namespace rtlm::golden
