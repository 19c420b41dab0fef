#pragma once
// A run's host memory: estimated from its parameters before the platform allocates anything
// large, and refused (exit 2) when the estimate exceeds run.max_memory; measured afterwards
// (peak resident set) so report.json can set one beside the other (docs/reliability.md).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "tlm/config.hpp"

namespace rtlm {

// What `rtlm` itself holds before a scene is built: code, the fitted calibration, the fidelity
// bounds, allocator arenas. Measured as the peak RSS of `rtlm run example` (134 MB in a
// release build, docs/reliability.md), rounded up.
constexpr std::uint64_t kProcessBaseBytes = 140ull << 20;

// The estimate, by component (names as report.json's memory_estimate and the refusal use them).
struct MemoryEstimate {
  std::vector<std::pair<std::string, std::uint64_t>> parts;
  void add(const std::string& component, std::uint64_t bytes) { parts.emplace_back(component, bytes); }
  std::uint64_t total() const;
  nlohmann::json to_json() const;  // {"component": bytes, ...}
  std::string describe() const;    // "process 140.0 MiB + simulated memory 8.0 MiB + ..."
};

// Declares run.max_memory and returns the limit in bytes, 0 for none: the parameter's -1 (the
// default) is 75 % of physical memory, 0 no limit, anything else bytes.
std::uint64_t max_memory_bytes(tlm::ParamRegistry& reg);
// Throws tlm::ConfigError naming the estimate by component, the limit and run.max_memory when
// the estimate exceeds the limit.
void check_memory(tlm::ParamRegistry& reg, const MemoryEstimate& estimate);

std::uint64_t physical_memory_bytes();  // sysconf(_SC_PHYS_PAGES) x page size; 0 if unknown
std::uint64_t peak_rss_bytes();         // getrusage(RUSAGE_SELF).ru_maxrss, in bytes

}  // namespace rtlm
