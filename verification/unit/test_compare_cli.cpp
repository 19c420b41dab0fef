// `rtlm compare` and `rtlm verify --junit` end to end (docs/compare.md): an identical rerun
// passes, an injected change is caught and named first, a timing change from --set is caught,
// trees of runs pair up, bad tolerance files exit 2 naming file and key, and the JUnit XML
// parses back with the right counts.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "verification/support/rtlm_cli.hpp"

namespace {

namespace fs = std::filesystem;
using rtlm::testing::read_json;
using rtlm::testing::run_rtlm;
using rtlm::testing::slurp;

const std::string kRun = "run example --fidelity lt --frames 1 --quiet";

// Two runs of the example scene (a few ms each), made once per test process. CTest runs each
// test in its own process, in parallel: the folder is per process, so one test's setup never
// removes the runs another is reading.
class CompareCli : public ::testing::Test {
 protected:
  static fs::path base() {
    return fs::path(RTLM_BINARY_DIR) / "test-scratch" / ("compare-cli-runs-" + std::to_string(::getpid()));
  }
  static void TearDownTestSuite() { fs::remove_all(base()); }
  static void SetUpTestSuite() {
    fs::remove_all(base());
    fs::create_directories(base());
    for (const char* r : {"a", "b"}) {
      const auto res = run_rtlm(kRun + " --out " + (base() / r).string(), base());
      ASSERT_EQ(res.code, 0) << res.err;
    }
  }
  static std::string out(const fs::path& d) { return slurp(d / "stdout.txt"); }

  // Writes text to dir/name and returns the path.
  static fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  }

  // Runs python3 on the JUnit file: well-formed XML, and the totals of <testsuites>.
  static std::string junit_totals(const fs::path& xml, const fs::path& dir) {
    const fs::path res = dir / "junit-totals.txt";
    const std::string cmd = "python3 -c \"import sys, xml.dom.minidom as m; d = m.parse(sys.argv[1]).documentElement; "
                            "print(d.tagName, d.getAttribute('tests'), d.getAttribute('failures'), "
                            "d.getAttribute('errors'), len(d.getElementsByTagName('failure')))\" " +
                            xml.string() + " >" + res.string() + " 2>&1";
    const int rc = rtlm::testing::exit_code(std::system(cmd.c_str()));
    std::string s = slurp(res);
    if (rc != 0) return "python3 failed: " + s;
    while (!s.empty() && s.back() == '\n') s.pop_back();
    return s;
  }
};

TEST_F(CompareCli, IdenticalRerunPasses) {
  const fs::path d = rtlm::testing::scratch("compare-cli/same");
  const auto r = run_rtlm("compare " + (base() / "a").string() + " " + (base() / "b").string(), d);
  EXPECT_EQ(r.code, 0) << r.err << out(d);
  EXPECT_NE(out(d).find("rtlm compare: OK: 0 differences beyond tolerance in 0 of 1 pair;"), std::string::npos) << out(d);
  // host_* times (and the peak RSS, host_peak_rss_bytes) differ between the runs and are
  // ignored, with a count.
  EXPECT_NE(out(d).find("built-in **.host_* 6"), std::string::npos) << out(d);
}

TEST_F(CompareCli, InjectedChangeIsCaughtAndNamedFirst) {
  const fs::path d = rtlm::testing::scratch("compare-cli/inject");
  fs::copy(base() / "b", d / "b", fs::copy_options::recursive);
  auto rep = read_json(d / "b" / "report.json");
  rep["stats"]["example"]["gen0"]["latency"]["mean"] = rep["stats"]["example"]["gen0"]["latency"]["mean"].get<double>() * 1.5;
  rep["stats"]["example"]["memory"]["reads"]["value"] = rep["stats"]["example"]["memory"]["reads"]["value"].get<int>() + 1;
  std::ofstream(d / "b" / "report.json") << rep.dump(2);
  const fs::path xml = d / "compare.xml";
  const auto r = run_rtlm("compare " + (base() / "a").string() + " " + (d / "b").string() + " --junit " + xml.string(), d);
  EXPECT_EQ(r.code, 1) << r.err << out(d);
  const std::string o = out(d);
  const auto header = o.find("change");
  ASSERT_NE(header, std::string::npos) << o;
  const std::string first_row = o.substr(o.find('\n', header) + 1, o.find('\n', o.find('\n', header) + 1) - o.find('\n', header) - 1);
  EXPECT_NE(first_row.find("stats.example.gen0.latency.mean"), std::string::npos) << o;
  EXPECT_NE(first_row.find("+50%"), std::string::npos) << o;
  EXPECT_NE(o.find("stats.example.memory.reads.value"), std::string::npos) << o;
  EXPECT_NE(o.find("FAIL: 2 differences beyond tolerance in 1 of 1 pair"), std::string::npos) << o;
  EXPECT_EQ(junit_totals(xml, d), "testsuites 1 1 0 1");
  EXPECT_NE(slurp(xml).find("largest: stats.example.gen0.latency.mean"), std::string::npos);

  // A tolerance file letting the latency move by 60 % leaves only the counter.
  const fs::path tol = write(d, "tol.json", R"({"rules": [{"match": "stats.**.latency.mean", "rel": 0.6}]})");
  const auto r2 = run_rtlm("compare -t " + tol.string() + " " + (base() / "a").string() + " " + (d / "b").string(), d);
  EXPECT_EQ(r2.code, 1) << r2.err;
  EXPECT_NE(out(d).find("FAIL: 1 difference beyond tolerance"), std::string::npos) << out(d);
  EXPECT_NE(out(d).find("1 within tolerance"), std::string::npos) << out(d);
}

TEST_F(CompareCli, TimingChangeFromSetIsCaught) {
  const fs::path d = rtlm::testing::scratch("compare-cli/set");
  const auto run = run_rtlm(kRun + " --set example.memory.latency='30 ns' --out " + (d / "slow").string(), d);
  ASSERT_EQ(run.code, 0) << run.err;
  const auto r = run_rtlm("compare --max-lines 3 " + (base() / "a" / "report.json").string() + " " + (d / "slow").string(), d);
  EXPECT_EQ(r.code, 1) << r.err;
  const std::string o = out(d);
  EXPECT_NE(o.find("params.example.memory.latency"), std::string::npos) << o;  // a string: sizeless, listed first
  EXPECT_NE(o.find("more (--max-lines 0 lists all)"), std::string::npos) << o;
  const auto r2 = run_rtlm("compare --max-lines 0 " + (base() / "a").string() + " " + (d / "slow").string(), d);
  EXPECT_EQ(r2.code, 1);
  EXPECT_NE(out(d).find("sim_time_per_frame_s"), std::string::npos) << out(d);
}

TEST_F(CompareCli, TreesOfRunsAndOneSidedRuns) {
  const fs::path d = rtlm::testing::scratch("compare-cli/tree");
  for (const char* r : {"ref/x", "ref/y", "new/x", "new/z"}) {
    fs::create_directories(d / r);
    fs::copy(base() / "a", d / r, fs::copy_options::recursive);
  }
  const fs::path xml = d / "tree.xml";
  const auto r = run_rtlm("compare " + (d / "ref").string() + " " + (d / "new").string() + " --junit " + xml.string(), d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(out(d).find("y/: only in REF"), std::string::npos) << out(d);
  EXPECT_NE(out(d).find("z/: only in NEW"), std::string::npos) << out(d);
  EXPECT_EQ(junit_totals(xml, d), "testsuites 3 2 0 2");
  fs::remove_all(d / "ref" / "y");
  fs::remove_all(d / "new" / "z");
  EXPECT_EQ(run_rtlm("compare " + (d / "ref").string() + " " + (d / "new").string(), d).code, 0) << out(d);
}

TEST_F(CompareCli, UsageErrorsExit2NamingFileAndKey) {
  const fs::path d = rtlm::testing::scratch("compare-cli/errors");
  const std::string a = (base() / "a").string(), b = (base() / "b").string();
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"-t " + write(d, "neg.json", R"({"default": {"rel": -1}})").string() + " " + a + " " + b,
       "neg.json: default.rel: must be a finite number >= 0 (got -1)"},
      {"-t " + write(d, "key.json", R"({"rules": [{"match": "a", "tolerance": 1}]})").string() + " " + a + " " + b,
       "key.json: rules[0].tolerance: unknown key; valid: match, abs, rel, exact, ignore, why"},
      {"-t " + write(d, "glob.json", R"({"rules": [{"match": "stats..x", "rel": 1}]})").string() + " " + a + " " + b,
       "glob.json: rules[0].match: bad glob 'stats..x'"},
      {"-t " + write(d, "syntax.json", "{\n  \"default\": {\"rel\": 1,}\n}").string() + " " + a + " " + b,
       "syntax.json:2:"},
      {"-t " + (d / "absent.json").string() + " " + a + " " + b, "absent.json"},
      {(d / "nothing").string() + " " + b, "REF '" + (d / "nothing").string() + "': no such file or directory"},
      {(base() / "a" / "report.json").string() + " " + base().string(), "cannot pair REF"},
      {"--max-lines -1 " + a + " " + b, "--max-lines: must be >= 0"},
      {"--junit " + (d / "no" / "such" / "x.xml").string() + " " + a + " " + b, "the directory"},
      {a, "new is required"},
  };
  for (const auto& c : cases) {
    const auto r = run_rtlm("compare " + c.args, d);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n  stderr: " << r.err;
  }
}

TEST_F(CompareCli, VerifyJunit) {
  const fs::path d = rtlm::testing::scratch("compare-cli/verify");
  // A small TRE view (as the golden tier's quick cases): one testcase, agreement as properties.
  const std::string small =
      " --set tre.render.width=64 --set tre.render.height=36 --set tre.render.visibility_steps=200"
      " --set tre.shade.haze_steps=200 --set tre.g5.enable=false --set tre.path.kind=fixed"
      " --set tre.map.width=256 --set tre.map.height=256";
  const fs::path xml = d / "verify.xml";
  const auto r = run_rtlm("verify tre-default --out " + (d / "run").string() + small + " --junit " + xml.string(), d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(junit_totals(xml, d), "testsuites 1 0 0 0");
  const std::string x = slurp(xml);
  EXPECT_NE(x.find("<testcase name=\"tre-default\" classname=\"verify.tre-default\""), std::string::npos) << x;
  EXPECT_NE(x.find("<property name=\"agreement\""), std::string::npos) << x;
  // A scene without a golden check: an error element carrying the message, still exit 2.
  const auto e = run_rtlm("verify example --out " + (d / "ex").string() + " --junit " + xml.string(), d);
  EXPECT_EQ(e.code, 2) << e.err;
  EXPECT_EQ(junit_totals(xml, d), "testsuites 1 0 1 0");
  EXPECT_NE(slurp(xml).find("no golden check"), std::string::npos);
}

}  // namespace
