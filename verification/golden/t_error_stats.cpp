#include "verification/golden/t_error_stats.hpp"

#include <algorithm>
#include <cmath>

namespace rtlm::golden {

namespace {

double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const auto n = static_cast<double>(sorted.size());
  const auto rank = static_cast<std::size_t>(std::ceil(q * n));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

}  // namespace

void TErrorSamples::add(double t_kernel, double t_embree) {
  const double dt = std::fabs(t_kernel - t_embree);
  abs_.push_back(dt);
  rel_.push_back(dt / std::max(t_embree, rel_floor_));
}

TErrorStats TErrorSamples::stats() {
  std::sort(abs_.begin(), abs_.end());
  std::sort(rel_.begin(), rel_.end());
  TErrorStats s;
  s.count = abs_.size();
  if (abs_.empty()) return s;
  s.max_abs = abs_.back();
  s.median_abs = percentile(abs_, 0.5);
  s.p99_abs = percentile(abs_, 0.99);
  s.max_rel = rel_.back();
  s.median_rel = percentile(rel_, 0.5);
  s.p99_rel = percentile(rel_, 0.99);
  return s;
}

nlohmann::json t_error_json(const TErrorStats& s, std::string_view unit) {
  return {{"count", s.count},
          {"abs", {{"max", s.max_abs}, {"median", s.median_abs}, {"p99", s.p99_abs}}},
          {"rel", {{"max", s.max_rel}, {"median", s.median_rel}, {"p99", s.p99_rel}}},
          {"unit", std::string(unit)}};
}

}  // namespace rtlm::golden
