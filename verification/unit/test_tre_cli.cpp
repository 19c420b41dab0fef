// The tre platform through `rtlm run`: determinism (same inputs, the same frames and report,
// bit for bit), the same images at every fidelity, the report's fields, and parameter errors.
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

using rtlm::testing::slurp;

fs::path scratch(const std::string& name) { return rtlm::testing::scratch("tre-cli-" + name); }

// The exit code of `rtlm ARGS`; its stderr in *err if err is given.
int run_rtlm(const std::string& args, const fs::path& dir, std::string* err = nullptr) {
  const rtlm::testing::CliResult r = rtlm::testing::run_rtlm(args, dir);
  if (err) *err = r.err;
  return r.code;
}

const std::string kSmall =
    " --set tre.render.width=128 --set tre.render.height=72 --set tre.map.width=256 --set tre.map.height=256"
    " --set tre.render.visibility_steps=200 --set tre.shade.haze_steps=200 --set tre.path.margin=40"
    " --set tre.path.clearance=15 --set tre.path.speed=5";

nlohmann::json report(const fs::path& d) { return nlohmann::json::parse(slurp(d / "report.json")); }

TEST(TreCli, RunsAreBitForBitRepeatable) {
  const fs::path a = scratch("det-a"), b = scratch("det-b");
  std::string err;
  ASSERT_EQ(run_rtlm("run tre-default --frames 3 --fidelity lt --out " + a.string() + kSmall, a, &err), 0) << err;
  ASSERT_EQ(run_rtlm("run tre-default --frames 3 --fidelity lt --out " + b.string() + kSmall, b, &err), 0) << err;
  for (int f = 0; f < 3; ++f) {
    const std::string name = "frame_000" + std::to_string(f) + ".png";
    ASSERT_TRUE(fs::exists(a / name));
    EXPECT_EQ(slurp(a / name), slurp(b / name)) << name;
  }
  const auto ra = report(a), rb = report(b);
  EXPECT_EQ(ra["sim_time_s"], rb["sim_time_s"]);
  EXPECT_EQ(ra["frame_times_s"], rb["frame_times_s"]);
  EXPECT_EQ(ra["summary"]["pipeline"], rb["summary"]["pipeline"]);
  EXPECT_EQ(ra["summary"]["spe"], rb["summary"]["spe"]);
  EXPECT_EQ(slurp(a / "stats.json"), slurp(b / "stats.json"));
  // The frames differ from one another (the camera moves).
  EXPECT_NE(slurp(a / "frame_0000.png"), slurp(a / "frame_0002.png"));
}

TEST(TreCli, EveryFidelityRendersTheSameFrames) {
  const fs::path fn = scratch("fid-functional"), lt = scratch("fid-lt"), at = scratch("fid-at");
  std::string err;
  ASSERT_EQ(run_rtlm("run tre-default --frames 2 --fidelity functional --out " + fn.string() + kSmall, fn, &err), 0) << err;
  ASSERT_EQ(run_rtlm("run tre-default --frames 2 --fidelity lt --out " + lt.string() + kSmall, lt, &err), 0) << err;
  ASSERT_EQ(run_rtlm("run tre-default --frames 2 --fidelity at --out " + at.string() + kSmall, at, &err), 0) << err;
  for (const char* f : {"frame_0000.png", "frame_0001.png"}) {
    EXPECT_EQ(slurp(fn / f), slurp(lt / f)) << f;
    EXPECT_EQ(slurp(fn / f), slurp(at / f)) << f;
  }
  const auto rf = report(fn), rl = report(lt), ra = report(at);
  EXPECT_TRUE(rf["fps"].is_null());  // functional: no time
  EXPECT_TRUE(rf["summary"]["relative_rate_vs_g5"].is_null());
  const double fps_lt = rl["summary"]["pipeline"]["throughput_fps"].get<double>();
  const double fps_at = ra["summary"]["pipeline"]["throughput_fps"].get<double>();
  EXPECT_GT(fps_lt, 0);
  EXPECT_NEAR(fps_at / fps_lt, 1.0, 0.1) << "lt and at disagree by more than 10 % on an unloaded ring";
  // The report carries what the issue lists.
  const auto& s = rl["summary"];
  for (const char* k : {"pipeline", "spe", "ray_kernel", "local_store", "dma", "xdr", "eib", "relative_rate_vs_g5", "g5"})
    EXPECT_TRUE(s.contains(k)) << k;
  EXPECT_EQ(s["spe"].size(), 7u);  // 8 SPEs, one compresses
  EXPECT_GT(s["relative_rate_vs_g5"].get<double>(), 1.0);
  const double cpi = s["ray_kernel"]["cpi"].get<double>();
  EXPECT_GT(cpi, 0.6);
  EXPECT_LT(cpi, 0.9);
  EXPECT_EQ(s["local_store"]["code_bytes"].get<int>(), 30 * 1024);
  EXPECT_EQ(s["local_store"]["stack_bytes"].get<int>(), 5 * 1024);
  EXPECT_GT(s["pipeline"]["latency_s_median"].get<double>(), s["pipeline"]["frame_interval_s"].get<double>())
      << "a three-stage pipeline's latency exceeds its frame interval";
  EXPECT_EQ(s["pipeline"]["holes_frame0"].get<int>(), 0);
}

TEST(TreCli, CroppedMapLoadsOnlyTheWindow) {
  const fs::path d = scratch("crop");
  std::string err;
  ASSERT_EQ(run_rtlm("run tre-default --frames 1 --fidelity functional --out " + d.string() + kSmall +
                     " --set tre.map.crop.x=32 --set tre.map.crop.y=48 --set tre.map.crop.w=160 --set tre.map.crop.h=128"
                     " --set tre.path.kind=fixed",
                 d, &err),
            0)
      << err;
  const auto m = report(d)["summary"]["map"];
  EXPECT_EQ(m["width"].get<int>(), 160);
  EXPECT_EQ(m["height"].get<int>(), 128);
  EXPECT_EQ(m["bytes"].get<int>(), 160 * 128 * 4);
}

TEST(TreCli, BadParametersAreNamed) {
  const fs::path d = scratch("bad");
  std::string err;
  EXPECT_EQ(run_rtlm("run tre-default --out " + d.string() + " --set tre.render.ms_max=1 --set tre.render.ms_min=4", d, &err), 2);
  EXPECT_NE(err.find("ms_max"), std::string::npos) << err;
  EXPECT_EQ(run_rtlm("run tre-default --out " + d.string() + " --set tre.map.crop.w=100", d, &err), 2);
  EXPECT_NE(err.find("tre.map.crop"), std::string::npos) << err;
  EXPECT_EQ(run_rtlm("run tre-default --out " + d.string() + kSmall + " --set tre.path.speed=500", d, &err), 2);
  EXPECT_NE(err.find("tre.path"), std::string::npos) << err;
  EXPECT_EQ(run_rtlm("run tre-default --out " + d.string() + " --set cell.spes=1", d, &err), 2);
  EXPECT_NE(err.find("ray-kernel SPE"), std::string::npos) << err;
  // A bad input file is a usage error (exit 2) naming the key and the file.
  EXPECT_EQ(run_rtlm("run tre-default --out " + d.string() + " --set tre.map.source=heightmap --set tre.map.file=/nonexistent.png",
                 d, &err),
            2);
  EXPECT_NE(err.find("tre.map.file = '/nonexistent.png'"), std::string::npos) << err;
}

}  // namespace

namespace {

TEST(TreCli, TwoWaySmpUsesFifteenRaySpesAndRendersFaster) {
  const fs::path up = scratch("up"), smp = scratch("smp");
  std::string err;
  const std::string common = " --frames 3 --fidelity lt --set cell.clock=2400000000 --set tre.g5.enable=false" + kSmall;
  ASSERT_EQ(run_rtlm("run tre-default --out " + up.string() + common, up, &err), 0) << err;
  ASSERT_EQ(run_rtlm("run tre-default --out " + smp.string() + common + " --set cell.chips=2", smp, &err), 0) << err;
  const auto su = report(up)["summary"], ss = report(smp)["summary"];
  EXPECT_EQ(su["ray_spes"].get<int>(), 7);
  EXPECT_EQ(ss["ray_spes"].get<int>(), 15);
  EXPECT_EQ(ss["chips"].get<int>(), 2);
  const double fu = su["pipeline"]["throughput_fps"].get<double>(), fs2 = ss["pipeline"]["throughput_fps"].get<double>();
  EXPECT_GT(fs2, 1.3 * fu) << "15 ray SPEs against 7";
  EXPECT_LT(fs2, 15.0 / 7.0 * fu * 1.05);
}

}  // namespace

namespace {

TEST(TreCli, KeyframePathsFromAFileOrBuiltIn) {
  const fs::path a = scratch("kf-file"), b = scratch("kf-builtin");
  std::string err;
  const std::string file = std::string(RTLM_SOURCE_DIR) + "/scenes/tre/flyover.json";
  const std::string small = " --frames 2 --fidelity functional --set tre.render.width=96 --set tre.render.height=54";
  ASSERT_EQ(run_rtlm("run tre-flyover --out " + a.string() + small + " --set tre.path.keyframes_file=" + file, a, &err), 0)
      << err;
  ASSERT_EQ(run_rtlm("run tre-flyover --out " + b.string() + small, b, &err), 0) << err;
  // The built-in scene carries the same keyframes as the file.
  EXPECT_EQ(slurp(a / "frame_0000.png"), slurp(b / "frame_0000.png"));
  EXPECT_EQ(slurp(a / "frame_0001.png"), slurp(b / "frame_0001.png"));
  EXPECT_NE(slurp(a / "frame_0000.png"), slurp(a / "frame_0001.png"));
  EXPECT_EQ(run_rtlm("run tre-flyover --out " + a.string() + small + " --set tre.path.keyframes=[1,2]", a, &err), 2);
  EXPECT_NE(err.find("tre.path.keyframes"), std::string::npos) << err;
  EXPECT_EQ(run_rtlm("run tre-flyover --out " + a.string() + small + " --set tre.path.keyframes_file=/nonexistent.json", a,
                 &err),
            2);
  EXPECT_NE(err.find("/nonexistent.json"), std::string::npos) << err;
}

}  // namespace
