#include "models/g5/g5.hpp"

#include <algorithm>
#include <bit>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::g5 {

Cache::Cache(std::uint32_t bytes, std::uint32_t ways, std::uint32_t line) : ways_(ways), line_(line) {
  if (ways == 0 || line == 0 || !std::has_single_bit(line) || bytes % (ways * line) != 0)
    throw std::invalid_argument(fmt::format("cache of {} bytes, {} ways, {}-byte lines: bytes must be a multiple of "
                                            "ways x line and the line a power of two", bytes, ways, line));
  sets_ = bytes / (ways * line);
  line_shift_ = static_cast<unsigned>(std::countr_zero(line));
  reset();
}

void Cache::reset() {
  tags_.assign(static_cast<std::size_t>(sets_) * ways_, std::numeric_limits<std::uint64_t>::max());
  stamp_.assign(tags_.size(), 0);
  clock_ = hits_ = misses_ = 0;
}

bool Cache::access(std::uint64_t addr) {
  const std::uint64_t ln = addr >> line_shift_;
  const std::size_t set = static_cast<std::size_t>(ln % sets_) * ways_;
  ++clock_;
  std::size_t victim = set;
  for (std::size_t w = set; w < set + ways_; ++w) {
    if (tags_[w] == ln) {
      stamp_[w] = clock_;
      ++hits_;
      return true;
    }
    if (stamp_[w] < stamp_[victim]) victim = w;
  }
  tags_[victim] = ln;
  stamp_[victim] = clock_;
  ++misses_;
  return false;
}

G5Params G5Params::declare(tlm::ParamRegistry& reg, const std::string& prefix) {
  G5Params p;
  p.clock_hz = reg.get_double(prefix + ".clock", 2.0e9, 1e8, 1e10, "Hz",
                              "G5 core clock (the TRE paper's baseline: 2.0 GHz G5 with VMX, one thread)");
  p.cpi = reg.get_double(prefix + ".cpi", 1.0, 0.25, 10, "cycles/instruction",
                         "cycles per ray-kernel instruction without cache stalls (assumed; calibration fits it)");
  p.l2_latency = reg.get_double(prefix + ".l2_latency", 12, 1, 100, "cycles",
                                "load-to-use of an L1 miss that hits L2 (assumed, 970FX class)");
  p.memory_latency = reg.get_double(prefix + ".memory_latency", 240, 10, 2000, "cycles",
                                    "an L2 miss to DDR memory through the northbridge (assumed: ~120 ns)");
  p.miss_overlap = reg.get_double(prefix + ".miss_overlap", 0.5, 0, 0.99, "fraction",
                                  "share of miss latency hidden by out-of-order execution and prefetch (assumed)");
  return p;
}

G5Core::G5Core(const G5Params& p) : p_(p), l1_(p.l1_bytes, p.l1_ways, p.line), l2_(p.l2_bytes, p.l2_ways, p.line) {}

void G5Core::access(std::uint64_t addr, std::uint32_t bytes) {
  const std::uint64_t first = addr / p_.line, last = (addr + std::max<std::uint32_t>(bytes, 1) - 1) / p_.line;
  for (std::uint64_t l = first; l <= last; ++l) {
    if (l1_.access(l * p_.line)) continue;
    const bool l2_hit = l2_.access(l * p_.line);
    stall_ += (l2_hit ? p_.l2_latency : p_.memory_latency) * (1.0 - p_.miss_overlap);
  }
}

void G5Core::reset_counts() {
  instructions_ = stall_ = 0;
  l1_.reset();
  l2_.reset();
}

}  // namespace rtlm::g5
