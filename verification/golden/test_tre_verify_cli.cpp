// `rtlm verify` on TRE scenes end to end: every sample the SPE ray kernels took, checked against
// Embree's grid geometry, on the views where vertical ray coherence could break (issue 4,
// "Where the method fails"): each renders correctly (>= 99.9 % agreement, every disagreement
// classified) or is rejected with a clear error (exit 2).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "verification/support/rtlm_cli.hpp"

namespace {

namespace fs = std::filesystem;

using rtlm::testing::run_rtlm;
using Result = rtlm::testing::CliResult;

fs::path scratch(const std::string& name) { return rtlm::testing::scratch("tre-verify-" + name); }

// Small and quick: a 384x384 procedural map, 160x90 frame, fixed camera.
const std::string kFrame =
    " --set tre.render.width=160 --set tre.render.height=90 --set tre.render.visibility_steps=300"
    " --set tre.shade.haze_steps=300 --set tre.g5.enable=false --set tre.path.kind=fixed";
const std::string kSmall = kFrame + " --set tre.map.width=384 --set tre.map.height=384";

nlohmann::json verify_ok(const std::string& name, const std::string& sets, const std::string& base = kSmall) {
  const fs::path d = scratch(name);
  const Result r = run_rtlm("verify tre-default --out " + d.string() + base + sets, d);
  EXPECT_EQ(r.code, 0) << r.err;
  nlohmann::json j;
  std::ifstream f(d / "verify.json");
  if (!f) {
    ADD_FAILURE() << "no verify.json: " << r.err;
    return j;
  }
  f >> j;
  EXPECT_GE(j["agreement"].get<double>(), 0.999) << name << ": " << j.dump();
  EXPECT_GT(j["rays"].get<long>(), 160 * 90) << name;
  // Every disagreement is classified.
  long classified = 0;
  for (const auto& [cls, n] : j["disagreements"].items()) classified += n.get<long>();
  EXPECT_EQ(classified, j["rays"].get<long>() - j["agree"].get<long>()) << name;
  EXPECT_TRUE(j["pass"].get<bool>());
  EXPECT_TRUE(fs::exists(d / "reference.png"));
  EXPECT_TRUE(fs::exists(d / "frame_0000.png"));
  return j;
}

void rejected(const std::string& name, const std::string& sets, const std::string& needle) {
  const fs::path d = scratch(name);
  const Result r = run_rtlm("verify tre-default --out " + d.string() + kSmall + sets, d);
  EXPECT_EQ(r.code, 2) << name << ": " << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << name << ": " << r.err;
}

TEST(TreVerifyCli, DefaultViewAgreesWithEmbreeAndTheReferenceRenderer) {
  const auto j = verify_ok("default", " --set tre.camera.pitch_deg=-12 --set tre.camera.yaw_deg=30");
  EXPECT_GT(j["image_vs_reference"]["psnr_db"].get<double>(), 25.0) << j.dump();
  EXPECT_GT(j["compressed_vs_uncompressed"]["psnr_db"].get<double>(), 30.0) << j.dump();
  EXPECT_GT(j["both_hit_same_cell"].get<long>(), 0);
  EXPECT_GT(j["both_miss"].get<long>(), 0);  // some sky
}

TEST(TreVerifyCli, LevelCameraUsesParallelCuts) { verify_ok("level", " --set tre.camera.pitch_deg=0"); }

TEST(TreVerifyCli, CameraLookingUpMarchesTowardsTheZenith) {
  verify_ok("up", " --set tre.camera.pitch_deg=20 --set tre.camera.altitude=3");
}

TEST(TreVerifyCli, CameraRollTiltsTheCuts) {
  verify_ok("roll", " --set tre.camera.roll_deg=35 --set tre.camera.pitch_deg=-15");
}

TEST(TreVerifyCli, SteepPitchJustOutsideTheLimitRenders) {
  // 45 deg field of view: the vanishing point leaves the screen below |pitch| = 67.5 deg.
  verify_ok("steep", " --set tre.camera.pitch_deg=-60 --set tre.camera.altitude=80");
}

TEST(TreVerifyCli, GrazingRaysOverFlatTerrain) {
  verify_ok("flat", " --set tre.map.relief_m=3 --set tre.camera.altitude=0.3 --set tre.camera.pitch_deg=0");
}

TEST(TreVerifyCli, RaysLeavingTheMapEdgeSeeSky) {
  const auto j = verify_ok("edge", " --set tre.camera.x=6 --set tre.camera.y=190 --set tre.camera.yaw_deg=170");
  EXPECT_GT(j["both_miss"].get<long>(), 0);
}

TEST(TreVerifyCli, ExtremeHeights) {
  verify_ok("extreme", " --set tre.map.relief_m=6400 --set tre.map.feature_m=3000 --set tre.camera.altitude=150");
}

TEST(TreVerifyCli, RealDemFromMatplotlib) {
  const std::string dem = std::string(RTLM_BINARY_DIR) + "/data/jacksboro_fault_dem.json";
  ASSERT_TRUE(fs::exists(dem)) << "the jacksboro_dem fixture did not run";
  verify_ok("dem", " --set tre.map.source=heightmap --set tre.map.file=" + dem +
                       " --set tre.camera.x=60 --set tre.camera.y=300 --set tre.camera.yaw_deg=-60"
                       " --set tre.camera.altitude=4 --set tre.camera.pitch_deg=-8",
            kFrame);
}

TEST(TreVerifyCli, ViewsTheMethodCannotRenderAreRejected) {
  rejected("down", " --set tre.camera.pitch_deg=-89", "vanishing point");
  rejected("upright", " --set tre.camera.pitch_deg=89", "vanishing point");
  rejected("below", " --set tre.camera.altitude=-5", "below the surface");
  rejected("outside", " --set tre.camera.x=-10", "outside");
  rejected("novis", " --set tre.render.visibility_steps=0", "visibility");
}

TEST(TreVerifyCli, PlatformsWithoutAGoldenCheckSaySo) {
  const fs::path d = scratch("example");
  const Result r = run_rtlm("verify example --out " + d.string(), d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("no golden check"), std::string::npos) << r.err;
}

}  // namespace
