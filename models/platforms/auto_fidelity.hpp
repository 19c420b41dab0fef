#pragma once
// `--fidelity auto --tolerance E`: per scene, the cheapest configuration of component levels
// whose measured frame-time error bound is at most E ("model no more than a scene needs").
//
// The bounds are measurements, not guesses: scripts/speed_accuracy.py runs every built-in scene
// at every configuration a platform offers, takes each configuration's relative frame-time
// error against the most detailed one (|t - t_ref| / t_ref, worst over the scenes of a class)
// and its host time per frame relative to the reference (median), and writes
// models/platforms/fidelity_bounds.json with the commands that measured them. The build embeds
// that file; RTLM_FIDELITY_BOUNDS=FILE replaces it at run time (to try a regenerated file).
//
// A platform names its scene's class from what decides the error (one SPE or several, the DMA
// pattern, the scheduler) and the configurations it can build; choose() picks among them.
// Components a scene does not need are recorded as level "none" (not built).
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/common/context.hpp"

namespace rtlm {

// What `--fidelity` (and `--tolerance`) asked for.
struct FidelityRequest {
  std::string level = "auto";
  std::optional<double> tolerance;  // only with level "auto"
  FidelityRequest() = default;
  FidelityRequest(const char* l) : level(l) {}         // NOLINT: a plain level name
  FidelityRequest(const std::string& l) : level(l) {}  // NOLINT
  FidelityRequest(std::string l, std::optional<double> t) : level(std::move(l)), tolerance(t) {}
  bool is_auto() const { return level == "auto"; }
};

// Valid tolerances: a relative frame-time error in [0, 1] (1: functional, no time, qualifies).
constexpr double kMinTolerance = 0.0;
constexpr double kMaxTolerance = 1.0;
// tlm::ConfigError naming the range when `t` is outside it (or not a number).
void check_tolerance(double t);

// One measured configuration of a scene class: a level per component.
struct BoundEntry {
  std::map<std::string, std::string> levels;  // component -> level
  double error = 0;                           // worst relative frame-time error vs the reference
  double host_ratio = 1;                      // host time per frame / the reference's (median)
  std::vector<std::string> scenes;            // where the worst was taken
  std::string command;                        // one command that measured it
};

struct ClassBounds {
  std::string name;
  std::string platform;
  std::map<std::string, std::string> reference;  // the most detailed configuration
  std::vector<BoundEntry> entries;               // the reference included (error 0)
};

class FidelityBounds {
 public:
  // Parses a bounds file's JSON text; tlm::ConfigError naming `where` and the key on bad input.
  static FidelityBounds parse(const std::string& text, const std::string& where);
  // The file embedded at build time, or $RTLM_FIDELITY_BOUNDS when set (read once).
  static const FidelityBounds& builtin();
  const ClassBounds* find(const std::string& cls) const;
  const nlohmann::json& provenance() const { return provenance_; }
  const std::string& source() const { return source_; }

 private:
  std::map<std::string, ClassBounds> classes_;
  nlohmann::json provenance_;
  std::string source_;
};

// A component's level in the resolved configuration.
struct ComponentChoice {
  std::string level;  // functional, lt, at, cycle, or "none" (not built)
  std::optional<double> bound;
  std::string reason;
};

struct AutoChoice {
  std::string scene_class;
  std::optional<double> tolerance;
  std::optional<double> bound;       // the configuration's measured bound
  std::optional<double> host_ratio;  // its measured host cost relative to the reference
  std::string reason;
  std::map<std::string, ComponentChoice> components;
  Fidelity level(const std::string& component) const;  // parse_fidelity of that component's level
  nlohmann::json to_json(const FidelityBounds& db) const;
};

// The cheapest (least host_ratio; ties: the lower levels) measured configuration of class `cls`
// whose bound is at most `tolerance`. A class with no measurements yields `fallback` (the
// most detailed configuration, bound 0 by definition) and says so. tlm::ConfigError when no
// allowed configuration meets the tolerance, naming the best bound there is.
AutoChoice choose(const FidelityBounds& db, const std::string& cls, double tolerance,
                  const std::map<std::string, std::string>& fallback);

// Adds a component the configuration does not come from the bounds (a part not built, or
// one whose level is fixed by the scene): level, and why.
void note_component(AutoChoice& c, const std::string& component, const std::string& level, const std::string& reason);

}  // namespace rtlm
