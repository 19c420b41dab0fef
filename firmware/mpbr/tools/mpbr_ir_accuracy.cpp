// mpbr_ir_accuracy: accuracy of the IR network (docs/mpbr-ir-net.md) on held-out synthetic
// indoor scenes: per-map error of INT8 (ir::run_int8, the array's bit-exact arithmetic)
// against the FP32 reference, and of both against the scenes' exact maps.
//   mpbr_ir_accuracy --weights firmware/mpbr/ir_weights/ir_net.json --first-seed 9001 --count 16
#include <cstdint>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "firmware/mpbr/ir_net.hpp"
#include "firmware/mpbr/rt_kernel.hpp"
#include "scenes/mpbr/background.hpp"
#include "scenes/mpbr/procedural.hpp"

namespace {

using rtlm::mpbr::ir::MapErrors;

struct Mean {
  MapErrors sum;
  int n = 0;
  void add(const MapErrors& e) {
    sum.albedo += e.albedo;
    sum.normal += e.normal;
    sum.depth += e.depth;
    sum.lighting += e.lighting;
    sum.albedo_rmse += e.albedo_rmse;
    sum.normal_angle_deg += e.normal_angle_deg;
    sum.depth_abs_rel += e.depth_abs_rel;
    sum.lighting_log_rmse += e.lighting_log_rmse;
    ++n;
  }
  nlohmann::json json() const {
    const double k = n ? 1.0 / n : 0.0;
    return {{"lighting_log_pct", sum.lighting * k}, {"albedo_log_pct", sum.albedo * k},
            {"normal_log_pct", sum.normal * k},     {"depth_log_pct", sum.depth * k},
            {"albedo_rmse", sum.albedo_rmse * k},   {"normal_angle_deg", sum.normal_angle_deg * k},
            {"depth_abs_rel", sum.depth_abs_rel * k}, {"lighting_log_rmse", sum.lighting_log_rmse * k},
            {"images", n}};
  }
};

// The RT render (firmware/mpbr/rt_kernel, 64-bit datapath) of `object` inserted into the
// scene's camera image with the given maps, placed on the scene's true floor.
rtlm::scenes::Image render(const rtlm::scenes::mpbr::SyntheticScene& sc, rtlm::scenes::mpbr::BackgroundMaps maps,
                           const rtlm::scenes::mpbr::Mesh& object) {
  rtlm::scenes::mpbr::PlacementParams pp;
  const auto scene = rtlm::mpbr::make_rt_scene(std::move(maps), sc.camera_image, sc.floor, object, pp, {},
                                               rtlm::mpbr::PartitionParams{});
  const rtlm::mpbr::RtKernel k(scene, {}, rtlm::mpbr::PcuParams{}, rtlm::mpbr::PpcdParams{});
  return k.render(false).image;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Accuracy of the Mobile-PBR IR network: INT8 vs FP32 and both vs the exact maps of held-out "
               "synthetic indoor scenes (per-map relative log-encoded L2 error, percent)"};
  std::string weights = "firmware/mpbr/ir_weights/ir_net.json", json_out;
  std::uint64_t first = 9001, count = 16;
  int width = 640, height = 480;
  app.add_option("--weights", weights, "weight file (scripts/train_ir_net.py)");
  app.add_option("--first-seed", first, "first held-out scene seed (training used 1000-1159)")
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 62));
  app.add_option("--count", count, "number of scenes")->check(CLI::Range(std::uint64_t{1}, std::uint64_t{10000}));
  app.add_option("--width", width, "image width (a multiple of the network's downsampling)")->check(CLI::Range(16, 8192));
  app.add_option("--height", height, "image height")->check(CLI::Range(16, 8192));
  app.add_option("--json", json_out, "also write the table as JSON");
  std::uint64_t rt_count = 0;
  std::string object = "builtin:torus-knot";
  app.add_option("--rt-count", rt_count, "also render the object into the first N scenes with FP32, INT8 and exact "
                                         "maps (RT kernel) and report SSIM")
      ->check(CLI::Range(std::uint64_t{0}, std::uint64_t{1000}));
  app.add_option("--object", object, "object for --rt-count (a built-in name)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  rtlm::mpbr::ir::IrNet net;
  try {
    net = rtlm::mpbr::ir::load_ir_net(weights);
  } catch (const std::exception& e) {
    std::cerr << "mpbr_ir_accuracy: " << e.what() << "\n";
    return 2;
  }
  Mean fp_truth, q_truth, q_fp;
  nlohmann::json rt = nlohmann::json::array();
  try {
    for (std::uint64_t s = 0; s < count; ++s) {
      rtlm::scenes::mpbr::SyntheticParams p;
      p.seed = first + s;
      p.width = width;
      p.height = height;
      const auto sc = rtlm::scenes::mpbr::synthetic_indoor(p);
      const auto fp = rtlm::mpbr::ir::infer_fp32(net, sc.camera_image, p.camera);
      const auto q = rtlm::mpbr::ir::infer_int8(net, sc.camera_image, p.camera);
      fp_truth.add(rtlm::mpbr::ir::map_errors(fp, sc.maps));
      q_truth.add(rtlm::mpbr::ir::map_errors(q, sc.maps));
      q_fp.add(rtlm::mpbr::ir::map_errors(q, fp));
      if (s < rt_count) {
        const auto mesh = rtlm::scenes::mpbr::builtin_object(object);
        const auto r_truth = render(sc, sc.maps, mesh), r_fp = render(sc, fp, mesh), r_q = render(sc, q, mesh);
        rt.push_back({{"seed", p.seed},
                      {"ssim_int8_vs_fp32", rtlm::scenes::ssim(r_q, r_fp)},
                      {"ssim_fp32_vs_truth", rtlm::scenes::ssim(r_fp, r_truth)},
                      {"ssim_int8_vs_truth", rtlm::scenes::ssim(r_q, r_truth)},
                      {"psnr_int8_vs_fp32", rtlm::scenes::psnr(r_q, r_fp)}});
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "mpbr_ir_accuracy: " << e.what() << "\n";
    return 1;
  }
  const nlohmann::json j = {{"weights", weights},
                            {"seeds", {first, first + count - 1}},
                            {"size", {height, width}},
                            {"macs", net.macs(height, width)},
                            {"fp32_vs_truth", fp_truth.json()},
                            {"int8_vs_truth", q_truth.json()},
                            {"int8_vs_fp32", q_fp.json()},
                            {"rt_render", rt}};
  fmt::print("IR network {} on seeds {}-{} at {}x{} ({} MAC per frame); mean over {} images\n", weights, first,
             first + count - 1, height, width, net.macs(height, width), count);
  fmt::print("| comparison | lighting % | albedo % | normal % | depth % | albedo RMSE | normal deg | depth abs rel | ln lighting RMSE |\n");
  fmt::print("|---|---|---|---|---|---|---|---|---|\n");
  for (const char* k : {"int8_vs_fp32", "fp32_vs_truth", "int8_vs_truth"}) {
    const auto& r = j[k];
    fmt::print("| {} | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.4f} | {:.2f} | {:.4f} | {:.4f} |\n", k,
               r["lighting_log_pct"].get<double>(), r["albedo_log_pct"].get<double>(),
               r["normal_log_pct"].get<double>(), r["depth_log_pct"].get<double>(), r["albedo_rmse"].get<double>(),
               r["normal_angle_deg"].get<double>(), r["depth_abs_rel"].get<double>(),
               r["lighting_log_rmse"].get<double>());
  }
  for (const auto& r : rt)
    fmt::print("RT render ({}) seed {}: SSIM INT8 vs FP32 maps {:.4f} (PSNR {:.1f} dB), FP32 vs exact maps {:.4f}, "
               "INT8 vs exact maps {:.4f}\n",
               object, r["seed"].get<std::uint64_t>(), r["ssim_int8_vs_fp32"].get<double>(),
               r["psnr_int8_vs_fp32"].get<double>(), r["ssim_fp32_vs_truth"].get<double>(),
               r["ssim_int8_vs_truth"].get<double>());
  if (!json_out.empty()) {
    std::ofstream f(json_out);
    f << j.dump(1) << "\n";
    if (!f) {
      std::cerr << fmt::format("mpbr_ir_accuracy: cannot write '{}'\n", json_out);
      return 1;
    }
  }
  return 0;
}
