#pragma once
// Statistics over time (gem5's periodic dumps, SST's numbered stat files): every statistic of
// a StatGroup tree sampled at fixed simulated intervals into one CSV file, one row per interval,
// one column per value, and optionally as Perfetto counter tracks from the same samples.
//
// Columns (fixed at construction: models register their stats while the platform is built):
//   interval, t_start_s, t_end_s        the interval [t_start, t_end) in simulated seconds
//   P            Counter P: its increase within the interval (a delta)
//   P.count      Average/Histogram P: samples taken within the interval (a delta)
//   P.mean       Average/Histogram P: the mean of those samples (empty when none)
//   P            Scalar/Formula P: its value at t_end (a gauge; a formula such as a
//                utilisation is whatever it computes from its inputs at that moment)
// Min, max and histogram buckets are not per interval (they cannot be differenced); the
// end-of-run stats.json keeps them. A counter that went down (reset() at the end of a warm-up)
// counts from zero again: its delta is the new value.
//
// Exact boundaries without perturbing the model: advance() is called between time steps with
// the time of the next event (Simulation::next_event_time()); the state is constant until
// then, so every boundary k*T in (now, next] gets the current values, i.e. the sample at k*T
// holds every event before k*T and none at or after it. The sampler schedules no event of its
// own: results, traces and kernel statistics are identical with and without it.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "tlm/stats.hpp"
#include "tlm/time.hpp"

namespace tlm {
namespace trace {
class PerfettoWriter;
}

class IntervalSampler {
 public:
  // Writes `path` (through path + ".tmp", renamed by finish()). Throws std::invalid_argument
  // for an interval of zero, std::runtime_error if the file cannot be created. `perfetto`
  // (optional) gets one counter track per column, group "stats", at each interval's start.
  // At most `max_rows` rows are written (then truncated() is true and sampling stops; the
  // file stays valid).
  IntervalSampler(const StatGroup& root, Time interval, std::string path,
                  trace::PerfettoWriter* perfetto = nullptr, std::uint64_t max_rows = 1'000'000);
  IntervalSampler(const IntervalSampler&) = delete;
  IntervalSampler& operator=(const IntervalSampler&) = delete;
  ~IntervalSampler();  // closes without renaming when finish() was not called

  // Between time steps: `now` is the current time (its events are done), `next` the time of
  // the next event (Time::max() when none). Writes a row for every boundary in (now, next].
  void advance(Time now, Time next);
  // At the end of the run: a last, partial row [last boundary, end] that also holds the events
  // at `end` itself (so each counter column sums to the counter's final value; the row may
  // have zero length), then the file is renamed into place. Throws std::runtime_error on a
  // write error.
  void finish(Time end);

  std::size_t columns() const { return cols_.size(); }
  std::uint64_t rows() const { return rows_; }
  bool truncated() const { return truncated_; }
  Time interval() const { return interval_; }

 private:
  enum class Kind : std::uint8_t { CounterDelta, CountDelta, MeanOfInterval, Gauge };
  struct Column {
    std::string name;
    const Stat* stat;
    Kind kind;
    std::uint64_t prev_count = 0;  // counter value / sample count at the last boundary
    double prev_sum = 0.0;         // sum of samples at the last boundary (means)
  };
  void write_row(Time t_end);

  Time interval_;
  std::string path_, tmp_;
  trace::PerfettoWriter* perfetto_;
  std::FILE* file_ = nullptr;
  std::vector<Column> cols_;
  Time last_;  // the end of the last row written (its next row starts here)
  Time next_boundary_;
  std::uint64_t rows_ = 0;
  std::string line_;  // reused row buffer
  bool finished_ = false;
  std::uint64_t max_rows_;
  bool truncated_ = false;
};

}  // namespace tlm
