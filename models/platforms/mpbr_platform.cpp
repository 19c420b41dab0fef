#include "models/platforms/mpbr_platform.hpp"

#include <fmt/format.h>

#include <memory>
#include <string>
#include <vector>

#include "models/mpbr/array_sim.hpp"
#include "models/mpbr/facts.hpp"
#include "models/mpbr/power.hpp"
#include "models/mpbr/workload.hpp"

namespace rtlm {

namespace {

using namespace rtlm::mpbr;

// What one frame measured.
struct FrameRecord {
  ArrayResult r;
  double energy_j = 0;
  double power_mw = 0;
};

class MpbrPlatform final : public Platform {
 public:
  MpbrPlatform(ModelContext& ctx, const PlatformInfo& info, const std::string& fidelity)
      : ctx_(ctx) {
    auto& reg = ctx.params;
    cfg_ = declare_array_params(reg);
    // The platform's fidelity is the RTTC's level; `auto` takes mpbr.rttc.fidelity (default
    // at, the event-skipping level, exact against cycle).
    const Fidelity from_param = cfg_.rttc == "cycle" ? Fidelity::Cycle : Fidelity::At;
    fid_ = require_level(info, fidelity, from_param);
    const tlm::ParamInfo* rp = reg.find("mpbr.rttc.fidelity");
    if (fidelity != "auto" && rp != nullptr && !rp->is_default() && fid_ != from_param)
      throw tlm::ConfigError(fmt::format(
          "--fidelity {} contradicts mpbr.rttc.fidelity = {} (set one of them)", fidelity, cfg_.rttc));
    cfg_.rttc = to_string(fid_);

    power_params_ = PowerParams::declare(reg, "mpbr", static_cast<int>(cfg_.rows),
                                         static_cast<int>(cfg_.cols), static_cast<int>(cfg_.banks));
    power_ = std::make_unique<PowerModel>(power_params_);
    supply_v_ = reg.get_double("mpbr.supply_v", facts::kVddNominal, facts::kVddMin, facts::kVddMax, "V",
                               "supply voltage; the RT clock follows it (Mobile-PBR JSSC 2025 Sec. V-A, "
                               "Fig. 16: 0.6-0.9 V, 148 MHz RT at 0.9 V)");
    // mpbr.clock.rt is the clock at the nominal 0.9 V; at a lower supply the array runs at the
    // V-f law's f_max (models/mpbr/power.hpp), rounded down to a whole hertz.
    cfg_.clock_hz = static_cast<std::uint64_t>(power_->max_hz(Mode::Rt, supply_v_));
    scan_ = ScanIo::declare(reg, "mpbr");
    scan_bytes_ = static_cast<std::uint64_t>(
        reg.get_int("mpbr.io.bytes_per_frame", facts::kTotalSramBytes, 0, std::int64_t{1} << 32, "bytes",
                    "bytes loaded/read through the scan I/O per frame; default all 296 kB of on-chip SRAM "
                    "once (Mobile-PBR JSSC 2025 Sec. V-A); reported apart from the frame time (Sec. V-C)"));

    // The synthetic workload (models/mpbr/workload.hpp). Nothing here is published: the paper
    // gives no distribution of ray-task lengths or memory-request rates.
    const std::string w = "mpbr.workload.";
    spec_.shape = parse_task_shape(reg.get_enum(w + "shape", "uniform", {"uniform", "heavy", "bimodal"},
                                                "task-length distribution (assumed; swept in bench_mpbr)"));
    spec_.tasks = static_cast<std::uint32_t>(reg.get_int(
        w + "tasks", 4800, 0, 100'000'000, "tasks", "ray tasks per frame (assumed: 100 per PE of the 8x6 array)"));
    spec_.min_cycles = static_cast<std::uint32_t>(reg.get_int(
        w + "min_cycles", 100, 1, 100'000'000, "cycles",
        "shortest task (uniform/heavy) or the short mode (bimodal); assumed"));
    spec_.max_cycles = static_cast<std::uint32_t>(reg.get_int(
        w + "max_cycles", 500, 1, 100'000'000, "cycles",
        "longest task (uniform/heavy cap) or the long mode (bimodal); assumed"));
    if (spec_.max_cycles < spec_.min_cycles)
      throw tlm::ConfigError(fmt::format("mpbr.workload.max_cycles = {} is below mpbr.workload.min_cycles = {}",
                                         spec_.max_cycles, spec_.min_cycles));
    spec_.alpha = reg.get_double(w + "alpha", 1.2, 0.1, 10.0, "", "Pareto shape of the heavy-tailed lengths (assumed)");
    spec_.long_fraction = reg.get_double(w + "long_fraction", 0.05, 0.0, 1.0, "",
                                         "bimodal: probability of a long task (assumed)");
    spec_.jitter = reg.get_double(w + "jitter", 0.1, 0.0, 0.99, "", "bimodal: relative jitter of each mode (assumed)");
    spec_.mem_per_kcycle = reg.get_double(w + "mem_per_kcycle", 10.0, 0.0, 1000.0, "requests/kcycle",
                                          "memory requests per 1000 compute cycles (assumed)");
    spec_.write_fraction =
        reg.get_double(w + "write_fraction", 0.5, 0.0, 1.0, "", "share of requests that are writes (assumed)");
    spec_.aligned_requests = reg.get_bool(w + "aligned", false,
                                          "requests at fixed fractions of each task (PEs that start together "
                                          "request together) instead of random points");
    spec_.words_per_bank = static_cast<std::uint32_t>(
        reg.get_int(w + "words_per_bank", 1024, 1, 1 << 24, "words", "address range per bank (assumed)"));
    spec_.bbox_share = reg.get_double(w + "bbox_share", 0.25, 0.0, 1.0, "",
                                      "share of a task's compute in BBOX evaluation (assumed; the paper "
                                      "gives no split)");
    spec_.triangle_share = reg.get_double(w + "triangle_share", 0.5, 0.0, 1.0, "",
                                          "share in triangle evaluation, the rest is shading (assumed)");
    if (spec_.bbox_share + spec_.triangle_share > 1.0 + 1e-12)
      throw tlm::ConfigError(fmt::format("mpbr.workload.bbox_share + triangle_share = {} exceeds 1",
                                         spec_.bbox_share + spec_.triangle_share));
    seed_ = static_cast<std::uint64_t>(reg.get_int(w + "seed", 1, 0, std::int64_t{1} << 62, "",
                                                   "workload seed; frame f uses seed + f"));
    spec_.banks = cfg_.banks;
    array_ = std::make_unique<ArraySim>(ctx, cfg_);
  }

  Fidelity fidelity() const override { return fid_; }

  tlm::Co<void> frame(int index) override {
    WorkloadSpec s = spec_;
    s.seed = seed_ + static_cast<std::uint64_t>(index);
    workload_ = make_workload(s);  // outlives the run: a member
    co_await array_->run(workload_);
    FrameRecord f;
    f.r = array_->result();
    const Activity a = activity(f.r);
    const double hz = static_cast<double>(cfg_.clock_hz);
    f.energy_j = power_->energy_j(a, Mode::Rt, supply_v_, hz);
    f.power_mw = a.cycles == 0 ? 0.0 : power_->power_mw(a, Mode::Rt, supply_v_, hz);
    frames_.push_back(std::move(f));
  }

  nlohmann::json summary() const override {
    nlohmann::json j;
    j["array"] = {{"rows", cfg_.rows},
                  {"cols", cfg_.cols},
                  {"pes", cfg_.pes()},
                  {"banks", cfg_.banks},
                  {"fifo_depth", cfg_.fifo_depth == 0 ? cfg_.pes() : cfg_.fifo_depth},
                  {"rttc", cfg_.rttc},
                  {"grts", cfg_.sched.grts},
                  {"gmac", cfg_.sched.gmac}};
    j["workload"] = {{"shape", to_string(spec_.shape)},
                     {"tasks_per_frame", spec_.tasks},
                     {"min_cycles", spec_.min_cycles},
                     {"max_cycles", spec_.max_cycles},
                     {"mem_per_kcycle", spec_.mem_per_kcycle},
                     {"seed", seed_}};
    j["clock_hz"] = cfg_.clock_hz;
    j["supply_v"] = supply_v_;
    nlohmann::json per = nlohmann::json::array();
    std::uint64_t cycles = 0, conflicts_r = 0, conflicts_w = 0, drops = 0, captures = 0, fifo_max = 0,
                  requests = 0, mem_cycles = 0, visited = 0, compute = 0;
    double util = 0, energy = 0;
    const double hz = static_cast<double>(cfg_.clock_hz);
    for (const FrameRecord& f : frames_) {
      const ArrayResult& r = f.r;
      per.push_back({{"cycles", r.total_cycles},
                     {"time_s", static_cast<double>(r.total_cycles) / hz},
                     {"pe_utilisation", r.utilisation()},
                     {"bank_conflicts", r.read_conflicts + r.write_conflicts},
                     {"fifo_max", r.fifo_max},
                     {"fifo_full_drops", r.rttc_full_drops},
                     {"energy_j", f.energy_j},
                     {"power_mw", f.power_mw}});
      cycles += r.total_cycles;
      conflicts_r += r.read_conflicts;
      conflicts_w += r.write_conflicts;
      drops += r.rttc_full_drops;
      captures += r.rttc_captures;
      fifo_max = std::max<std::uint64_t>(fifo_max, r.fifo_max);
      requests += r.mem_requests;
      mem_cycles += r.mem_access_cycles;
      visited += r.visited_cycles;
      compute += r.compute_cycles;
      util += r.utilisation();
      energy += f.energy_j;
    }
    const auto n = static_cast<double>(frames_.size());
    j["frames"] = per;
    if (frames_.empty()) return j;
    const double frame_cycles = static_cast<double>(cycles) / n;
    const double frame_s = frame_cycles / hz;
    j["frame_cycles"] = frame_cycles;
    j["frame_time_s"] = frame_s;
    j["fps"] = frame_s > 0 ? nlohmann::json(1.0 / frame_s) : nlohmann::json(nullptr);
    j["pe_utilisation"] = util / n;
    j["compute_cycles_per_frame"] = static_cast<double>(compute) / n;
    j["bank_conflicts"] = {{"read", conflicts_r}, {"write", conflicts_w}, {"total", conflicts_r + conflicts_w}};
    j["memory"] = {{"requests", requests},
                   {"access_cycles", mem_cycles},
                   {"mean_access_cycles",
                    requests ? static_cast<double>(mem_cycles) / static_cast<double>(requests) : 0.0}};
    j["fifo"] = {{"depth", cfg_.fifo_depth == 0 ? cfg_.pes() : cfg_.fifo_depth},
                 {"max_occupancy", fifo_max},
                 {"captures", captures},
                 {"full_drops", drops}};
    j["rttc_visited_cycles"] = visited;
    j["energy_per_frame_j"] = energy / n;
    j["frames_per_joule"] = energy > 0 ? nlohmann::json(n / energy) : nlohmann::json(nullptr);
    j["power_mw"] = frame_s > 0 ? energy / n / frame_s * 1e3 : 0.0;
    j["power_note"] = "RT mode; activity: PCU and OBJMEM per compute cycle, one PAMEM access per request, "
                      "RTTC/scheduler and per-PE clock tree every cycle (models/mpbr/power.hpp)";
    const double scan_s = scan_.transfer_time(scan_bytes_).to_seconds();
    j["scan_io"] = {{"bytes_per_frame", scan_bytes_},
                    {"time_per_frame_s", scan_s},
                    {"fps_including_scan_io", frame_s + scan_s > 0 ? 1.0 / (frame_s + scan_s) : 0.0},
                    {"note", "not in the frame time (the paper's frame rates exclude reloading, Sec. V-C)"}};
    return j;
  }

 private:
  // A frame's activity for the power model.
  Activity activity(const ArrayResult& r) const {
    Activity a;
    a.cycles = r.total_cycles;
    a[Unit::Pcu] = r.compute_cycles;
    a[Unit::Objmem] = r.compute_cycles;  // operands from OBJMEM each busy cycle (as full_load)
    a[Unit::Pamem] = r.mem_requests;     // one bank access per request
    a[Unit::Sched] = r.total_cycles;     // the RTTC turns every cycle
    a[Unit::Clock] = static_cast<std::uint64_t>(cfg_.pes()) * r.total_cycles;
    return a;
  }

  ModelContext& ctx_;
  Fidelity fid_ = Fidelity::At;
  ArrayConfig cfg_;
  PowerParams power_params_;
  std::unique_ptr<PowerModel> power_;
  double supply_v_ = facts::kVddNominal;
  ScanIo scan_;
  std::uint64_t scan_bytes_ = 0;
  WorkloadSpec spec_;
  std::uint64_t seed_ = 1;
  Workload workload_;
  std::unique_ptr<ArraySim> array_;
  std::vector<FrameRecord> frames_;
};

}  // namespace

PlatformInfo mpbr_platform_info() {
  PlatformInfo info;
  info.name = "mpbr";
  info.description = "Mobile-PBR: 8x6 PE array, RTTC, GRTS/GMAC or baseline, power (synthetic ray tasks for now)";
  info.levels = {Fidelity::At, Fidelity::Cycle};
  info.build = [levels = info.levels](ModelContext& ctx, const std::string& fidelity) {
    const PlatformInfo self{"mpbr", "", levels, {}};
    return std::unique_ptr<Platform>(new MpbrPlatform(ctx, self, fidelity));
  };
  return info;
}

}  // namespace rtlm
