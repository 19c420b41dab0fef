#include "models/platforms/mpbr_platform.hpp"

#include <filesystem>

#include <fmt/format.h>

#include <algorithm>
#include <iostream>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <chrono>
#include <cmath>
#include <limits>

#include "firmware/mpbr/bbox_partition.hpp"
#include "firmware/mpbr/ir_net.hpp"
#include "firmware/mpbr/pe_cycles.hpp"
#include "firmware/mpbr/rt_kernel.hpp"
#include "models/mpbr/array_sim.hpp"
#include "models/mpbr/facts.hpp"
#include "models/mpbr/lt_schedule.hpp"
#include "models/mpbr/objmem.hpp"
#include "models/mpbr/power.hpp"
#include "models/mpbr/systolic.hpp"
#include "models/mpbr/workload.hpp"
#include "scenes/image_io.hpp"
#include "scenes/mpbr/background.hpp"
#include "scenes/mpbr/background_processing.hpp"
#include "scenes/mpbr/mesh.hpp"
#include "scenes/mpbr/placement.hpp"
#include "scenes/mpbr/procedural.hpp"
#include "verification/golden/embree_device.hpp"
#include "verification/golden/mpbr_background_mesh.hpp"
#include "verification/golden/mpbr_embree.hpp"
#include "tlm/input_file.hpp"

namespace rtlm {

namespace {

using namespace rtlm::mpbr;

// What one frame measured.
struct FrameRecord {
  ArrayResult r;
  double energy_j = 0;  // ir-rt: IR + RT
  double power_mw = 0;
  double rt_energy_j = 0;
  std::optional<PeCycles> pe;  // ray-traced scenes: where the frame's PE-cycles went
};

class MpbrPlatform final : public Platform {
 public:
  MpbrPlatform(ModelContext& ctx, const PlatformInfo& info, const FidelityRequest& request)
      : ctx_(ctx) {
    auto& reg = ctx.params;
    cfg_ = declare_array_params(reg);
    // The platform's fidelity: at and cycle are the RTTC's levels (`auto` takes
    // mpbr.rttc.fidelity, default at, exact against cycle); lt and functional schedule the same
    // tasks without the RTTC (models/mpbr/lt_schedule.hpp).
    const std::string& fidelity = request.level;
    const Fidelity from_param = cfg_.rttc == "cycle" ? Fidelity::Cycle : Fidelity::At;
    fid_ = require_level(info, fidelity, from_param);
    const tlm::ParamInfo* rp = reg.find("mpbr.rttc.fidelity");
    if (fidelity != "auto" && rp != nullptr && !rp->is_default() && fid_ != from_param)
      throw tlm::ConfigError(fmt::format(
          "--fidelity {} contradicts mpbr.rttc.fidelity = {} (set one of them)", fidelity, cfg_.rttc));
    if (fid_ == Fidelity::At || fid_ == Fidelity::Cycle) cfg_.rttc = to_string(fid_);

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
    source_ = reg.get_enum(w + "source", "synthetic", {"synthetic", "rt"},
                           "where the ray tasks come from: synthetic (the shapes above) or rt (the PE "
                           "ray-tracing kernel on the object and background below)");
    declare_rt(reg, ctx.assets);
    declare_ir(reg);
    if (request.tolerance) {
      // The class: where the tasks come from (and their shape) and the scheduler; the error of
      // the cheaper schedules depends on both (docs/speed-accuracy.md).
      const std::string sched = cfg_.sched.grts && cfg_.sched.gmac     ? "grts+gmac"
                                : !cfg_.sched.grts && !cfg_.sched.gmac ? "baseline"
                                : cfg_.sched.grts                      ? "grts"
                                                                       : "gmac";
      const std::string cls = source_ == "rt" ? "mpbr/rt/" + sched
                                              : fmt::format("mpbr/synthetic-{}/{}", to_string(spec_.shape), sched);
      auto_ = choose(FidelityBounds::builtin(), cls, *request.tolerance, {{"schedule", "cycle"}});
      if (rp != nullptr && !rp->is_default() && (auto_->level("schedule") == Fidelity::At ||
                                                 auto_->level("schedule") == Fidelity::Cycle)) {
        // mpbr.rttc.fidelity set by hand: at and cycle are exact against each other, keep it.
        auto_->components["schedule"] = {cfg_.rttc, 0.0, "mpbr.rttc.fidelity set: at and cycle are equal (tested)"};
      }
      fid_ = auto_->level("schedule");
      if (fid_ == Fidelity::At || fid_ == Fidelity::Cycle) cfg_.rttc = to_string(fid_);
      // Mobile-PBR's IR mode runs the same array as a systolic array: built only for ir-rt.
      if (mode_ == "ir-rt")
        note_component(*auto_, "ir_array", to_string(fid_),
                       "ir-rt: the systolic array steps at the schedule's level; lt's formula equals the stepped "
                       "count when no PAMEM bank conflicts stall it (tested; at adds 1 480 stall cycles, 0.04 %, on the trained network)");
      else
        note_component(*auto_, "ir_array", "none",
                       "RT-only scene: no inverse-rendering stage, so no systolic array (WMEM/OMEM) is built");
    }
    if (fid_ == Fidelity::At || fid_ == Fidelity::Cycle) array_ = std::make_unique<ArraySim>(ctx, cfg_);
  }

  void enable_verification() override {
    if (source_ != "rt")
      throw tlm::ConfigError("rtlm verify needs a ray-traced scene (mpbr.workload.source = rt: mpbr-default, "
                             "mpbr-spheres, mpbr-<mesh>); this one runs synthetic tasks");
    record_ = true;
  }

  void prepare(int frames, const std::filesystem::path& out_dir) override {
    (void)frames;
    (void)out_dir;
    estimate_memory();
    check_memory(ctx_.params, memory_);  // before the maps, the mesh and the network are built
    if (source_ == "rt") build_rt();
  }

  MemoryEstimate memory_estimate() const override { return memory_; }

  // The host memory from the parameters; the per-unit sizes are measured on the built-in scenes
  // (docs/reliability.md): nothing here depends on the frame count.
  void estimate_memory() {
    memory_ = MemoryEstimate{};
    memory_.add("process", kProcessBaseBytes);
    const auto per_frame_tasks = static_cast<std::uint64_t>(spec_.tasks);
    memory_.add("array_and_tasks", (4u << 20) + per_frame_tasks * 256u);
    if (source_ != "rt") return;
    const auto pixels = static_cast<std::uint64_t>(ppcd_.map_width) * static_cast<std::uint64_t>(ppcd_.map_height);
    // Four maps, the camera image, the processed copies (depth mesh, regions) and the frame.
    memory_.add("background_maps", pixels * kBackgroundBytesPerPixel);
    if (mode_ == "ir-rt") {
      std::error_code ec;
      const auto weights = std::filesystem::file_size(ir_weights_path(), ec);
      memory_.add("ir_network", pixels * kIrBytesPerPixel + (ec ? 0 : 2 * weights));
    }
    if (!scenes::mpbr::is_builtin_object(mesh_name_)) {
      std::error_code ec;
      const auto bytes = std::filesystem::file_size(asset("mpbr.object.mesh", mesh_name_), ec);
      memory_.add("mesh_and_partition", ec ? 0 : bytes * kMeshBytesPerFileByte);
    } else {
      memory_.add("mesh_and_partition", 8u << 20);
    }
  }
  static constexpr std::uint64_t kBackgroundBytesPerPixel = 160, kIrBytesPerPixel = 150, kMeshBytesPerFileByte = 6;

  // ---- the end-to-end IR-RT flow (mpbr.mode = ir-rt) ----
  void declare_ir(tlm::ParamRegistry& reg) {
    mode_ = reg.get_enum("mpbr.mode", "rt", {"rt", "ir-rt"},
                         "rt: the four background maps are given (RT-only mode, Mobile-PBR JSSC 2025 Sec. V-C); "
                         "ir-rt: the array first infers them from the camera image in IR mode, then ray-traces "
                         "(the end-to-end IR-RT flow, Fig. 11; docs/mpbr-ir-rt.md)");
    sys_ = SystolicParams::declare(reg, "mpbr.ir");
    ir_weights_ = reg.get_string("mpbr.ir.weights", "",
                                 "ir-rt: IR network weight file (docs/mpbr-ir-net.md), found under --assets DIR; "
                                 "empty: the network trained in this repository (firmware/mpbr/ir_weights/)");
    ir_maps_ = reg.get_enum("mpbr.ir.maps", "int8", {"int8", "fp32", "exact"},
                            "ir-rt: the maps RT uses: the array's INT8 inference, the FP32 reference inference, "
                            "or the exact synthetic maps (the IR time is charged in every case)");
    ir_compare_ = reg.get_bool("mpbr.ir.compare_render", false,
                               "ir-rt: also ray-trace with the FP32 reference's maps and report the SSIM of the "
                               "INT8 render against it (the paper: no SSIM loss); doubles the setup time");
    if (mode_ == "ir-rt" && source_ != "rt")
      throw tlm::ConfigError("mpbr.mode = ir-rt needs mpbr.workload.source = rt (a ray-traced scene such as "
                             "mpbr-default); synthetic tasks have no camera image");
    sys_.power = power_params_;
    sys_.io = scan_;
    sys_.supply_v = supply_v_;
    try {
      sys_.validate();
    } catch (const std::invalid_argument& e) {
      throw tlm::ConfigError(std::string("mpbr.ir: ") + e.what());
    }
  }

  std::filesystem::path ir_weights_path() const {
    if (ir_weights_.empty()) return RTLM_IR_NET_DEFAULT;
    return asset("mpbr.ir.weights", ir_weights_);
  }

  // Runs IR on the camera image: the INT8 network on the systolic array model (bit-exact to
  // the reference ops), the FP32 reference beside it, and the maps' errors against each other
  // and against the exact maps. Returns the maps RT is to use (mpbr.ir.maps).
  scenes::mpbr::BackgroundMaps run_ir(const scenes::Image& camera_image, const scenes::mpbr::BackgroundMaps& exact) {
    namespace sm = scenes::mpbr;
    const std::filesystem::path wp = ir_weights_path();  // ConfigError naming the key if missing
    irnet_ = tlm::load_for_key("mpbr.ir.weights", wp.string(), [&] { return ir::load_ir_net(wp); });
    const ir::QTensor input = ir::quantise_input(camera_image, irnet_.net.input_scale);
    ir_run_ = run_network(irnet_.net, input, sys_, fid_);
    sm::BackgroundMaps int8 = ir::decode_maps(irnet_, ir::dequantise(ir_run_.output), camera_);
    sm::BackgroundMaps fp32 = ir::infer_fp32(irnet_, camera_image, camera_);
    auto errs = [](const ir::MapErrors& e) {
      return nlohmann::json{{"lighting_pct", e.lighting},
                            {"albedo_pct", e.albedo},
                            {"normal_pct", e.normal},
                            {"depth_pct", e.depth},
                            {"albedo_rmse", e.albedo_rmse},
                            {"normal_angle_deg", e.normal_angle_deg},
                            {"depth_abs_rel", e.depth_abs_rel},
                            {"lighting_log_rmse", e.lighting_log_rmse}};
    };
    ir_accuracy_ = {{"metric", "relative log-encoded L2 error, percent (docs/mpbr-ir-net.md)"},
                    {"int8_vs_fp32", errs(ir::map_errors(int8, fp32))},
                    {"int8_vs_exact", errs(ir::map_errors(int8, exact))},
                    {"fp32_vs_exact", errs(ir::map_errors(fp32, exact))}};
    if (ir_compare_) fp32_maps_ = fp32;
    if (ir_maps_ == "fp32") return fp32;
    if (ir_maps_ == "exact") return exact;
    return int8;
  }

  Fidelity fidelity() const override { return fid_; }
  nlohmann::json fidelity_auto() const override {
    return auto_ ? auto_->to_json(FidelityBounds::builtin()) : nlohmann::json(nullptr);
  }

  tlm::Co<void> frame(int index) override {
    if (source_ == "synthetic") {
      WorkloadSpec s = spec_;
      s.seed = seed_ + static_cast<std::uint64_t>(index);
      workload_ = make_workload(s);  // outlives the run: a member
    }
    // The ray-traced scene runs the RT program on the array: each task is computed when a PE
    // takes it (firmware/mpbr/rt_kernel.hpp, RtProgram), against that PE's OBJMEM, which keeps
    // its segments from one frame to the next.
    std::unique_ptr<RtProgram> prog;
    if (source_ == "rt") prog = std::make_unique<RtProgram>(*kernel_, objmem_state_, record_);
    TaskSource* src = prog ? static_cast<TaskSource*>(prog.get()) : nullptr;
    std::unique_ptr<WorkloadSource> fixed;
    if (!src) src = (fixed = std::make_unique<WorkloadSource>(workload_)).get();
    FrameRecord f;
    if (mode_ == "ir-rt") {
      // IR mode first: the array infers the maps from this frame's camera image at the IR
      // clock; the scene is static, so every frame charges the same inference (run once at
      // setup). The IR -> RT reload of PAMEM is reported apart (Sec. V-C).
      const tlm::Clock ir_clk(static_cast<std::uint64_t>(std::floor(power_->max_hz(Mode::Ir, supply_v_))));
      co_await tlm::wait(ir_clk.cycles(ir_run_.cycles));
    }
    if (array_) {
      co_await array_->run(*src);
      f.r = array_->result();
    } else {
      f.r = fid_ == Fidelity::Lt ? lt_schedule(cfg_, *src) : functional_schedule(cfg_, *src);
      const tlm::Clock clk(cfg_.clock_hz);
      co_await tlm::wait(clk.cycles(f.r.total_cycles));
    }
    if (prog) {
      rt_frame_ = prog->finish();
      f.pe = pe_cycles(rt_frame_.stats, f.r, cfg_.sched);
    }
    const Activity a = activity(f.r);
    const double hz = static_cast<double>(cfg_.clock_hz);
    f.energy_j = power_->energy_j(a, Mode::Rt, supply_v_, hz);
    f.power_mw = a.cycles == 0 ? 0.0 : power_->power_mw(a, Mode::Rt, supply_v_, hz);
    f.rt_energy_j = f.energy_j;
    if (mode_ == "ir-rt") {
      const double t = static_cast<double>(f.r.total_cycles) / hz + ir_run_.seconds;
      f.energy_j += ir_run_.energy_j;
      f.power_mw = t > 0 ? f.energy_j / t * 1e3 : 0.0;
    }
    add_frame(f);
  }

  // Folds a finished frame into the totals the summary reports; its row of summary.frames is
  // kept for the first kListedFrames frames only, so nothing grows with --frames.
  void add_frame(const FrameRecord& f) {
    const ArrayResult& r = f.r;
    const double hz = static_cast<double>(cfg_.clock_hz);
    if (totals_.rows.size() < kListedFrames)
      totals_.rows.push_back({{"cycles", r.total_cycles},
                              {"time_s", static_cast<double>(r.total_cycles) / hz},
                              {"pe_utilisation", r.utilisation()},
                              {"bank_conflicts", r.read_conflicts + r.write_conflicts},
                              {"fifo_max", r.fifo_max},
                              {"fifo_full_drops", r.rttc_full_drops},
                              {"energy_j", f.energy_j},
                              {"power_mw", f.power_mw}});
    auto& t = totals_;
    ++t.frames;
    t.cycles += r.total_cycles;
    t.conflicts_r += r.read_conflicts;
    t.conflicts_w += r.write_conflicts;
    t.drops += r.rttc_full_drops;
    t.captures += r.rttc_captures;
    t.fifo_max = std::max<std::uint64_t>(t.fifo_max, r.fifo_max);
    t.requests += r.mem_requests;
    t.mem_cycles += r.mem_access_cycles;
    t.visited += r.visited_cycles;
    t.compute += r.compute_cycles;
    t.util += r.utilisation();
    t.energy += f.energy_j;
    t.rt_energy += f.rt_energy_j;
    if (f.pe) t.pe += *f.pe;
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
    if (source_ == "synthetic")
      j["workload"] = {{"source", "synthetic"},
                       {"shape", to_string(spec_.shape)},
                       {"tasks_per_frame", spec_.tasks},
                       {"min_cycles", spec_.min_cycles},
                       {"max_cycles", spec_.max_cycles},
                       {"mem_per_kcycle", spec_.mem_per_kcycle},
                       {"seed", seed_}};
    else
      j["workload"] = rt_summary();
    j["level"] = to_string(fid_);
    j["clock_hz"] = cfg_.clock_hz;
    j["supply_v"] = supply_v_;
    const FrameTotals& t = totals_;
    const std::uint64_t cycles = t.cycles, conflicts_r = t.conflicts_r, conflicts_w = t.conflicts_w, drops = t.drops,
                        captures = t.captures, fifo_max = t.fifo_max, requests = t.requests, mem_cycles = t.mem_cycles,
                        visited = t.visited, compute = t.compute;
    const double util = t.util, energy = t.energy;
    const double hz = static_cast<double>(cfg_.clock_hz);
    nlohmann::json per = t.rows;
    const auto n = static_cast<double>(t.frames);
    j["frames"] = per;
    if (t.frames > t.rows.size()) j["frames_listed"] = fmt::format("the first {} of {} frames", t.rows.size(), t.frames);
    j["mode"] = mode_;
    if (t.frames == 0) return j;
    const double frame_cycles = static_cast<double>(cycles) / n;
    const double rt_s = frame_cycles / hz;
    // ir-rt: frame time, fps, energy and power are end to end (IR then RT); ir_rt splits them.
    const double frame_s = mode_ == "ir-rt" ? rt_s + ir_run_.seconds : rt_s;
    if (mode_ == "ir-rt") {
      j["ir_rt"] = ir_rt_summary(rt_s, t.rt_energy / n);
    }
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
    if (source_ == "rt") {
      j["pe_cycles"] = to_json(t.pe, t.frames);
    }
    j["energy_per_frame_j"] = energy / n;
    j["frames_per_joule"] = energy > 0 ? nlohmann::json(n / energy) : nlohmann::json(nullptr);
    j["power_mw"] = frame_s > 0 ? energy / n / frame_s * 1e3 : 0.0;
    j["power_note"] = mode_ == "ir-rt" ? "IR then RT per frame (ir_rt.ir, ir_rt.rt); RT activity: PCU and OBJMEM per compute cycle, one PAMEM access per request, RTTC/scheduler and per-PE clock tree every cycle; IR: models/mpbr/systolic.hpp" : "RT mode; activity: PCU and OBJMEM per compute cycle, one PAMEM access per request, "
                      "RTTC/scheduler and per-PE clock tree every cycle (models/mpbr/power.hpp)";
    const double scan_s = scan_.transfer_time(scan_bytes_).to_seconds();
    j["scan_io"] = {{"bytes_per_frame", scan_bytes_},
                    {"time_per_frame_s", scan_s},
                    {"fps_including_scan_io", frame_s + scan_s > 0 ? 1.0 / (frame_s + scan_s) : 0.0},
                    {"note", "not in the frame time (the paper's frame rates exclude reloading, Sec. V-C)"}};
    return j;
  }

 private:
  std::vector<std::string> write_outputs(const std::filesystem::path& dir) override {
    if (source_ != "rt" || !kernel_) return {};
    scenes::write_png(dir / "image.png", rt_frame_.image);
    scenes::write_png(dir / "background.png", rt_scene_.camera_image);
    if (mode_ != "ir-rt") return {"image.png", "background.png"};
    // The maps RT used (inferred by IR unless mpbr.ir.maps = exact).
    std::filesystem::create_directories(dir / "ir");
    scenes::mpbr::write_background({dir / "ir/albedo.png", dir / "ir/normal.png", dir / "ir/depth.exr",
                                    dir / "ir/lighting.exr"},
                                   rt_scene_.maps);
    return {"image.png", "background.png", "ir/albedo.png", "ir/normal.png", "ir/depth.exr", "ir/lighting.exr"};
  }

  nlohmann::json verify(const std::filesystem::path& dir) override;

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

  // ---- the ray-traced scene (mpbr.workload.source = rt) ----
  void declare_rt(tlm::ParamRegistry& reg, const std::vector<std::filesystem::path>& assets) {
    assets_ = assets;
    const std::string o = "mpbr.object.", b = "mpbr.background.", r = "mpbr.rt.", pt = "mpbr.partition.";
    mesh_name_ = reg.get_string(o + "mesh", "builtin:torus-knot",
                                "the inserted object: builtin:torus-knot, builtin:spheres, or an OBJ/glTF file "
                                "found under --assets DIR");
    material_ = reg.get_enum(o + "material", "file", {"file", "diffuse", "plastic", "mirror", "glass"},
                             "material of every triangle: as the file (or built-in) gives it, or one of the presets");
    place_.share_of = reg.get_enum(o + "share_of", "box", {"box", "pixels"},
                                   "what view_share measures: box = the projected bounding box's height or width "
                                   "against the image's; pixels = the share of the image's pixels the object's "
                                   "silhouette covers (every shape then covers the same pixels)") == "pixels"
                          ? scenes::mpbr::PlacementParams::ShareOf::Pixels
                          : scenes::mpbr::PlacementParams::ShareOf::Box;
    place_.view_share = reg.get_double(o + "view_share", place_.view_share, 0.001, 1.0, "",
                                       "share of the view the object fills (mpbr.object.share_of; assumed 0.4 of the "
                                       "box: the paper does not publish its placements)");
    place_.anchor_row = reg.get_double(o + "anchor_row", place_.anchor_row, 0.01, 0.99, "",
                                       "image row (share of the height) whose centre pixel sees the floor point "
                                       "the object stands on (assumed)");
    bg_source_ = reg.get_enum(b + "source", "synthetic", {"synthetic", "files"},
                              "background maps: the built-in synthetic indoor scene, or four files (below)");
    bg_seed_ = static_cast<std::uint64_t>(
        reg.get_int(b + "seed", 1, 0, std::int64_t{1} << 62, "", "synthetic indoor scene seed"));
    const char* names[4] = {"albedo", "normal", "depth", "lighting"};
    const char* what[4] = {"albedo map (PNG/EXR...)", "normal map (8/16-bit PNG as 0.5n+0.5, or float EXR)",
                           "depth map (one-channel float EXR, metres along the optical axis)",
                           "lighting map (RGB float EXR)"};
    for (int i = 0; i < 4; ++i)
      bg_files_[static_cast<std::size_t>(i)] = reg.get_string(
          b + names[i], "", std::string("background.source = files: ") + what[i] + ", found under --assets DIR");
    camera_.vfov_deg = reg.get_double(b + "vfov_deg", camera_.vfov_deg, 1.0, 179.0, "deg",
                                      "vertical field of view of the background's camera (assumed 60)");
    proc_.light_threshold = static_cast<float>(
        reg.get_double(b + "light_threshold", proc_.light_threshold, 0.0, 1e9, "",
                       "lighting threshold t: pixels below it skip the lighting mapping (assumed; Sec. II-A)"));
    proc_.pamem_bytes = static_cast<std::uint64_t>(
        reg.get_int("mpbr.pamem.bytes", static_cast<std::int64_t>(proc_.pamem_bytes), 1024, std::int64_t{1} << 30,
                    "bytes", "PAMEM size holding the clustered maps (assumed 64 kB of the 296 kB total)"));
    auto& k = kp_;
    k.max_depth = static_cast<int>(reg.get_int(r + "max_depth", k.max_depth, 0, 16, "generations",
                                               "reflection/refraction generations after the primary ray"));
    k.max_lights = static_cast<int>(reg.get_int(r + "max_lights", k.max_lights, 0, 64, "lights",
                                                "brightest lights of the 3-D lighting map used"));
    k.shadows = reg.get_bool(r + "shadows", k.shadows, "shadow rays from object hits (object onto itself)");
    k.background_shadows = reg.get_bool(r + "background_shadows", k.background_shadows,
                                        "shadow tasks on the background (object onto background)");
    k.partitioning = reg.get_bool(r + "partitioning", k.partitioning,
                                  "BBOX partitioning; false: the object unpartitioned (mpbr.rt.unpartitioned), "
                                  "costed from rays measured at setup (docs/mpbr-rt.md)");
    const std::string un = reg.get_enum(r + "unpartitioned", "leaves", {"leaves", "segments", "flat"},
                                        "without partitioning: leaves = the partition's OBJMEM-sized leaves, each "
                                        "behind its box, without the layers above; segments = the file order's "
                                        "chunks, each behind its box; flat = every triangle (docs/mpbr-rt.md)");
    k.unpartitioned = un == "flat" ? Unpartitioned::Flat : un == "leaves" ? Unpartitioned::Leaves : Unpartitioned::Segments;
    k.unpartitioned_samples = static_cast<int>(
        reg.get_int(r + "unpartitioned_samples", k.unpartitioned_samples, 1, 256, "rays per axis",
                    "camera rays per axis over the object's box that measure the unpartitioned cost"));
    k.ebbox = reg.get_bool(r + "ebbox", k.ebbox, "EBBOX skips during traversal");
    k.early_exit = reg.get_bool(r + "early_exit", k.early_exit,
                                "a closest-hit ray skips boxes that begin beyond its closest hit so far (nearest "
                                "child first); false: every box along the ray and every triangle of every leaf "
                                "it enters is tested (same image; shadow rays stop at their first hit either way)");
    const std::string sl = reg.get_enum(
        r + "segment_load", "resident", {"resident", "chain", "free"},
        "resident: a leaf visit loads its segment (materials, TBBOX chain, triangles) into the PE's OBJMEM unless "
        "it is still there from an earlier task on that PE (least recently used segments leave first); chain: every "
        "leaf visit loads it; free: segments resident, no load cost");
    k.segment_load = sl == "resident" ? SegmentLoad::Resident : sl == "chain" ? SegmentLoad::Chain : SegmentLoad::Free;
    auto width = [&](const char* key, const char* stage) {
      const std::string name = r + "width." + key;
      const auto v = static_cast<int>(reg.get_int(name, 32, 0, 64, "bits",
                                                  std::string("width of the MAC, adder and compares the PCU charges for ") +
                                                      stage + " (division and sqrt stay on the 64-bit unit); 0: the "
                                                      "PE's width (mpbr.pe.width); else 8..64 (default 32: the paper "
                                                      "enables 64 bits for the intersection stage)"));
      if (v != 0 && v < 8)
        throw tlm::ConfigError(fmt::format("{} = {}: valid are 0 (the PE's width) or 8..64 bits", name, v));
      return v;
    };
    k.setup_bits = width("setup", "ray setup (camera rays, secondary directions, background-shadow origins)");
    k.shade_bits = width("shade", "shading (hit setup, light terms, specular, compositing)");
    k.march_bits = width("march", "the screen-space march over the depth map");
    k.load_bytes_per_cycle = static_cast<int>(reg.get_int(r + "load_bytes_per_cycle", k.load_bytes_per_cycle, 1,
                                                          4096, "bytes/cycle", "OBJMEM fill bandwidth (assumed)"));
    k.near_threshold_lsb = reg.get_int(r + "near_threshold_lsb", k.near_threshold_lsb, 0, std::int64_t{1} << 40,
                                       "LSB", "TIE near-threshold in frame-t LSBs (assumed)");
    k.ambient = reg.get_double(r + "ambient", k.ambient, 0.0, 10.0, "",
                               "ambient = this x the mean shading of the unlit background (assumed)");
    k.march_stride_px = static_cast<int>(reg.get_int(r + "march_stride_px", k.march_stride_px, 1, 256, "pixels",
                                                     "screen-space march step over the depth map"));
    k.march_max_steps = static_cast<int>(
        reg.get_int(r + "march_max_steps", k.march_max_steps, 1, 100000, "steps", "march steps per ray at most"));
    k.march_refine = static_cast<int>(
        reg.get_int(r + "march_refine", k.march_refine, 0, 32, "steps", "bisection steps after a crossing"));
    k.march_thickness = reg.get_double(r + "march_thickness", k.march_thickness, 1e-6, 10.0, "",
                                       "a crossing behind the map surface by at most this share of its depth hits");
    k.occlusion_slack = reg.get_double(r + "occlusion_slack", k.occlusion_slack, 0.0, 10.0, "",
                                       "a primary ray searches the object to (1 + this) x the pixel's depth");
    k.shadow_margin = reg.get_double(r + "shadow_margin", k.shadow_margin, 0.0, 100.0, "",
                                     "background shadow region: at most this x the object box beyond each side");
    k.secondary_tmin = reg.get_double(r + "secondary_tmin", k.secondary_tmin, 1e-12, 0.1, "",
                                      "secondary rays start this share of the mesh diagonal past their origin");
    k.banks = cfg_.banks;
    fanout_ = static_cast<int>(reg.get_int(pt + "fanout", 8, 2, 64, "children",
                                           "child TBBOXes per TBBOX, a power of two (assumed)"));
    if ((fanout_ & (fanout_ - 1)) != 0)
      throw tlm::ConfigError(fmt::format("mpbr.partition.fanout = {} must be a power of two in [2, 64]", fanout_));
    ebbox_min_ = reg.get_double(pt + "ebbox_min_area_fraction", 0.1, 0.0, 1.0, "",
                                "keep an EBBOX only if it catches this share of the rays hitting its parent (assumed)");
    ebbox_max_ = static_cast<int>(reg.get_int(pt + "max_ebbox_per_node", 4, 0, 64, "boxes",
                                              "EBBOXes kept per parent TBBOX at most (assumed)"));
    leaf_triangles_ = static_cast<int>(reg.get_int(
        pt + "leaf_triangles", 0, 0, 4096, "triangles",
        "leaf TBBOX size: 0 = chosen offline by the optimiser (the lowest expected BBIE + TIE + load cycles per ray "
        "within max_bbox_overhead, docs/mpbr-rt.md); N = at most N per leaf (a large N fills each leaf to the "
        "OBJMEM's capacity, the reading before the optimiser)"));
    max_bbox_overhead_ = reg.get_double(pt + "max_bbox_overhead", 0.056, 1e-4, 10.0, "",
                                        "BBOX records at most this share of the triangle records (published 5.6 %, "
                                        "Sec. II-B): the optimiser's bound");
    pcu_ = PcuParams::declare(reg, "mpbr.pe");
    objmem_ = ObjMemParams::declare(reg, "mpbr.objmem");
    ppcd_ = PpcdParams::declare(reg, "mpbr");
    proc_.ppcd = ppcd_;
  }

  std::filesystem::path asset(const std::string& key, const std::string& name) const {
    if (name.empty()) throw tlm::ConfigError(key + " is not set (mpbr.background.source = files needs all four maps)");
    try {
      return scenes::mpbr::find_asset(name, assets_);
    } catch (const std::runtime_error& e) {
      throw tlm::ConfigError(key + ": " + e.what());
    }
  }

  void build_rt() {
    namespace sm = scenes::mpbr;
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    sm::Plane floor;
    sm::BackgroundMaps maps;
    scenes::Image camera_image;
    if (bg_source_ == "synthetic") {
      sm::SyntheticParams sp;
      sp.seed = bg_seed_;
      sp.camera = camera_;
      sm::SyntheticScene sc = sm::synthetic_indoor(sp);
      maps = std::move(sc.maps);
      camera_image = std::move(sc.camera_image);
      floor = sc.floor;
      bg_desc_ = sc.description;
    } else {
      sm::BackgroundFiles files{asset("mpbr.background.albedo", bg_files_[0]),
                                asset("mpbr.background.normal", bg_files_[1]),
                                asset("mpbr.background.depth", bg_files_[2]),
                                asset("mpbr.background.lighting", bg_files_[3])};
      // A failure names the map's own key (the message says which map it was).
      const std::array<std::pair<const char*, const std::filesystem::path*>, 4> keyed{
          {{"albedo", &files.albedo}, {"normal", &files.normal}, {"depth", &files.depth}, {"lighting", &files.lighting}}};
      std::string key = "mpbr.background.albedo", file = files.albedo.string();
      try {
        maps = sm::load_background(files, camera_, ppcd_.map_width, ppcd_.map_height);
      } catch (const std::exception& e) {
        const std::string m = e.what();
        for (const auto& [name, path] : keyed)
          if (m.find(std::string("background ") + name) != std::string::npos) {
            key = std::string("mpbr.background.") + name;
            file = path->string();
          }
        tlm::load_for_key(key, file, [&] { throw; });
      }
      camera_image = scenes::Image(maps.width, maps.height);
      for (int y = 0; y < maps.height; ++y)
        for (int x = 0; x < maps.width; ++x)
          for (int c = 0; c < 3; ++c)
            camera_image.at(x, y, c) =
                sm::srgb_encode(std::clamp(maps.albedo.at(x, y, c) * maps.lighting.at(x, y, c), 0.0f, 1.0f));
      floor = sm::floor_from_maps(maps);
      bg_desc_ = "files: " + files.albedo.string() + ", " + files.normal.string() + ", " + files.depth.string() +
                 ", " + files.lighting.string();
    }
    if (mode_ == "ir-rt") {
      const auto ti = clock::now();
      exact_maps_ = maps;
      maps = run_ir(camera_image, exact_maps_);
      try {
        floor = sm::floor_from_maps(maps);
      } catch (const std::runtime_error& e) {
        throw std::runtime_error(std::string("mpbr.mode = ir-rt: the inferred maps show no floor to stand the object "
                                        "on: ") + e.what());
      }
      host_ir_s_ = std::chrono::duration<double>(clock::now() - ti).count();
    }
    const auto t1 = clock::now();
    sm::Mesh mesh;
    if (sm::is_builtin_object(mesh_name_)) {
      try {
        mesh = sm::builtin_object(mesh_name_);
      } catch (const std::runtime_error& e) {
        throw tlm::ConfigError(std::string("mpbr.object.mesh: ") + e.what());
      }
    } else {
      const std::filesystem::path mp = asset("mpbr.object.mesh", mesh_name_);
      mesh = tlm::load_for_key("mpbr.object.mesh", mp.string(), [&] { return sm::load_mesh(mp); });
    }
    apply_material(mesh);
    mesh_warnings_ = mesh.warnings;
    // On stderr too (not only in report.json): a mesh that loaded with problems should be seen.
    for (const std::string& w : mesh_warnings_) std::cerr << "rtlm: warning: mpbr.object.mesh: " << w << "\n";
    PartitionParams pp = PartitionParams::from_objmem(objmem_, static_cast<int>(mesh.materials.size()));
    pp.fanout = fanout_;
    pp.ebbox_min_area_fraction = ebbox_min_;
    pp.max_ebbox_per_node = ebbox_max_;
    pp.leaf_triangles = leaf_triangles_;
    pp.max_bbox_overhead = max_bbox_overhead_;
    const UnitCosts uc = unit_costs(pcu_);  // the optimiser weighs BBIE and TIE at the PE's width
    pp.bbie_cycles = static_cast<double>(uc.bbie);
    pp.tie_cycles = static_cast<double>(uc.tie);
    pp.load_cycles_per_byte = 1.0 / kp_.load_bytes_per_cycle;
    sm::Placement pl;
    rt_scene_ = make_rt_scene(std::move(maps), std::move(camera_image), floor, mesh, place_, proc_, pp, &pl);
    placement_ = {{"scale", pl.scale},
                  {"share", pl.share},
                  {"pixel_share", pl.pixel_share},
                  {"share_of", place_.share_of == sm::PlacementParams::ShareOf::Pixels ? "pixels" : "box"},
                  {"anchor", {pl.anchor.x, pl.anchor.y, pl.anchor.z}},
                  {"screen_lo", {pl.screen_lo.x, pl.screen_lo.y}},
                  {"screen_hi", {pl.screen_hi.x, pl.screen_hi.y}}};
    const auto t2 = clock::now();
    kernel_ = std::make_unique<RtKernel>(rt_scene_, kp_, pcu_, ppcd_);
    if (mode_ == "ir-rt" && ir_compare_) {
      // The same object in the same place over the FP32 reference's maps.
      RtScene ref = make_rt_scene(std::move(fp32_maps_), rt_scene_.camera_image, floor, mesh, place_, proc_, pp);
      // Both rendered on the host: the array's image does not depend on the schedule (tested).
      const RtFrame ref_frame = RtKernel(ref, kp_, pcu_, ppcd_).render(false);
      const RtFrame int8_frame = kernel_->render(false);
      ir_render_ssim_ = scenes::ssim(int8_frame.image, ref_frame.image);
      ir_render_psnr_ = scenes::psnr(int8_frame.image, ref_frame.image);
    }
    host_background_s_ = std::chrono::duration<double>(t1 - t0).count();
    host_object_s_ = std::chrono::duration<double>(t2 - t1).count();
  }

  void apply_material(scenes::mpbr::Mesh& mesh) const {
    if (material_ == "file") return;
    scenes::mpbr::Material m;
    m.name = material_;
    if (material_ == "plastic") {
      m.diffuse = {0.7f, 0.1f, 0.08f};
      m.specular = {0.5f, 0.5f, 0.5f};
      m.specular_exponent = 40;
    } else if (material_ == "mirror") {
      m.specular = {0.8f, 0.8f, 0.8f};
      m.specular_exponent = 200;
      m.reflectivity = 0.9f;
    } else if (material_ == "glass") {
      m.specular = {0.8f, 0.8f, 0.8f};
      m.specular_exponent = 200;
      m.refractive_index = 1.5f;
      m.reflectivity = 0.08f;
      m.transmission = 0.9f;
    }
    mesh.materials = {m};
    mesh.material_of.assign(mesh.triangles.size(), 0);
  }

  nlohmann::json ir_rt_summary(double rt_s, double rt_energy_j) const {
    const IrRun& r = ir_run_;
    nlohmann::json j;
    j["network"] = {{"weights", irnet_.source}, {"layers", irnet_.net.layers.size()}, {"macs", r.macs}};
    j["ir"] = {{"level", to_string(r.fidelity)},
               {"cycles", r.cycles},
               {"stall_cycles", r.stall_cycles},
               {"time_s", r.seconds},
               {"fps", r.seconds > 0 ? nlohmann::json(1.0 / r.seconds) : nlohmann::json(nullptr)},
               {"utilisation", r.utilisation},
               {"energy_j", r.energy_j},
               {"power_mw", r.power_mw},
               {"ungated_power_mw", r.ungated_power_mw},
               {"gating_saving", r.gating_saving},
               {"frames_per_joule", r.energy_j > 0 ? nlohmann::json(1.0 / r.energy_j) : nlohmann::json(nullptr)},
               {"offchip_bytes", r.offchip_bytes},
               {"offchip_time_s", r.offchip_seconds},
               {"offchip_note", "feature maps between layers through the scan I/O; not in the IR time"},
               {"layers", to_json(r)["layers"]}};
    j["mode_switch"] = {{"bytes_out", r.mode_switch.out_bytes},
                        {"bytes_in", r.mode_switch.in_bytes},
                        {"time_s", r.mode_switch.seconds},
                        {"ir_cycles", r.mode_switch.ir_cycles},
                        {"note", "IR results read out of OMEM and reloaded into PAMEM for RT through the scan "
                                 "I/O; reported apart from the frame rate, as the paper does (Sec. V-C)"}};
    j["rt"] = {{"time_s", rt_s},
               {"fps", rt_s > 0 ? nlohmann::json(1.0 / rt_s) : nlohmann::json(nullptr)},
               {"energy_j", rt_energy_j},
               {"frames_per_joule", rt_energy_j > 0 ? nlohmann::json(1.0 / rt_energy_j) : nlohmann::json(nullptr)}};
    const double t = r.seconds + rt_s, e = r.energy_j + rt_energy_j;
    j["end_to_end"] = {{"time_s", t},
                       {"fps", t > 0 ? nlohmann::json(1.0 / t) : nlohmann::json(nullptr)},
                       {"energy_per_frame_j", e},
                       {"frames_per_joule", e > 0 ? nlohmann::json(1.0 / e) : nlohmann::json(nullptr)},
                       {"power_mw", t > 0 ? e / t * 1e3 : 0.0}};
    j["maps_used"] = ir_maps_;
    j["accuracy"] = ir_accuracy_;
    if (ir_compare_)
      j["render_vs_fp32_maps"] = {{"ssim", ir_render_ssim_}, {"psnr_db", ir_render_psnr_}};
    j["published"] = {{"end_to_end_avg_fps", 25.8},
                      {"ir_frames_per_s_per_w", 500},
                      {"ir_plus_rt_frames_per_s_per_w", 790},
                      {"ir_power_mw", 40},
                      {"source", "Mobile-PBR JSSC 2025 abstract, Sec. V-A, V-C"}};
    j["host_ir_s"] = host_ir_s_;
    return j;
  }

  nlohmann::json rt_summary() const {
    nlohmann::json j;
    j["source"] = "rt";
    if (!kernel_) return j;
    const auto& st = rt_scene_.processed.maps.storage;
    j["object"] = {{"mesh", mesh_name_},
                   {"material", material_},
                   {"triangles", rt_scene_.mesh.triangle_count()},
                   {"materials", rt_scene_.mesh.materials.size()},
                   {"placement", placement_},
                   {"warnings", mesh_warnings_}};
    j["background"] = {{"source", bg_source_},
                       {"description", bg_desc_},
                       {"lights", rt_scene_.processed.lighting.lights.size()},
                       {"lights_used", kernel_->lights().size()},
                       {"dark_pixels_skipped", rt_scene_.processed.lighting.skipped},
                       {"clusters", {st.nx, st.ny}},
                       {"pamem_bytes_used", st.compressed_bytes},
                       {"pamem_bytes", st.pamem_bytes},
                       {"raw_bytes", st.raw_bytes},
                       {"compression_ratio", st.ratio},
                       {"clustered_shading_psnr_db", st.shading_psnr_db}};
    j["partition"] = to_json(rt_scene_.partition.stats);
    j["kernel"] = to_json(rt_frame_.stats);
    j["kernel"]["width_bits"] = pcu_.format.width;
    if (!kp_.partitioning) j["kernel"]["unpartitioned_cycles_per_traversal"] = kernel_->flat_traversal_cycles();
    j["kernel"]["partitioning"] = kp_.partitioning;
    if (!kp_.partitioning) {
      j["kernel"]["unpartitioned"] = to_string(kp_.unpartitioned);
      j["kernel"]["unpartitioned_ties_per_traversal"] = kernel_->flat_traversal_ties();
      j["kernel"]["unpartitioned_loads_per_traversal"] = kernel_->flat_traversal_loads();
    }
    j["kernel"]["segment_load"] = to_string(kp_.segment_load);
    // The last frame's (frames differ only through the OBJMEMs' contents at their start).
    std::uint64_t tasks = 0, cycles = 0, requests = 0;
    for (const KindLedger& l : rt_frame_.stats.ledger) {
      cycles += l.compute_cycles();
      requests += l.request_count();
    }
    const RtFrameStats& fs = rt_frame_.stats;
    tasks = fs.primary_tasks + fs.shadow_tasks + fs.reflection_tasks + fs.refraction_tasks +
            fs.background_shadow_tasks + fs.composite_tasks;
    j["tasks_per_frame"] = tasks;
    j["task_cycles_per_frame"] = cycles;
    j["memory_requests_per_frame"] = requests;
    j["kernel"]["width_bits_by_stage"] = {{"setup", kp_.setup_bits ? kp_.setup_bits : pcu_.format.width},
                                          {"shade", kp_.shade_bits ? kp_.shade_bits : pcu_.format.width},
                                          {"march", kp_.march_bits ? kp_.march_bits : pcu_.format.width}};
    // Host seconds of building the scene; the RT program itself runs inside each frame
    // (report.json host_run_s).
    j["host_s"] = {{"background", host_background_s_}, {"scene", host_object_s_}};
    return j;
  }

  std::string source_ = "synthetic";
  std::vector<std::filesystem::path> assets_;
  std::string mesh_name_, material_, bg_source_, bg_desc_;
  std::array<std::string, 4> bg_files_;
  std::uint64_t bg_seed_ = 1;
  scenes::mpbr::CameraIntrinsics camera_;
  scenes::mpbr::PlacementParams place_;
  scenes::mpbr::ProcessingParams proc_;
  RtKernelParams kp_;
  PcuParams pcu_;
  ObjMemParams objmem_;
  PpcdParams ppcd_;
  int fanout_ = 8, ebbox_max_ = 4, leaf_triangles_ = 0;
  double max_bbox_overhead_ = 0.056;
  double ebbox_min_ = 0.1;
  bool record_ = false;
  RtScene rt_scene_;
  std::unique_ptr<RtKernel> kernel_;
  ArrayObjmem objmem_state_;  // the PEs' OBJMEMs, kept across frames
  RtFrame rt_frame_;          // the last frame's
  nlohmann::json placement_;
  std::vector<std::string> mesh_warnings_;
  double host_background_s_ = 0, host_object_s_ = 0;
  // ir-rt
  std::string mode_ = "rt", ir_weights_, ir_maps_ = "int8";
  bool ir_compare_ = false;
  SystolicParams sys_;
  ir::IrNet irnet_;
  IrRun ir_run_;
  nlohmann::json ir_accuracy_;
  scenes::mpbr::BackgroundMaps exact_maps_, fp32_maps_;
  double ir_render_ssim_ = std::numeric_limits<double>::quiet_NaN(), ir_render_psnr_ = ir_render_ssim_;
  double host_ir_s_ = 0;

  ModelContext& ctx_;
  Fidelity fid_ = Fidelity::At;
  std::optional<AutoChoice> auto_;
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
  // The frames' sums (add_frame), and summary.frames' rows of the first kListedFrames.
  static constexpr std::size_t kListedFrames = 10'000;
  struct FrameTotals {
    std::uint64_t frames = 0, cycles = 0, conflicts_r = 0, conflicts_w = 0, drops = 0, captures = 0, fifo_max = 0,
                  requests = 0, mem_cycles = 0, visited = 0, compute = 0;
    double util = 0, energy = 0, rt_energy = 0;
    PeCycles pe;
    nlohmann::json rows = nlohmann::json::array();
  };
  FrameTotals totals_;
  MemoryEstimate memory_;
};


nlohmann::json MpbrPlatform::verify(const std::filesystem::path& dir) {
  (void)dir;
  golden::EmbreeDevice dev;
  const golden::EmbreeTriangles tri(dev, rt_scene_.mesh.positions, rt_scene_.mesh.triangles);
  const golden::MpbrVerifyResult r = golden::verify_rays(tri, rt_frame_.rays);
  nlohmann::json j = golden::to_json(r);
  const int width = pcu_.format.width;
  j["width_bits"] = width;
  // The goal is set at the published intersection width (64 bits); narrower widths are
  // measurements of where the method fails, with no goal.
  const bool goal = width == 64;
  j["goal_agreement"] = goal ? nlohmann::json(0.9999) : nlohmann::json(nullptr);
  const auto other = r.disagreements.count("other") ? r.disagreements.at("other") : 0;
  j["unclassified"] = other;
  const golden::DepthMesh dm = golden::build_depth_mesh(rt_scene_.maps, {});
  j["background_rays"] = golden::to_json(golden::verify_background_rays(dm, rt_frame_.background_rays, {}));
  j["pass"] = !goal || (r.agreement >= 0.9999 && other == 0);
  return j;
}

}  // namespace

PlatformInfo mpbr_platform_info() {
  PlatformInfo info;
  info.name = "mpbr";
  info.description = "Mobile-PBR: 8x6 PE array, RTTC, GRTS/GMAC or baseline, power; the PE ray-tracing kernel or synthetic tasks";
  info.levels = {Fidelity::Functional, Fidelity::Lt, Fidelity::At, Fidelity::Cycle};
  info.build = [levels = info.levels](ModelContext& ctx, const FidelityRequest& fidelity) {
    const PlatformInfo self{"mpbr", "", levels, {}};
    return std::unique_ptr<Platform>(new MpbrPlatform(ctx, self, fidelity));
  };
  return info;
}

}  // namespace rtlm
