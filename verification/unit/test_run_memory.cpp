// A run's host memory (issue 16, docs/reliability.md): nothing grows with --frames, so
// --frames 2000000000 on a TRE scene runs under a 2 GB address-space limit until it is stopped;
// run.max_memory refuses a run whose estimate (by component) exceeds it, with exit 2 naming
// the key; and the estimate report.json records stays within a factor of the measured peak.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "verification/support/rtlm_cli.hpp"

namespace {

namespace fs = std::filesystem;

// ASan reserves terabytes of address space for its shadow and holds freed memory in a
// quarantine: no address-space cap and no RSS figures under it.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
const std::string kCap = "";
#else
constexpr bool kAsan = false;
const std::string kCap = "prlimit --as=2000000000 ";
#endif
using rtlm::testing::read_json;
using rtlm::testing::run_rtlm;
using rtlm::testing::scratch;
using ::testing::HasSubstr;

// tre-default made small: a 256 x 256 map rendered at 128 x 72 (fast frames, the same path kind).
const std::string kSmallTre =
    " --set tre.render.width=128 --set tre.render.height=72 --set tre.map.width=256 --set tre.map.height=256"
    " --set tre.render.visibility_steps=200 --set tre.shade.haze_steps=200 --set tre.path.margin=40"
    " --set tre.path.clearance=15 --set tre.path.speed=5";

TEST(RunMemory, TwoBillionFramesRunInConstantMemoryUntilStopped) {
  const fs::path small = scratch("memory/two-frames");
  // At lt: functional time does not advance, and the stop request is polled between time steps.
  auto r = run_rtlm("run tre-default --fidelity lt --frames 2 --quiet --out " + small.string() + kSmallTre, small,
                    "timeout 120 " + kCap);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto two = read_json(small / "report.json");
  ASSERT_TRUE(two.contains("host_peak_rss_bytes"));
  const double two_rss = two["host_peak_rss_bytes"].get<double>();

  // The path, the pipeline's records and the report's lists are all per frame or bounded: the
  // run starts rendering at once (it used to build a 4.3 GB path first) and is stopped by
  // SIGTERM a few seconds in, after some frames.
  const fs::path d = scratch("memory/two-billion");
  const std::string run = kCap + std::string(RTLM_BINARY_DIR) +
                          "/rtlm run tre-default --fidelity lt --frames 2000000000 --quiet --out " + d.string() +
                          kSmallTre + " 2>" + (d / "stderr.txt").string() + " >/dev/null";
  const std::string frame = (d / "frame_0002.png").string();
  const std::string cmd = "sh -c '" + run + " & p=$!; i=0; while [ ! -e " + frame +
                          " ] && [ $i -lt 1200 ]; do sleep 0.05; i=$((i+1)); done; sleep 2; kill -TERM $p; wait $p'";
  const int code = rtlm::testing::exit_code(std::system(("timeout 180 " + cmd).c_str()));
  const std::string err = rtlm::testing::slurp(d / "stderr.txt");
  EXPECT_EQ(code, 1) << err;
  EXPECT_THAT(err, HasSubstr("interrupted (SIGTERM)"));
  const auto rep = read_json(d / "report.json");
  ASSERT_TRUE(rep.contains("interrupted")) << err;
  EXPECT_TRUE(rep["interrupted"].get<bool>());
  EXPECT_EQ(rep["frames_requested"].get<long long>(), 2000000000LL);
  EXPECT_GE(rep["frames"].get<int>(), 3) << err;
  // The memory of a 2-frame run, give or take the allocator.
  const double rss = rep["host_peak_rss_bytes"].get<double>();
  if (!kAsan) {
    EXPECT_LT(rss, 1.15 * two_rss + 16e6) << "2 frames: " << two_rss << " bytes; " << rep["frames"] << " frames: " << rss;
  }
  // The estimate does not depend on the frame count.
  EXPECT_EQ(rep["memory_estimate_bytes"], two["memory_estimate_bytes"]);
}

TEST(RunMemory, MaxMemoryRefusesARunWhoseEstimateExceedsIt) {
  const fs::path d = scratch("memory/refused");
  for (const char* scene : {"tre-default", "mpbr-default", "mpbr-synthetic"}) {
    const auto r = run_rtlm(std::string("run ") + scene + " --frames 1 --quiet --set run.max_memory=100000000 --out " +
                                (d / scene).string(),
                            d, "timeout 60");
    EXPECT_EQ(r.code, 2) << scene << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr("run.max_memory")) << scene;
    EXPECT_THAT(r.err, HasSubstr("process ")) << scene;  // the estimate by component
    EXPECT_THAT(r.err, HasSubstr("limit of 95.4 MiB (100000000 bytes)")) << scene;
    EXPECT_THAT(r.err, HasSubstr("--set run.max_memory=BYTES (0: no limit)")) << scene;
    EXPECT_FALSE(fs::exists(d / scene / "report.json")) << scene;
  }
  const auto tre = run_rtlm("run tre-default --frames 1 --quiet --set run.max_memory=100000000 --out " + (d / "t").string(),
                            d, "timeout 60");
  EXPECT_THAT(tre.err, HasSubstr("simulated_memory"));
  // A value outside the range names the key and the range; 0 is no limit.
  auto r = run_rtlm("run example --quiet --set run.max_memory=-2 --out " + (d / "neg").string(), d, "timeout 60");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("run.max_memory"));
  r = run_rtlm("run example --frames 1 --quiet --set run.max_memory=0 --out " + (d / "none").string(), d, "timeout 60");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(read_json(d / "none" / "report.json")["memory_limit_bytes"], 0);
  // And rtlm list --params shows it.
  r = run_rtlm("list --params --scene example", d, "timeout 60");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(rtlm::testing::slurp(d / "stdout.txt"), HasSubstr("run.max_memory"));
}

// The estimate against the measured peak resident set, for scenes of each platform: within a
// factor of 1.5 either way (docs/reliability.md gives the figures).
TEST(RunMemory, EstimateIsWithinAFactorOfTheMeasuredPeak) {
  if (kAsan) GTEST_SKIP() << "ASan's shadow and quarantine are not in the estimate";
  struct Case {
    const char* args;
  };
  for (const Case c : {Case{"tre-default --fidelity functional --frames 2"}, Case{"mpbr-synthetic --frames 1"},
                       Case{"mpbr-spheres --fidelity lt"}, Case{"example --frames 1"}}) {
    const fs::path d = scratch("memory/estimate");
    const auto r = run_rtlm(std::string("run ") + c.args + " --quiet --out " + d.string(), d, "timeout 300");
    ASSERT_EQ(r.code, 0) << c.args << ": " << r.err;
    const auto rep = read_json(d / "report.json");
    const double est = rep["memory_estimate_bytes"].get<double>(), rss = rep["host_peak_rss_bytes"].get<double>();
    EXPECT_GT(rss, est / 1.5) << c.args << ": estimate " << rep["memory_estimate"].dump() << ", peak " << rss;
    EXPECT_LT(rss, est * 1.5) << c.args << ": estimate " << rep["memory_estimate"].dump() << ", peak " << rss;
  }
}

}  // namespace
