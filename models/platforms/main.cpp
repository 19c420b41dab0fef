// rtlm: the RenderTLM command line (run, verify, compare, list, sweep). Exit codes: 0 ok, 1 run
// error (compare: a difference), 2 usage or configuration error.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <utility>
#include <filesystem>
#include <iostream>

#include "models/platforms/compare.hpp"
#include "models/platforms/run.hpp"
#include "tlm/config.hpp"
#include "verification/calibration/calibrate.hpp"

namespace {
std::vector<std::string> split_commas(const std::vector<std::string>& in) {
  std::vector<std::string> out;
  for (const auto& s : in) {
    std::size_t pos = 0;
    while (pos <= s.size()) {
      std::size_t c = s.find(',', pos);
      if (c == std::string::npos) c = s.size();
      if (c > pos) out.push_back(s.substr(pos, c - pos));
      pos = c + 1;
    }
  }
  return out;
}

// `rtlm sweep ARGS`: replaces this process with scripts/sweep.py ARGS, this binary as --rtlm
// (docs/sweeps.md). The script and the .venv are those of the source tree rtlm was built from.
int exec_sweep_script(const std::vector<std::string>& args) {
  const std::string src = RTLM_SOURCE_DIR;
  const char* env = std::getenv("RTLM_PYTHON");
  const std::string python = env ? env : src + "/.venv/bin/python";
  if (access(python.c_str(), X_OK) != 0) {
    std::cerr << "rtlm: sweep: no Python at " << python << " (run scripts/setup, or set RTLM_PYTHON)\n";
    return rtlm::kUsageError;
  }
  std::vector<std::string> words{python, src + "/scripts/sweep.py"};
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) words.insert(words.end(), {"--rtlm", self.string()});  // a later --rtlm wins
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  execv(python.c_str(), argv.data());
  std::cerr << "rtlm: sweep: cannot run " << python << ": " << std::strerror(errno) << "\n";
  return rtlm::kUsageError;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"RenderTLM: transaction-level models of the Cell BE (TRE) and Mobile-PBR", "rtlm"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "rtlm 0.1.0");

  rtlm::RunOptions opt;
  std::vector<std::string> traces;
  auto* run = app.add_subcommand("run", "run a scene and write report.json, stats.json and traces");
  run->add_option("scene", opt.scene, "built-in scene (see `rtlm list`)")->required();
  run->add_option("--out,-o", opt.out_dir, "output directory (default out/SCENE)");
  run->add_option("--fidelity", opt.fidelity, "model detail: functional, lt, at, cycle or auto")
      ->check(CLI::IsMember({"functional", "lt", "at", "cycle", "auto"}))
      ->default_str("auto");
  double tolerance = -1;
  auto* tol = run->add_option("--tolerance", tolerance,
                              "with --fidelity auto: the frame-time error allowed (relative, 0-1, e.g. 0.02); auto "
                              "picks per component the cheapest level whose measured bound meets it");
  run->add_option("--frames", opt.frames, "frames to simulate (default: the scene's)")
      ->check(CLI::Range(1, std::numeric_limits<int>::max()));
  run->add_option("--config,-c", opt.config_file, "JSON parameter file (nested objects or dotted keys)")
      ->check(CLI::ExistingFile);
  run->add_option("--set", opt.sets, "override a parameter: --set example.generators=4 (repeatable)");
  run->add_option("--trace", traces, "traces to write: vcd, fst, perfetto (comma-separated; vcd,fst writes both waveforms)");
  run->add_option("--trace-window", opt.trace_window, "trace only [T0, T1): e.g. '10 us:2 ms', '5 us:'");
  run->add_option("--trace-filter", opt.trace_filter, "trace only names matching these globs (comma-separated)");
  run->add_option("--assets", opt.assets, "folder where scenes find meshes and maps (repeatable, searched in order)")
      ->check(CLI::ExistingDirectory);
  run->add_flag("--stats-text", opt.stats_text, "also write stats.txt, a readable table");
  run->add_option("--stats-interval", opt.stats_interval,
                  "also write stats_intervals.csv: every statistic per interval T of simulated time (counters as "
                  "deltas, gauges as values; e.g. '10 us'), plus Perfetto counter tracks with --trace perfetto");
  bool quiet = false;
  run->add_flag("--quiet,-q", quiet, "no progress line");
  run->add_option("--calibration", opt.calibration, "parameter layer under the scene: a fitted file, or 'none' "
                                                   "(default: the built-in verification/calibration/fitted.json)");
  run->add_flag_callback("--uncalibrated", [&opt] { opt.calibration = "none"; }, "same as --calibration none");

  rtlm::RunOptions vopt;
  vopt.fidelity = "functional";
  vopt.frames = 1;
  auto* ver = app.add_subcommand("verify", "golden check of a scene: every sample against Embree, images against a "
                                           "reference renderer; writes DIR/verify.json, exits 1 below the goal");
  ver->add_option("scene", vopt.scene, "built-in scene (tre-*, mpbr-* with ray tracing)")->required();
  ver->add_option("--out,-o", vopt.out_dir, "output directory (default out/SCENE)");
  ver->add_option("--fidelity", vopt.fidelity, "model detail (results do not depend on it): functional, lt, at, cycle")
      ->check(CLI::IsMember({"functional", "lt", "at", "cycle"}))
      ->default_str("functional");
  ver->add_option("--frames", vopt.frames, "frames to render and check (default 1)")
      ->check(CLI::Range(1, std::numeric_limits<int>::max()));
  ver->add_option("--config,-c", vopt.config_file, "JSON parameter file")->check(CLI::ExistingFile);
  ver->add_option("--set", vopt.sets, "override a parameter (repeatable)");
  ver->add_option("--assets", vopt.assets, "folder where scenes find meshes and maps (repeatable)")
      ->check(CLI::ExistingDirectory);
  ver->add_option("--calibration", vopt.calibration, "fitted parameter file, or 'none' (as for run)");
  ver->add_option("--junit", vopt.junit, "also write the result as JUnit XML to FILE (a testcase per scene)");

  rtlm::compare::Options copt;
  auto* cmp = app.add_subcommand("compare", "compare two runs' report.json/stats.json/verify.json (files, run directories "
                                            "or directories of runs) under per-statistic tolerances; exits 1 on a "
                                            "difference (docs/compare.md)");
  cmp->add_option("ref", copt.ref, "the reference: a JSON file, a run directory or a directory of runs")->required();
  cmp->add_option("new", copt.now, "the run to check, of the same kind")->required();
  cmp->add_option("--tolerances,-t", copt.tolerances, "tolerance file (JSON: default, rules; docs/compare.md); default: "
                                                      "exact, ignoring host_* times and stat descriptions");
  cmp->add_flag("--ref-keys-only", copt.ref_keys_only, "compare only the values REF holds (REF is a selection)");
  cmp->add_flag("--all", copt.all, "also list the changes within tolerance");
  cmp->add_option("--max-lines", copt.max_lines, "changes listed per compared pair (default 40; 0: all)");
  cmp->add_option("--junit", copt.junit, "also write the result as JUnit XML to FILE (a testcase per pair)");
  auto* cal = rtlm::calibration::add_subcommand(app);

  bool params = false;
  std::string list_scene;
  auto* lst = app.add_subcommand("list", "list platforms and scenes, or parameters with --params");
  lst->add_flag("--params", params, "print every parameter: name, value, default, unit, range, description");
  lst->add_option("--scene", list_scene, "with --params: the values this scene sets");

  auto* swp = app.add_subcommand("sweep", "parameter sweep: scripts/sweep.py ARGS with this rtlm "
                                          "(docs/sweeps.md; `rtlm sweep --help` for its options)");
  swp->prefix_command();
  swp->set_help_flag();  // --help goes to the script

  // A first word that is no subcommand is a mistake even beside --help (CLI11 would print the
  // main help and exit 0 for `rtlm serve --help`).
  if (argc > 1 && argv[1][0] != '-') {
    const std::string word = argv[1];
    std::string names;
    bool known = false;
    for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; })) {
      known = known || s->check_name(word);
      names += (names.empty() ? "" : ", ") + s->get_name();
    }
    if (!known) {
      std::cerr << "rtlm: unknown command '" << tlm::clip_long_runs(word) << "'; commands: " << names
                << " (rtlm --help)\n";
      return rtlm::kUsageError;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? 0 : rtlm::kUsageError;
  }
  // An explicit empty --out is a mistake, not a request for the default directory.
  for (auto [sub, o] : {std::pair<CLI::App*, rtlm::RunOptions*>{run, &opt}, std::pair<CLI::App*, rtlm::RunOptions*>{ver, &vopt}})
    if (*sub && sub->get_option("--out")->count() > 0 && o->out_dir.empty()) {
      std::cerr << "rtlm: --out: the output directory name is empty (omit --out for out/SCENE)\n";
      return rtlm::kUsageError;
    }
  if (*run) {
    opt.traces = split_commas(traces);
    if (tol->count() > 0) opt.tolerance = tolerance;
    opt.progress = !quiet && isatty(2);
    return rtlm::run_scene(opt);
  }
  if (*ver) {
    vopt.verify = true;
    vopt.progress = isatty(2);
    return rtlm::run_scene(vopt);
  }
  if (*cmp) return rtlm::compare::run(copt, std::cout, std::cerr);
  if (*lst) return rtlm::list(params, list_scene);
  if (*swp) return exec_sweep_script(swp->remaining());
  if (*cal) return rtlm::calibration::run_subcommand();
  return rtlm::kUsageError;
}
