#pragma once
// The TRE paper's baseline (rate 1): a 2.0 GHz PowerPC G5 (970) running the ray kernel and
// shader single-threaded with VMX, from main memory through its caches, with no image encode.
// The model is a throughput core plus a two-level cache:
//   time = (instructions * cpi + L1-miss stalls) / clock
// where an L1 miss that hits L2 stalls l2_latency cycles and an L2 miss memory_latency cycles,
// times (1 - miss_overlap) for the misses the out-of-order core and its prefetch streams hide.
// Cache geometry from the IBM PowerPC 970FX User's Manual: L1 data 32 KB, 2-way, 128-byte lines;
// L2 512 KB, 8-way, 128-byte lines. The latencies, cpi and overlap are assumptions (defaults
// cited in g5.cpp) that calibration fits to the published relative rates.
#include <cstdint>
#include <string>
#include <vector>

#include "tlm/config.hpp"

namespace rtlm::g5 {

// A set-associative cache with LRU replacement (tags only).
class Cache {
 public:
  Cache(std::uint32_t bytes, std::uint32_t ways, std::uint32_t line);
  // True on a hit; a miss allocates the line.
  bool access(std::uint64_t addr);
  std::uint64_t hits() const { return hits_; }
  std::uint64_t misses() const { return misses_; }
  std::uint32_t line() const { return line_; }
  void reset();

 private:
  std::uint32_t ways_, line_, sets_;
  unsigned line_shift_;
  std::vector<std::uint64_t> tags_;   // sets * ways, ~0 empty
  std::vector<std::uint64_t> stamp_;  // LRU stamps
  std::uint64_t clock_ = 0, hits_ = 0, misses_ = 0;
};

struct G5Params {
  double clock_hz = 2.0e9;
  double cpi = 1.0;
  double l2_latency = 12;
  double memory_latency = 240;
  double miss_overlap = 0.5;
  std::uint32_t l1_bytes = 32 * 1024, l1_ways = 2, l2_bytes = 512 * 1024, l2_ways = 8, line = 128;
  static G5Params declare(tlm::ParamRegistry& reg, const std::string& prefix = "g5");
};

class G5Core {
 public:
  explicit G5Core(const G5Params& p);
  const G5Params& params() const { return p_; }
  // A data access of `bytes` at `addr` (every line it touches).
  void access(std::uint64_t addr, std::uint32_t bytes);
  void execute(double instructions) { instructions_ += instructions; }
  double instructions() const { return instructions_; }
  double stall_cycles() const { return stall_; }
  double cycles() const { return instructions_ * p_.cpi + stall_; }
  double seconds() const { return cycles() / p_.clock_hz; }
  const Cache& l1() const { return l1_; }
  const Cache& l2() const { return l2_; }
  void reset_counts();

 private:
  G5Params p_;
  Cache l1_, l2_;
  double instructions_ = 0, stall_ = 0;
};

}  // namespace rtlm::g5
