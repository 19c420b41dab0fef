#include "verification/calibration/calibrate.hpp"

#include "scenes/mpbr/mesh.hpp"
#include "tlm/input_file.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <sstream>

#include <Eigen/Dense>
#include <ceres/ceres.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace rtlm::calibration {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int kUsage = 2, kFail = 1;

struct Options {
  std::string out_dir = "build/calibration";
  std::string write_fitted;
  std::string targets = std::string(RTLM_SOURCE_DIR) + "/verification/calibration/targets.json";
  std::string params = std::string(RTLM_SOURCE_DIR) + "/verification/calibration/params.json";
  std::vector<std::string> assets;
  bool quick = false;
  bool self_check = false;
  bool reuse = false;
  int jobs = 2;
  int starts = 16;
  unsigned seed = 1;
};

Options& options() {
  static Options o;
  return o;
}

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

json read_json(const std::string& path) {
  std::string text;
  try {
    text = tlm::read_text_file(path, "");
  } catch (const std::exception& e) {
    throw UsageError(e.what());
  }
  try {
    return json::parse(text);
  } catch (const std::exception& e) {
    throw UsageError(path + ": not JSON: " + e.what());
  }
}

// ---------------------------------------------------------------------------------------------
// Parameters and targets

struct Param {
  std::string name;
  double lo = 0, hi = 1, def = 0;
  bool integer = false, ns = false;
  std::optional<double> prior, prior_sigma;
  std::string prior_source, why;
  std::string set_value(double v) const {
    if (integer) return fmt::format("{}", static_cast<long long>(std::llround(v)));
    if (ns) return fmt::format("{:.6g} ns", v);
    return fmt::format("{:.9g}", v);
  }
  double round(double v) const {
    v = std::clamp(v, lo, hi);
    if (integer) return static_cast<double>(std::llround(v));
    return std::stod(fmt::format("{:.6g}", v));
  }
};

struct Target {
  std::string id, kind, unit, what, source, note;
  double value = 0, lo = 0, hi = 0, sigma = 0.05;
  // Relative error: 0 inside a range or under an upper bound.
  double rel_error(double model) const {
    if (kind == "range") {
      if (model < lo) return (model - lo) / lo;
      if (model > hi) return (model - hi) / hi;
      return 0.0;
    }
    if (kind == "upper") return model > value ? (model - value) / value : 0.0;
    return (model - value) / value;
  }
  std::string published() const {
    if (kind == "range") return fmt::format("{:g}-{:g}", lo, hi);
    if (kind == "upper") return fmt::format("< {:g}", value);
    return fmt::format("{:g}", value);
  }
};

using Point = std::map<std::string, double>;  // fitted parameter values by name

// The platforms that declare a parameter (by its prefix), and a scene's platform (by its name).
std::vector<std::string> platforms_of(const std::string& param) {
  if (param.rfind("cell.", 0) == 0) return {"cell", "tre"};
  if (param.rfind("g5.", 0) == 0) return {"tre"};
  if (param.rfind("mpbr.", 0) == 0) return {"mpbr"};
  return {};
}
std::string platform_of_scene(const std::string& scene) { return scene.substr(0, scene.find('-')); }

// ---------------------------------------------------------------------------------------------
// Full runs: `rtlm run` as a child process, a few at a time.

double param_number(const json& report, const std::string& name);

struct RunSpec {
  std::string id, scene, fidelity = "at";
  int frames = 1;
  std::vector<std::string> sets;
  bool assets = false;
};

struct RunOut {
  json report;
  double host_s = 0;
};

class Runner {
 public:
  Runner(fs::path dir, const std::vector<Param>& params) : dir_(std::move(dir)), params_(params) {
    exe_ = fs::read_symlink("/proc/self/exe");
  }
  int runs() const { return runs_; }
  int reused() const { return reused_; }
  double host_s() const { return host_s_; }

  std::vector<RunOut> run(const std::vector<std::pair<RunSpec, Point>>& jobs) {
    std::vector<RunOut> out(jobs.size());
    std::map<pid_t, std::size_t> live;
    std::map<std::size_t, std::chrono::steady_clock::time_point> started;
    std::size_t next = 0;
    auto reap = [&] {
      int status = 0;
      pid_t pid = ::wait(&status);
      if (pid < 0) throw std::runtime_error("wait() failed");
      auto it = live.find(pid);
      if (it == live.end()) return;
      const std::size_t i = it->second;
      live.erase(it);
      const fs::path rdir = run_dir(jobs[i].first, i);
      out[i].host_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started[i]).count();
      host_s_ += out[i].host_s;
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::ifstream log(rdir / "rtlm.log");
        std::stringstream ss;
        ss << log.rdbuf();
        throw std::runtime_error(fmt::format("full run '{}' failed (exit {}): {}", jobs[i].first.id,
                                             WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str()));
      }
      out[i].report = read_json((rdir / "report.json").string());
    };
    while (next < jobs.size() || !live.empty()) {
      if (live.empty() && next >= jobs.size()) break;
      while (next < jobs.size() && static_cast<int>(live.size()) < std::max(1, options().jobs)) {
        const std::size_t i = next++;
        auto argv = command(jobs[i].first, jobs[i].second, run_dir(jobs[i].first, i));
        if (options().reuse && reusable(jobs[i].first, argv, run_dir(jobs[i].first, i), out[i])) {
          ++reused_;
          continue;
        }
        fs::create_directories(run_dir(jobs[i].first, i));
        started[i] = std::chrono::steady_clock::now();
        pid_t pid = ::fork();
        if (pid < 0) throw std::runtime_error("fork() failed");
        if (pid == 0) {
          const std::string log = (run_dir(jobs[i].first, i) / "rtlm.log").string();
          FILE* f = std::freopen(log.c_str(), "w", stderr);
          if (f) std::freopen(log.c_str(), "a", stdout);
          std::vector<char*> a;
          for (auto& s : argv) a.push_back(s.data());
          a.push_back(nullptr);
          ::execv(exe_.c_str(), a.data());
          std::_Exit(127);
        }
        live[pid] = i;
        ++runs_;
      }
      if (!live.empty()) reap();
    }
    return out;
  }

 private:
  // --reuse: a finished run in the same place whose scene, level, frames and every --set
  // value match (the models must not have changed since).
  bool reusable(const RunSpec& s, const std::vector<std::string>& argv, const fs::path& dir, RunOut& out) const {
    std::error_code ec;
    if (!fs::exists(dir / "report.json", ec)) return false;
    json r;
    try {
      r = read_json((dir / "report.json").string());
    } catch (const std::exception&) {
      return false;
    }
    if (r.value("scene", "") != s.scene || r.value("fidelity_requested", "") != s.fidelity ||
        r.value("frames_requested", 0) != s.frames || r.value("interrupted", true) || r.contains("error"))
      return false;
    if (!r.contains("calibration") || !r["calibration"]["file"].is_null()) return false;
    for (std::size_t k = 0; k + 1 < argv.size(); ++k) {
      if (argv[k] != "--set") continue;
      const std::string& a = argv[k + 1];
      const auto eq = a.find('=');
      const std::string key = a.substr(0, eq), val = a.substr(eq + 1);
      if (!r["params"].contains(key)) return false;
      const json& v = r["params"][key];
      if (v.is_number()) {
        double x = 0;
        try {
          x = std::stod(val);
        } catch (const std::exception&) {
          return false;
        }
        if (std::abs(v.get<double>() - x) > 1e-9 * std::max(1.0, std::abs(x))) return false;
      } else if (v.is_boolean()) {
        if ((val == "true") != v.get<bool>()) return false;
      } else if (v.is_string()) {
        // Times: compare in ns.
        try {
          if (std::abs(param_number(r, key) - std::stod(val)) > 1e-9 * std::max(1.0, std::stod(val))) return false;
        } catch (const std::exception&) {
          if (v.get<std::string>() != val) return false;
        }
      }
    }
    out.report = std::move(r);
    out.host_s = out.report.value("host_time_s", 0.0);
    return true;
  }
  fs::path run_dir(const RunSpec& s, std::size_t i) const {
    return dir_ / fmt::format("{:03d}-{}", batch_base_ + i, s.id);
  }
  std::vector<std::string> command(const RunSpec& s, const Point& p, const fs::path& out) const {
    std::vector<std::string> a{exe_.string(), "run", s.scene, "--calibration", "none", "-q", "--fidelity",
                               s.fidelity, "--frames", std::to_string(s.frames), "--out", out.string()};
    for (const auto& prm : params_) {
      auto it = p.find(prm.name);
      if (it == p.end()) continue;
      const auto pl = platforms_of(prm.name);
      if (std::find(pl.begin(), pl.end(), platform_of_scene(s.scene)) == pl.end()) continue;
      a.push_back("--set");
      a.push_back(prm.name + "=" + prm.set_value(it->second));
    }
    for (const auto& x : s.sets) {
      a.push_back("--set");
      a.push_back(x);
    }
    if (s.assets)
      for (const auto& d : options().assets) {
        a.push_back("--assets");
        a.push_back(d);
      }
    return a;
  }

 public:
  void next_batch(std::size_t n) { batch_base_ += n; }

 private:
  fs::path dir_;
  fs::path exe_;
  const std::vector<Param>& params_;
  std::size_t batch_base_ = 0;
  int runs_ = 0, reused_ = 0;
  double host_s_ = 0;
};

double stat_value(const json& report, const std::string& dotted, const char* field = "value") {
  const json* j = &report.at("stats");
  std::size_t pos = 0;
  while (pos < dotted.size()) {
    std::size_t d = dotted.find('.', pos);
    if (d == std::string::npos) d = dotted.size();
    const std::string k = dotted.substr(pos, d - pos);
    if (!j->contains(k)) throw std::runtime_error("stats.json has no '" + dotted + "'");
    j = &(*j)[k];
    pos = d + 1;
  }
  const json& v = j->at(field);
  return v.is_null() ? 0.0 : v.get<double>();
}

double param_number(const json& report, const std::string& name) {
  const json& v = report.at("params").at(name);
  if (v.is_number()) return v.get<double>();
  // Time parameters print as "40 ns"; the calibrated ones are all in ns.
  std::istringstream ss(v.get<std::string>());
  double x = 0;
  std::string unit;
  ss >> x >> unit;
  if (unit == "ns") return x;
  if (unit == "us") return x * 1e3;
  if (unit == "ps") return x * 1e-3;
  if (unit == "s") return x * 1e9;
  throw std::runtime_error("cannot read time parameter " + name + " = " + v.get<std::string>());
}

// ---------------------------------------------------------------------------------------------
// Experiments: a full run (or several) and a surrogate predicting target values from params.

class Experiment {
 public:
  virtual ~Experiment() = default;
  std::string id;
  RunSpec spec;
  // Parameters this experiment's surrogate depends on (only fitted ones matter).
  virtual std::vector<std::string> sensitive() const = 0;
  // Runs besides the base run the surrogate needs (finite differences), given the base point.
  virtual std::vector<std::pair<RunSpec, Point>> extra_runs(const Point&, const std::vector<Param>&) { return {}; }
  // Builds the surrogate from the base run at point p (and the extra runs, when given).
  virtual void build(const Point& p, const RunOut& base, const std::vector<RunOut>& extra, bool rebase) = 0;
  // Surrogate predictions.
  virtual void predict(const Point& p, std::map<std::string, double>& out) const = 0;
  // Values straight from a full run (no surrogate).
  virtual void measure(const RunOut& run, std::map<std::string, double>& out) const = 0;
};

// The TRE on the Cell against the G5. The surrogate: per ray SPE, the SPU op counts the run
// recorded (stats cell.chip0.speN.spu.ops.*) times the cost table's throughput cycles give its
// compute cycles; the frame interval's compute share (the busiest SPE's cycles per frame over
// the interval) scales with them, the rest (DMA waits, pipeline) stays; the G5's frame time is
// its instructions x cpi + L2 hits x l2_latency + memory misses x memory_latency, the misses
// hidden by miss_overlap.
class TreExperiment : public Experiment {
 public:
  TreExperiment(std::string clock_label, double clock_hz, bool quick, bool with_cpi)
      : label_(std::move(clock_label)), with_cpi_(with_cpi) {
    id = "tre-" + label_;
    spec = {id, quick ? "tre-default" : "tre-benchmark", "lt", quick ? 2 : 3,
            {fmt::format("cell.clock={:.0f}", clock_hz)}, false};
  }
  std::vector<std::string> sensitive() const override {
    std::vector<std::string> s{"g5.cpi", "g5.l2_latency", "g5.memory_latency", "g5.miss_overlap",
                               "cell.spu.cost.dual_issue", "cell.spu.cost.exposed_latency"};
    for (const auto& e : kEntries) {
      s.push_back("cell.spu.cost." + e.name + ".latency");
      s.push_back("cell.spu.cost." + e.name + ".issue");
    }
    return s;
  }
  void build(const Point&, const RunOut& base, const std::vector<RunOut>&, bool) override {
    const json& r = base.report;
    const json& sum = r.at("summary");
    base_params_.clear();
    for (const auto& n : sensitive()) base_params_[n] = r.at("params").at(n).get<double>();
    clock_ = sum.at("clock_hz").get<double>();
    frames_ = r.at("frames").get<int>();
    interval0_ = sum.at("pipeline").at("frame_interval_s").get<double>();
    const json& g = sum.at("g5");
    g5_instr_ = g.at("instructions").get<double>();
    g5_l2hit_ = g.at("l1_misses").get<double>() - g.at("l2_misses").get<double>();
    g5_mem_ = g.at("l2_misses").get<double>();
    g5_clock_ = g.at("clock_hz").get<double>();
    ops_.clear();
    for (const auto& s : sum.at("spe")) {
      std::vector<double> n;
      const std::string name = s.at("spe").get<std::string>();
      for (const auto& e : kEntries) {
        // stats: cell.chipC.speN.spu.ops.<entry>, present only for entries charged.
        const json* j = &r.at("stats");
        std::string path = name + ".spu.ops";
        std::size_t pos = 0;
        while (j && pos <= path.size()) {
          std::size_t d = path.find('.', pos);
          if (d == std::string::npos) d = path.size();
          const std::string part = path.substr(pos, d - pos);
          j = j->contains(part) ? &(*j)[part] : nullptr;
          pos = d + 1;
        }
        if (!j) j = &kEmpty;
        n.push_back(j->contains(e.name) ? (*j)[e.name].at("value").get<double>() : 0.0);
      }
      ops_.push_back(n);
      // Check that the cost formula reproduces the recorded cycles.
      const double rec = s.at("cycles").get<double>();
      const double mine = cycles(n, base_params_);
      // The table charges in fixed point (SpuCostTable::kFracBits): a non-integer dual issue
      // rounds each op's cycles, a few 1e-6 of the total.
      if (std::abs(mine - rec) > 1e-4 * rec + 64)
        throw std::runtime_error(fmt::format("{}: SPU surrogate gives {} cycles for {}, the run recorded {}", id,
                                             mine, name, rec));
    }
    instructions_ = 0;
    for (const auto& n : ops_)
      for (double c : n) instructions_ += c;
    maxc0_ = max_cycles(base_params_);
    compute_share_ = std::min(1.0, maxc0_ / frames_ / clock_ / interval0_);
  }
  void predict(const Point& p, std::map<std::string, double>& out) const override {
    auto q = base_params_;
    for (auto& [k, v] : q)
      if (auto it = p.find(k); it != p.end()) v = it->second;
    const double r = max_cycles(q) / maxc0_;
    const double interval = interval0_ * (1.0 - compute_share_ + compute_share_ * r);
    const double ov = 1.0 - q.at("g5.miss_overlap");
    const double g5 = (g5_instr_ * q.at("g5.cpi") + g5_l2hit_ * q.at("g5.l2_latency") * ov +
                       g5_mem_ * q.at("g5.memory_latency") * ov) /
                      g5_clock_;
    out["tre.rate_" + label_] = g5 / interval;
    if (with_cpi_) {
      double c = 0;
      for (const auto& n : ops_) c += cycles(n, q);
      out["tre.spe_ray_kernel_cpi"] = c / instructions_;
    }
  }
  void measure(const RunOut& run, std::map<std::string, double>& out) const override {
    const json& s = run.report.at("summary");
    out["tre.rate_" + label_] = s.at("relative_rate_vs_g5").get<double>();
    if (with_cpi_) out["tre.spe_ray_kernel_cpi"] = s.at("ray_kernel").at("cpi").get<double>();
  }

 private:
  struct Entry {
    std::string name;
    bool pairs;
  };
  // models/cell/spu_costs.cpp's built-in entries and whether they pair (dual issue).
  static inline const std::vector<Entry> kEntries{{"instr", true},    {"ls", true},    {"sp_float", true},
                                                  {"dp_float", false}, {"fixed", true}, {"shuffle", true},
                                                  {"branch_miss", false}};
  static inline const json kEmpty = json::object();
  // SpuCostTable::throughput_cycles.
  static double tp(const Entry& e, const std::map<std::string, double>& q) {
    const double issue = q.at("cell.spu.cost." + e.name + ".issue");
    const double lat = q.at("cell.spu.cost." + e.name + ".latency");
    const double c = issue + q.at("cell.spu.cost.exposed_latency") * std::max(0.0, lat - issue);
    return e.pairs ? c / q.at("cell.spu.cost.dual_issue") : c;
  }
  static double cycles(const std::vector<double>& n, const std::map<std::string, double>& q) {
    double c = 0;
    for (std::size_t k = 0; k < kEntries.size(); ++k) c += n[k] * tp(kEntries[k], q);
    return c;
  }
  double max_cycles(const std::map<std::string, double>& q) const {
    double m = 0;
    for (const auto& n : ops_) m = std::max(m, cycles(n, q));
    return m;
  }
  std::string label_;
  bool with_cpi_;
  std::map<std::string, double> base_params_;
  std::vector<std::vector<double>> ops_;
  double clock_ = 0, interval0_ = 0, g5_instr_ = 0, g5_l2hit_ = 0, g5_mem_ = 0, g5_clock_ = 0;
  double instructions_ = 0, maxc0_ = 0, compute_share_ = 1;
  int frames_ = 1;
};

// A quantity read from a run that is (close to) linear in the parameters: the surrogate is
// q(p) = q0 + J (p - p0), J from one finite-difference run per parameter (step +1 for an
// integer, 5 % of the bounds otherwise). Rebasing at a new point re-runs the base only and
// keeps J. Used where a run records no operation counts for the parameter (Mobile-PBR's PE
// costs are summed into compute cycles; latencies of the DMA path).
struct Quantity {
  std::string target;
  std::function<double(const json&)> read;       // the linear quantity from report.json
  std::function<double(double, const json&)> to;  // quantity -> target value
};

class FdExperiment : public Experiment {
 public:
  FdExperiment(std::string name, RunSpec s, std::vector<std::string> fd, std::vector<Quantity> q)
      : fd_(std::move(fd)), q_(std::move(q)) {
    id = std::move(name);
    spec = std::move(s);
    spec.id = id;
  }
  std::vector<std::string> sensitive() const override { return fd_; }
  std::vector<std::pair<RunSpec, Point>> extra_runs(const Point& p, const std::vector<Param>& params) override {
    std::vector<std::pair<RunSpec, Point>> r;
    steps_.clear();
    for (const auto& name : fd_) {
      auto it = p.find(name);
      if (it == p.end()) continue;  // not fitted
      const Param& prm = *std::find_if(params.begin(), params.end(), [&](const Param& x) { return x.name == name; });
      // Big enough to see through the clock-edge steps of a latency (a run's times are
      // quantised to bus and XDR cycles), small enough to stay local.
      double h = prm.integer ? std::max(1.0, std::round(0.1 * (prm.hi - prm.lo))) : 0.05 * (prm.hi - prm.lo);
      if (it->second + h > prm.hi) h = -h;
      Point q = p;
      q[name] += h;
      steps_.push_back({name, h});
      RunSpec s = spec;
      s.id = id + "+" + name;
      r.push_back({s, q});
    }
    return r;
  }
  void build(const Point& p, const RunOut& base, const std::vector<RunOut>& extra, bool rebase) override {
    p0_ = p;
    base_ = base.report;
    q0_.clear();
    for (const auto& q : q_) q0_.push_back(q.read(base.report));
    if (rebase) return;
    J_.assign(q_.size(), {});
    for (std::size_t k = 0; k < steps_.size(); ++k)
      for (std::size_t i = 0; i < q_.size(); ++i)
        J_[i][steps_[k].first] = (q_[i].read(extra[k].report) - q0_[i]) / steps_[k].second;
  }
  void predict(const Point& p, std::map<std::string, double>& out) const override {
    for (std::size_t i = 0; i < q_.size(); ++i) {
      double v = q0_[i];
      for (const auto& [name, d] : J_[i])
        if (auto it = p.find(name); it != p.end()) v += d * (it->second - p0_.at(name));
      out[q_[i].target] = q_[i].to(v, base_);
    }
  }
  void measure(const RunOut& run, std::map<std::string, double>& out) const override {
    for (const auto& q : q_) out[q.target] = q.to(q.read(run.report), run.report);
  }
  const std::vector<std::map<std::string, double>>& jacobian() const { return J_; }

 private:
  std::vector<std::string> fd_;
  std::vector<Quantity> q_;
  std::vector<std::pair<std::string, double>> steps_;
  Point p0_;
  json base_;
  std::vector<double> q0_;
  std::vector<std::map<std::string, double>> J_;
};

// A target the parameter itself implies (no run): the SPU's DMA issue time.
class IssueTimeExperiment : public Experiment {
 public:
  IssueTimeExperiment() {
    id = "dma-issue";
  }
  std::vector<std::string> sensitive() const override { return {"cell.mfc.issue_cycles"}; }
  void build(const Point&, const RunOut&, const std::vector<RunOut>&, bool) override {}
  void predict(const Point& p, std::map<std::string, double>& out) const override {
    auto it = p.find("cell.mfc.issue_cycles");
    out["cell.dma_issue_ns"] = (it == p.end() ? 10.0 : it->second) / 3.2;  // 3.2 GHz: ns = cycles / 3.2
  }
  void measure(const RunOut&, std::map<std::string, double>&) const override {}
};

std::vector<std::unique_ptr<Experiment>> make_experiments(bool quick) {
  std::vector<std::unique_ptr<Experiment>> e;
  e.push_back(std::make_unique<TreExperiment>("2.4GHz", 2.4e9, quick, false));
  e.push_back(std::make_unique<TreExperiment>("3.2GHz", 3.2e9, quick, true));
  e.push_back(std::make_unique<IssueTimeExperiment>());
  const std::vector<std::string> dma{"cell.mfc.setup_cycles", "cell.eib.command_latency", "cell.xdr.access_latency",
                                     "cell.mfc.issue_cycles"};
  auto ident = [](double v, const json&) { return v; };
  auto gbps = [](double v, const json&) { return v; };
  e.push_back(std::make_unique<FdExperiment>(
      "dma-line",
      RunSpec{"", "cell-memory", "at", 1,
              {"cell.spes=1", "cell.traffic.size=128", "cell.traffic.depth=1", "cell.traffic.bytes=16384"}, false},
      dma,
      std::vector<Quantity>{{"cell.dma_line_ns",
                             [](const json& r) { return stat_value(r, "cell.chip0.spe0.mfc.command_latency", "mean"); },
                             ident}}));
  auto bw = [](int spes) {
    return [spes](const json& r) {
      return r.at("summary").at("bytes_per_frame").get<double>() / r.at("sim_time_per_frame_s").get<double>() /
             1e9 / spes;
    };
  };
  // Point to point: each SPE's stream to its ring neighbour while all eight run (Kistler's 25.6 GB/s is
  // one port's bandwidth); aggregate: the eight together.
  e.push_back(std::make_unique<FdExperiment>("dma-ring", RunSpec{"", "cell-ring", "at", 1, {}, false}, dma,
                                             std::vector<Quantity>{{"cell.dma_p2p_GBps", bw(8), gbps},
                                                                   {"cell.dma_aggregate_GBps", bw(1), gbps}}));
  if (quick) return e;
  const std::vector<std::string> pe{"mpbr.pe.cost.mac_pass", "mpbr.pe.cost.add_pass", "mpbr.pe.cost.cmp",
                                    "mpbr.pe.cost.div_overhead", "mpbr.pe.cost.sqrt_overhead"};
  auto cycles = [](const json& r) { return r.at("summary").at("frame_cycles").get<double>(); };
  auto fps = [](double c, const json& r) { return r.at("summary").at("clock_hz").get<double>() / c; };
  for (const char* mesh : {"beetle", "teapot", "fandisk", "stanford-bunny", "horse", "woody"}) {
    std::string tid = std::string("mpbr.fps.") + mesh;
    std::replace(tid.begin(), tid.end(), '-', '_');
    std::vector<Quantity> q{{tid, cycles, fps}};
    auto fd = pe;
    if (std::string(mesh) == "beetle") {
      // Power at the frame's activity: linear in the costs (through the activity) and in leakage.
      q.push_back({"mpbr.power_rt_mW", [](const json& r) { return r.at("summary").at("power_mw").get<double>(); },
                   ident});
      fd.push_back("mpbr.power.leakage_mw");
    }
    e.push_back(std::make_unique<FdExperiment>(std::string("mpbr-") + mesh,
                                               RunSpec{"", std::string("mpbr-") + mesh, "at", 1, {}, true}, fd, q));
  }
  return e;
}

// ---------------------------------------------------------------------------------------------
// The fit

struct Problem {
  std::vector<Param> params;  // fitted, in order
  std::vector<Target> targets;
  std::vector<const Experiment*> experiments;
  bool use_priors = true;
  // Every fitted parameter also has a weak pull toward its declared default (sigma = this share
  // of its bounds), so a parameter no target determines stays where the model's author put it
  // instead of drifting to a bound (Tikhonov regularisation).
  double default_sigma = 0.5;

  Point point(const double* z) const {
    Point p;
    for (std::size_t i = 0; i < params.size(); ++i) p[params[i].name] = params[i].lo + z[i] * (params[i].hi - params[i].lo);
    return p;
  }
  std::vector<double> z_of(const Point& p) const {
    std::vector<double> z;
    for (const auto& prm : params) z.push_back((p.at(prm.name) - prm.lo) / (prm.hi - prm.lo));
    return z;
  }
  std::map<std::string, double> predict(const Point& p) const {
    std::map<std::string, double> out;
    for (const auto* e : experiments) e->predict(p, out);
    return out;
  }
  // Numeric differentiation evaluates every target's block at the same points: predict once.
  const std::map<std::string, double>& predict_z(const double* z) const {
    std::vector<double> key(z, z + params.size());
    auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
    if (cache_.size() > 4096) cache_.clear();
    return cache_.emplace(std::move(key), predict(point(z))).first->second;
  }
  void clear_cache() const { cache_.clear(); }
  mutable std::map<std::vector<double>, std::map<std::string, double>> cache_;
};

struct TargetResidual {
  const Problem* pb;
  std::size_t t;
  bool operator()(double const* const* z, double* r) const {
    const auto& m = pb->predict_z(z[0]);
    const Target& tg = pb->targets[t];
    r[0] = tg.rel_error(m.at(tg.id)) / tg.sigma;
    return true;
  }
};

struct PriorResidual {
  double lo, range, value, scale;
  bool operator()(double const* const* z, double* r) const {
    r[0] = (lo + z[0][0] * range - value) / scale;
    return true;
  }
};

struct FitResult {
  std::vector<double> z;
  double cost = 0;
  bool converged = false;
  int iterations = 0;
};

// Builds the Ceres problem over z in [0,1]^n; active[t] selects targets.
std::unique_ptr<ceres::Problem> build_problem(const Problem& pb, std::vector<double>& z, const std::vector<bool>& active,
                                              bool with_priors = true) {
  auto prob = std::make_unique<ceres::Problem>();
  const int n = static_cast<int>(pb.params.size());
  for (std::size_t t = 0; t < pb.targets.size(); ++t) {
    if (!active[t]) continue;
    auto* cf = new ceres::DynamicNumericDiffCostFunction<TargetResidual, ceres::CENTRAL>(new TargetResidual{&pb, t});
    cf->AddParameterBlock(n);
    cf->SetNumResiduals(1);
    // Huber in units of the target's sigma: beyond 1 sigma a residual counts linearly.
    prob->AddResidualBlock(cf, new ceres::HuberLoss(1.0), z.data());
  }
  if (pb.use_priors && with_priors)
    for (int i = 0; i < n; ++i) {
      const Param& prm = pb.params[i];
      if (!prm.prior) {
        if (pb.default_sigma <= 0) continue;
        struct Def {
          int i;
          double zdef, sig;
          bool operator()(double const* const* z, double* r) const {
            r[0] = (z[0][i] - zdef) / sig;
            return true;
          }
        };
        auto* cd = new ceres::DynamicNumericDiffCostFunction<Def, ceres::CENTRAL>(
            new Def{i, (prm.def - prm.lo) / (prm.hi - prm.lo), pb.default_sigma});
        cd->AddParameterBlock(n);
        cd->SetNumResiduals(1);
        prob->AddResidualBlock(cd, nullptr, z.data());
        continue;
      }
      // The prior is on one coordinate of the block.
      struct One {
        PriorResidual pr;
        int i;
        bool operator()(double const* const* z, double* r) const {
          const double* zi = z[0] + i;
          return pr(&zi, r);
        }
      };
      auto* cf1 = new ceres::DynamicNumericDiffCostFunction<One, ceres::CENTRAL>(
          new One{{prm.lo, prm.hi - prm.lo, *prm.prior, *prm.prior * *prm.prior_sigma}, i});
      cf1->AddParameterBlock(n);
      cf1->SetNumResiduals(1);
      prob->AddResidualBlock(cf1, nullptr, z.data());
    }
  if (prob->NumResidualBlocks() == 0) return prob;
  for (int i = 0; i < n; ++i) {
    prob->SetParameterLowerBound(z.data(), i, 0.0);
    prob->SetParameterUpperBound(z.data(), i, 1.0);
  }
  return prob;
}

FitResult fit(const Problem& pb, std::vector<double> z0, const std::vector<bool>& active) {
  FitResult r;
  r.z = std::move(z0);
  for (auto& v : r.z) v = std::clamp(v, 0.0, 1.0);
  auto prob = build_problem(pb, r.z, active);
  if (prob->NumResidualBlocks() == 0) return r;
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 200;
  o.function_tolerance = 1e-10;
  o.parameter_tolerance = 1e-10;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary s;
  ceres::Solve(o, prob.get(), &s);
  r.cost = s.final_cost;
  r.converged = s.termination_type == ceres::CONVERGENCE;
  r.iterations = static_cast<int>(s.iterations.size());
  return r;
}

struct Analysis {
  json covariance, correlation, sigma, singular_values, undetermined;
  bool covariance_ok = false;
};

Analysis analyse(const Problem& pb, std::vector<double> z, const std::vector<bool>& active) {
  Analysis a;
  const int n = static_cast<int>(pb.params.size());
  auto prob = build_problem(pb, z, active);
  // Jacobian of the target residuals alone, in z (robust-loss corrected): what the targets
  // determine, without the priors.
  ceres::CRSMatrix crs;
  double cost = 0;
  std::vector<double> zt = z;
  auto tprob = build_problem(pb, zt, active, false);
  tprob->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row)
    for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) J(row, crs.cols[k]) = crs.values[k];
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  const double smax = sv.size() ? sv(0) : 0.0;
  a.singular_values = json::array();
  for (int i = 0; i < sv.size(); ++i) a.singular_values.push_back(sv(i));
  // Null space (singular value < 1e-6 of the largest, or missing rows): parameters with weight there.
  std::vector<double> null_weight(n, 0.0);
  const Eigen::MatrixXd V = svd.matrixV();
  for (int k = 0; k < n; ++k) {
    const double s = k < sv.size() ? sv(k) : 0.0;
    if (s > 1e-6 * smax && s > 1e-12) continue;
    for (int i = 0; i < n; ++i) null_weight[i] = std::max(null_weight[i], std::abs(V(i, k)));
  }
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;  // pseudo-inverse: drop directions below min_reciprocal_condition_number
  co.min_reciprocal_condition_number = 1e-12;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> blocks{{z.data(), z.data()}};
  std::vector<double> cz(static_cast<std::size_t>(n * n), 0.0);
  a.covariance_ok = cov.Compute(blocks, prob.get()) && cov.GetCovarianceBlock(z.data(), z.data(), cz.data());
  a.covariance = json::array();
  a.correlation = json::array();
  a.sigma = json::object();
  a.undetermined = json::array();
  for (int i = 0; i < n; ++i) {
    const double ri = pb.params[i].hi - pb.params[i].lo;
    json row = json::array(), crow = json::array();
    for (int j = 0; j < n; ++j) {
      const double rj = pb.params[j].hi - pb.params[j].lo;
      row.push_back(cz[i * n + j] * ri * rj);
      const double d = std::sqrt(cz[i * n + i] * cz[j * n + j]);
      crow.push_back(d > 0 ? cz[i * n + j] / d : 0.0);
    }
    a.covariance.push_back(row);
    a.correlation.push_back(crow);
    const double sz = std::sqrt(std::max(0.0, cz[i * n + i]));
    a.sigma[pb.params[i].name] = sz * ri;
    // Undetermined: in the Jacobian's null space, or a standard deviation over half its bounds.
    if (null_weight[i] > 0.1 || sz > 0.25)
      a.undetermined.push_back({{"param", pb.params[i].name},
                                {"null_space_weight", null_weight[i]},
                                {"sigma_over_range", sz},
                                {"why", null_weight[i] > 0.1 ? (pb.params[i].prior ? "in the null space of the targets' "
                                                                                     "Jacobian: its prior sets it"
                                                                                   : "in the null space of the targets' "
                                                                                     "Jacobian (no target moves it, or "
                                                                                     "only together with others): its "
                                                                                     "default's weak pull sets it")
                                                             : "standard deviation over a quarter of its bounds"}});
  }
  return a;
}

// ---------------------------------------------------------------------------------------------

std::vector<Param> load_params(const json& pj, const json& tj) {
  std::vector<Param> out;
  const json& priors = tj.value("priors", json::object());
  for (const auto& p : pj.at("params")) {
    Param x;
    x.name = p.at("name").get<std::string>();
    x.lo = p.at("lo").get<double>();
    x.hi = p.at("hi").get<double>();
    x.integer = p.value("int", false);
    x.ns = p.value("unit", "") == "ns";
    x.why = p.value("why", "");
    if (!(x.lo < x.hi)) throw UsageError("params.json: " + x.name + ": needs lo < hi");
    if (priors.contains(x.name)) {
      x.prior = priors[x.name].at("value").get<double>();
      x.prior_sigma = priors[x.name].at("sigma").get<double>();
      x.prior_source = priors[x.name].value("source", "");
    }
    out.push_back(x);
  }
  return out;
}

std::vector<Target> load_targets(const json& tj) {
  std::vector<Target> out;
  for (const auto& t : tj.at("targets")) {
    if (t.value("use", "fit") != "fit") continue;
    Target x;
    x.id = t.at("id").get<std::string>();
    x.kind = t.value("kind", "value");
    if (x.kind == "range") {
      x.lo = t.at("lo").get<double>();
      x.hi = t.at("hi").get<double>();
      x.value = 0.5 * (x.lo + x.hi);
    } else {
      x.value = t.at("value").get<double>();
    }
    x.sigma = t.value("sigma", 0.05);
    x.unit = t.value("unit", "");
    x.what = t.value("what", "");
    x.source = t.value("source", "");
    x.note = t.value("note", "");
    out.push_back(x);
  }
  return out;
}

json point_json(const Point& p) {
  json j = json::object();
  for (const auto& [k, v] : p) j[k] = v;
  return j;
}

int calibrate_main() {
  const Options& opt = options();
  const auto t_start = std::chrono::steady_clock::now();
  const json tj = read_json(opt.targets), pj = read_json(opt.params);
  std::vector<Param> all_params = load_params(pj, tj);
  std::vector<Target> all_targets = load_targets(tj);
  auto experiments = make_experiments(opt.quick);
  for (const auto& e : experiments)
    if (e->spec.assets && opt.assets.empty())
      throw UsageError("the Mobile-PBR targets need the Table II meshes: pass --assets DIR (the repository's scenes/data/models is used when no --assets is given)");
  // The targets the experiments predict, the parameters they are sensitive to.
  std::set<std::string> predicted, sensitive;
  for (const auto& e : experiments) {
    for (const auto& s : e->sensitive()) sensitive.insert(s);
  }
  fs::path out = opt.out_dir;
  fs::create_directories(out);
  Runner runner(out / "runs", all_params);

  // Declared defaults of every fitted parameter: from the base runs (uncalibrated).
  Problem pb;
  for (const auto& p : all_params)
    if (sensitive.count(p.name)) pb.params.push_back(p);

  // Self-check: the targets are the model's own outputs at known parameters.
  Point truth;
  if (opt.self_check) {
    truth = {{"g5.cpi", 3.0}, {"cell.spu.cost.dual_issue", 1.6}, {"cell.xdr.access_latency", 55.0}};
    std::vector<Param> keep;
    for (const auto& p : pb.params)
      if (truth.count(p.name)) keep.push_back(p);
    pb.params = keep;
    pb.use_priors = false;
  }

  // 1. Base runs at the declared defaults (read back from the runs' params).
  auto run_base = [&](const Point& p, const char* what) {
    std::vector<std::pair<RunSpec, Point>> jobs;
    std::vector<Experiment*> which;
    for (auto& e : experiments)
      if (!e->spec.scene.empty()) {
        jobs.push_back({e->spec, p});
        which.push_back(e.get());
      }
    std::cerr << fmt::format("rtlm calibrate: {} full runs ({})\n", jobs.size(), what);
    auto res = runner.run(jobs);
    runner.next_batch(jobs.size());
    std::map<std::string, RunOut> by;
    for (std::size_t i = 0; i < which.size(); ++i) by[which[i]->id] = res[i];
    return by;
  };
  Point p0;
  std::map<std::string, double> m0;  // full runs at the declared defaults
  {
    auto base = run_base({}, "declared defaults");
    for (auto& prm : pb.params) {
      for (auto& [id, r] : base)
        if (r.report.at("params").contains(prm.name)) {
          prm.def = param_number(r.report, prm.name);
          break;
        }
      p0[prm.name] = prm.def;
    }
    for (auto& e : experiments) {
      RunOut none;
      auto extra = e->extra_runs(p0, pb.params);
      std::vector<RunOut> er;
      if (!extra.empty()) {
        std::cerr << fmt::format("rtlm calibrate: {} finite-difference runs for {}\n", extra.size(), e->id);
        er = runner.run(extra);
        runner.next_batch(extra.size());
      }
      e->build(p0, e->spec.scene.empty() ? none : base.at(e->id), er, false);
      if (e->spec.scene.empty()) e->predict(p0, m0);
      else e->measure(base.at(e->id), m0);
    }
  }
  auto phase = [t_start](const char* what) {
    std::cerr << fmt::format("rtlm calibrate: {:.1f} s: {}\n",
                             std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count(), what);
  };
  phase("surrogates built");
  for (const auto& e : experiments) pb.experiments.push_back(e.get());
  {
    const auto m = pb.predict(p0);
    for (const auto& [k, v] : m) predicted.insert(k);
  }
  // Only targets some experiment predicts.
  for (const auto& t : all_targets)
    if (predicted.count(t.id)) pb.targets.push_back(t);
  if (opt.self_check) {
    auto truth_runs = run_base(truth, "self-check: the known parameters");
    std::map<std::string, double> tv;
    for (const auto& e : experiments) {
      if (e->spec.scene.empty()) {
        e->predict(truth, tv);
        continue;
      }
      e->measure(truth_runs.at(e->id), tv);
    }
    for (auto& t : pb.targets) {
      t.kind = "value";
      t.value = tv.at(t.id);
      t.sigma = 0.01;
    }
  }
  const std::size_t nt = pb.targets.size();
  std::vector<bool> all(nt, true);

  auto full_check = [&](const Point& p, const char* what) {
    auto runs = run_base(p, what);
    std::map<std::string, double> m;
    for (const auto& e : experiments) {
      if (e->spec.scene.empty()) e->predict(p, m);
      else e->measure(runs.at(e->id), m);
    }
    return std::make_pair(m, runs);
  };
  auto round_point = [&](const std::vector<double>& z) {
    Point p = pb.point(z.data());
    for (const auto& prm : pb.params) p[prm.name] = prm.round(p[prm.name]);
    return p;
  };

  // 2. Fit on the surrogate from the defaults, re-check, rebase the surrogates, fit again.
  FitResult f1 = fit(pb, pb.z_of(p0), all);
  Point p1 = round_point(f1.z);
  auto [m1, runs1] = full_check(p1, "re-check of the first fit");
  std::map<std::string, double> s1 = pb.predict(p1);
  for (auto& e : experiments)
    if (!e->spec.scene.empty()) e->build(p1, runs1.at(e->id), {}, true);
  pb.clear_cache();

  phase("first fit re-checked, surrogates rebased");
  // 3. The final fit, from many starts.
  std::mt19937_64 rng(opt.seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<FitResult> starts;
  starts.push_back(fit(pb, pb.z_of(p1), all));
  starts.push_back(fit(pb, pb.z_of(p0), all));
  for (int s = 0; s < opt.starts; ++s) {
    std::vector<double> z(pb.params.size());
    for (auto& v : z) v = U(rng);
    starts.push_back(fit(pb, z, all));
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < starts.size(); ++i)
    if (starts[i].cost < starts[best].cost) best = i;
  const FitResult& fb = starts[best];
  Point p2 = round_point(fb.z);
  phase("final fit from many starts");
  const Analysis an = analyse(pb, fb.z, all);
  auto [m2, runs2] = full_check(p2, "re-check at the fitted point");
  const auto s2 = pb.predict(p2);

  phase("fitted point re-checked");
  // 4. Leave-one-out and each target alone.
  json loo = json::array();
  for (std::size_t t = 0; t < nt; ++t) {
    std::vector<bool> act = all;
    act[t] = false;
    FitResult fl = fit(pb, fb.z, act);
    for (int s = 0; s < (opt.quick ? 1 : 3); ++s) {
      std::vector<double> z(pb.params.size());
      for (auto& v : z) v = U(rng);
      FitResult g = fit(pb, z, act);
      if (g.cost < fl.cost) fl = g;
    }
    const auto pred = pb.predict(pb.point(fl.z.data()));
    std::vector<bool> only(nt, false);
    only[t] = true;
    FitResult alone = fit(pb, fb.z, only);
    const auto pa = pb.predict(pb.point(alone.z.data()));
    const Target& tg = pb.targets[t];
    loo.push_back({{"target", tg.id},
                   {"predicted_without_it", pred.at(tg.id)},
                   {"rel_error_without_it", tg.rel_error(pred.at(tg.id))},
                   {"in_fit_surrogate", s2.at(tg.id)},
                   {"rel_error_in_fit", tg.rel_error(s2.at(tg.id))},
                   {"alone_model", pa.at(tg.id)},
                   {"alone_rel_error", tg.rel_error(pa.at(tg.id))}});
  }

  phase("leave-one-out");
  // 5. Report.
  json rep;
  rep["mode"] = opt.self_check ? "self-check" : (opt.quick ? "quick" : "full");
  rep["targets_file"] = opt.targets;
  rep["params_file"] = opt.params;
  json tjs = json::array();
  double worst = 0;
  for (const auto& t : pb.targets) {
    const double e0 = 0;
    (void)e0;
    tjs.push_back({{"id", t.id},
                   {"kind", t.kind},
                   {"published", t.published()},
                   {"value", t.value},
                   {"sigma", t.sigma},
                   {"unit", t.unit},
                   {"what", t.what},
                   {"source", t.source},
                   {"note", t.note},
                   {"uncalibrated_full", m0.at(t.id)},
                   {"uncalibrated_rel_error", t.rel_error(m0.at(t.id))},
                   {"first_fit_full", m1.at(t.id)},
                   {"first_fit_surrogate", s1.at(t.id)},
                   {"model_full", m2.at(t.id)},
                   {"model_surrogate", s2.at(t.id)},
                   {"rel_error", t.rel_error(m2.at(t.id))}});
    worst = std::max(worst, std::abs(t.rel_error(m2.at(t.id))) / t.sigma);
  }
  rep["targets"] = tjs;
  rep["omitted_targets"] = tj.value("omitted", json::array());
  // Uncalibrated full values (the base runs at the defaults are in runs/; re-read via measure).
  json pjs = json::array();
  for (std::size_t i = 0; i < pb.params.size(); ++i) {
    const Param& prm = pb.params[i];
    const double z = fb.z[i];
    pjs.push_back({{"name", prm.name},
                   {"default", prm.def},
                   {"lo", prm.lo},
                   {"hi", prm.hi},
                   {"integer", prm.integer},
                   {"unit", prm.ns ? "ns" : ""},
                   {"prior", prm.prior ? json(*prm.prior) : json(nullptr)},
                   {"prior_sigma", prm.prior_sigma ? json(*prm.prior_sigma) : json(nullptr)},
                   {"prior_source", prm.prior_source},
                   {"why", prm.why},
                   {"fitted_continuous", prm.lo + z * (prm.hi - prm.lo)},
                   {"fitted", p2.at(prm.name)},
                   {"sigma", an.sigma.at(prm.name)},
                   {"at_bound", z < 1e-3 ? "lower" : (z > 1 - 1e-3 ? "upper" : "")}});
  }
  rep["params"] = pjs;
  rep["covariance"] = an.covariance;
  rep["correlation"] = an.correlation;
  rep["covariance_ok"] = an.covariance_ok;
  rep["singular_values"] = an.singular_values;
  rep["undetermined"] = an.undetermined;
  rep["loo"] = loo;
  json sj = json::array();
  for (const auto& s : starts) {
    Point p = pb.point(s.z.data());
    sj.push_back({{"cost", s.cost}, {"converged", s.converged}, {"iterations", s.iterations}, {"x", point_json(p)}});
  }
  rep["starts"] = sj;
  rep["best_start"] = best;
  rep["first_fit"] = {{"cost", f1.cost}, {"x", point_json(p1)}};
  rep["final_cost"] = fb.cost;
  if (auto* tre = dynamic_cast<const TreExperiment*>(experiments[0].get()); tre && m2.count("tre.rate_2.4GHz"))
    rep["tre_clock_scaling"] = {{"published", 50.0 / 36.0},
                                {"clock_ratio", 3.2 / 2.4},
                                {"model_full", m2.at("tre.rate_3.2GHz") / m2.at("tre.rate_2.4GHz")}};
  rep["runs"] = runner.runs() + runner.reused();
  rep["runs_reused"] = runner.reused();
  rep["run_host_s_sum"] = runner.host_s();
  rep["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  int rc = 0;
  if (opt.self_check) {
    json sc = json::array();
    for (const auto& prm : pb.params) {
      const double got = p2.at(prm.name), want = truth.at(prm.name);
      // 2 %, or one 400 MHz XDR clock for a memory latency: run times are quantised to it, so
      // any value within a clock gives the same targets.
      const double tol = prm.ns ? 2.5 : 0.02 * std::abs(want);
      const bool ok = std::abs(got - want) <= tol;
      if (!ok) rc = kFail;
      sc.push_back({{"param", prm.name}, {"truth", want}, {"recovered", got}, {"ok", ok}});
    }
    for (const auto& t : pb.targets)
      if (std::abs(t.rel_error(m2.at(t.id))) > 0.01) rc = kFail;
    rep["self_check"] = {{"params", sc}, {"pass", rc == 0}};
  }
  std::ofstream(out / "calibration.json") << rep.dump(2) << "\n";

  // The fitted file: each parameter under every platform that declares it.
  json fitted;
  fitted["about"] = "Fitted parameters (rtlm calibrate, docs/calibration.md): the layer above the models' declared "
                    "defaults and below scene, --config and --set. Regenerate with scripts/calibrate.";
  fitted["generated"] = {{"mode", rep["mode"]}, {"targets", pb.targets.size()}, {"final_cost", fb.cost}};
  fitted["platforms"] = json::object();
  for (const auto& prm : pb.params) {
    json v = prm.integer ? json(static_cast<long long>(p2.at(prm.name))) : json(p2.at(prm.name));
    if (prm.ns) v = prm.set_value(p2.at(prm.name));
    for (const auto& pl : platforms_of(prm.name)) fitted["platforms"][pl][prm.name] = v;
  }
  std::ofstream(out / "fitted.json") << fitted.dump(2) << "\n";
  if (!opt.write_fitted.empty()) {
    std::ofstream f(opt.write_fitted);
    f << fitted.dump(2) << "\n";
    if (!f) throw std::runtime_error("cannot write " + opt.write_fitted);
  }
  std::cerr << fmt::format(
      "rtlm calibrate: {} targets, {} parameters, {} full runs in {:.0f} s; worst full-run residual {:.2f} sigma; "
      "{}/calibration.json{}\n",
      nt, pb.params.size(), runner.runs(), rep["wall_s"].get<double>(), worst, out.string(),
      opt.self_check ? (rc == 0 ? "; self-check PASS" : "; self-check FAIL") : "");
  return rc;
}

}  // namespace

CLI::App* add_subcommand(CLI::App& app) {
  Options& o = options();
  auto* c = app.add_subcommand("calibrate",
                               "fit the cost tables to the published targets (Ceres on run-built surrogates, "
                               "re-checked by full runs); writes DIR/calibration.json and DIR/fitted.json");
  c->add_option("--out,-o", o.out_dir, "output directory (default build/calibration)");
  c->add_option("--write-fitted", o.write_fitted, "also write the fitted parameter file here "
                                                  "(scripts/calibrate: verification/calibration/fitted.json)");
  c->add_option("--targets", o.targets, "targets file")->check(CLI::ExistingFile);
  c->add_option("--params", o.params, "fitted parameters and bounds")->check(CLI::ExistingFile);
  c->add_option("--assets", o.assets, "folder holding the Table II meshes (repeatable)")->check(CLI::ExistingDirectory);
  c->add_flag("--quick", o.quick, "TRE on tre-default and the Cell DMA targets only (seconds; for tests)");
  c->add_flag("--self-check", o.self_check,
              "targets made by full runs at known parameters must be recovered (exit 1 otherwise); implies --quick");
  c->add_flag("--reuse", o.reuse, "reuse finished runs in DIR/runs whose scene, level, frames and parameters match "
                                  "(only while the models are unchanged)");
  c->add_option("--jobs,-j", o.jobs, "full runs at a time")->check(CLI::Range(1, 64));
  c->add_option("--starts", o.starts, "random starts of the final fit")->check(CLI::Range(0, 10000));
  c->add_option("--seed", o.seed, "seed of the random starts");
  return c;
}

int run_subcommand() {
  Options& o = options();
  if (o.self_check) o.quick = true;
  if (o.assets.empty() && !o.quick) {
    const fs::path d = rtlm::scenes::mpbr::builtin_models_dir();
    if (fs::is_directory(d)) o.assets.push_back(fs::canonical(d).string());
  }
  try {
    return calibrate_main();
  } catch (const UsageError& e) {
    std::cerr << "rtlm calibrate: " << e.what() << "\n";
    return kUsage;
  } catch (const std::exception& e) {
    std::cerr << "rtlm calibrate: " << e.what() << "\n";
    return kFail;
  }
}

}  // namespace rtlm::calibration
