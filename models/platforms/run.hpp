#pragma once
// The rtlm runner: builds a scene's platform from its configuration, runs its frames, and
// writes report.json, stats.json and the traces asked for.
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace tlm {
class ParamRegistry;
}

namespace rtlm {

struct RunOptions {
  std::string scene;
  std::string out_dir;
  std::string fidelity = "auto";
  std::optional<double> tolerance;  // --tolerance E: with --fidelity auto only
  int frames = 0;  // 0: the scene's default
  std::string config_file;
  std::vector<std::string> sets;  // "a.b.c=v"
  std::vector<std::string> traces;  // "vcd", "perfetto"
  std::string trace_window;
  std::string trace_filter;
  bool stats_text = false;
  std::string stats_interval;  // --stats-interval T: "" = off; else DIR/stats_intervals.csv per T
  bool progress = false;
  std::vector<std::string> assets;  // --assets DIR (repeatable): where scenes find meshes and maps
  std::string calibration;  // "" = built-in fitted defaults, "none" = uncalibrated, else a file
  bool verify = false;  // `rtlm verify`: record, run, then the platform's golden check
  std::string junit;  // with verify: also write the result as JUnit XML to this file (junit.hpp)
  // Where errors, warnings and the closing summary line go (nullptr: std::cerr). Embedders
  // (the Python module) pass their own stream to turn messages into exceptions.
  std::ostream* log = nullptr;
  // SIGINT/SIGTERM stop the run with a partial report (the CLI). An embedder that keeps its
  // own handlers sets this false and requests a stop with tlm::request_interrupt().
  bool install_signal_handlers = true;
  // Polled between time steps with the signal flag: true stops this run as Ctrl-C would
  // (a per-run stop for embedders running several simulations in one process). It may count
  // its calls and look only at every Nth (the poll comes every time step).
  std::function<bool()> stop_requested;
  // The same question answered at once, for the builders' checkpoints before and after the
  // simulation (asked at most every 200 ms; tlm::HostWork). Empty: stop_requested is asked.
  std::function<bool()> stop_requested_now;
};

// Exit codes of the rtlm command.
enum ExitCode : int { kOk = 0, kRunError = 1, kUsageError = 2 };

struct PlatformInfo;
struct SceneInfo;

// Builds platform `plat` with the built-in calibrated defaults and, if `scene` is given, that
// scene's settings, and hands `fn` its parameter registry (every declared parameter with its
// value, default, range and source): `rtlm list --params` and the Python module's params().
// Errors are thrown (tlm::ConfigError for configuration errors).
void with_platform_params(const PlatformInfo& plat, const SceneInfo* scene,
                          const std::function<void(const tlm::ParamRegistry&)>& fn);

// Runs one scene; prints errors on stderr and returns the exit code.
int run_scene(const RunOptions& opt);
// `rtlm list`: platforms and scenes; with params, every parameter of every platform (or of
// the platform of `scene`) as a table.
int list(bool params, const std::string& scene);

}  // namespace rtlm
