// The end-to-end IR-RT flow (`mpbr-ir-rt`, mpbr.mode = ir-rt) through the rtlm command: the
// camera image -> INT8 inference on the systolic array model -> decoded maps -> clustering ->
// RT of the torus knot -> composite. Checks the report's stages add up, the INT8 maps stay
// close to the FP32 reference's, the inferred maps are written, and the errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <utility>

#include "verification/support/rtlm_cli.hpp"

namespace {

using rtlm::testing::read_json;
using rtlm::testing::run_rtlm;
using rtlm::testing::scratch;

// One run per test process, shared by the report checks (a few seconds in release). CTest runs
// each test in its own process, in parallel: the directory is named after the first test
// that asks, so no two processes share one.
const std::filesystem::path& run_dir() {
  static const std::filesystem::path dir =
      scratch(std::string("mpbr_ir_rt_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  return dir;
}

const nlohmann::json& ir_rt_report() {
  static const nlohmann::json report = [] {
    const auto& dir = run_dir();
    const auto r = run_rtlm("run mpbr-ir-rt --fidelity lt --set mpbr.ir.compare_render=true --out " + (dir / "out").string(), dir);
    EXPECT_EQ(r.code, 0) << r.err;
    return read_json(dir / "out" / "report.json");
  }();
  return report;
}

TEST(MpbrIrRt, StagesAddUpToTheEndToEndFrame) {
  const nlohmann::json& rep = ir_rt_report();
  ASSERT_TRUE(rep.contains("summary")) << rep.dump();
  const auto& s = rep["summary"];
  EXPECT_EQ(s["mode"], "ir-rt");
  const auto& x = s["ir_rt"];
  const double ir = x["ir"]["time_s"].get<double>(), rt = x["rt"]["time_s"].get<double>();
  EXPECT_GT(ir, 0);
  EXPECT_GT(rt, 0);
  EXPECT_NEAR(x["end_to_end"]["time_s"].get<double>(), ir + rt, 1e-12);
  EXPECT_NEAR(x["end_to_end"]["fps"].get<double>(), 1.0 / (ir + rt), 1e-9);
  // The runner's simulated frame time is the IR wait plus the RT array's cycles (to the
  // femtosecond rounding of the two clocks).
  EXPECT_NEAR(rep["sim_time_per_frame_s"].get<double>(), ir + rt, 1e-8);
  EXPECT_NEAR(x["end_to_end"]["energy_per_frame_j"].get<double>(),
              x["ir"]["energy_j"].get<double>() + x["rt"]["energy_j"].get<double>(), 1e-15);
  EXPECT_NEAR(s["energy_per_frame_j"].get<double>(), x["end_to_end"]["energy_per_frame_j"].get<double>(), 1e-15);
  // IR: the network's MACs on the 96 MACs of the array; utilisation from those.
  const double macs = x["network"]["macs"].get<double>(), cycles = x["ir"]["cycles"].get<double>();
  EXPECT_GT(macs, 1e6);
  EXPECT_NEAR(x["ir"]["utilisation"].get<double>(), macs / (96.0 * cycles), 1e-9);
  double layer_macs = 0, layer_cycles = 0;
  for (const auto& l : x["ir"]["layers"]) {
    layer_macs += l["macs"].get<double>();
    layer_cycles += l["cycles"].get<double>();
  }
  EXPECT_EQ(layer_macs, macs);
  EXPECT_EQ(layer_cycles, cycles);
  // Clock gating saves power in IR mode; the mode switch is reported apart, not in the frame.
  EXPECT_LT(x["ir"]["power_mw"].get<double>(), x["ir"]["ungated_power_mw"].get<double>());
  EXPECT_GT(x["mode_switch"]["time_s"].get<double>(), 0);
}

TEST(MpbrIrRt, Int8MapsStayCloseToTheFp32Reference) {
  const auto& x = ir_rt_report()["summary"]["ir_rt"];
  const auto& q = x["accuracy"]["int8_vs_fp32"];
  // Bounds about twice the errors measured with the committed network (docs/mpbr-ir-rt.md:
  // lighting 10.5 %, albedo 3.2 %, normal 5.2 %, depth 1.9 %), and below the network's own
  // error against the exact maps: quantisation must not be what limits the maps.
  const std::pair<const char*, double> bound[] = {
      {"lighting_pct", 20.0}, {"albedo_pct", 7.0}, {"normal_pct", 10.0}, {"depth_pct", 4.0}};
  for (const auto& [m, b] : bound) {
    EXPECT_LT(q[m].get<double>(), b) << m;
    EXPECT_GT(q[m].get<double>(), 0.0) << m;  // INT8 is not the FP32 net: some error must show
    EXPECT_LT(q[m].get<double>(), x["accuracy"]["fp32_vs_exact"][m].get<double>()) << m;
  }
  const double ssim = x["render_vs_fp32_maps"]["ssim"].get<double>();
  EXPECT_GT(ssim, 0.99);  // measured 0.9974
  EXPECT_LE(ssim, 1.0);
  std::printf("[measured] INT8 vs FP32 maps: lighting %.3f %%, albedo %.3f %%, normal %.3f %%, depth %.3f %%; "
              "render SSIM %.5f\n",
              q["lighting_pct"].get<double>(), q["albedo_pct"].get<double>(), q["normal_pct"].get<double>(),
              q["depth_pct"].get<double>(), ssim);
}

TEST(MpbrIrRt, WritesTheInferredMaps) {
  ASSERT_TRUE(ir_rt_report().contains("outputs"));
  const auto dir = run_dir() / "out";
  for (const char* f : {"image.png", "ir/albedo.png", "ir/normal.png", "ir/depth.exr", "ir/lighting.exr"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
}

TEST(MpbrIrRt, Errors) {
  const auto dir = scratch("mpbr_ir_rt_errors");
  auto r = run_rtlm("run mpbr-synthetic --set mpbr.mode=ir-rt --out " + (dir / "a").string(), dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("mpbr.mode = ir-rt needs mpbr.workload.source = rt"), std::string::npos) << r.err;
  r = run_rtlm("run mpbr-ir-rt --set mpbr.ir.weights=no-such-net.json --out " + (dir / "b").string(), dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("mpbr.ir.weights"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no-such-net.json"), std::string::npos) << r.err;
  r = run_rtlm("run mpbr-ir-rt --set mpbr.ir.maps=float --out " + (dir / "c").string(), dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("mpbr.ir.maps"), std::string::npos) << r.err;
}

}  // namespace
