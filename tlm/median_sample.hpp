#pragma once
// The median of a stream of values in bounded memory, for reports over runs of any length:
// exact (the same value as sorting every value) for up to `capacity` values; past that, the
// median of an evenly spaced subsample of at least capacity / 2 of them (every 2^k-th value,
// k growing as the stream does), so a run of 10^9 frames keeps no 10^9-entry list.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace tlm {

class MedianSample {
 public:
  explicit MedianSample(std::size_t capacity = std::size_t{1} << 16) : cap_(std::max<std::size_t>(capacity, 2)) {}

  void add(double v) {
    if (seen_ % stride_ == 0) {
      if (kept_.size() == cap_) {  // full: keep every other value and take every 2 stride-th from now
        std::size_t j = 0;
        for (std::size_t i = 0; i < kept_.size(); i += 2) kept_[j++] = kept_[i];
        kept_.resize(j);
        stride_ *= 2;
      }
      if (seen_ % stride_ == 0) kept_.push_back(v);
    }
    ++seen_;
  }
  // 0 when empty; the mean of the middle two for an even count.
  double median() const {
    if (kept_.empty()) return 0;
    std::vector<double> v = kept_;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  }
  bool exact() const { return stride_ == 1; }
  std::uint64_t count() const { return seen_; }
  std::size_t kept() const { return kept_.size(); }

 private:
  std::size_t cap_;
  std::vector<double> kept_;
  std::uint64_t seen_ = 0, stride_ = 1;
};

}  // namespace tlm
