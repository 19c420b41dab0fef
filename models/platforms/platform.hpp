#pragma once
// What the rtlm runner needs from a platform: run one frame as a coroutine, and say what it
// built. Platforms and their built-in scenes are listed in scenes.cpp (a configuration
// string picks one; no code changes for a sweep).
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/common/context.hpp"
#include "models/platforms/auto_fidelity.hpp"
#include "models/platforms/memory_budget.hpp"
#include "tlm/config.hpp"

namespace rtlm {

class Platform {
 public:
  virtual ~Platform() = default;
  // The fidelity level actually used (after resolving `auto`).
  virtual Fidelity fidelity() const = 0;
  // With `--fidelity auto --tolerance E`: what auto chose per component and why
  // (AutoChoice::to_json; report.json's `fidelity_auto`); null otherwise.
  virtual nlohmann::json fidelity_auto() const { return nullptr; }
  // Called once before the run with the number of frames and the output directory (a
  // platform that streams frames out, or pipelines them, needs both up front).
  virtual void prepare(int frames, const std::filesystem::path& out_dir) {
    (void)frames;
    (void)out_dir;
  }
  // The host memory the run needs, by component, from its parameters (report.json's
  // memory_estimate). A platform that allocates much checks it against run.max_memory
  // (check_memory) before it does; the default is the process alone.
  virtual MemoryEstimate memory_estimate() const {
    MemoryEstimate e;
    e.add("process", kProcessBaseBytes);
    return e;
  }
  // Runs frame `index` to completion in simulated time.
  virtual tlm::Co<void> frame(int index) = 0;
  // Platform-specific report fields (checksums, utilisation, bytes per link...).
  virtual nlohmann::json summary() const { return nlohmann::json::object(); }
  // Golden checks (`rtlm verify`): called before prepare() to make the run record what the
  // check needs; verify() then compares against the golden reference, writes its files into
  // `dir` and returns the result (with a boolean "pass"). Platforms without one say so.
  virtual void enable_verification() {
    throw tlm::ConfigError("this platform has no golden check (rtlm verify supports the tre scenes)");
  }
  virtual nlohmann::json verify(const std::filesystem::path& dir) {
    (void)dir;
    return nlohmann::json::object();
  }
  // Writes images or other artefacts into `dir`; returns the file names written.
  virtual std::vector<std::string> write_outputs(const std::filesystem::path& dir) {
    (void)dir;
    return {};
  }
};

struct PlatformInfo {
  std::string name;
  std::string description;
  std::vector<Fidelity> levels;  // the fidelity levels it offers
  // Builds the platform; `fidelity` is one of its levels or "auto" (with a tolerance or not).
  std::function<std::unique_ptr<Platform>(ModelContext&, const FidelityRequest& fidelity)> build;
};

// A built-in scene: a platform plus parameter values that differ from its defaults.
struct SceneInfo {
  std::string name;
  std::string platform;
  std::string description;
  nlohmann::json settings;  // flat or nested parameter values
  int default_frames = 1;
};

const std::vector<PlatformInfo>& platforms();
const std::vector<SceneInfo>& builtin_scenes();
const PlatformInfo& find_platform(const std::string& name);
const SceneInfo& find_scene(const std::string& name);  // tlm::ConfigError listing the scenes

// Resolves a requested fidelity against a platform's levels; tlm::ConfigError naming the
// valid levels when the platform does not offer it.
Fidelity require_level(const PlatformInfo& p, const std::string& requested, Fidelity auto_choice);

}  // namespace rtlm
