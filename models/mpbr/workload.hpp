#pragma once
// Synthetic ray-task workloads for the Mobile-PBR scheduling model (GRTS/GMAC/RTTC): each
// task is a sequence of compute phases (cycles) and memory requests (read/write, bank,
// address), standing in for one ray's BBOX / triangle / shading work. The PE datapath model
// (models/mpbr/pcu.*) produces real task costs; these generators give controlled shapes for
// the scheduler study. Deterministic: the same spec and seed give the same workload on every
// host (own PRNG and integer arithmetic, no std:: distributions).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace rtlm::mpbr {

// Which part of the PE's RT controller a compute phase stands for (JSSC 2025 Sec. IV-A,
// Fig. 13(b)): the BBOX intersection evaluator, the triangle intersection evaluator, or the
// object shader. None: not split (the scheduling study needs only lengths). Traces show it.
enum class Stage : std::uint8_t { None, Bbox, Triangle, Shade };
const char* to_string(Stage s);

// One step of a ray task.
struct TaskPhase {
  enum class Kind : std::uint8_t { Compute, Read, Write };
  Kind kind = Kind::Compute;
  std::uint32_t cycles = 0;  // Compute: duration in cycles (>= 1)
  std::uint16_t bank = 0;    // Read/Write: target SRAM bank
  std::uint32_t addr = 0;    // Read/Write: word address inside the bank
  Stage stage = Stage::None;  // Compute: which evaluator
};

// Accounting classes a task can belong to (RayTask::account). The array sums each class's busy
// and memory-wait cycles (ArrayResult); a class changes nothing in the schedule.
inline constexpr std::size_t kAccounts = 8;

struct RayTask {
  std::vector<TaskPhase> phases;
  // Its accounting class, < kAccounts (the RT kernel puts its task kind here; synthetic
  // workloads leave 0). Bookkeeping only: the schedule never reads it.
  std::uint8_t account = 0;
  std::uint64_t compute_cycles() const;
};

// t.account as an index; std::invalid_argument when it is not below kAccounts.
std::size_t account_index(const RayTask& t);

struct Workload {
  std::string name;
  std::vector<RayTask> tasks;  // handed out in this order
  std::uint64_t compute_cycles() const;
  std::uint64_t memory_requests() const;
};

// Task-length distributions.
enum class TaskShape : std::uint8_t {
  Uniform,      // compute cycles uniform in [min_cycles, max_cycles]
  HeavyTailed,  // Pareto(alpha) from min_cycles, capped at max_cycles
  Bimodal,      // min_cycles (short) or max_cycles (long) with probability long_fraction,
                // each jittered by +-jitter
};
const char* to_string(TaskShape s);
TaskShape parse_task_shape(const std::string& s);  // std::invalid_argument naming choices

struct WorkloadSpec {
  TaskShape shape = TaskShape::Uniform;
  std::uint32_t tasks = 480;
  std::uint32_t min_cycles = 100;
  std::uint32_t max_cycles = 500;
  double alpha = 1.2;            // HeavyTailed: Pareto shape
  double long_fraction = 0.05;   // Bimodal: probability of a long task
  double jitter = 0.1;           // Bimodal: relative jitter of each mode
  double mem_per_kcycle = 10.0;  // memory requests per 1000 compute cycles (mean)
  double write_fraction = 0.5;   // share of requests that are writes
  std::uint32_t banks = 8;       // SRAM banks requests spread over (uniformly)
  std::uint32_t words_per_bank = 1024;
  // Requests are issued at fixed fractions of a task's compute time (evenly spaced) rather
  // than at random points: PEs that start together then request together, as rays of one
  // round do in the barrier baseline (the conflict case the paper describes).
  bool aligned_requests = false;
  // Split of each task's compute time into BBOX evaluation, triangle evaluation and shading
  // (the rest), in that order; compute chunks that straddle a boundary are cut in two. Both 0:
  // no split. Cutting adds no cycles and draws no random numbers: the same spec with and
  // without a split schedules identically (tested).
  double bbox_share = 0;
  double triangle_share = 0;
  std::uint64_t seed = 1;
};

// Builds a workload; `name` defaults to "<shape>-s<seed>".
Workload make_workload(const WorkloadSpec& spec);

// A small deterministic PRNG (splitmix64), exposed for tests and random workload specs.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next();
  // Uniform integer in [lo, hi] (inclusive).
  std::uint64_t uniform(std::uint64_t lo, std::uint64_t hi);
  // Uniform double in [0, 1).
  double unit();

 private:
  std::uint64_t s_;
};

}  // namespace rtlm::mpbr
