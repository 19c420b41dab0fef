#include "tlm/stats_sampler.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>

#include "tlm/trace/perfetto.hpp"

namespace tlm {

namespace {

// Exact decimal seconds of an integer femtosecond count (no floating point: the file is the
// same on every machine), trailing zeros dropped: 1'500'000'000 fs -> "0.0000015".
std::string seconds_text(Time t) {
  const auto v = t.value();
  std::string s = fmt::format("{}.{:015}", v / 1'000'000'000'000'000ULL, v % 1'000'000'000'000'000ULL);
  while (s.back() == '0') s.pop_back();
  if (s.back() == '.') s.pop_back();
  return s;
}

// A column name is a stat path; CSV needs quotes only for commas, quotes or line breaks, which
// stat names ([A-Za-z0-9_-] segments) cannot hold.
void append_number(std::string& out, double v) {
  if (std::isfinite(v)) fmt::format_to(std::back_inserter(out), "{}", v);  // shortest round trip
}

std::uint64_t count_of(const Stat& s) {
  if (const auto* a = dynamic_cast<const Average*>(&s)) return a->count();
  return dynamic_cast<const Histogram&>(s).count();
}
double sum_of(const Stat& s) {
  if (const auto* a = dynamic_cast<const Average*>(&s)) return a->sum();
  return dynamic_cast<const Histogram&>(s).sum();
}
double gauge_of(const Stat& s) {
  if (const auto* c = dynamic_cast<const Scalar*>(&s)) return c->value();
  return dynamic_cast<const Formula&>(s).value();
}

}  // namespace

IntervalSampler::IntervalSampler(const StatGroup& root, Time interval, std::string path,
                                 trace::PerfettoWriter* perfetto, std::uint64_t max_rows)
    : interval_(interval), path_(std::move(path)), tmp_(path_ + ".tmp"), perfetto_(perfetto),
      last_(Time::zero()), next_boundary_(interval), max_rows_(max_rows) {
  if (interval_ == Time::zero()) throw std::invalid_argument("stats interval must be > 0");
  root.for_each([this](const std::string& p, const Stat& s) {
    const std::string kind = s.kind();
    if (kind == "counter") {
      cols_.push_back({p, &s, Kind::CounterDelta});
    } else if (kind == "average" || kind == "histogram") {
      cols_.push_back({p + ".count", &s, Kind::CountDelta});
      cols_.push_back({p + ".mean", &s, Kind::MeanOfInterval});
    } else {
      cols_.push_back({p, &s, Kind::Gauge});
    }
  });
  file_ = std::fopen(tmp_.c_str(), "w");
  if (!file_) throw std::runtime_error(fmt::format("cannot write {}: {}", tmp_, std::strerror(errno)));
  line_ = "interval,t_start_s,t_end_s";
  for (const auto& c : cols_) (line_ += ',') += c.name;
  line_ += '\n';
  std::fwrite(line_.data(), 1, line_.size(), file_);
}

IntervalSampler::~IntervalSampler() {
  if (file_) std::fclose(file_);
}

void IntervalSampler::advance(Time now, Time next) {
  if (truncated_) return;
  // Boundaries in (now, next]: the state seen here holds until `next`. A boundary at or before
  // `now` was written by an earlier call (the first call comes at time 0, before any step).
  while (next_boundary_ > now && next_boundary_ <= next && next != Time::max()) {
    if (rows_ + 1 >= max_rows_) {  // keep one row for finish()
      truncated_ = true;
      return;
    }
    write_row(next_boundary_);
    next_boundary_ += interval_;
  }
}

void IntervalSampler::write_row(Time t_end) {
  line_.clear();
  fmt::format_to(std::back_inserter(line_), "{},{},{}", rows_, seconds_text(last_), seconds_text(t_end));
  for (auto& c : cols_) {
    line_ += ',';
    double v = 0.0;
    bool have = true;
    switch (c.kind) {
      case Kind::CounterDelta:
      case Kind::CountDelta: {
        const std::uint64_t now = c.kind == Kind::CounterDelta ? dynamic_cast<const Counter&>(*c.stat).value()
                                                               : count_of(*c.stat);
        const std::uint64_t d = now >= c.prev_count ? now - c.prev_count : now;  // reset: from 0
        c.prev_count = now;
        fmt::format_to(std::back_inserter(line_), "{}", d);
        v = static_cast<double>(d);
        break;
      }
      case Kind::MeanOfInterval: {
        const std::uint64_t n = count_of(*c.stat);
        const double s = sum_of(*c.stat);
        const bool reset = n < c.prev_count;
        const std::uint64_t dn = reset ? n : n - c.prev_count;
        const double ds = reset ? s : s - c.prev_sum;
        c.prev_count = n;
        c.prev_sum = s;
        have = dn > 0;
        if (have) {
          v = ds / static_cast<double>(dn);
          append_number(line_, v);
        }
        break;
      }
      case Kind::Gauge:
        v = gauge_of(*c.stat);
        append_number(line_, v);
        have = std::isfinite(v);
        break;
    }
    if (perfetto_ && have) perfetto_->counter("stats", c.name, last_, v);
  }
  line_ += '\n';
  if (std::fwrite(line_.data(), 1, line_.size(), file_) != line_.size())
    throw std::runtime_error(fmt::format("error writing {}: {}", tmp_, std::strerror(errno)));
  last_ = t_end;
  ++rows_;
}

void IntervalSampler::finish(Time end) {
  if (finished_) return;
  finished_ = true;
  // The last row holds what happened since the last boundary, events at `end` itself included
  // (it may have zero length): the counter columns then sum to the end-of-run totals.
  if (end >= last_ && !truncated_) write_row(end);
  const bool bad = std::fflush(file_) != 0 || std::ferror(file_);
  std::fclose(file_);
  file_ = nullptr;
  if (bad) throw std::runtime_error(fmt::format("error writing {}: {}", tmp_, std::strerror(errno)));
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw std::runtime_error(fmt::format("cannot rename {} to {}: {}", tmp_, path_, ec.message()));
}

}  // namespace tlm
