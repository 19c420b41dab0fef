#include "models/platforms/run.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>
#include <csignal>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "models/platforms/junit.hpp"
#include "models/platforms/platform.hpp"
#include "models/platforms/progress.hpp"
#include "scenes/mpbr/mesh.hpp"
#include "tlm/input_file.hpp"
#include "tlm/interrupt.hpp"
#include "tlm/output_file.hpp"
#include "tlm/stats_sampler.hpp"
#include "tlm/trace/filter.hpp"
#include "verification/calibration/fitted_defaults.hpp"

namespace rtlm {

namespace fs = std::filesystem;

namespace {

// Written to a temporary name beside it and renamed: a reader never sees half a file.
void write_json(const fs::path& path, const nlohmann::json& j) { tlm::write_file_whole(path, j.dump(2) + "\n"); }

// Holds DIR/.rtlm.lock (flock, released by the kernel when the process ends, however it
// ends) for the run's lifetime: a second run into the same --out is refused instead of both
// writing the same files. The file holds the holder's pid for the message.
class OutputLock {
 public:
  explicit OutputLock(const fs::path& dir) : path_(dir / ".rtlm.lock") {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0)
      throw tlm::ConfigError(fmt::format("--out: cannot create {}: {}", path_.string(), std::strerror(errno)));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      char buf[32] = {};
      const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
      ::close(fd_);
      fd_ = -1;
      const std::string pid = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string("?");
      throw tlm::ConfigError(fmt::format("--out: {} is in use by another rtlm run (pid {}, holding {}); wait for it "
                                         "or choose another --out",
                                         dir.string(), pid.substr(0, pid.find('\n')), path_.string()));
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
      // The lock holds without the pid; only the message would lack it.
    }
  }
  ~OutputLock() {
    if (fd_ >= 0) ::close(fd_);  // releases the flock; the file stays (removing it would race)
  }
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

 private:
  fs::path path_;
  int fd_ = -1;
};

// What an earlier run left in DIR: frames (frame_NNNN.png), removed so DIR holds only this
// run's, and the partial files (NAME.tmp, tlm/output_file.hpp) of a run killed mid-write.
// Only names rtlm writes are touched: --out may be a folder holding the user's own files.
struct Stale {
  int frames = 0, partials = 0;
};
Stale remove_stale_outputs(const fs::path& dir) {
  auto is_frame = [](std::string_view name) {
    return name.size() == 14 && name.substr(0, 6) == "frame_" && name.substr(10) == ".png" &&
           std::all_of(name.begin() + 6, name.begin() + 10, [](char c) { return c >= '0' && c <= '9'; });
  };
  static constexpr std::array<std::string_view, 12> kOutputs{
      "report.json", "stats.json",     "stats.txt",        "trace.vcd",  "trace.fst",      "trace.json",
      "verify.json", "image.png",      "background.png",   "stats_intervals.csv", "uncompressed.png", "reference.png"};
  Stale n;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (!e.is_regular_file(ec)) continue;
    const std::string_view sv(name);
    if (is_frame(sv)) {
      if (fs::remove(e.path(), ec)) ++n.frames;
    } else if (sv.size() > 4 && sv.substr(sv.size() - 4) == ".tmp") {
      const std::string_view base = sv.substr(0, sv.size() - 4);
      if ((is_frame(base) || std::find(kOutputs.begin(), kOutputs.end(), base) != kOutputs.end()) &&
          fs::remove(e.path(), ec))
        ++n.partials;
    }
  }
  return n;
}

// Each frame's time for report.json's frame_times_s, for up to kListedFrameTimes frames (a
// 2.4 MB list); past that the first ones and the running minimum, maximum and mean: nothing
// the runner keeps grows with --frames.
constexpr std::size_t kListedFrameTimes = 100'000;
struct FrameTimes {
  std::vector<tlm::Time> listed;
  int count = 0;
  tlm::Time min = tlm::Time::zero(), max = tlm::Time::zero();
  double sum_s = 0;
  void add(tlm::Time t) {
    if (listed.size() < kListedFrameTimes) listed.push_back(t);
    min = count == 0 ? t : std::min(min, t);
    max = count == 0 ? t : std::max(max, t);
    sum_s += t.to_seconds();
    ++count;
  }
};

// --stats-interval rows at most: a 1 fs interval on a 1 s run would otherwise write 10^15.
constexpr std::uint64_t kMaxIntervalRows = 1'000'000;

// Kernel-level statistics every run reports.
void register_kernel_stats(tlm::Simulation& sim, tlm::StatGroup& stats) {
  auto& k = stats.child("kernel");
  k.formula("events", [&sim] { return static_cast<double>(sim.events_triggered()); }, "",
            "event triggers (timed, delta and immediate)");
  k.formula("delta_cycles", [&sim] { return static_cast<double>(sim.delta_count()); }, "",
            "delta cycles including timed steps");
  k.formula("activations", [&sim] { return static_cast<double>(sim.process_activations()); }, "",
            "process resumptions and method calls");
}

}  // namespace

namespace {

// A run stopped (signal, embedder's stop) while its platform was being built: the platform's
// parts are gone, so report.json says what was asked for and where it stopped, stats.json is
// empty (nothing was simulated), and the traces are closed valid. Exit 1, as for any stop.
int write_build_interrupted(const RunOptions& opt, const SceneInfo& scene, const PlatformInfo& plat, const fs::path& out,
                            const tlm::ParamRegistry& params, const nlohmann::json& calib_info,
                            tlm::trace::VcdWriter* vcd, tlm::trace::PerfettoWriter* perfetto, tlm::Time now,
                            std::chrono::steady_clock::time_point host_start, std::ostream& err) {
  std::vector<std::string> outputs{"report.json", "stats.json"};
  if (vcd) vcd->close(now);
  if (perfetto) perfetto->close();
  for (const auto& t : opt.traces) outputs.push_back(t == "perfetto" ? "trace.json" : "trace." + t);
  const double host_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - host_start).count();
  const int frames = opt.frames > 0 ? opt.frames : scene.default_frames;
  nlohmann::json report{{"scene", scene.name},
                        {"platform", plat.name},
                        {"fidelity_requested", opt.fidelity},
                        {"frames", 0},
                        {"frames_requested", frames},
                        {"sim_time_s", 0.0},
                        {"host_time_s", host_s},
                        {"host_build_s", host_s},
                        {"interrupted", true},
                        {"interrupted_phase", "build"},
                        {"calibration", calib_info},
                        {"params", params.to_json()},
                        {"stats", nlohmann::json::object()},
                        {"outputs", outputs}};
  if (tlm::interrupt_signal() != 0) report["interrupted_by"] = tlm::interrupt_signal_name();
  try {
    write_json(out / "report.json", report);
    write_json(out / "stats.json", nlohmann::json::object());
  } catch (const std::exception& e) {
    err << "rtlm: " << tlm::clip_long_runs(e.what()) << "\n";
    return kRunError;
  }
  const std::string by = tlm::interrupt_signal_name();
  err << "rtlm: interrupted" << (by.empty() ? "" : " (" + by + ")") << " while building scene '" << scene.name
      << "' after " << fmt::format("{:.1f}", host_s) << " s; nothing simulated; report in " << out.string() << "\n";
  return kRunError;
}

// run_scene's body; with verify, the verification's result goes to *verify_result (if given).
int run_scene_once(const RunOptions& opt, nlohmann::json* verify_result) {
  const auto host_start = std::chrono::steady_clock::now();
  std::ostream& err = opt.log ? *opt.log : std::cerr;  // errors, warnings and the summary line
  // Ctrl-C from the start: one during configuration, building or setup stops the run at its
  // first time step with a partial report; a second one kills (SA_RESETHAND).
  if (opt.install_signal_handlers) tlm::install_signal_handlers();
  // Phase 1: configuration. Any error here is a usage/config error (exit 2).
  const SceneInfo* scene = nullptr;
  const PlatformInfo* plat = nullptr;
  tlm::Config config;
  tlm::trace::TraceFilter filter;
  bool want_vcd = false, want_fst = false, want_perfetto = false;
  tlm::Time stats_interval = tlm::Time::zero();  // --stats-interval: 0 = off
  nlohmann::json calib_info;
  try {
    scene = &find_scene(opt.scene);
    plat = &find_platform(scene->platform);
    // Fitted defaults (docs/calibration.md) below the scene, --config and --set.
    calib_info = calibration::load_calibration_layer(opt.calibration, plat->name, config);
    config.load_json_text(scene->settings.dump(), "scene '" + scene->name + "'");
    if (!opt.config_file.empty()) config.load_json_file(opt.config_file);
    for (const auto& s : opt.sets) config.set_override(s);
    for (const auto& t : opt.traces) {
      if (t == "vcd") want_vcd = true;
      else if (t == "fst") want_fst = true;
      else if (t == "perfetto") want_perfetto = true;
      else throw tlm::ConfigError("--trace: unknown trace kind '" + t + "'; valid: vcd, fst, perfetto");
    }
    filter = tlm::trace::TraceFilter::parse(opt.trace_window, opt.trace_filter);
    if (!opt.stats_interval.empty()) {
      try {
        stats_interval = tlm::parse_time(opt.stats_interval);
      } catch (const std::exception& e) {
        throw tlm::ConfigError("--stats-interval: " + std::string(e.what()));
      }
      if (stats_interval == tlm::Time::zero())
        throw tlm::ConfigError("--stats-interval '" + opt.stats_interval + "': must be > 0 (e.g. '10 us')");
    }
    if (opt.frames < 0) throw tlm::ConfigError("--frames must be >= 1");
    if (opt.tolerance) {
      if (opt.fidelity != "auto")
        throw tlm::ConfigError("--tolerance " + fmt::format("{}", *opt.tolerance) + " needs --fidelity auto (got --fidelity " +
                               opt.fidelity + ")");
      check_tolerance(*opt.tolerance);
    }
  } catch (const std::exception& e) {
    err << "rtlm: " << tlm::clip_long_runs(e.what()) << "\n";
    return kUsageError;
  }

  const fs::path out = opt.out_dir.empty() ? fs::path("out") / scene->name : fs::path(opt.out_dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    err << "rtlm: cannot create output directory " << out << ": " << ec.message() << "\n";
    return kUsageError;
  }
  // One run per output directory; a FIFO or device where an output goes would block the run
  // or be clobbered: refused now.
  std::unique_ptr<OutputLock> lock;
  try {
    lock = std::make_unique<OutputLock>(out);
    for (const char* f : {"report.json", "stats.json", "stats.txt", "trace.vcd", "trace.fst", "trace.json",
                          "stats_intervals.csv"})
      tlm::check_output_file(out / f, "--out");
  } catch (const std::exception& e) {
    err << "rtlm: " << tlm::clip_long_runs(e.what()) << "\n";
    return kUsageError;
  }
  const Stale stale = remove_stale_outputs(out);
  if (stale.frames > 0)
    err << "rtlm: removed " << stale.frames << " frame_*.png left in " << out.string() << " by an earlier run\n";
  if (stale.partials > 0)
    err << "rtlm: removed " << stale.partials << " partial file(s) (*.tmp) left in " << out.string()
        << " by a run that was killed while writing\n";

  tlm::Simulation sim(scene->name);
  tlm::ParamRegistry params(config);
  tlm::StatGroup stats;
  std::unique_ptr<tlm::trace::VcdWriter> vcd;
  std::unique_ptr<tlm::trace::PerfettoWriter> perfetto;
  ModelContext ctx{sim, params, stats, nullptr, nullptr, {}};  // outlives the platform, which keeps it
  for (const auto& a : opt.assets) ctx.assets.emplace_back(a);
  ctx.assets.push_back(scenes::mpbr::builtin_models_dir());  // after the user's folders
  // The long host-side jobs before and after the simulation (loading and partitioning a mesh,
  // generating a terrain, checking the views) call tlm::checkpoint(): a signal or the
  // embedder's stop ends them within about a second, and the progress line shows them.
  Progress progress(opt.progress);
  tlm::HostWork host_work([&opt] {
                            const auto& ask = opt.stop_requested_now ? opt.stop_requested_now : opt.stop_requested;
                            return ask && ask();
                          },
                          [&](std::string_view job, double f) {
                            progress.update(f >= 0 ? fmt::format("{}: {} {:.0f} %", scene->name, job, 100.0 * f)
                                                   : fmt::format("{}: {}", scene->name, job));
                          });
  // The phase a stop request ended ("build", "prepare", "simulation", "outputs"); empty: none.
  std::string interrupted_in;
  std::unique_ptr<Platform> platform;
  try {
    if (want_vcd || want_fst)  // one writer for both: the same signals and changes in each file
      vcd = std::make_unique<tlm::trace::VcdWriter>(
          tlm::trace::VcdWriter::Files{.vcd = want_vcd ? (out / "trace.vcd").string() : "",
                                       .fst = want_fst ? (out / "trace.fst").string() : ""},
          filter);
    if (want_perfetto) perfetto = std::make_unique<tlm::trace::PerfettoWriter>((out / "trace.json").string(), filter);
    ctx.vcd = vcd.get();
    ctx.perfetto = perfetto.get();
    (void)max_memory_bytes(params);  // run.max_memory: platforms check their estimate against it
    platform = plat->build(ctx, FidelityRequest(opt.fidelity, opt.tolerance));
    params.check_unused();
  } catch (const tlm::Interrupted&) {
    interrupted_in = "build";
  } catch (const tlm::ConfigError& e) {
    err << "rtlm: configuration error: " << tlm::clip_long_runs(e.what()) << "\n";
    return kUsageError;
  } catch (const std::exception& e) {
    err << "rtlm: cannot build scene '" << scene->name << "': " << tlm::clip_long_runs(e.what()) << "\n";
    return kRunError;
  }
  if (!platform) {  // stopped while building: no platform, so no statistics or summary to give
    progress.finish();
    return write_build_interrupted(opt, *scene, *plat, out, params, calib_info, vcd.get(), perfetto.get(), sim.now(),
                                   host_start, err);
  }
  register_kernel_stats(sim, stats);
  // --stats-interval: every statistic per interval of simulated time (tlm/stats_sampler.hpp),
  // sampled between time steps from the poll below, so the model's events are untouched.
  std::unique_ptr<tlm::IntervalSampler> sampler;
  if (stats_interval != tlm::Time::zero()) {
    try {
      sampler = std::make_unique<tlm::IntervalSampler>(stats, stats_interval, (out / "stats_intervals.csv").string(),
                                                       perfetto.get(), kMaxIntervalRows);
    } catch (const std::exception& e) {
      err << "rtlm: " << tlm::clip_long_runs(e.what()) << "\n";
      return kRunError;
    }
  }

  // Phase 2: the run. Errors here (faults, deadlocks) are run errors (exit 1).
  const int frames = opt.frames > 0 ? opt.frames : scene->default_frames;
  FrameTimes frame_times;
  int current_frame = 0;
  std::uint64_t polls = 0;
  // Polled between time steps, outside simulated time: the progress line costs the model
  // nothing and cannot change its results.
  sim.set_interrupt_poll([&] {
    // Between delta cycles the state at this time is not final yet: samples only between steps.
    if (sampler && sim.polling_between_time_steps()) sampler->advance(sim.now(), sim.next_event_time());
    if (opt.progress && (++polls & 0xfff) == 0)
      progress.update(fmt::format("{}: frame {}/{}  sim {}", scene->name, current_frame + 1, frames, sim.now().str()));
    return tlm::interrupt_requested() || (opt.stop_requested && opt.stop_requested());
  });
  try {
    if (opt.verify) platform->enable_verification();
    platform->prepare(frames, out);
  } catch (const tlm::Interrupted&) {
    interrupted_in = "prepare";
  } catch (const tlm::ConfigError& e) {
    err << "rtlm: configuration error: " << tlm::clip_long_runs(e.what()) << "\n";
    return kUsageError;
  } catch (const std::exception& e) {
    err << "rtlm: cannot prepare scene '" << scene->name << "': " << tlm::clip_long_runs(e.what()) << "\n";
    return kRunError;
  }
  sim.spawn("rtlm.frames", [&]() -> tlm::Co<void> {
    for (int f = 0; f < frames; ++f) {
      current_frame = f;
      const tlm::Time t0 = sim.now();
      co_await platform->frame(f);
      frame_times.add(sim.now() - t0);
      progress.update(fmt::format("{}: frame {}/{}  sim {}", scene->name, f + 1, frames, sim.now().str()), true);
    }
  });
  std::string error;
  bool config_error = false;
  auto run_start = std::chrono::steady_clock::now();
  if (interrupted_in.empty()) {
    try {
      sim.run();
    } catch (const tlm::ConfigError& e) {  // a bad input found as the frames reach it (a frame's view)
      error = e.what();
      config_error = true;
    } catch (const std::exception& e) {
      error = e.what();
    }
    if (sim.interrupted()) interrupted_in = "simulation";
  }
  progress.finish();
  const auto host_end = std::chrono::steady_clock::now();
  const double host_s = std::chrono::duration<double>(host_end - host_start).count();
  const double host_run_s = std::chrono::duration<double>(host_end - run_start).count();
  if (vcd) vcd->close(sim.now());
  if (sampler) {
    try {
      sampler->finish(sim.now());
    } catch (const std::exception& e) {
      if (error.empty()) error = std::string("writing stats_intervals.csv: ") + e.what();
    }
    if (sampler->truncated())
      err << "rtlm: warning: stats_intervals.csv stopped after " << sampler->rows() << " rows (at most "
          << kMaxIntervalRows << "): --stats-interval " << opt.stats_interval << " is too fine for this run\n";
  }
  if (perfetto) perfetto->close();
  // A trace that matched nothing is almost always a mistyped filter or window: said, not silent.
  const std::string narrowing = (opt.trace_filter.empty() ? "" : " --trace-filter '" + opt.trace_filter + "'") +
                                (opt.trace_window.empty() ? "" : " --trace-window '" + opt.trace_window + "'");
  if (vcd && vcd->declared_count() > 0 && vcd->enabled_count() == 0)
    err << "rtlm: warning: " << (want_vcd ? "trace.vcd" : "trace.fst") << " has no signals:" << narrowing << " matches none of the "
              << vcd->declared_count() << " signals (try a broader glob, e.g. '*')\n";
  if (perfetto && perfetto->events_written() == 0)
    err << "rtlm: warning: trace.json has no events:" << (narrowing.empty() ? " the run produced none" : narrowing + " matched none")
              << "\n";

  nlohmann::json report;
  const tlm::Time total = sim.now();
  const int done = frame_times.count;
  report["scene"] = scene->name;
  report["platform"] = plat->name;
  report["fidelity"] = to_string(platform->fidelity());
  report["fidelity_requested"] = opt.fidelity;
  if (opt.tolerance) report["fidelity_auto"] = platform->fidelity_auto();
  report["frames"] = done;
  report["frames_requested"] = frames;
  const double per_frame = done ? total.to_seconds() / done : 0.0;
  report["sim_time_s"] = total.to_seconds();
  report["sim_time_per_frame_s"] = per_frame;
  report["fps"] = per_frame > 0 ? nlohmann::json(1.0 / per_frame) : nlohmann::json(nullptr);  // functional: no time
  // Said in the file, since a pipelined platform has a second rate in its summary.
  report["fps_definition"] = "frames / sim_time_s: the whole run, pipeline fill and drain included (a pipelined "
                             "platform's steady-state rate is summary.pipeline.throughput_fps)";
  nlohmann::json ft = nlohmann::json::array();
  for (auto t : frame_times.listed) ft.push_back(t.to_seconds());
  report["frame_times_s"] = ft;
  if (static_cast<std::size_t>(done) > frame_times.listed.size())
    report["frame_times_s_summary"] = {{"listed", frame_times.listed.size()},
                                       {"frames", done},
                                       {"min_s", frame_times.min.to_seconds()},
                                       {"max_s", frame_times.max.to_seconds()},
                                       {"mean_s", frame_times.sum_s / done}};
  report["host_time_s"] = host_s;
  report["host_s_per_frame"] = done ? host_s / done : 0.0;
  // Building the platform (maps, meshes) apart from simulating the frames.
  report["host_build_s"] = host_s - host_run_s;
  report["host_run_s"] = host_run_s;
  report["host_run_s_per_frame"] = done ? host_run_s / done : 0.0;
  // A signal while the outputs are written: they are still written whole, and said to be so.
  if (interrupted_in.empty() && tlm::interrupt_requested()) interrupted_in = "outputs";
  // Host memory: the estimate from the parameters (run.max_memory checks it) and the peak.
  const MemoryEstimate mem = platform->memory_estimate();
  report["memory_estimate_bytes"] = mem.total();
  report["memory_estimate"] = mem.to_json();
  report["memory_limit_bytes"] = max_memory_bytes(params);
  report["host_peak_rss_bytes"] = peak_rss_bytes();
  report["interrupted"] = !interrupted_in.empty();
  if (!interrupted_in.empty()) {
    report["interrupted_phase"] = interrupted_in;
    if (tlm::interrupt_signal() != 0) report["interrupted_by"] = tlm::interrupt_signal_name();
  }
  if (!error.empty()) report["error"] = error;
  report["calibration"] = calib_info;
  report["summary"] = platform->summary();
  report["params"] = params.to_json();
  report["stats"] = stats.to_json();
  std::vector<std::string> outputs{"report.json", "stats.json"};
  try {
    for (auto& o : platform->write_outputs(out)) outputs.push_back(o);
  } catch (const std::exception& e) {
    if (error.empty()) error = std::string("writing outputs: ") + e.what();
  }
  if (want_vcd) outputs.push_back("trace.vcd");
  if (want_fst) outputs.push_back("trace.fst");
  if (perfetto) outputs.push_back("trace.json");
  if (sampler) {
    outputs.push_back("stats_intervals.csv");
    report["stats_interval"] = {{"interval_s", stats_interval.to_seconds()},
                                {"file", "stats_intervals.csv"},
                                {"rows", sampler->rows()},
                                {"columns", sampler->columns()},
                                {"truncated", sampler->truncated()}};
  }
  report["outputs"] = outputs;
  try {
    write_json(out / "report.json", report);
    write_json(out / "stats.json", stats.to_json());
    if (opt.stats_text) {
      tlm::write_file_whole(out / "stats.txt", stats.format_text());
    }
  } catch (const std::exception& e) {
    err << "rtlm: " << tlm::clip_long_runs(e.what()) << "\n";
    return kRunError;
  }
  if (!error.empty() && config_error) {
    err << "rtlm: configuration error: " << tlm::clip_long_runs(error) << " (at " << sim.now().str() << ", after "
        << done << " of " << frames << " frames; partial results in " << out.string() << ")\n";
    return kUsageError;
  }
  if (!error.empty()) {
    err << "rtlm: run error in scene '" << scene->name << "' at " << sim.now().str() << ": " << error << "\n";
    return kRunError;
  }
  if (!interrupted_in.empty()) {
    const std::string by = tlm::interrupt_signal_name();
    err << "rtlm: interrupted" << (by.empty() ? "" : " (" + by + ")") << " during " << interrupted_in << " at "
        << sim.now().str() << " after " << done << " of " << frames << " frames; "
        << (interrupted_in == "outputs" ? "outputs written whole" : "partial results") << " in " << out.string()
        << "\n";
    return kRunError;
  }
  if (opt.verify) {
    nlohmann::json v;
    try {
      v = platform->verify(out);
      write_json(out / "verify.json", v);
      if (verify_result) *verify_result = v;
    } catch (const tlm::Interrupted& e) {
      err << "rtlm: verification of '" << scene->name << "' " << e.what() << "; the run's outputs are whole in "
          << out.string() << "\n";
      return kRunError;
    } catch (const std::exception& e) {
      err << "rtlm: verification of '" << scene->name << "' failed to run: " << tlm::clip_long_runs(e.what()) << "\n";
      return kRunError;
    }
    const bool pass = v.value("pass", false);
    err << fmt::format("rtlm: verify '{}': {} of {} samples agree with Embree ({:.4f} %), {}; {}\n", scene->name,
                             v.value("agree", 0), v.value("rays", 0), 100.0 * v.value("agreement", 0.0),
                             pass ? "PASS" : "FAIL", (out / "verify.json").string());
    return pass ? kOk : kRunError;
  }
  err << fmt::format("rtlm: {} frames of '{}' at {} in {:.3f} s host: {:.6g} s simulated per frame "
                           "({:.4g} fps); outputs in {}\n",
                           done, scene->name, to_string(platform->fidelity()), host_s, per_frame,
                           per_frame > 0 ? 1.0 / per_frame : 0.0, out.string());
  return kOk;
}

// Copies what is written to it into `text` and on to another stream.
class TeeBuf : public std::streambuf {
 public:
  explicit TeeBuf(std::ostream& to) : to_(to) {}
  std::string text;

 protected:
  int overflow(int c) override {
    if (c != traits_type::eof()) {
      text.push_back(static_cast<char>(c));
      to_.put(static_cast<char>(c));
    }
    return c;
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    text.append(s, static_cast<std::size_t>(n));
    to_.write(s, n);
    return n;
  }

 private:
  std::ostream& to_;
};

// `rtlm verify --junit FILE`: the run, then one testcase for the scene with the agreement
// numbers; a failure below the goal, an error when the run or the check did not complete.
int run_verify_junit(const RunOptions& opt) {
  std::ostream& err = opt.log ? *opt.log : std::cerr;
  try {
    junit::check_output(opt.junit, "--junit");
  } catch (const std::exception& e) {
    err << "rtlm: " << tlm::clip_long_runs(e.what()) << "\n";
    return kUsageError;
  }
  TeeBuf tee(err);
  std::ostream log(&tee);
  RunOptions o = opt;
  o.log = &log;
  nlohmann::json v;
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = run_scene_once(o, &v);
  junit::TestCase c;
  c.name = opt.scene;
  c.classname = "verify." + opt.scene;
  c.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  c.system_out = tee.text;
  if (v.is_object()) {
    for (const char* k : {"agree", "rays", "agreement", "goal_agreement", "pass"})
      if (v.contains(k)) c.properties.emplace_back(k, v[k].dump());
    if (rc != kOk)
      c.failure = junit::Problem{fmt::format("{} of {} samples agree with Embree ({:.4f} %), below the goal",
                                             v.value("agree", 0), v.value("rays", 0), 100.0 * v.value("agreement", 0.0)),
                                 "verify", tee.text};
  } else if (rc != kOk) {
    const std::string first = tee.text.substr(0, tee.text.find('\n'));
    c.error = junit::Problem{first.empty() ? fmt::format("exit code {}", rc) : first,
                             rc == kUsageError ? "usage-error" : "run-error", tee.text};
  }
  junit::TestSuite s;
  s.name = "rtlm verify";
  s.time_s = c.time_s;
  s.cases.push_back(std::move(c));
  try {
    junit::write(opt.junit, {s}, "rtlm verify");
  } catch (const std::exception& e) {
    err << "rtlm: --junit: " << e.what() << "\n";
    return rc == kOk ? kRunError : rc;
  }
  return rc;
}
}  // namespace

int run_scene(const RunOptions& opt) {
  return opt.verify && !opt.junit.empty() ? run_verify_junit(opt) : run_scene_once(opt, nullptr);
}

void with_platform_params(const PlatformInfo& plat, const SceneInfo* scene,
                          const std::function<void(const tlm::ParamRegistry&)>& fn) {
  tlm::Config config;
  calibration::load_calibration_layer("", plat.name, config);
  if (scene) config.load_json_text(scene->settings.dump(), "scene '" + scene->name + "'");
  tlm::Simulation sim(plat.name);
  tlm::ParamRegistry params(config);
  tlm::StatGroup stats;
  ModelContext ctx{sim, params, stats, nullptr, nullptr, {}};
  (void)max_memory_bytes(params);
  auto built = plat.build(ctx, FidelityRequest("auto"));
  fn(params);
}

int list(bool with_params, const std::string& scene_name) {
  try {
    const SceneInfo* only = scene_name.empty() ? nullptr : &find_scene(scene_name);
    if (!with_params) {
      std::cout << "Platforms:\n";
      for (const auto& p : platforms()) {
        std::string levels;
        for (Fidelity f : p.levels) levels += std::string(levels.empty() ? "" : ", ") + to_string(f);
        std::cout << fmt::format("  {:<20} {} [levels: {}, auto]\n", p.name, p.description, levels);
      }
      std::cout << "\nScenes:\n";
      for (const auto& s : builtin_scenes())
        std::cout << fmt::format("  {:<20} ({}) {}, {} frame(s) by default\n", s.name, s.platform, s.description,
                                 s.default_frames);
      std::cout << "\nParameters: rtlm list --params [--scene SCENE]\n";
      return kOk;
    }
    for (const auto& p : platforms()) {
      if (only && only->platform != p.name) continue;
      with_platform_params(p, only, [&](const tlm::ParamRegistry& params) {
        std::cout << "Parameters of platform '" << p.name << "'"
                  << (only ? " as scene '" + only->name + "' sets them" : std::string()) << ":\n"
                  << params.format_table() << "\n";
      });
    }
    return kOk;
  } catch (const tlm::ConfigError& e) {
    std::cerr << "rtlm: " << tlm::clip_long_runs(e.what()) << "\n";
    return kUsageError;
  }
}

}  // namespace rtlm
