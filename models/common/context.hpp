#pragma once
// What every model is built with: the simulation, the parameter registry it declares its
// parameters in, the statistics group it registers under, and the trace writers (null when
// that trace is off).
#include <filesystem>
#include <vector>

#include "tlm/config.hpp"
#include "tlm/payload.hpp"
#include "tlm/simulation.hpp"
#include "tlm/stats.hpp"
#include "tlm/trace/perfetto.hpp"
#include "tlm/trace/vcd.hpp"

namespace rtlm {

enum class Fidelity { Functional, Lt, At, Cycle };
const char* to_string(Fidelity f);
Fidelity parse_fidelity(const std::string& s);  // throws tlm::ConfigError naming the choices

// Carries a transaction's trace-flow id from initiator to target, so the Perfetto trace can
// draw an arrow between the two slices.
struct TraceFlow final : tlm::Extension {
  std::uint64_t id = 0;
};

struct ModelContext {
  tlm::Simulation& sim;
  tlm::ParamRegistry& params;
  tlm::StatGroup& stats;
  tlm::trace::VcdWriter* vcd = nullptr;
  tlm::trace::PerfettoWriter* perfetto = nullptr;
  // Folders searched for scene assets (meshes, background maps), in order (`--assets DIR`).
  std::vector<std::filesystem::path> assets;
};

}  // namespace rtlm
