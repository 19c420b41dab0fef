#include "models/platforms/memory_budget.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <fmt/format.h>

namespace rtlm {

namespace {
std::string mib(std::uint64_t bytes) { return fmt::format("{:.1f} MiB", static_cast<double>(bytes) / (1 << 20)); }
}  // namespace

std::uint64_t MemoryEstimate::total() const {
  std::uint64_t t = 0;
  for (const auto& [name, bytes] : parts) t += bytes;
  return t;
}

nlohmann::json MemoryEstimate::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [name, bytes] : parts) j[name] = bytes;
  return j;
}

std::string MemoryEstimate::describe() const {
  std::string s;
  for (const auto& [name, bytes] : parts) s += (s.empty() ? "" : " + ") + name + " " + mib(bytes);
  return s;
}

std::uint64_t physical_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page) : 0;
}

std::uint64_t peak_rss_bytes() {
  rusage u{};
  if (::getrusage(RUSAGE_SELF, &u) != 0) return 0;
  return static_cast<std::uint64_t>(u.ru_maxrss) * 1024u;  // Linux: kilobytes
}

std::uint64_t max_memory_bytes(tlm::ParamRegistry& reg) {
  const std::int64_t v = reg.get_int(
      "run.max_memory", -1, -1, std::int64_t{1} << 62, "bytes",
      "refuse a run whose estimated host memory (report.json memory_estimate) exceeds this; -1 = 75 % of "
      "physical memory, 0 = no limit (docs/reliability.md)");
  if (v == 0) return 0;
  if (v > 0) return static_cast<std::uint64_t>(v);
  return physical_memory_bytes() / 4 * 3;
}

void check_memory(tlm::ParamRegistry& reg, const MemoryEstimate& estimate) {
  const std::uint64_t limit = max_memory_bytes(reg);
  const std::uint64_t total = estimate.total();
  if (limit == 0 || total <= limit) return;
  const tlm::ParamInfo* p = reg.find("run.max_memory");
  const bool by_default = p == nullptr || p->is_default();
  throw tlm::ConfigError(fmt::format(
      "run.max_memory: the run needs an estimated {} ({} bytes: {}), more than the limit of {} ({} bytes{}); "
      "make the scene smaller (e.g. tre.map.crop.*, tre.render.width/height, mpbr.ppcd.map_width/height) or raise "
      "the limit with --set run.max_memory=BYTES (0: no limit)",
      mib(total), total, estimate.describe(), mib(limit), limit,
      by_default ? ", the default: 75 % of physical memory" : ""));
}

}  // namespace rtlm
