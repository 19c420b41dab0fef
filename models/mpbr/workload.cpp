#include "models/mpbr/workload.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rtlm::mpbr {

std::uint64_t RayTask::compute_cycles() const {
  std::uint64_t c = 0;
  for (const auto& p : phases)
    if (p.kind == TaskPhase::Kind::Compute) c += p.cycles;
  return c;
}

std::size_t account_index(const RayTask& t) {
  if (t.account >= kAccounts)
    throw std::invalid_argument("ray task: accounting class " + std::to_string(t.account) +
                                " not below " + std::to_string(kAccounts));
  return t.account;
}

std::uint64_t Workload::compute_cycles() const {
  std::uint64_t c = 0;
  for (const auto& t : tasks) c += t.compute_cycles();
  return c;
}

std::uint64_t Workload::memory_requests() const {
  std::uint64_t n = 0;
  for (const auto& t : tasks)
    for (const auto& p : t.phases)
      if (p.kind != TaskPhase::Kind::Compute) ++n;
  return n;
}

const char* to_string(TaskShape s) {
  switch (s) {
    case TaskShape::Uniform:
      return "uniform";
    case TaskShape::HeavyTailed:
      return "heavy";
    case TaskShape::Bimodal:
      return "bimodal";
  }
  return "?";
}

const char* to_string(Stage s) {
  switch (s) {
    case Stage::None:
      return "compute";
    case Stage::Bbox:
      return "bbox";
    case Stage::Triangle:
      return "triangle";
    case Stage::Shade:
      return "shade";
  }
  return "?";
}

TaskShape parse_task_shape(const std::string& s) {
  if (s == "uniform") return TaskShape::Uniform;
  if (s == "heavy") return TaskShape::HeavyTailed;
  if (s == "bimodal") return TaskShape::Bimodal;
  throw std::invalid_argument("task shape '" + s + "' is not one of: uniform, heavy, bimodal");
}

std::uint64_t SplitMix64::next() {
  std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::uint64_t SplitMix64::uniform(std::uint64_t lo, std::uint64_t hi) {
  if (hi <= lo) return lo;
  const std::uint64_t span = hi - lo + 1;  // hi - lo < 2^64 - 1 in every use here
  return lo + next() % span;               // modulo bias < span / 2^64: negligible
}

double SplitMix64::unit() {
  return static_cast<double>(next() >> 11) * 0x1.0p-53;
}

namespace {

std::uint32_t clamp_cycles(double v, std::uint32_t lo, std::uint32_t hi) {
  if (!(v >= lo)) return lo;  // also catches NaN
  if (v >= hi) return hi;
  return static_cast<std::uint32_t>(v);
}

std::uint32_t draw_length(const WorkloadSpec& s, SplitMix64& rng) {
  const std::uint32_t lo = std::max<std::uint32_t>(1, s.min_cycles);
  const std::uint32_t hi = std::max(lo, s.max_cycles);
  switch (s.shape) {
    case TaskShape::Uniform:
      return static_cast<std::uint32_t>(rng.uniform(lo, hi));
    case TaskShape::HeavyTailed: {
      const double u = 1.0 - rng.unit();  // (0, 1]
      return clamp_cycles(lo * std::pow(u, -1.0 / s.alpha), lo, hi);
    }
    case TaskShape::Bimodal: {
      const bool is_long = rng.unit() < s.long_fraction;
      const double mode = is_long ? hi : lo;
      const double j = (2.0 * rng.unit() - 1.0) * s.jitter;
      return clamp_cycles(mode * (1.0 + j), 1,
                          std::max(hi, static_cast<std::uint32_t>(mode * (1.0 + s.jitter)) + 1));
    }
  }
  return lo;
}

// Cuts the task's compute timeline at len * bbox_share and len * (bbox + triangle share).
void split_stages(RayTask& task, std::uint32_t len, const WorkloadSpec& s) {
  const double b = std::clamp(s.bbox_share, 0.0, 1.0);
  const double t = std::clamp(s.triangle_share, 0.0, 1.0 - b);
  const auto end_bbox = static_cast<std::uint64_t>(std::llround(len * b));
  const auto end_tri = static_cast<std::uint64_t>(std::llround(len * (b + t)));
  auto stage_at = [&](std::uint64_t pos) {
    return pos < end_bbox ? Stage::Bbox : pos < end_tri ? Stage::Triangle : Stage::Shade;
  };
  std::vector<TaskPhase> out;
  out.reserve(task.phases.size() + 2);
  std::uint64_t pos = 0;
  for (const TaskPhase& ph : task.phases) {
    if (ph.kind != TaskPhase::Kind::Compute) {
      out.push_back(ph);
      continue;
    }
    std::uint64_t left = ph.cycles;
    while (left > 0) {
      const Stage st = stage_at(pos);
      const std::uint64_t limit = st == Stage::Bbox ? end_bbox : st == Stage::Triangle ? end_tri : ~0ull;
      const std::uint64_t n = std::min(left, limit - pos);
      TaskPhase c;
      c.cycles = static_cast<std::uint32_t>(n);
      c.stage = st;
      out.push_back(c);
      pos += n;
      left -= n;
    }
  }
  task.phases = std::move(out);
}

}  // namespace

Workload make_workload(const WorkloadSpec& spec) {
  if (spec.banks == 0 || spec.words_per_bank == 0)
    throw std::invalid_argument("workload: banks and words_per_bank must be >= 1");
  Workload w;
  w.name = std::string(to_string(spec.shape)) + "-s" + std::to_string(spec.seed);
  SplitMix64 rng(spec.seed);
  w.tasks.reserve(spec.tasks);
  for (std::uint32_t t = 0; t < spec.tasks; ++t) {
    const std::uint32_t len = draw_length(spec, rng);
    // Requests: the mean rate times the length, rounded stochastically.
    const double want = len * spec.mem_per_kcycle / 1000.0;
    std::uint32_t n = static_cast<std::uint32_t>(want);
    if (rng.unit() < want - n) ++n;
    n = std::min<std::uint32_t>(n, len - 1);  // every compute chunk keeps >= 1 cycle
    // Each of the n + 1 compute chunks gets 1 cycle plus a share of the rest, cut at
    // sorted random points (or evenly when requests are aligned).
    const std::uint64_t extra = len - (n + 1);
    std::vector<std::uint64_t> cuts;
    cuts.reserve(n + 2);
    cuts.push_back(0);
    for (std::uint32_t i = 1; i <= n; ++i)
      cuts.push_back(spec.aligned_requests ? extra * i / (n + 1) : rng.uniform(0, extra));
    std::sort(cuts.begin() + 1, cuts.end());
    cuts.push_back(extra);
    RayTask task;
    task.phases.reserve(2 * n + 1);
    for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
      const auto c = static_cast<std::uint32_t>(1 + cuts[i + 1] - cuts[i]);
      task.phases.push_back({TaskPhase::Kind::Compute, c, 0, 0});
      if (i + 2 < cuts.size()) {
        TaskPhase m;
        m.kind = rng.unit() < spec.write_fraction ? TaskPhase::Kind::Write : TaskPhase::Kind::Read;
        m.bank = static_cast<std::uint16_t>(rng.uniform(0, spec.banks - 1));
        m.addr = static_cast<std::uint32_t>(rng.uniform(0, spec.words_per_bank - 1));
        task.phases.push_back(m);
      }
    }
    if (spec.bbox_share > 0 || spec.triangle_share > 0) split_stages(task, len, spec);
    w.tasks.push_back(std::move(task));
  }
  return w;
}

}  // namespace rtlm::mpbr
