// _rtlm: the C++ side of the rtlm Python package (docs/python.md), the command layer for Python
// as main.cpp is for the shell. It runs rtlm::run_scene with the GIL released, its messages
// into a string instead of stderr and no signal handlers of its own; rtlm/__init__.py turns
// exit codes into exceptions and the run's files into a Report.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/platforms/platform.hpp"
#include "models/platforms/run.hpp"
#include "scenes/image_io.hpp"
#include "tlm/config.hpp"

namespace py = pybind11;

namespace {

// run_scene's stop_requested for a run started from Python: every ~20 ms of host time it takes
// the GIL for a moment to run Python's signal handlers (Ctrl-C raises KeyboardInterrupt there,
// kept to be raised when the run has ended) and to ask the caller's stop callable. Either
// stops the run as SIGINT stops the CLI: at the next time step, with a partial report.
class PythonStop {
 public:
  explicit PythonStop(py::object stop) : stop_(std::move(stop)) {}

  bool operator()() {
    if (stopped_) return true;
    if ((++polls_ & 255) != 0) return false;  // the clock is read every 256 time steps
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(20)) return false;
    last_ = now;
    return ask();
  }
  // Asked at once (the builders' checkpoints, themselves at most every 200 ms).
  bool now() {
    if (stopped_) return true;
    last_ = std::chrono::steady_clock::now();
    return ask();
  }

 private:
  bool ask() {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) {  // a handler raised (KeyboardInterrupt): kept for later
      pending_ = std::make_unique<py::error_already_set>();
      stopped_ = true;
    } else if (!stop_.is_none()) {
      try {
        stopped_ = py::bool_(stop_());
      } catch (py::error_already_set& e) {
        pending_ = std::make_unique<py::error_already_set>(std::move(e));
        stopped_ = true;
      }
    }
    return stopped_;
  }

 public:
  // With the GIL held, after the run: re-raises what a signal handler or the stop callable
  // raised during it.
  void rethrow() {
    if (pending_) {
      py::error_already_set e = std::move(*pending_);
      pending_.reset();
      throw e;
    }
  }
  bool stopped() const { return stopped_; }

 private:
  py::object stop_;
  std::uint64_t polls_ = 0;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  bool stopped_ = false;
  std::unique_ptr<py::error_already_set> pending_;
};

py::list scenes() {
  py::list out;
  for (const auto& s : rtlm::builtin_scenes()) {
    py::dict d;
    d["name"] = s.name;
    d["platform"] = s.platform;
    d["description"] = s.description;
    d["default_frames"] = s.default_frames;
    d["settings"] = s.settings.dump();
    out.append(d);
  }
  return out;
}

py::list platforms() {
  py::list out;
  for (const auto& p : rtlm::platforms()) {
    std::vector<std::string> levels;
    for (rtlm::Fidelity f : p.levels) levels.emplace_back(rtlm::to_string(f));
    levels.emplace_back("auto");
    py::dict d;
    d["name"] = p.name;
    d["description"] = p.description;
    d["levels"] = levels;
    out.append(d);
  }
  return out;
}

// The parameters of a scene's platform as the scene sets them (`rtlm list --params --scene S`
// as data): one JSON object per parameter, values in their JSON form (Time as "10 ns" text).
// Returns (exit code, message, JSON text of the rows); the message is the CLI's.
py::tuple params(const std::string& scene_name) {
  std::string message;
  nlohmann::json rows = nlohmann::json::array();
  int rc = rtlm::kOk;
  {
    py::gil_scoped_release nogil;  // building a platform may load maps and meshes
    try {
      const rtlm::SceneInfo& scene = rtlm::find_scene(scene_name);
      rtlm::with_platform_params(rtlm::find_platform(scene.platform), &scene,
                                 [&](const tlm::ParamRegistry& registry) {
        for (const tlm::ParamInfo& p : registry.params()) {
          nlohmann::json r;
          r["name"] = p.name;
          r["value"] = tlm::param_value_json(p.value);
          r["default"] = tlm::param_value_json(p.default_value);
          r["unit"] = p.unit;
          r["range"] = p.range_str();
          r["description"] = p.description;
          r["type"] = tlm::to_string(p.type);
          r["min"] = p.min ? tlm::param_value_json(*p.min) : nlohmann::json(nullptr);
          r["max"] = p.max ? tlm::param_value_json(*p.max) : nlohmann::json(nullptr);
          r["choices"] = p.choices;
          r["set_by_scene"] = p.user_set;
          r["source"] = p.source;
          rows.push_back(std::move(r));
        }
      });
    } catch (const tlm::ConfigError& e) {
      message = "rtlm: " + tlm::clip_long_runs(e.what());
      rc = rtlm::kUsageError;
    } catch (const std::exception& e) {
      message = "rtlm: cannot build scene '" + scene_name + "': " + tlm::clip_long_runs(e.what());
      rc = rtlm::kRunError;
    }
  }
  return py::make_tuple(rc, message, rc == rtlm::kOk ? rows.dump() : std::string());
}

// One run_scene call. Returns (exit code, everything it would have printed on stderr).
py::tuple run(const std::string& scene, const std::string& out_dir, const std::string& fidelity,
              std::optional<double> tolerance, int frames, const std::string& config_file,
              const std::vector<std::string>& sets, const std::vector<std::string>& traces,
              const std::string& trace_window, const std::string& trace_filter, bool stats_text,
              const std::vector<std::string>& assets, const std::string& calibration, bool verify,
              py::object stop) {
  rtlm::RunOptions opt;
  opt.scene = scene;
  opt.out_dir = out_dir;
  opt.fidelity = fidelity;
  opt.tolerance = tolerance;
  opt.frames = frames;
  opt.config_file = config_file;
  opt.sets = sets;
  opt.traces = traces;
  opt.trace_window = trace_window;
  opt.trace_filter = trace_filter;
  opt.stats_text = stats_text;
  opt.assets = assets;
  opt.calibration = calibration;
  opt.verify = verify;
  opt.progress = false;
  opt.install_signal_handlers = false;  // Python keeps its own SIGINT handler
  std::ostringstream log;
  opt.log = &log;
  PythonStop poll(std::move(stop));
  opt.stop_requested = [&poll] { return poll(); };
  opt.stop_requested_now = [&poll] { return poll.now(); };
  int rc = 0;
  {
    py::gil_scoped_release nogil;
    rc = rtlm::run_scene(opt);
  }
  poll.rethrow();
  return py::make_tuple(rc, log.str(), poll.stopped());
}

// A PNG (or any image OpenImageIO reads) as a (height, width, 3) uint8 array: the display
// values scenes::read_image gives, back to the 8-bit values the file holds (v * 255 exactly).
py::array_t<std::uint8_t> read_png(const std::string& path) {
  rtlm::scenes::Image img;
  {
    py::gil_scoped_release nogil;
    img = rtlm::scenes::read_image(path);
  }
  py::array_t<std::uint8_t> a({static_cast<py::ssize_t>(img.height), static_cast<py::ssize_t>(img.width),
                               static_cast<py::ssize_t>(3)});
  std::uint8_t* p = a.mutable_data();
  for (std::size_t i = 0; i < img.rgb.size(); ++i) p[i] = rtlm::scenes::quantize8(img.rgb[i]);
  return a;
}

}  // namespace

PYBIND11_MODULE(_rtlm, m) {
  m.doc() = "RenderTLM's C++ side; use the rtlm package (docs/python.md)";
  m.def("scenes", &scenes, "built-in scenes: name, platform, description, default_frames, settings (JSON)");
  m.def("platforms", &platforms, "platforms: name, description, levels");
  m.def("params", &params, py::arg("scene"), "(exit code, message, JSON rows) of a scene's parameters");
  m.def("run", &run, py::arg("scene"), py::arg("out_dir"), py::arg("fidelity") = "auto",
        py::arg("tolerance") = py::none(), py::arg("frames") = 0, py::arg("config_file") = "",
        py::arg("sets") = std::vector<std::string>{}, py::arg("traces") = std::vector<std::string>{},
        py::arg("trace_window") = "", py::arg("trace_filter") = "", py::arg("stats_text") = false,
        py::arg("assets") = std::vector<std::string>{}, py::arg("calibration") = "", py::arg("verify") = false,
        py::arg("stop") = py::none(),
        "run_scene with the GIL released: (exit code, log text, stopped by the stop callable or a signal)");
  m.def("read_png", &read_png, py::arg("path"), "an image file as a (height, width, 3) uint8 array");
  m.attr("OK") = static_cast<int>(rtlm::kOk);
  m.attr("RUN_ERROR") = static_cast<int>(rtlm::kRunError);
  m.attr("USAGE_ERROR") = static_cast<int>(rtlm::kUsageError);
}
