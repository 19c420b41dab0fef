// The `tre` platform: IBM's Terrain Rendering Engine on the modelled Cell (docs/tre.md).
// Builds the map (procedural or a heightmap, optionally a cropped window of it) straight into
// simulated main memory, the Cell system, the TRE server (PPE threads, ray SPEs, compression
// SPE, client) and the G5 baseline; the report carries the pipeline's throughput and latency,
// per-stage times, SPE utilisation, DMA, EIB and XDR use, local-store use and the rate
// relative to the G5.
#include "models/platforms/tre_platform.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "firmware/tre/g5_kernel.hpp"
#include "firmware/tre/server.hpp"
#include "models/cell/cell_system.hpp"
#include "models/g5/g5.hpp"
#include "scenes/camera_path.hpp"
#include "scenes/terrain/fractal.hpp"
#include "scenes/image_io.hpp"
#include "scenes/terrain/heightmap.hpp"
#include "tlm/input_file.hpp"
#include "tlm/interrupt.hpp"
#include "verification/golden/embree_device.hpp"
#include "verification/golden/tre_embree.hpp"
#include "verification/golden/tre_reference.hpp"
#include "verification/golden/tre_verify.hpp"
#include "firmware/tre/codec.hpp"

namespace rtlm {

namespace {

using tre::MapView;
// Frames whose views are checked before the run starts; later ones as the server plans them.
constexpr int kViewsCheckedUpFront = 1000;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// The value at a dotted path of a stats JSON tree (0 when absent).
double stat(const nlohmann::json& j, const std::string& path) {
  const nlohmann::json* cur = &j;
  std::size_t pos = 0;
  while (pos <= path.size()) {
    const std::size_t dot = path.find('.', pos);
    const std::string key = path.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos);
    if (!cur->is_object() || !cur->contains(key)) return 0;
    cur = &(*cur)[key];
    if (dot == std::string::npos) break;
    pos = dot + 1;
  }
  if (cur->is_number()) return cur->get<double>();
  if (cur->is_object() && cur->contains("value") && (*cur)["value"].is_number()) return (*cur)["value"].get<double>();
  return 0;
}

class TrePlatform final : public Platform {
 public:
  TrePlatform(ModelContext& ctx, const PlatformInfo& info, const FidelityRequest& fidelity) : ctx_(ctx) {
    auto& reg = ctx.params;
    // ---- The map ------------------------------------------------------------------------
    source_ = reg.get_enum("tre.map.source", "procedural", {"procedural", "heightmap"},
                           "where the map comes from: the seeded fractal generator or a heightmap file");
    scenes::Window crop;
    crop.x = static_cast<int>(reg.get_int("tre.map.crop.x", 0, 0, 1 << 20, "texels", "crop window left (client's map cropping)"));
    crop.y = static_cast<int>(reg.get_int("tre.map.crop.y", 0, 0, 1 << 20, "texels", "crop window top"));
    crop.w = static_cast<int>(reg.get_int("tre.map.crop.w", 0, 0, 1 << 20, "texels",
                                          "crop window width (0 with h = 0: the whole map)"));
    crop.h = static_cast<int>(reg.get_int("tre.map.crop.h", 0, 0, 1 << 20, "texels", "crop window height"));
    if ((crop.w == 0) != (crop.h == 0))
      throw tlm::ConfigError(fmt::format("tre.map.crop: w = {} and h = {}: give both or neither", crop.w, crop.h));
    if (source_ == "procedural") {
      fp_.seed = static_cast<std::uint64_t>(reg.get_int("tre.map.seed", 1, 0, std::int64_t{1} << 53, "", "fractal seed"));
      fp_.width = static_cast<int>(reg.get_int("tre.map.width", 1024, 16, 65536, "texels", "map width"));
      fp_.height = static_cast<int>(reg.get_int("tre.map.height", 1024, 16, 65536, "texels", "map height"));
      fp_.spacing_m = reg.get_double("tre.map.spacing_m", 10, 0.01, 1e5, "m",
                                     "metres between texels (TRE benchmark: a 10 m map)");
      fp_.relief_m = reg.get_double("tre.map.relief_m", fp_.relief_m, 1, 6500, "m", "lowest to highest possible point");
      fp_.feature_size_m = reg.get_double("tre.map.feature_m", fp_.feature_size_m, 10, 1e7, "m",
                                          "wavelength of the largest terrain features");
      fp_.threads = 2;  // results do not depend on it (scenes/terrain/fractal.hpp)
      try {
        info_ = scenes::fractal_info(fp_, crop);
      } catch (const std::invalid_argument& e) {
        throw tlm::ConfigError(std::string("tre.map: ") + e.what());
      }
    } else {
      hp_.height_file = reg.get_string("tre.map.file", "", "heightmap image (16-bit greyscale PNG/TIFF) or its JSON sidecar");
      hp_.colour_file = reg.get_string("tre.map.colour_file", "", "optional colour image of the same size");
      hp_.spacing_m = reg.get_double("tre.map.spacing_m", 10, 0.01, 1e5, "m", "metres between texels");
      hp_.height_scale_m = reg.get_double("tre.map.height_scale_m", 0.1, 1e-6, 1e3, "m", "metres per 16-bit height unit");
      if (hp_.height_file.empty()) throw tlm::ConfigError("tre.map.source = heightmap needs tre.map.file");
      const std::string named = hp_.height_file;
      if (hp_.height_file.size() > 5 && hp_.height_file.substr(hp_.height_file.size() - 5) == ".json") {
        const std::string colour = hp_.colour_file;
        hp_ = tlm::load_for_key("tre.map.file", named, [&] { return scenes::read_heightmap_sidecar(named); });
        if (!colour.empty()) hp_.colour_file = colour;
      }
      hp_.crop = crop;
      // Only the crop is read. Errors in the colour image name their file in the message.
      loaded_ = tlm::load_for_key("tre.map.file", named, [&] { return scenes::load_heightmap(hp_); });
      info_ = loaded_.info;
    }
    // ---- Rendering ------------------------------------------------------------------------
    auto& rs = sc_.render;
    rs.width = static_cast<int>(reg.get_int("tre.render.width", 320, 16, 8192, "pixels", "output width (benchmark: 1280)"));
    rs.height = static_cast<int>(reg.get_int("tre.render.height", 180, 16, 8192, "pixels", "output height (benchmark: 720)"));
    rs.fov_y_deg = reg.get_double("tre.render.fov_deg", 45, 5, 150, "deg", "vertical field of view");
    rs.visibility_steps = reg.get_double("tre.render.visibility_steps", 512, 0, 1e6, "map steps",
                                         "march limit: map steps to full haze (benchmark: 2048, i.e. 20 km at 10 m)");
    rs.ms_horizontal = reg.get_double("tre.render.ms_horizontal", 1.33, 1, 8, "cuts/pixel",
                                      "cut density across the screen (the paper: 1.33 x)");
    rs.ms_min = reg.get_double("tre.render.ms_min", 2, 0.5, 64, "samples/pixel", "sparsest sampling along a cut (2)");
    rs.ms_max = reg.get_double("tre.render.ms_max", 8, 0.5, 64, "samples/pixel", "densest sampling along a cut (8)");
    if (rs.ms_max < rs.ms_min)
      throw tlm::ConfigError(fmt::format("tre.render.ms_max = {} is below tre.render.ms_min = {}", rs.ms_max, rs.ms_min));
    sc_.kernel.shade = tre::ShadeParams::declare(reg, "tre.shade");
    sc_.kernel.terrain = info_;
    sc_.kernel.code_bytes = static_cast<std::uint32_t>(
        reg.get_int("tre.spe.code_kb", 30, 1, 256, "KB", "ray kernel code in local store (the paper: 30 KB)") * 1024);
    sc_.kernel.stack_bytes = static_cast<std::uint32_t>(
        reg.get_int("tre.spe.stack_kb", 5, 1, 256, "KB", "ray kernel stack (the paper: 5 KB)") * 1024);
    sc_.kernel.buffer_bytes = static_cast<std::uint32_t>(
        reg.get_int("tre.spe.buffer_kb", 212, 1, 256, "KB", "ray kernel buffer area (the paper: 212 KB)") * 1024);
    sc_.prep.per_frame_cycles = reg.get_double("tre.ppe.frame_cycles", sc_.prep.per_frame_cycles, 0, 1e10, "cycles",
                                               "PPE frame preparation per frame (assumed; calibration fits it)");
    sc_.prep.per_block_cycles = reg.get_double("tre.ppe.block_cycles", sc_.prep.per_block_cycles, 0, 1e8, "cycles",
                                               "PPE frame preparation per work block (assumed)");
    sc_.compress = true;
    sc_.compress_params = tre::CompressKernel::declare(reg, "tre.compress");
    sc_.quality = static_cast<std::uint32_t>(reg.get_int("tre.compress.quality", 80, 1, 100, "", "codec quality"));
    sc_.net_bytes_per_s = reg.get_double("tre.net.bandwidth", 125e6, 1e3, 1e12, "bytes/s",
                                         "server-to-client link (the paper: gigabit Ethernet)");
    sc_.record_samples = reg.get_bool("tre.record_samples", false, "keep every sample's ray for `rtlm verify`");
    sc_.keep_images = reg.get_bool("tre.keep_images", false, "keep every decoded frame in memory (tests)");
    // ---- Camera -------------------------------------------------------------------------------
    path_kind_ = reg.get_enum("tre.path.kind", "random", {"random", "keyframes", "fixed"},
                              "camera: the paper's random smooth path, keyframes from a file, or a fixed pose");
    fps_ = reg.get_double("tre.path.fps", 30, 0.1, 1000, "frames/s", "flythrough time between frames");
    rp_.speed = reg.get_double("tre.path.speed", 8, 0.01, 1e5, "map units/s", "random path speed");
    rp_.clearance = reg.get_double("tre.path.clearance", 25, 0.1, 1e5, "map units", "random path height above terrain");
    rp_.pitch = reg.get_double("tre.path.pitch_deg", 10, 0, 60, "deg", "random path: how far the camera looks down") * kDeg;
    rp_.margin = reg.get_double("tre.path.margin", 32, 0, 1e6, "map units", "random path: distance kept from map edges");
    path_seed_ = static_cast<std::uint64_t>(reg.get_int("tre.path.seed", 7, 0, std::int64_t{1} << 53, "", "random path seed"));
    keyframes_file_ = reg.get_string("tre.path.keyframes_file", "", "JSON keyframes file (tre.path.kind = keyframes)");
    keyframes_inline_ = reg.get_string("tre.path.keyframes", "",
                                       "JSON keyframes given inline, as text (used when no keyframes_file)");
    cam_.eye.x = reg.get_double("tre.camera.x", info_.width / 2.0, -1e9, 1e9, "texels", "fixed camera x");
    cam_.eye.y = reg.get_double("tre.camera.y", info_.height / 2.0, -1e9, 1e9, "texels", "fixed camera y");
    altitude_ = reg.get_double("tre.camera.altitude", 40, -1e9, 1e9, "map units", "fixed camera height above the ground");
    cam_.yaw = reg.get_double("tre.camera.yaw_deg", 30, -1e4, 1e4, "deg", "fixed camera heading from +x towards +y") * kDeg;
    cam_.pitch = reg.get_double("tre.camera.pitch_deg", -12, -90, 90, "deg", "fixed camera pitch (+ up)") * kDeg;
    cam_.roll = reg.get_double("tre.camera.roll_deg", 0, -180, 180, "deg", "fixed camera roll") * kDeg;
    g5_enable_ = reg.get_bool("tre.g5.enable", true, "also run frame 0 on the G5 baseline for relative_rate_vs_g5");
    g5p_ = g5::G5Params::declare(reg, "g5");

    // ---- The Cell system --------------------------------------------------------------------
    const int spes = static_cast<int>(reg.get_int("cell.spes", 8, 1, 8, "SPEs per chip", "SPEs in use on each chip (CBE: 8 per chip)"));
    const int chips = static_cast<int>(reg.get_int("cell.chips", 1, 1, 2, "chips",
                                                   "Cell chips; 2 = the 2-way SMP over the BIF (TRE paper's dual-Cell blade)"));
    const int ray = std::max(1, spes * chips - 1);
    cell::CellLevels levels;
    if (fidelity.tolerance) {
      // The class: one chip or two (the BIF), and one ray SPE (alone on the bus but for the
      // compression SPE) or several contending for the EIB and XDR.
      const std::string cls = fmt::format("tre/{}chip/{}", chips, ray == 1 ? "one-ray-spe" : "multi");
      auto_ = choose(FidelityBounds::builtin(), cls, *fidelity.tolerance, {{"cores", "at"}, {"interconnect", "at"}});
      levels = {auto_->level("cores"), auto_->level("interconnect")};
      fid_ = levels.cores;
      // The map is already loaded only as far as the scene needs: a crop window reads (or
      // generates) just the crop, whatever the level.
      note_component(*auto_, "map",
                     info_.crop.w > 0 ? fmt::format("crop {}x{} at ({}, {})", info_.crop.w, info_.crop.h, info_.crop.x,
                                                    info_.crop.y)
                                      : "whole",
                     info_.crop.w > 0 ? "only the crop window is read or generated into simulated memory"
                                      : "no tre.map.crop.*: the whole map is loaded");
      note_component(*auto_, "g5", g5_enable_ ? "functional" : "none",
                     g5_enable_ ? "the G5 baseline runs frame 0 for relative_rate_vs_g5 (an analytic cost model, no "
                                  "simulated time)"
                                : "tre.g5.enable = false: not run");
    } else {
      fid_ = require_level(info, fidelity.level, Fidelity::Lt);
      levels = fid_;
    }
    layout_ = tre::make_layout(info_, rs, ray);
    // 2-way SMP: chip 0's memory ends on a boundary no DMA element straddles (a map row, or the
    // start of an accumulation buffer, plan, stream or job area), the first such boundary past
    // half the data; chip 1 holds the rest. So the map is split by rows across the chips.
    std::uint64_t mem_default = std::max<std::uint64_t>(layout_.total, 1u << 20);
    if (chips > 1) {
      const std::uint64_t want = std::max<std::uint64_t>((layout_.total + 1) / 2, 1u << 20);
      std::vector<std::uint64_t> cuts;
      const std::uint64_t row = layout_.map_pitch * 4u;
      const std::uint64_t first_row = (want + row - 1) / row;
      if (first_row <= static_cast<std::uint64_t>(info_.height)) cuts.push_back(first_row * row);
      for (std::uint64_t c : {layout_.accum_ea[0], layout_.accum_ea[1], layout_.plan_ea[0], layout_.plan_ea[1],
                              layout_.plan_ea[2], layout_.stream_ea[0], layout_.stream_ea[1], layout_.stream_ea[2],
                              layout_.job_ea[0], layout_.total})
        if (c >= want) cuts.push_back(c);
      mem_default = *std::min_element(cuts.begin(), cuts.end());
    }
    if (mem_default > (std::uint64_t{1} << 32))
      throw tlm::ConfigError(fmt::format("the map and frame buffers need {} MB, more than the 4 GiB per chip the model "
                                         "addresses; crop the map (tre.map.crop.*)", layout_.total >> 20));
    // The host memory before allocating it (run.max_memory): the simulated memory holds the map
    // and every frame buffer; the rest is per frame, or fixed (docs/reliability.md).
    const std::uint64_t mem_per_chip = cell::CellSystem::declare_memory(reg, mem_default);
    const auto pixels = static_cast<std::uint64_t>(rs.width) * static_cast<std::uint64_t>(rs.height);
    memory_.add("process", kProcessBaseBytes);
    memory_.add("simulated_memory", mem_per_chip * static_cast<std::uint64_t>(chips));
    if (source_ != "procedural")  // the loaded crop, until it is copied into simulated memory
      memory_.add("heightmap_load", static_cast<std::uint64_t>(info_.width) * static_cast<std::uint64_t>(info_.height) * 4u);
    // The client's decoded frame and frame 0's, the PNG row buffers, a frame plan: 48 bytes a pixel.
    memory_.add("frame_buffers", pixels * 48u);
    check_memory(reg, memory_);
    cell_ = std::make_unique<cell::CellSystem>(ctx, levels, mem_default);
    if (cell_->memory_bytes() * static_cast<std::uint64_t>(cell_->chips()) < layout_.total)
      throw tlm::ConfigError(fmt::format("cell.memory = {} bytes per chip is too small: the TRE needs {} bytes (map {} "
                                         "bytes plus frame buffers)",
                                         cell_->memory_bytes(), layout_.total,
                                         layout_.map_pitch * static_cast<std::uint64_t>(info_.height) * 4u));
    load_map();
    map_ = MapView(info_, reinterpret_cast<const scenes::Texel*>(cell_->all_memory().data() + layout_.map_ea),
                   layout_.map_pitch);
  }

  Fidelity fidelity() const override { return fid_; }
  nlohmann::json fidelity_auto() const override {
    return auto_ ? auto_->to_json(FidelityBounds::builtin()) : nlohmann::json(nullptr);
  }

  void prepare(int frames, const std::filesystem::path& out) override {
    frames_ = frames;
    // What grows with the frames: only what tests and `rtlm verify` ask to keep.
    const auto pixels = static_cast<std::uint64_t>(sc_.render.width) * static_cast<std::uint64_t>(sc_.render.height);
    const auto nf = static_cast<std::uint64_t>(frames);
    if (sc_.keep_images) memory_.add("kept_images", nf * pixels * 12u);
    if (sc_.record_samples)  // about ms_max samples a pixel, each a SampleRecord
      memory_.add("recorded_samples",
                  nf * pixels * static_cast<std::uint64_t>(std::ceil(sc_.render.ms_max)) * sizeof(tre::SampleRecord) +
                      pixels * sizeof(tre::AccumPixel));
    check_memory(ctx_.params, memory_);
    try {
      make_path();
    } catch (const tlm::ConfigError&) {
      throw;
    } catch (const tlm::Interrupted&) {
      throw;
    } catch (const std::exception& e) {
      throw tlm::ConfigError(fmt::format("tre.path: {}", e.what()));
    }
    sc_.frames_dir = out;
    server_ = std::make_unique<tre::TreServer>(ctx_, *cell_, map_, layout_, sc_, [this](int f) { return pose(f); });
    if (verifying_)
      server_->on_rendered = [this](int f, const tre::AccumPixel* a) {
        if (f == 0)
          accum0_.assign(a, a + static_cast<std::size_t>(sc_.render.width) * static_cast<std::size_t>(sc_.render.height));
      };
    // Check the first frames' views before any simulated time passes (a clear error up front);
    // the server checks every frame's as it prepares it, with the same message and exit code 2.
    const int checked = std::min(frames, kViewsCheckedUpFront);
    for (int f = 0; f < checked; ++f) {
      tlm::checkpoint("checking every frame's view", static_cast<double>(f) / checked);  // Ctrl-C / SIGTERM
      const tre::View v(pose(f), sc_.render.width, sc_.render.height, sc_.render.fov_y_deg * kDeg);
      try {
        (void)tre::plan_frame(v, sc_.render, map_, 1, f, sc_.prep);
      } catch (const tre::ViewError& e) {
        throw tlm::ConfigError(fmt::format("frame {}: view rejected: {}", f, e.what()));
      }
    }
    server_->start(frames);
  }

  tlm::Co<void> frame(int index) override {
    while (server_->delivered() < index + 1) co_await server_->delivered_event();
    if (index == frames_ - 1 && g5_enable_) run_g5();
  }

  nlohmann::json summary() const override {
    nlohmann::json j;
    const double hz = static_cast<double>(cell_->core_hz());
    j["clock_hz"] = cell_->core_hz();
    j["chips"] = cell_->chips();
    j["levels"] = {{"cores", to_string(cell_->fidelity())}, {"interconnect", to_string(cell_->interconnect_fidelity())}};
    if (!server_) return j;  // stopped in prepare() before the server existed: nothing ran
    j["ray_spes"] = server_->ray_spes();
    j["compression_spe"] = server_->compression_spe() ? server_->compression_spe()->name() : "";
    j["map"] = {{"width", info_.width},
                {"height", info_.height},
                {"spacing_m", info_.spacing_m},
                {"source", info_.source},
                {"crop", {info_.crop.x, info_.crop.y, info_.crop.w, info_.crop.h}},
                {"bytes", layout_.map_pitch * static_cast<std::uint64_t>(info_.height) * 4u}};
    j["render"] = {{"width", sc_.render.width},
                   {"height", sc_.render.height},
                   {"visibility_steps", sc_.render.visibility_steps},
                   {"multisampling", fmt::format("{} x ({}-{} dynamic)", sc_.render.ms_horizontal, sc_.render.ms_min,
                                                 sc_.render.ms_max)}};
    // Pipeline: throughput from the steady-state delivery interval, latency per frame
    // (gathered as frames are delivered: tre::PipelineSummary).
    const tre::PipelineSummary& ps = server_->pipeline();
    const int n = ps.frames;
    double interval = 0;
    if (n >= 2) interval = (ps.last.delivered - ps.first.delivered).to_seconds() / (n - 1);
    else if (n == 1) interval = (ps.first.delivered - ps.first.prep_begin).to_seconds();
    j["pipeline"] = {{"frames", n},
                     {"throughput_fps", interval > 0 ? nlohmann::json(1.0 / interval) : nlohmann::json(nullptr)},
                     {"throughput_definition",
                      "1 / frame_interval_s: the steady-state rate, (last - first delivery) / (frames - 1), without "
                      "the pipeline's fill; what relative_rate_vs_g5 uses (report.json's fps is frames / sim_time_s)"},
                     {"frame_interval_s", interval},
                     {"latency_s_median", ps.latency.median()},
                     {"stage_s_median",
                      {{"prep", ps.prep.median()}, {"render", ps.render.median()}, {"compress", ps.compress.median()},
                       {"deliver", ps.deliver.median()}}},
                     {"holes_frame0", n == 0 ? 0 : ps.first.holes},
                     {"blocks_frame0", n == 0 ? 0 : ps.first.blocks},
                     {"stream_bytes_frame0", n == 0 ? 0 : ps.first.stream_bytes}};
    if (!ps.latency.exact())
      j["pipeline"]["medians_note"] = fmt::format("over {} of the {} frames, evenly spaced (tlm/median_sample.hpp)",
                                                  ps.latency.kept(), n);
    // Ray SPEs.
    const double sim_s = ctx_.sim.now().to_seconds();
    nlohmann::json spes = nlohmann::json::array();
    std::uint64_t instr = 0, cycles = 0, foot = 0, accum = 0, elems = 0, samples = 0;
    tre::CutCounters cuts;
    std::uint32_t peak = 0;
    for (const auto& k : server_->kernels()) {
      const auto& st = k->stats();
      const auto& spe = const_cast<tre::RayKernel&>(*k).spe();
      const double busy = spe.cycles() / hz;
      spes.push_back({{"spe", spe.name()},
                      {"utilisation", sim_s > 0 ? busy / sim_s : 0.0},
                      {"cycles", spe.cycles()},
                      {"instructions", st.instructions},
                      {"blocks", st.cuts.blocks}});
      instr += st.instructions;
      cycles += spe.cycles();
      foot += st.footprint_bytes;
      accum += st.accum_bytes;
      elems += st.list_elements;
      cuts += st.cuts;
      peak = std::max(peak, st.peak_buffer_bytes);
    }
    samples = cuts.terrain + cuts.sky;
    j["spe"] = spes;
    j["ray_kernel"] = {{"cpi", instr ? static_cast<double>(cycles) / static_cast<double>(instr) : 0.0},
                       {"cpi_published", {0.70, 0.80}},
                       {"instructions", instr},
                       {"samples", samples},
                       {"samples_per_pixel",
                        n ? static_cast<double>(samples) / n / (sc_.render.width * sc_.render.height) : 0.0},
                       {"terrain_samples", cuts.terrain},
                       {"sky_samples", cuts.sky},
                       {"lockstep_iterations", cuts.lockstep},
                       {"dropped_samples", cuts.dropped}};
    const auto& ls_spe = const_cast<tre::RayKernel&>(*server_->kernels().front()).spe();
    const cell::LsUsage u = ls_spe.ls_usage();
    j["local_store"] = {{"code_bytes", u.code},
                        {"stack_bytes", u.stack},
                        {"buffer_bytes", u.buffer},
                        {"buffer_peak_frame_bytes", peak},
                        {"published_kb", {{"code", 30}, {"buffers", 212}, {"stack", 5}}}};
    const nlohmann::json stats = ctx_.stats.to_json();
    double xdr_bytes = 0, ring_util = 0;
    int rings = 0;
    for (int c = 0; c < cell_->chips(); ++c) {
      for (int ch = 0; ch < 2; ++ch) xdr_bytes += stat(stats, fmt::format("cell.chip{}.xdr.channel{}.bytes", c, ch));
      for (int r = 0; r < 4; ++r, ++rings) ring_util += stat(stats, fmt::format("cell.chip{}.eib.ring{}.utilisation", c, r));
    }
    j["dma"] = {{"footprint_bytes", foot}, {"accumulation_bytes_each_way", accum}, {"list_elements", elems}};
    j["xdr"] = {{"bytes", xdr_bytes},
                {"utilisation", sim_s > 0 ? xdr_bytes / (sim_s * 25.6e9 * cell_->chips()) : 0.0},
                {"peak_bytes_per_s_per_chip", 25.6e9}};
    j["eib"] = {{"ring_utilisation_mean", rings ? ring_util / rings : 0.0}};
    if (g5_) {
      j["g5"] = *g5_;
      const double g5_s = (*g5_)["frame_s"].get<double>();
      j["relative_rate_vs_g5"] = interval > 0 ? nlohmann::json(g5_s / interval) : nlohmann::json(nullptr);
    } else {
      j["relative_rate_vs_g5"] = nullptr;
    }
    j["published_relative_rate"] = {{"g5", 1}, {"cell_2.4GHz_UP", 36}, {"cell_3.2GHz_UP", 50}};
    return j;
  }

  void enable_verification() override {
    verifying_ = true;
    sc_.record_samples = true;
    sc_.keep_images = true;
  }

  nlohmann::json verify(const std::filesystem::path& dir) override {
    // A host copy of the map with contiguous rows (Embree's vertex grid, the reference renderer).
    scenes::Terrain t;
    t.info = info_;
    t.texels.resize(static_cast<std::size_t>(info_.width) * static_cast<std::size_t>(info_.height));
    for (int y = 0; y < info_.height; ++y)
      std::memcpy(t.texels.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(info_.width),
                  map_.texels + static_cast<std::size_t>(y) * map_.pitch, static_cast<std::size_t>(info_.width) * 4u);
    golden::EmbreeDevice dev;
    golden::EmbreeHeightfield hf(dev, t.info, t.texels.data());
    golden::VerifyOptions o;
    const auto& samples = server_->samples();
    const golden::VerifyResult r = golden::verify_samples(hf, samples, o);
    nlohmann::json j = golden::to_json(r);
    j["goal_agreement"] = 0.999;
    j["frames"] = server_->delivered();
    // Images: the kernel's frame 0 before compression, the client's decoded frame 0, and the
    // plain reference renderer (one ray per pixel through Embree, the same shader).
    const tre::View v(pose(0), sc_.render.width, sc_.render.height, sc_.render.fov_y_deg * kDeg);
    const scenes::Image kernel = tre::normalise_accum(accum0_, sc_.render.width, sc_.render.height);
    const scenes::Image reference =
        golden::render_reference(hf, t, v, sc_.kernel.shade, static_cast<float>(sc_.render.visibility_steps));
    scenes::write_png(dir / "uncompressed.png", kernel);
    scenes::write_png(dir / "reference.png", reference);
    const scenes::TilePsnr worst = scenes::worst_tile(kernel, reference);
    j["image_vs_reference"] = {{"psnr_db", scenes::psnr(kernel, reference)},
                               {"worst_tile", {{"x", worst.x}, {"y", worst.y}, {"psnr_db", worst.psnr}}}};
    if (!server_->images().empty()) {
      const scenes::Image& decoded = server_->images().front();
      const scenes::TilePsnr wc = scenes::worst_tile(decoded, kernel);
      j["compressed_vs_uncompressed"] = {{"psnr_db", scenes::psnr(decoded, kernel)},
                                         {"worst_tile", {{"x", wc.x}, {"y", wc.y}, {"psnr_db", wc.psnr}}},
                                         {"stream_bytes", server_->pipeline().first.stream_bytes}};
    }
    j["pass"] = r.agreement >= 0.999;
    return j;
  }

  std::vector<std::string> write_outputs(const std::filesystem::path& dir) override {
    std::vector<std::string> out;
    (void)dir;
    if (!server_) return out;  // stopped in prepare() before the server existed
    for (int f = 0; f < server_->delivered(); ++f) out.push_back(tre::Client::frame_file_name(static_cast<std::uint32_t>(f)));
    return out;
  }

  tre::TreServer& server() { return *server_; }
  const MapView& map() const { return map_; }
  const tre::ServerConfig& config() const { return sc_; }
  MemoryEstimate memory_estimate() const override { return memory_; }
  scenes::CameraPose pose(int f) const {
    if (path_kind_ == "fixed") return cam_;
    if (flight_) return flight_->at(flight_->start() + f / fps_);
    return path_.at(path_.start() + f / fps_);
  }

 private:
  void load_map() {
    std::uint8_t* base = cell_->all_memory().data() + layout_.map_ea;
    auto* texels = reinterpret_cast<scenes::Texel*>(base);
    const std::size_t w = static_cast<std::size_t>(info_.width), pitch = layout_.map_pitch;
    if (source_ == "procedural") {
      scenes::generate_fractal(fp_, info_.crop, texels);  // rows w apart
    } else {
      std::memcpy(texels, loaded_.texels.data(), loaded_.bytes());
      loaded_ = scenes::Terrain{};
    }
    if (pitch != w)  // spread the rows to the 16-byte pitch, last row first
      for (std::size_t y = static_cast<std::size_t>(info_.height); y-- > 0;)
        std::memmove(texels + y * pitch, texels + y * w, w * 4u);
  }

  void make_path() {
    if (path_kind_ == "fixed") {
      if (cam_.eye.x >= 0 && cam_.eye.y >= 0 && cam_.eye.x <= info_.width - 1 && cam_.eye.y <= info_.height - 1)
        cam_.eye.z = tre::surface_height(map_, cam_.eye.x, cam_.eye.y) + altitude_;
      else
        cam_.eye.z = altitude_;
      return;
    }
    if (path_kind_ == "keyframes") {
      nlohmann::json j;
      std::string where;
      if (!keyframes_file_.empty()) {
        where = keyframes_file_;
        const std::string text = tlm::read_text_file(keyframes_file_, "tre.path.keyframes_file");
        try {
          j = nlohmann::json::parse(text);
        } catch (const std::exception& e) {
          throw tlm::ConfigError(fmt::format("{}: not JSON: {}", keyframes_file_, e.what()));
        }
      } else if (!keyframes_inline_.empty()) {
        where = "tre.path.keyframes";
        try {
          j = nlohmann::json::parse(keyframes_inline_);
        } catch (const std::exception& e) {
          throw tlm::ConfigError(fmt::format("tre.path.keyframes: not JSON: {}", e.what()));
        }
      } else {
        throw tlm::ConfigError("tre.path.kind = keyframes needs tre.path.keyframes_file or tre.path.keyframes");
      }
      path_ = scenes::CameraPath::from_keyframes(scenes::parse_keyframes(j, where));
      return;
    }
    rp_.duration_s = std::max(2.0, (frames_ + 2) / fps_);
    rp_.max_pitch = std::max(rp_.max_pitch, rp_.pitch);
    // Flown as the frames ask for it (CameraPath::random_smooth's path, without holding it).
    flight_.emplace(path_seed_, info_, map_.texels, map_.pitch, rp_);
  }

  void run_g5() {
    g5::G5Core core(g5p_);
    const tre::View v(pose(0), sc_.render.width, sc_.render.height, sc_.render.fov_y_deg * kDeg);
    const tre::G5Frame g = tre::run_g5_frame(v, sc_.render, map_, sc_.kernel.shade, sc_.kernel.mix, sc_.prep, core);
    g5_ = nlohmann::json{{"frame_s", g.seconds},
                         {"fps", g.seconds > 0 ? 1.0 / g.seconds : 0.0},
                         {"instructions", g.instructions},
                         {"stall_cycles", g.stall_cycles},
                         {"l1_misses", g.l1_misses},
                         {"l2_misses", g.l2_misses},
                         {"accesses", g.accesses},
                         {"clock_hz", g5p_.clock_hz}};
  }

  ModelContext& ctx_;
  Fidelity fid_ = Fidelity::Lt;
  std::optional<AutoChoice> auto_;
  std::string source_;
  scenes::FractalParams fp_;
  scenes::HeightmapParams hp_;
  scenes::Terrain loaded_;
  scenes::TerrainInfo info_;
  tre::ServerConfig sc_;
  tre::Layout layout_;
  std::unique_ptr<cell::CellSystem> cell_;
  MapView map_;
  std::unique_ptr<tre::TreServer> server_;
  std::string path_kind_, keyframes_file_, keyframes_inline_;
  double fps_ = 30, altitude_ = 40;
  int frames_ = 1;
  std::uint64_t path_seed_ = 7;
  scenes::RandomPathParams rp_;
  scenes::CameraPath path_ = scenes::CameraPath::from_keyframes(
      {scenes::Keyframe{0.0, scenes::CameraPose{}}, scenes::Keyframe{1.0, scenes::CameraPose{}}});
  mutable std::optional<scenes::RandomFlight> flight_;  // tre.path.kind = random
  scenes::CameraPose cam_;
  MemoryEstimate memory_;
  bool g5_enable_ = true;
  g5::G5Params g5p_;
  std::optional<nlohmann::json> g5_;
  bool verifying_ = false;
  std::vector<tre::AccumPixel> accum0_;
};

}  // namespace

PlatformInfo tre_platform_info() {
  PlatformInfo info;
  info.name = "tre";
  info.description = "IBM's Terrain Rendering Engine on the Cell model (PPE prep, SPE ray kernels, compression SPE, client)";
  info.levels = {Fidelity::Functional, Fidelity::Lt, Fidelity::At};
  info.build = [levels = info.levels](ModelContext& ctx, const FidelityRequest& fidelity) {
    const PlatformInfo self{"tre", "", levels, {}};
    return std::unique_ptr<Platform>(new TrePlatform(ctx, self, fidelity));
  };
  return info;
}

}  // namespace rtlm
