#include <fmt/format.h>

#include "models/platforms/cell_platform.hpp"
#include "models/platforms/example_platform.hpp"
#include "models/platforms/mpbr_platform.hpp"
#include "models/platforms/platform.hpp"
#include "models/platforms/tre_platform.hpp"

namespace rtlm {

const std::vector<PlatformInfo>& platforms() {
  static const std::vector<PlatformInfo> list = {example_platform_info(), cell_platform_info(), tre_platform_info(),
                                                  mpbr_platform_info()};
  return list;
}

namespace {
// Mobile-PBR ray-traced scenes: the object, a description, and further settings.
SceneInfo mpbr_rt_scene(const std::string& name, const std::string& mesh, const std::string& what,
                        nlohmann::json extra = nlohmann::json::object()) {
  nlohmann::json s = {{"mpbr", {{"workload", {{"source", "rt"}}}, {"object", {{"mesh", mesh}}}}}};
  s.merge_patch(extra);
  return {name, "mpbr", what, s, 1};
}

std::vector<SceneInfo> mpbr_rt_scenes() {
  std::vector<SceneInfo> v = {
      mpbr_rt_scene("mpbr-default", "builtin:torus-knot",
                    "Mobile-PBR ray tracing: a glossy torus knot (4.6k triangles) in the synthetic indoor "
                    "background, GRTS + GMAC + partitioning"),
      mpbr_rt_scene("mpbr-spheres", "builtin:spheres",
                    "the paper's RT-only case: four spheres (diffuse, mirror, glass, plastic) on the floor"),
      mpbr_rt_scene("mpbr-ir-rt", "builtin:torus-knot",
                    "mpbr-default end to end: IR on the INT8 systolic array infers the four maps from the camera "
                    "image, then RT inserts the torus knot (docs/mpbr-ir-rt.md)",
                    {{"mpbr", {{"mode", "ir-rt"}}}}),
  };
  // One scene per Table II mesh of scenes/data/models (the default asset folder; --assets DIR
  // folders are searched first).
  for (const char* m : {"beetle", "cheburashka", "cow", "fandisk", "homer", "horse", "rocker-arm", "spot",
                        "stanford-bunny", "teapot", "woody"})
    v.push_back(mpbr_rt_scene(std::string("mpbr-") + m, std::string(m) + ".obj",
                              std::string("Table II object ") + m + ".obj (scenes/data/models, or an --assets DIR holding it)"));
  return v;
}
}  // namespace

const std::vector<SceneInfo>& builtin_scenes() {
  static const std::vector<SceneInfo> list = [] {
    std::vector<SceneInfo> l = {
      {"example", "example", "two generators sharing one memory (the kernel's end-to-end exercise)",
       nlohmann::json::object(), 4},
      {"example-contended", "example", "eight generators hammering one memory port",
       {{"example", {{"generators", 8}, {"generator", {{"think_cycles", 2}}}}}}, 2},
      {"example-single", "example", "one generator alone: no contention, lt is exact",
       {{"example", {{"generators", 1}}}}, 4},
      {"cell-memory", "cell", "eight SPEs streaming 16 KB gets from XDR memory (saturates the MIC)",
       nlohmann::json::object(), 2},
      {"cell-ring", "cell", "eight SPEs putting to ring-neighbour local stores (EIB aggregate bandwidth)",
       {{"cell", {{"traffic", {{"pattern", "ring"}}}}}}, 2},
      {"cell-smp", "cell", "2-way SMP: chip 0's SPEs read chip 1's memory across the BIF",
       {{"cell", {{"chips", 2}, {"traffic", {{"pattern", "far-memory"}, {"bytes", 262144}}}}}}, 2},
      {"tre-default", "tre",
       "TRE flythrough on a random smooth path: 1024x1024 procedural map, 320x180, 512 map steps, 8 SPEs at 3.2 GHz",
       {{"tre", {{"path", {{"speed", 30}}}, {"shade", {{"haze_steps", 512}}}}}}, 24},
      {"tre-flyover", "tre", "TRE on keyframes (scenes/tre/flyover.json, built in): a banking flight along a coast",
       {{"tre", {{"path", {{"kind", "keyframes"}, {"fps", 2}, {"keyframes", R"json([
  {"t": 0.0, "x": 150, "y": 880, "z": 80, "yaw_deg": -40, "pitch_deg": -14, "roll_deg": 0},
  {"t": 2.0, "x": 360, "y": 700, "z": 70, "yaw_deg": -30, "pitch_deg": -12, "roll_deg": 8},
  {"t": 4.0, "x": 560, "y": 560, "z": 75, "yaw_deg": -10, "pitch_deg": -16, "roll_deg": 0},
  {"t": 6.0, "x": 760, "y": 480, "z": 90, "yaw_deg": 20, "pitch_deg": -20, "roll_deg": -6}
])json"}}},
                 {"shade", {{"haze_steps", 512}}}}}},
       12},
      {"tre-benchmark", "tre",
       "TRE benchmark settings: 1280x720, 7455x8005 procedural map at 10 m, 2048 map steps to full haze, "
       "1.33 x (2-8) multisampling",
       {{"tre",
         {{"map", {{"width", 7455}, {"height", 8005}, {"spacing_m", 10}}},
          {"render", {{"width", 1280}, {"height", 720}, {"visibility_steps", 2048}}},
          {"shade", {{"haze_steps", 2048}}}}}},
       3},
      {"mpbr-synthetic", "mpbr", "Mobile-PBR 8x6 array, GRTS + GMAC, 4800 synthetic ray tasks per frame",
       nlohmann::json::object(), 2},
      {"mpbr-baseline", "mpbr", "the same tasks under the paper's baseline: barrier rounds, conflicting writes",
       {{"mpbr", {{"sched", {{"grts", false}, {"gmac", false}}}}}}, 2},
      {"mpbr-bimodal", "mpbr", "rare very long ray tasks (0.5% of 100k cycles): where GRTS pays most",
       {{"mpbr", {{"workload", {{"shape", "bimodal"}, {"tasks", 9600}, {"min_cycles", 100}, {"max_cycles", 100000},
                                 {"long_fraction", 0.005}, {"mem_per_kcycle", 2}}}}}}, 1},
    };
    for (auto& s : mpbr_rt_scenes()) l.push_back(std::move(s));
    return l;
  }();
  return list;
}

const PlatformInfo& find_platform(const std::string& name) {
  for (const auto& p : platforms())
    if (p.name == name) return p;
  std::string names;
  for (const auto& p : platforms()) names += (names.empty() ? "" : ", ") + p.name;
  throw tlm::ConfigError(fmt::format("unknown platform '{}'; platforms: {}", name, names));
}

const SceneInfo& find_scene(const std::string& name) {
  for (const auto& s : builtin_scenes())
    if (s.name == name) return s;
  std::string names;
  for (const auto& s : builtin_scenes()) names += (names.empty() ? "" : ", ") + s.name;
  throw tlm::ConfigError(fmt::format("unknown scene '{}'; built-in scenes: {} (see `rtlm list`)", name, names));
}

Fidelity require_level(const PlatformInfo& p, const std::string& requested, Fidelity auto_choice) {
  if (requested == "auto") return auto_choice;
  Fidelity f = parse_fidelity(requested);
  for (Fidelity l : p.levels)
    if (l == f) return f;
  std::string names;
  for (Fidelity l : p.levels) names += std::string(names.empty() ? "" : ", ") + to_string(l);
  throw tlm::ConfigError(fmt::format("platform '{}' has no '{}' level; it offers: {}, auto", p.name, requested, names));
}

}  // namespace rtlm
