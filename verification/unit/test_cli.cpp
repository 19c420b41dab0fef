// The rtlm command end to end: outputs, determinism, trace validity, exit codes and the
// messages of configuration errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "verification/support/rtlm_cli.hpp"

namespace fs = std::filesystem;
using ::testing::HasSubstr;

namespace {
using Result = rtlm::testing::CliResult;
using rtlm::testing::run_rtlm;
using rtlm::testing::slurp;

fs::path scratch(const std::string& name) { return rtlm::testing::scratch("cli/" + name); }
}  // namespace

TEST(Cli, RunWritesReportWithRequiredFields) {
  fs::path d = scratch("report");
  Result r = run_rtlm("run example --frames 2 --out " + d.string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  auto rep = nlohmann::json::parse(slurp(d / "report.json"));
  for (const char* k : {"scene", "platform", "fidelity", "frames", "sim_time_per_frame_s", "fps", "host_time_s", "stats"})
    EXPECT_TRUE(rep.contains(k)) << k;
  EXPECT_EQ(rep["scene"], "example");
  EXPECT_EQ(rep["frames"], 2);
  EXPECT_EQ(rep["fidelity"], "at");  // auto with two generators
  EXPECT_GT(rep["sim_time_per_frame_s"].get<double>(), 0.0);
  EXPECT_NEAR(rep["fps"].get<double>() * rep["sim_time_per_frame_s"].get<double>(), 1.0, 1e-12);
  EXPECT_EQ(rep["summary"]["data_errors"], 0);
  EXPECT_EQ(rep["stats"]["example"]["gen0"]["transactions"]["value"], 4000);
  EXPECT_TRUE(fs::exists(d / "stats.json"));
}

TEST(Cli, SameRunTwiceGivesByteIdenticalOutputs) {
  fs::path a = scratch("det_a"), b = scratch("det_b");
  const std::string args = "run example-contended --frames 1 --trace vcd,perfetto --out ";
  ASSERT_EQ(run_rtlm(args + a.string(), a).code, 0);
  ASSERT_EQ(run_rtlm(args + b.string(), b).code, 0);
  for (const char* f : {"trace.vcd", "trace.json", "stats.json"}) {
    std::string x = slurp(a / f), y = slurp(b / f);
    EXPECT_GT(x.size(), 100u) << f;
    EXPECT_TRUE(x == y) << f << " differs between two identical runs";
  }
}

TEST(Cli, CellScenesAreDeterministicAndTraced) {
  for (const char* scene : {"cell-ring", "cell-smp"}) {
    fs::path a = scratch(std::string(scene) + "_a"), b = scratch(std::string(scene) + "_b");
    const std::string args = std::string("run ") + scene + " --frames 1 --set cell.traffic.bytes=65536 "
                             "--trace vcd,perfetto --out ";
    Result ra = run_rtlm(args + a.string(), a);
    ASSERT_EQ(ra.code, 0) << ra.err;
    ASSERT_EQ(run_rtlm(args + b.string(), b).code, 0);
    for (const char* f : {"trace.vcd", "trace.json", "stats.json"}) {
      std::string x = slurp(a / f), y = slurp(b / f);
      EXPECT_GT(x.size(), 100u) << scene << " " << f;
      EXPECT_TRUE(x == y) << scene << ": " << f << " differs between two identical runs";
    }
    auto rep = nlohmann::json::parse(slurp(a / "report.json"));
    EXPECT_EQ(rep["platform"], "cell");
    EXPECT_GT(rep["sim_time_per_frame_s"].get<double>(), 0.0);
  }
}

TEST(Cli, ResultsAgreeAcrossFidelityLevels) {
  std::string sums[3];
  const char* levels[3] = {"functional", "lt", "at"};
  for (int i = 0; i < 3; ++i) {
    fs::path d = scratch(std::string("fid_") + levels[i]);
    ASSERT_EQ(run_rtlm(std::string("run example --frames 1 --fidelity ") + levels[i] + " --out " + d.string(), d).code, 0);
    auto rep = nlohmann::json::parse(slurp(d / "report.json"));
    EXPECT_EQ(rep["fidelity"], levels[i]);
    EXPECT_EQ(rep["summary"]["data_errors"], 0);
    sums[i] = rep["summary"]["memory_checksum"];
  }
  EXPECT_EQ(sums[0], sums[1]);
  EXPECT_EQ(sums[1], sums[2]);
}

TEST(Cli, TracesAreValidAndHonourWindowAndFilter) {
  fs::path d = scratch("traces");
  Result r = run_rtlm("run example --frames 1 --trace vcd,perfetto --trace-window '5 us:20 us' "
                  "--trace-filter 'example.memory*,example.gen0*' --out " + d.string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  auto tj = nlohmann::json::parse(slurp(d / "trace.json"));
  ASSERT_TRUE(tj.contains("traceEvents"));
  int slices = 0;
  for (const auto& e : tj["traceEvents"]) {
    if (e["ph"] == "M" && e["name"] == "thread_name") {
      std::string n = e["args"]["name"];
      EXPECT_TRUE(n.rfind("example.memory", 0) == 0 || n.rfind("example.gen0", 0) == 0) << n;
    }
    if (e["ph"] == "X") {
      ++slices;
      double ts = e["ts"].get<double>(), dur = e["dur"].get<double>();
      EXPECT_LT(ts, 20.0);
      EXPECT_GE(ts + dur, 5.0);
    }
  }
  EXPECT_GT(slices, 10);
  std::string vcd = slurp(d / "trace.vcd");
  EXPECT_THAT(vcd, HasSubstr("$enddefinitions $end"));
  EXPECT_THAT(vcd, HasSubstr("$scope module memory $end"));
  EXPECT_THAT(vcd, ::testing::Not(HasSubstr("gen1")));
  EXPECT_THAT(vcd, HasSubstr("#5000000000"));  // the window start, in fs
  if (std::system("command -v vcd2fst >/dev/null 2>&1") == 0) {
    std::string cmd = "vcd2fst " + (d / "trace.vcd").string() + " " + (d / "trace.fst").string() + " >/dev/null 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0);
    EXPECT_GT(fs::file_size(d / "trace.fst"), 0u);
  }
}

TEST(Cli, ConfigErrorsExitTwoWithNamedKeys) {
  fs::path d = scratch("cfgerr");
  Result r = run_rtlm("run example --set example.generators=100 --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("example.generators"));
  EXPECT_THAT(r.err, HasSubstr("[1, 64]"));
  r = run_rtlm("run example --set example.generatorz=3 --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("did you mean 'example.generators'"));
  r = run_rtlm("run example --set example.memory.latency=fast --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("example.memory.latency"));
  r = run_rtlm("run example --set example.inject_fault=sometimes --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("none, address, deadlock"));
  std::ofstream(d / "bad.json") << "{\n  \"example\": {\n    \"generators\": 2,\n    \"memroy\": {\"size\": 4096}\n  }\n}\n";
  r = run_rtlm("run example --config " + (d / "bad.json").string() + " --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("example.memroy.size"));
  EXPECT_THAT(r.err, HasSubstr("bad.json:4:"));
  std::ofstream(d / "syntax.json") << "{\"example\": {\"generators\": 2,}}";
  r = run_rtlm("run example --config " + (d / "syntax.json").string() + " --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("syntax.json"));
  r = run_rtlm("run example --fidelity cycle --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("offers: functional, lt, at"));
  r = run_rtlm("run example --fidelity turbo --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  r = run_rtlm("run nosuchscene --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("built-in scenes: example"));
  r = run_rtlm("frobnicate", d);
  EXPECT_EQ(r.code, 2);
}

TEST(Cli, RunErrorsExitOneAndStillWriteValidTraces) {
  fs::path d = scratch("runerr");
  Result r = run_rtlm("run example --set example.inject_fault=address --trace vcd,perfetto --out " + d.string(), d);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("address error"));
  EXPECT_NO_THROW(nlohmann::json::parse(slurp(d / "trace.json")));
  EXPECT_THAT(slurp(d / "trace.vcd"), HasSubstr("$enddefinitions $end"));
  r = run_rtlm("run example --set example.inject_fault=deadlock --out " + d.string(), d);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("deadlock"));
  EXPECT_THAT(r.err, HasSubstr("'rtlm.frames' waits on event 'example.fault.never_notified'"));
  auto rep = nlohmann::json::parse(slurp(d / "report.json"));
  EXPECT_THAT(rep["error"].get<std::string>(), HasSubstr("deadlock"));
}

TEST(Cli, InterruptLeavesValidTracesAndPartialReport) {
  fs::path d = scratch("sigint");
  // Far more frames than fit in the time: SIGINT arrives mid-run. rtlm installs its handler
  // before it opens the trace files, so the signal goes once trace.vcd.tmp exists (not after a
  // fixed delay, which a loaded machine can outlast before the handler is in place; the trace
  // has its final name only when whole).
  const std::string run = std::string(RTLM_BINARY_DIR) + "/rtlm run example --frames 1000000 --trace vcd,perfetto " +
                          "--trace-window :50us --out " + d.string() + " 2>" + (d / "stderr.txt").string() + " >" +
                          (d / "stdout.txt").string();
  const std::string vcd_path = (d / "trace.vcd.tmp").string();
  const std::string cmd = "sh -c '" + run + " & p=$!; i=0; while [ ! -e " + vcd_path +
                          " ] && [ $i -lt 1200 ]; do sleep 0.05; i=$((i+1)); done; sleep 0.2; kill -INT $p; wait $p'";
  const int st = std::system(cmd.c_str());
  const Result r{rtlm::testing::exit_code(st), slurp(d / "stderr.txt")};
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("interrupted"));
  auto rep = nlohmann::json::parse(slurp(d / "report.json"));
  EXPECT_TRUE(rep["interrupted"].get<bool>());
  EXPECT_LT(rep["frames"].get<int>(), 1000000);
  EXPECT_NO_THROW(nlohmann::json::parse(slurp(d / "trace.json")));
  std::string vcd = slurp(d / "trace.vcd");
  EXPECT_THAT(vcd, HasSubstr("$enddefinitions $end"));
  EXPECT_EQ(vcd.back(), '\n');
}

TEST(Cli, HelpAndListing) {
  fs::path d = scratch("help");
  EXPECT_EQ(run_rtlm("--help", d).code, 0);
  EXPECT_THAT(slurp(d / "stdout.txt"), HasSubstr("run"));
  EXPECT_EQ(run_rtlm("run --help", d).code, 0);
  EXPECT_THAT(slurp(d / "stdout.txt"), HasSubstr("--trace-window"));
  EXPECT_EQ(run_rtlm("list", d).code, 0);
  EXPECT_THAT(slurp(d / "stdout.txt"), HasSubstr("example-contended"));
  EXPECT_EQ(run_rtlm("list --params", d).code, 0);
  std::string t = slurp(d / "stdout.txt");
  EXPECT_THAT(t, HasSubstr("example.memory.latency"));
  EXPECT_THAT(t, HasSubstr("example.generator.quantum"));
}

// The Mobile-PBR platform end to end: both scenes give byte-identical traces and statistics
// on reruns, and the report carries the frame, utilisation, FIFO, energy and scan-I/O fields.
TEST(Cli, MpbrScenesAreDeterministicAndReportEnergyAndScanIo) {
  for (const char* scene : {"mpbr-synthetic", "mpbr-baseline"}) {
    fs::path a = scratch(std::string(scene) + "_a"), b = scratch(std::string(scene) + "_b");
    const std::string args = std::string("run ") + scene +
                             " --frames 2 --set mpbr.workload.tasks=960 --trace vcd,perfetto --out ";
    Result ra = run_rtlm(args + a.string(), a);
    ASSERT_EQ(ra.code, 0) << ra.err;
    ASSERT_EQ(run_rtlm(args + b.string(), b).code, 0);
    for (const char* f : {"trace.vcd", "trace.json", "stats.json"}) {
      std::string x = slurp(a / f), y = slurp(b / f);
      EXPECT_GT(x.size(), 100u) << scene << " " << f;
      EXPECT_TRUE(x == y) << scene << ": " << f << " differs between two identical runs";
    }
    auto rep = nlohmann::json::parse(slurp(a / "report.json"));
    EXPECT_EQ(rep["platform"], "mpbr");
    EXPECT_EQ(rep["fidelity"], "at");
    EXPECT_EQ(rep["frames"], 2);
    const auto& s = rep["summary"];
    ASSERT_EQ(s["frames"].size(), 2u);
    // The kernel's frame time is the array's cycles at the clock.
    const double frame_s = s["frame_time_s"].get<double>();
    EXPECT_NEAR(rep["sim_time_per_frame_s"].get<double>(), frame_s, 1e-12);
    EXPECT_NEAR(s["frame_cycles"].get<double>() / s["clock_hz"].get<double>(), frame_s, 1e-12);
    EXPECT_EQ(s["clock_hz"], 148000000);
    EXPECT_GT(s["pe_utilisation"].get<double>(), 0.3);
    EXPECT_LE(s["pe_utilisation"].get<double>(), 1.0);
    EXPECT_EQ(rep["stats"]["mpbr"]["array"]["tasks_done"]["value"], 2 * 960);
    // Energy and frames per joule from the power model; full load is 55 mW, so a frame's
    // average power is below that.
    const double e = s["energy_per_frame_j"].get<double>();
    EXPECT_GT(e, 0.0);
    EXPECT_NEAR(s["frames_per_joule"].get<double>() * e, 1.0, 1e-9);
    EXPECT_GT(s["power_mw"].get<double>(), 5.0);
    EXPECT_LT(s["power_mw"].get<double>(), 55.0);
    // Scan I/O apart: 296 kB over a 32-bit port at 50 MHz, not in the frame time.
    EXPECT_NEAR(s["scan_io"]["time_per_frame_s"].get<double>(), 296.0 * 1024 / 4 / 50e6, 1e-9);
    EXPECT_LT(s["scan_io"]["fps_including_scan_io"].get<double>(), rep["fps"].get<double>());
    EXPECT_EQ(s["fifo"]["depth"], 48);
  }
}

// GRTS + GMAC against the baseline on the same tasks: shorter frames, no write conflicts;
// the baseline's writes do conflict.
TEST(Cli, MpbrGrtsGmacBeatTheBaseline) {
  fs::path a = scratch("mpbr_fast"), b = scratch("mpbr_base");
  ASSERT_EQ(run_rtlm("run mpbr-synthetic --frames 1 --out " + a.string(), a).code, 0);
  ASSERT_EQ(run_rtlm("run mpbr-baseline --frames 1 --out " + b.string(), b).code, 0);
  auto fast = nlohmann::json::parse(slurp(a / "report.json"))["summary"];
  auto base = nlohmann::json::parse(slurp(b / "report.json"))["summary"];
  EXPECT_EQ(fast["compute_cycles_per_frame"], base["compute_cycles_per_frame"]);
  EXPECT_LT(fast["frame_cycles"].get<double>(), base["frame_cycles"].get<double>());
  EXPECT_GT(fast["pe_utilisation"].get<double>(), base["pe_utilisation"].get<double>());
  EXPECT_EQ(fast["bank_conflicts"]["write"], 0);
  EXPECT_GT(base["bank_conflicts"]["write"].get<int>(), 0);
  EXPECT_EQ(base["fifo"]["captures"], 0);  // nothing for the RTTC to report in the baseline
}

// --fidelity picks the RTTC level: cycle-stepped and event-skipping give the same frames and
// the same VCD file, byte for byte.
TEST(Cli, MpbrCycleAndAtLevelsAgree) {
  fs::path a = scratch("mpbr_at"), c = scratch("mpbr_cycle");
  const std::string args = " --frames 2 --set mpbr.workload.tasks=480 --trace vcd --out ";
  ASSERT_EQ(run_rtlm("run mpbr-synthetic --fidelity at" + args + a.string(), a).code, 0);
  Result rc = run_rtlm("run mpbr-synthetic --fidelity cycle" + args + c.string(), c);
  ASSERT_EQ(rc.code, 0) << rc.err;
  auto x = nlohmann::json::parse(slurp(a / "report.json"));
  auto y = nlohmann::json::parse(slurp(c / "report.json"));
  EXPECT_EQ(y["fidelity"], "cycle");
  EXPECT_EQ(x["summary"]["frames"], y["summary"]["frames"]);
  EXPECT_EQ(x["sim_time_s"], y["sim_time_s"]);
  EXPECT_LT(x["summary"]["rttc_visited_cycles"].get<double>(), y["summary"]["rttc_visited_cycles"].get<double>());
  EXPECT_TRUE(slurp(a / "trace.vcd") == slurp(c / "trace.vcd"));
  // Without a trace the at level runs PEs ahead instead of stepping: the same frames again.
  for (const char* scene : {"mpbr-synthetic", "mpbr-baseline"}) {
    fs::path p = scratch(std::string(scene) + "_noat"), q = scratch(std::string(scene) + "_nocycle");
    const std::string rest = " --frames 2 --set mpbr.workload.tasks=480 --out ";
    ASSERT_EQ(run_rtlm(std::string("run ") + scene + " --fidelity at" + rest + p.string(), p).code, 0);
    ASSERT_EQ(run_rtlm(std::string("run ") + scene + " --fidelity cycle" + rest + q.string(), q).code, 0);
    auto u = nlohmann::json::parse(slurp(p / "report.json"));
    auto v = nlohmann::json::parse(slurp(q / "report.json"));
    EXPECT_EQ(u["summary"]["frames"], v["summary"]["frames"]) << scene;
    EXPECT_EQ(u["summary"]["fifo"], v["summary"]["fifo"]) << scene;
    EXPECT_EQ(u["stats"]["mpbr"], v["stats"]["mpbr"]) << scene;
  }
}

TEST(Cli, MpbrConfigErrorsNameTheProblem) {
  fs::path d = scratch("mpbr_cfgerr");
  // lt and functional schedule the same tasks without the RTTC: asking for them and an RTTC
  // level at once is a contradiction.
  Result r = run_rtlm("run mpbr-synthetic --fidelity lt --set mpbr.rttc.fidelity=cycle --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("contradicts mpbr.rttc.fidelity"));
  r = run_rtlm("run mpbr-synthetic --fidelity cycle --set mpbr.rttc.fidelity=at --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("mpbr.rttc.fidelity"));
  r = run_rtlm("run mpbr-synthetic --set mpbr.workload.min_cycles=600 --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("mpbr.workload.max_cycles = 500 is below mpbr.workload.min_cycles = 600"));
  r = run_rtlm("run mpbr-synthetic --set mpbr.workload.bbox_share=0.7 --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("bbox_share + triangle_share"));
  r = run_rtlm("run mpbr-synthetic --set mpbr.supply_v=1.2 --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("mpbr.supply_v"));
  r = run_rtlm("run mpbr-synthetic --set mpbr.array.rows=0 --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("mpbr.array.rows"));
  r = run_rtlm("run mpbr-synthetic --set mpbr.workload.shape=gaussian --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("uniform, heavy, bimodal"));
}
