// `rtlm verify` and `rtlm run` on the Mobile-PBR ray-traced scenes end to end: every ray the PE
// kernel traced (primary, shadow, reflection, refraction) against Embree over the same
// triangles, the background rays against the depth-map mesh, the goal at 64 bits, the narrower
// datapaths, the Table II meshes from scenes/data/models, the fidelity levels and the errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "scenes/mpbr/background.hpp"
#include "verification/support/rtlm_cli.hpp"

namespace {

namespace fs = std::filesystem;
using rtlm::testing::read_json;
using rtlm::testing::run_rtlm;
using rtlm::testing::scratch;

// Small: the object fills 15 % of the view.
const std::string kSmall = " --set mpbr.object.view_share=0.15";
const std::string kModels = std::string(RTLM_SOURCE_DIR) + "/scenes/data/models";

nlohmann::json verify(const std::string& name, const std::string& scene, const std::string& sets,
                      int expect_code = 0) {
  const fs::path d = scratch("mpbr-verify-" + name);
  const auto r = run_rtlm("verify " + scene + " --out " + d.string() + kSmall + sets, d);
  EXPECT_EQ(r.code, expect_code) << name << ": " << r.err;
  nlohmann::json j = read_json(d / "verify.json");
  EXPECT_FALSE(j.empty()) << name << ": no verify.json: " << r.err;
  EXPECT_TRUE(fs::exists(d / "image.png")) << name;
  if (j.empty()) return j;
  long classified = 0;
  for (const auto& [cls, n] : j["disagreements"].items()) classified += n.get<long>();
  EXPECT_EQ(classified, j["rays"].get<long>() - j["agree"].get<long>()) << name;
  return j;
}

void expect_goal(const nlohmann::json& j, const std::string& name) {
  EXPECT_GE(j.value("agreement", 0.0), 0.9999) << name << ": " << j.dump().substr(0, 2000);
  EXPECT_EQ(j.value("unclassified", -1), 0) << name;
  EXPECT_TRUE(j.value("pass", false)) << name;
}

TEST(MpbrVerifyCli, DefaultSceneMeetsTheGoalAt64Bits) {
  const auto j = verify("default", "mpbr-default", "");
  expect_goal(j, "default");
  EXPECT_GT(j["rays"].get<long>(), 5000);
  for (const char* k : {"primary", "shadow", "reflection"})
    EXPECT_GT(j["by_kind"][k]["rays"].get<long>(), 0) << k;
  // Background rays: most reflections that hit the room land within 2 px of Embree's point on
  // the depth-map mesh; the ones the map cannot answer are counted.
  const auto& b = j["background_rays"];
  EXPECT_GT(b["rays"].get<long>(), 100);
  EXPECT_GT(b["hit"]["agreement"].get<double>(), 0.7) << b.dump().substr(0, 2000);
  EXPECT_TRUE(b.contains("unanswered"));
}

TEST(MpbrVerifyCli, SpheresRefractAndMeetTheGoal) {
  const auto j = verify("spheres", "mpbr-spheres", " --set mpbr.object.view_share=0.25");
  expect_goal(j, "spheres");
  EXPECT_GT(j["by_kind"]["refraction"]["rays"].get<long>(), 0);
}

// The mesh scenes find their meshes in the repository's scenes/data/models with no option.
TEST(MpbrVerifyCli, TableIIMeshFromTheRepositoryAssets) {
  ASSERT_TRUE(fs::exists(kModels + "/stanford-bunny.obj")) << kModels;
  const auto j = verify("bunny", "mpbr-stanford-bunny", "");
  expect_goal(j, "bunny");
}

TEST(MpbrVerifyCli, NarrowDatapathsAreMeasuredNotJudged) {
  const auto j64 = verify("w64", "mpbr-default", "");
  const auto j32 = verify("w32", "mpbr-default", " --set mpbr.pe.width=32");
  const auto j48 = verify("w48", "mpbr-default", " --set mpbr.pe.width=48");
  EXPECT_EQ(j32["width_bits"].get<int>(), 32);
  EXPECT_TRUE(j32["goal_agreement"].is_null());
  EXPECT_TRUE(j32.value("pass", false));
  EXPECT_LE(j32["agreement"].get<double>(), j64["agreement"].get<double>());
  EXPECT_LE(j32["agreement"].get<double>(), j48["agreement"].get<double>() + 1e-9);
  EXPECT_LT(j32["agreement"].get<double>(), 0.9999);  // 32 bits visibly degrade (published)
}

TEST(MpbrRunCli, EveryFidelityLevelRunsTheSameTasks) {
  const std::string set = " --set mpbr.object.view_share=0.08 -q";
  long tasks = -1;
  double cycles_at = 0, cycles_cycle = 0, cycles_lt = 0, cycles_fn = 0;
  for (const char* level : {"functional", "lt", "at", "cycle"}) {
    const fs::path d = scratch(std::string("mpbr-run-") + level);
    const auto r = run_rtlm("run mpbr-default --out " + d.string() + " --fidelity " + level + set, d);
    ASSERT_EQ(r.code, 0) << level << ": " << r.err;
    const auto rep = read_json(d / "report.json");
    EXPECT_EQ(rep["fidelity"], level);
    const auto& s = rep["summary"];
    const long t = s["workload"]["tasks_per_frame"].get<long>();
    if (tasks < 0) tasks = t;
    EXPECT_EQ(t, tasks) << level;
    EXPECT_GT(s["fps"].get<double>(), 0.0) << level;
    EXPECT_TRUE(fs::exists(d / "image.png"));
    const double c = s["frame_cycles"].get<double>();
    if (std::string(level) == "functional") cycles_fn = c;
    if (std::string(level) == "lt") cycles_lt = c;
    if (std::string(level) == "at") cycles_at = c;
    if (std::string(level) == "cycle") cycles_cycle = c;
  }
  EXPECT_EQ(cycles_at, cycles_cycle);  // the event-skipping RTTC is exact
  EXPECT_LE(cycles_fn, cycles_lt);
  EXPECT_LE(cycles_fn, cycles_at);
}

TEST(MpbrRunCli, BackgroundFromMapFiles) {
  // The synthetic room's maps written as PNG + EXR files, found under --assets: the same
  // render as the built-in background up to the files' 8-bit albedo/normal quantisation.
  namespace sm = rtlm::scenes::mpbr;
  const fs::path assets = scratch("mpbr-files-assets");
  const sm::SyntheticScene sc = sm::synthetic_indoor({});
  sm::write_background({assets / "albedo.png", assets / "normal.png", assets / "depth.exr", assets / "lighting.exr"},
                       sc.maps);
  const fs::path d = scratch("mpbr-files"), b = scratch("mpbr-files-builtin");
  const std::string files = " --set mpbr.background.source=files --set mpbr.background.albedo=albedo.png"
                            " --set mpbr.background.normal=normal.png --set mpbr.background.depth=depth.exr"
                            " --set mpbr.background.lighting=lighting.exr --set mpbr.object.view_share=0.1 -q";
  const auto r = run_rtlm("run mpbr-default --out " + d.string() + " --assets " + assets.string() + files, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rb = run_rtlm("run mpbr-default --out " + b.string() + " --set mpbr.object.view_share=0.1 -q", b);
  ASSERT_EQ(rb.code, 0) << rb.err;
  const auto rep = read_json(d / "report.json"), ref = read_json(b / "report.json");
  EXPECT_EQ(rep["summary"]["workload"]["background"]["source"], "files");
  EXPECT_TRUE(fs::exists(d / "image.png"));
  const double px = rep["summary"]["workload"]["kernel"]["object_pixels"].get<double>();
  const double px_ref = ref["summary"]["workload"]["kernel"]["object_pixels"].get<double>();
  EXPECT_NEAR(px, px_ref, 0.05 * px_ref);  // the floor found in the maps places it the same way
  // A missing map file is named.
  const fs::path e = scratch("mpbr-files-missing");
  const auto rm = run_rtlm("run mpbr-default --out " + e.string() + " --assets " + e.string() + files, e);
  EXPECT_EQ(rm.code, 2) << rm.err;
  EXPECT_NE(rm.err.find("albedo.png"), std::string::npos) << rm.err;
}

TEST(MpbrRunCli, ErrorsNameTheProblem) {
  struct Case {
    std::string name, args, needle;
    int code;
  };
  const std::vector<Case> cases = {
      {"missing-mesh", "run mpbr-default --set mpbr.object.mesh=no-such-mesh.obj", "mpbr.object.mesh", 2},
      {"bad-builtin", "run mpbr-default --set mpbr.object.mesh=builtin:dragon", "builtin:torus-knot", 2},
      {"files-unset", "run mpbr-default --set mpbr.background.source=files", "mpbr.background.albedo", 2},
      {"verify-synthetic", "verify mpbr-synthetic", "mpbr.workload.source = rt", 2},
      {"bad-fanout", "run mpbr-default --set mpbr.partition.fanout=6", "power of two", 2},
      {"bad-width", "run mpbr-default --set mpbr.pe.width=200", "mpbr.pe.width", 2},
  };
  for (const Case& c : cases) {
    const fs::path d = scratch("mpbr-err-" + c.name);
    const auto r = run_rtlm(c.args + " --out " + d.string(), d);
    EXPECT_EQ(r.code, c.code) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.name << ": " << r.err;
  }
}

}  // namespace
