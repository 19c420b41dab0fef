// The fitted-defaults layer (docs/calibration.md): loaded by every `rtlm run` above the declared
// defaults and below scene/--config/--set, switched off by --uncalibrated, replaced by
// --calibration FILE, recorded in report.json; bad files are configuration errors (exit 2).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "verification/calibration/fitted_defaults.hpp"
#include "verification/support/rtlm_cli.hpp"

namespace fs = std::filesystem;
using ::testing::HasSubstr;

namespace {
using rtlm::testing::slurp;
fs::path scratch(const std::string& name) { return rtlm::testing::scratch("calibration/" + name); }
struct Result {
  int code;
  std::string err;
  nlohmann::json report;  // report.json of a run that exited 0
};
// `rtlm ARGS -q --out D`.
Result run_rtlm(const std::string& args, const fs::path& d) {
  const rtlm::testing::CliResult c = rtlm::testing::run_rtlm(args + " -q --out " + d.string(), d);
  Result r{c.code, c.err, nullptr};
  if (r.code == 0) r.report = nlohmann::json::parse(slurp(d / "report.json"));
  return r;
}
void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }
const char* kRun = "run cell-memory --fidelity lt --frames 1 --set cell.spes=1 --set cell.traffic.bytes=16384";
}  // namespace

TEST(CalibrationLayer, BuiltInFileParsesAndNamesOnlyDeclaredPlatforms) {
  auto j = nlohmann::json::parse(rtlm::calibration::builtin_fitted_text());
  ASSERT_TRUE(j.contains("platforms"));
  for (auto& [plat, params] : j["platforms"].items()) {
    EXPECT_TRUE(plat == "cell" || plat == "tre" || plat == "mpbr") << plat;
    EXPECT_TRUE(params.is_object());
  }
}

TEST(CalibrationLayer, ReportNamesTheFileAndUncalibratedUsesDefaults) {
  fs::path d = scratch("report");
  Result r = run_rtlm(kRun, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.report["calibration"]["file"].get<std::string>(), HasSubstr("verification/calibration/fitted.json"));
  Result u = run_rtlm(std::string(kRun) + " --uncalibrated", scratch("uncal"));
  ASSERT_EQ(u.code, 0) << u.err;
  EXPECT_TRUE(u.report["calibration"]["file"].is_null());
  EXPECT_EQ(u.report["params"]["cell.mfc.setup_cycles"], 16);  // the declared default
}

TEST(CalibrationLayer, FileLayerSitsBelowSetAndAboveDefaults) {
  fs::path d = scratch("layer");
  write(d / "fit.json", R"({"platforms": {"cell": {"cell.mfc.setup_cycles": 40, "cell.mfc.issue_cycles": 12}}})");
  Result r = run_rtlm(std::string(kRun) + " --calibration " + (d / "fit.json").string() + " --set cell.mfc.issue_cycles=7",
                  scratch("layer-run"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.report["params"]["cell.mfc.setup_cycles"], 40);  // from the file
  EXPECT_EQ(r.report["params"]["cell.mfc.issue_cycles"], 7);   // --set wins
  EXPECT_EQ(r.report["calibration"]["params"], 2);
}

TEST(CalibrationLayer, BadFilesAreConfigurationErrors) {
  fs::path d = scratch("bad");
  write(d / "notjson.json", "{");
  write(d / "noplat.json", R"({"x": 1})");
  write(d / "unknown.json", R"({"platforms": {"cell": {"cell.mfc.no_such": 1}}})");
  write(d / "range.json", R"({"platforms": {"cell": {"cell.mfc.setup_cycles": -5}}})");
  Result a = run_rtlm(std::string(kRun) + " --calibration " + (d / "notjson.json").string(), scratch("bad-a"));
  EXPECT_EQ(a.code, 2);
  EXPECT_THAT(a.err, HasSubstr("not JSON"));
  Result b = run_rtlm(std::string(kRun) + " --calibration " + (d / "noplat.json").string(), scratch("bad-b"));
  EXPECT_EQ(b.code, 2);
  EXPECT_THAT(b.err, HasSubstr("'platforms'"));
  Result c = run_rtlm(std::string(kRun) + " --calibration " + (d / "unknown.json").string(), scratch("bad-c"));
  EXPECT_EQ(c.code, 2);
  EXPECT_THAT(c.err, HasSubstr("cell.mfc.no_such"));
  Result e = run_rtlm(std::string(kRun) + " --calibration " + (d / "range.json").string(), scratch("bad-e"));
  EXPECT_EQ(e.code, 2);
  EXPECT_THAT(e.err, HasSubstr("setup_cycles"));
  Result f = run_rtlm(std::string(kRun) + " --calibration " + (d / "missing.json").string(), scratch("bad-f"));
  EXPECT_EQ(f.code, 2);
  EXPECT_THAT(f.err, HasSubstr("cannot read"));
}
