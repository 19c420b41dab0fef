// `--fidelity auto --tolerance E`: the bounds file parser, the choice per tolerance, the
// report's fidelity_auto record, the errors (exit code 2) and determinism.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "models/platforms/auto_fidelity.hpp"
#include "tlm/config.hpp"
#include "verification/support/rtlm_cli.hpp"

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using rtlm::choose;
using rtlm::FidelityBounds;
using rtlm::testing::slurp;
using Result = rtlm::testing::CliResult;

namespace {

// A bounds file of two classes: one with a ladder of configurations, one without its reference.
const char* kBounds = R"json({
  "generated": {"command": "test"},
  "classes": {
    "demo/shared": {
      "platform": "demo",
      "reference": {"a": "at", "b": "at"},
      "configs": [
        {"levels": {"a": "at", "b": "at"}, "error": 0, "host_ratio": 1, "scenes": ["s1"], "command": "x"},
        {"levels": {"a": "at", "b": "lt"}, "error": 0.004, "host_ratio": 0.9, "scenes": ["s1"]},
        {"levels": {"a": "lt", "b": "lt"}, "error": 0.03, "host_ratio": 0.2, "scenes": ["s1", "s2"]},
        {"levels": {"a": "functional", "b": "functional"}, "error": 1, "host_ratio": 0.1}
      ]
    },
    "demo/partial": {
      "platform": "demo",
      "reference": {"a": "cycle"},
      "configs": [
        {"levels": {"a": "lt"}, "error": 0.08, "host_ratio": 0.1},
        {"levels": {"a": "functional"}, "error": 0.5, "host_ratio": 0.05}
      ]
    }
  }
})json";

std::string level(const rtlm::AutoChoice& c, const std::string& comp) { return c.components.at(comp).level; }

fs::path scratch(const std::string& name) { return rtlm::testing::scratch("auto_fidelity/" + name); }

// `ENV rtlm ARGS -q --out DIR`.
Result run_rtlm(const std::string& args, const fs::path& dir, const std::string& env = "") {
  return rtlm::testing::run_rtlm(args + " -q --out " + dir.string(), dir, env);
}

nlohmann::json report(const fs::path& dir) { return nlohmann::json::parse(slurp(dir / "report.json")); }

}  // namespace

TEST(AutoFidelity, PicksTheCheapestConfigurationWithinEachTolerance) {
  const auto db = FidelityBounds::parse(kBounds, "test");
  // 0: only exact configurations; the reference is the only one.
  auto c = choose(db, "demo/shared", 0.0, {});
  EXPECT_EQ(level(c, "a"), "at");
  EXPECT_EQ(level(c, "b"), "at");
  EXPECT_EQ(*c.bound, 0.0);
  // Per component: at cores over an lt part.
  c = choose(db, "demo/shared", 0.01, {});
  EXPECT_EQ(level(c, "a"), "at");
  EXPECT_EQ(level(c, "b"), "lt");
  EXPECT_DOUBLE_EQ(*c.bound, 0.004);
  EXPECT_DOUBLE_EQ(*c.host_ratio, 0.9);
  c = choose(db, "demo/shared", 0.03, {});  // the bound is inclusive
  EXPECT_EQ(level(c, "a"), "lt");
  EXPECT_THAT(c.reason, HasSubstr("s1, s2"));
  c = choose(db, "demo/shared", 1.0, {});
  EXPECT_EQ(level(c, "a"), "functional");
}

TEST(AutoFidelity, UnmeasuredClassFallsBackToTheMostDetailedLevel) {
  const auto db = FidelityBounds::parse(kBounds, "test");
  const auto c = choose(db, "demo/unknown", 0.5, {{"a", "cycle"}, {"b", "at"}});
  EXPECT_EQ(level(c, "a"), "cycle");
  EXPECT_EQ(level(c, "b"), "at");
  EXPECT_EQ(*c.bound, 0.0);
  EXPECT_THAT(c.reason, HasSubstr("no measured bounds for scene class 'demo/unknown'"));
}

TEST(AutoFidelity, ToleranceNoConfigurationMeetsNamesTheBestBound) {
  const auto db = FidelityBounds::parse(kBounds, "test");
  try {
    (void)choose(db, "demo/partial", 0.01, {});
    FAIL() << "expected a ConfigError";
  } catch (const tlm::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no measured configuration of scene class 'demo/partial' meets it"));
    EXPECT_THAT(e.what(), HasSubstr("best bound available is 0.08 (a=lt"));
  }
  EXPECT_EQ(level(choose(db, "demo/partial", 0.1, {}), "a"), "lt");
}

TEST(AutoFidelity, ToleranceOutOfRangeIsAnError) {
  const auto db = FidelityBounds::parse(kBounds, "test");
  for (double t : {-0.01, 1.5, std::nan("")}) EXPECT_THROW(choose(db, "demo/shared", t, {}), tlm::ConfigError) << t;
}

TEST(AutoFidelity, BadBoundsFilesNameTheKey) {
  auto msg = [](const std::string& text) {
    try {
      (void)FidelityBounds::parse(text, "b.json");
    } catch (const tlm::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(msg("{"), HasSubstr("b.json: not JSON"));
  EXPECT_THAT(msg("{}"), HasSubstr("no 'classes'"));
  EXPECT_THAT(msg(R"({"classes": {"x": {"platform": "p", "reference": {"a": "at"}, "configs": [
      {"levels": {"a": "fast"}, "error": 0, "host_ratio": 1}]}}})"),
              HasSubstr("classes.x.configs[0].levels.a: level must be one of"));
  EXPECT_THAT(msg(R"({"classes": {"x": {"platform": "p", "reference": {"a": "at"}, "configs": [
      {"levels": {"a": "at"}, "error": -1, "host_ratio": 1}]}}})"),
              HasSubstr("classes.x.configs[0].error: a non-negative number"));
}

// The embedded bounds (models/platforms/fidelity_bounds.json, generated by speed_accuracy.py):
// every measured class parses, holds its reference at error 0, and auto's choice is the least
// host_ratio within each tolerance.
TEST(AutoFidelity, EmbeddedBoundsAreMeasuredAndConsistent) {
  const auto& db = FidelityBounds::builtin();
  const auto j = nlohmann::json::parse(slurp(fs::path(RTLM_SOURCE_DIR) / "models/platforms/fidelity_bounds.json"));
  ASSERT_TRUE(j.contains("generated"));
  EXPECT_TRUE(j["generated"].contains("command"));
  ASSERT_GE(j["classes"].size(), 10u) << "speed_accuracy.py measures every platform's classes";
  for (const auto& [name, cls] : j["classes"].items()) {
    bool ref = false;
    for (const auto& e : cls["configs"]) {
      EXPECT_FALSE(e.value("command", "").empty()) << name;
      if (e["levels"] == cls["reference"]) {
        ref = true;
        EXPECT_EQ(e["error"].get<double>(), 0.0) << name;
      }
    }
    EXPECT_TRUE(ref) << name << ": no entry for its reference";
    for (double tol : {0.0, 0.001, 0.01, 0.05, 0.2, 1.0}) {
      const auto c = choose(db, name, tol, {});
      EXPECT_LE(*c.bound, tol) << name;
      for (const auto& e : cls["configs"])
        if (e["error"].get<double>() <= tol) {
          EXPECT_LE(*c.host_ratio, e["host_ratio"].get<double>()) << name << " " << tol;
        }
    }
  }
}

TEST(AutoFidelityCli, ReportRecordsTheChoicePerComponent) {
  const fs::path d = scratch("report");
  ASSERT_EQ(run_rtlm("run cell-memory --set cell.spes=1 --frames 1 --fidelity auto --tolerance 0.02", d).code, 0);
  const auto r = report(d);
  ASSERT_TRUE(r.contains("fidelity_auto"));
  const auto& fa = r["fidelity_auto"];
  EXPECT_EQ(fa["tolerance"], 0.02);
  EXPECT_EQ(fa["scene_class"], "cell/memory/single");
  EXPECT_LE(fa["bound"].get<double>(), 0.02);
  for (const char* comp : {"cores", "interconnect"}) {
    ASSERT_TRUE(fa["components"].contains(comp)) << comp;
    EXPECT_TRUE(fa["components"][comp]["level"].is_string());
    EXPECT_FALSE(fa["components"][comp]["reason"].get<std::string>().empty());
  }
  EXPECT_FALSE(fa["reason"].get<std::string>().empty());
  EXPECT_EQ(r["summary"]["levels"]["cores"], fa["components"]["cores"]["level"]);
  EXPECT_EQ(r["summary"]["levels"]["interconnect"], fa["components"]["interconnect"]["level"]);
  EXPECT_EQ(r["fidelity"], fa["components"]["cores"]["level"]);
  // Without --tolerance there is no record (auto keeps its default choice).
  const fs::path e = scratch("no_tolerance");
  ASSERT_EQ(run_rtlm("run example-single --frames 1", e).code, 0);
  EXPECT_FALSE(report(e).contains("fidelity_auto"));
}

TEST(AutoFidelityCli, MpbrRecordsTheSystolicArrayAsNotBuilt) {
  const fs::path d = scratch("mpbr");
  ASSERT_EQ(run_rtlm("run mpbr-synthetic --frames 1 --set mpbr.workload.tasks=480 --fidelity auto --tolerance 0.05", d).code,
            0);
  const auto fa = report(d)["fidelity_auto"];
  EXPECT_EQ(fa["scene_class"], "mpbr/synthetic-uniform/grts+gmac");
  EXPECT_EQ(fa["components"]["ir_array"]["level"], "none");
  EXPECT_THAT(fa["components"]["ir_array"]["reason"].get<std::string>(), HasSubstr("no systolic array"));
  EXPECT_EQ(report(d)["fidelity"], fa["components"]["schedule"]["level"]);
}

TEST(AutoFidelityCli, TreRecordsTheCroppedMap) {
  const fs::path d = scratch("tre");
  ASSERT_EQ(run_rtlm("run tre-default --frames 1 --set tre.render.width=64 --set tre.render.height=36 --set "
                 "tre.map.crop.x=100 --set tre.map.crop.y=200 --set tre.map.crop.w=256 --set tre.map.crop.h=256 "
                 "--set tre.g5.enable=false --set tre.path.kind=fixed --fidelity auto --tolerance 0.05",
                 d)
                .code,
            0);
  const auto fa = report(d)["fidelity_auto"];
  EXPECT_EQ(fa["scene_class"], "tre/1chip/multi");
  EXPECT_EQ(fa["components"]["map"]["level"], "crop 256x256 at (100, 200)");
  EXPECT_EQ(fa["components"]["g5"]["level"], "none");
  EXPECT_EQ(report(d)["summary"]["map"]["width"], 256);
}

TEST(AutoFidelityCli, ErrorsExitWithCode2) {
  const fs::path d = scratch("errors");
  Result r = run_rtlm("run example --tolerance 1.5", d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--tolerance 1.5 is out of range"));
  r = run_rtlm("run example --tolerance -0.1", d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("out of range"));
  r = run_rtlm("run example --fidelity at --tolerance 0.1", d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--tolerance 0.1 needs --fidelity auto (got --fidelity at)"));
  r = run_rtlm("run example --tolerance abc", d);
  EXPECT_EQ(r.code, 2);
  // A bounds file where nothing meets the tolerance: the best bound is named.
  const fs::path b = d / "bounds.json";
  std::ofstream(b) << R"({"classes": {"example/shared": {"platform": "example", "reference": {"traffic": "at"},
      "configs": [{"levels": {"traffic": "lt"}, "error": 0.25, "host_ratio": 0.5, "command": "t"}]}}})";
  r = run_rtlm("run example --tolerance 0.1", d, "RTLM_FIDELITY_BOUNDS=" + b.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("best bound available is 0.25 (traffic=lt"));
  r = run_rtlm("run example --tolerance 0.1", d, "RTLM_FIDELITY_BOUNDS=" + (d / "missing.json").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("cannot read"));
  // Levels the Cell system cannot combine.
  r = run_rtlm("run cell-memory --fidelity functional --set cell.interconnect.fidelity=lt", d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("cell.interconnect.fidelity = lt needs timed cores"));
}

TEST(AutoFidelityCli, SameRequestTwiceGivesTheSameChoiceAndTiming) {
  const fs::path a = scratch("det_a"), b = scratch("det_b");
  const std::string args = "run cell-ring --frames 1 --fidelity auto --tolerance 0.01";
  ASSERT_EQ(run_rtlm(args, a).code, 0);
  ASSERT_EQ(run_rtlm(args, b).code, 0);
  const auto ra = report(a), rb = report(b);
  EXPECT_EQ(ra["fidelity_auto"], rb["fidelity_auto"]);
  EXPECT_EQ(ra["frame_times_s"], rb["frame_times_s"]);
  EXPECT_EQ(slurp(a / "stats.json"), slurp(b / "stats.json"));
}

TEST(AutoFidelityCli, AtCoresOverAnLtInterconnectRun) {
  const fs::path d = scratch("at_lt");
  ASSERT_EQ(run_rtlm("run cell-ring --frames 1 --fidelity at --set cell.interconnect.fidelity=lt", d).code, 0);
  const auto r = report(d);
  EXPECT_EQ(r["summary"]["levels"]["cores"], "at");
  EXPECT_EQ(r["summary"]["levels"]["interconnect"], "lt");
  const fs::path e = scratch("at_at");
  ASSERT_EQ(run_rtlm("run cell-ring --frames 1 --fidelity at", e).code, 0);
  // Same bytes moved; a timing within the lt interconnect's tested bound of at (docs/cell.md:
  // lt vs at within a few percent on these patterns).
  const double t = r["sim_time_per_frame_s"].get<double>(), t_at = report(e)["sim_time_per_frame_s"].get<double>();
  EXPECT_NEAR(t / t_at, 1.0, 0.05);
  EXPECT_EQ(r["summary"]["bytes_per_frame"], report(e)["summary"]["bytes_per_frame"]);
}
