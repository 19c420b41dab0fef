// `rtlm compare`'s comparison logic (models/platforms/compare.hpp, docs/compare.md): flattening,
// globs, tolerance files and their errors, the rules applied to values, the order of changes,
// pairing of files, run directories and trees; junit::escape.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "models/platforms/compare.hpp"
#include "models/platforms/junit.hpp"
#include "tlm/config.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
namespace cmp = rtlm::compare;

cmp::Tolerances tolerances(const char* text) { return cmp::Tolerances::parse(json::parse(text), "tol.json"); }

TEST(CompareFlatten, DottedPathsOfLeaves) {
  const auto f = cmp::flatten(json::parse(R"({"a": {"b": 1, "c": [2, {"d": "x"}], "e": {}, "f": []}, "g": null})"));
  const std::map<std::string, json> want{{"a.b", 1}, {"a.c[0]", 2}, {"a.c[1].d", "x"},
                                         {"a.e", json::object()}, {"a.f", json::array()}, {"g", nullptr}};
  EXPECT_EQ(f, want);
  EXPECT_EQ(cmp::flatten(json(3)), (std::map<std::string, json>{{"", 3}}));
  // A key holding dots (the timing tier's references) flattens to the same path as the nesting.
  EXPECT_EQ(cmp::flatten(json::parse(R"({"stats.x.mean": 2})")), cmp::flatten(json::parse(R"({"stats": {"x": {"mean": 2}}})")));
}

TEST(CompareFlatten, RefusesAbsurdNesting) {
  json j = 1;
  for (int i = 0; i < 300; ++i) j = json::array({j});
  EXPECT_THROW(cmp::flatten(j), tlm::ConfigError);
}

TEST(CompareGlob, Matches) {
  struct Case {
    const char* glob;
    const char* path;
    bool match;
  };
  const Case cases[] = {
      {"host_time_s", "host_time_s", true},      {"host_*", "host_time_s", true},
      {"host_*", "summary.host_s", false},       {"**.host_*", "summary.host_s", true},
      {"**.host_*", "host_s", true},             {"**.host_*.**", "summary.host_s.background", true},
      {"stats.*.mean", "stats.gen0.mean", true}, {"stats.*.mean", "stats.a.gen0.mean", false},
      {"stats.**.mean", "stats.a.gen0.mean", true}, {"stats.**.mean", "stats.mean", true},
      {"stats.**", "stats.a.b", true},           {"stats.**", "stats", true},
      {"stats.**", "statsx", false},             {"gen?.bytes", "gen7.bytes", true},
      {"gen?.bytes", "gen10.bytes", false},      {"*.buckets[*]", "lat.buckets[3]", true},
      {"frame_times_s[1]", "frame_times_s[1]", true}, {"frame_times_s[1]", "frame_times_s[10]", false},
      {"a*b*c", "axxbyyc", true},                {"a*b*c", "axxbyy", false},
      {"**", "anything.at.all", true},           {"*", "a.b", false},
  };
  for (const auto& c : cases) EXPECT_EQ(cmp::glob_match(c.glob, c.path), c.match) << c.glob << " vs " << c.path;
}

TEST(CompareGlob, Problems) {
  for (const char* bad : {"", ".a", "a.", "a..b", "a**", "**b.c", "a.{b,c}", "a\\.b", "a.***"})
    EXPECT_NE(cmp::glob_problem(bad), "") << bad;
  for (const char* ok : {"a", "**", "a.**.b", "*", "x[*]", "a-b_c.d?"}) EXPECT_EQ(cmp::glob_problem(ok), "") << ok;
}

TEST(CompareTolerances, ParsesFile) {
  const auto t = tolerances(R"({"about": "x", "default": {"rel": 1e-12}, "ref_keys_only": true,
      "rules": [{"match": "stats.**.mean", "rel": 0.01, "why": "noisy"}, {"match": "a.*", "abs": 2, "rel": 0.5},
                {"match": "fidelity", "exact": true}, {"match": "outputs[*]", "ignore": true}]})");
  EXPECT_TRUE(t.ref_keys_only);
  EXPECT_EQ(t.fallback.kind, cmp::Rule::Kind::kTolerance);
  EXPECT_EQ(t.fallback.rel, 1e-12);
  ASSERT_EQ(t.rules.size(), 3u + 4u);  // the three built-in ignores, then the file's four
  EXPECT_EQ(t.rules[0].label, "built-in **.host_*");
  EXPECT_EQ(t.rules[3].label, "rules[0] stats.**.mean");
  EXPECT_EQ(t.rules[4].describe(), "abs=2 rel=0.5");
  EXPECT_EQ(t.rules[5].kind, cmp::Rule::Kind::kExact);
  EXPECT_EQ(t.rules[6].kind, cmp::Rule::Kind::kIgnore);
  EXPECT_EQ(&t.rule_for("stats.x.y.mean"), &t.rules[3]);
  EXPECT_EQ(t.rule_for("stats.x.desc").label, "built-in **.desc");  // before any rule of the file
  EXPECT_EQ(&t.rule_for("nothing"), &t.fallback);
  EXPECT_EQ(tolerances(R"({"builtin_ignores": false})").rules.size(), 0u);
  EXPECT_EQ(cmp::Tolerances::builtin().fallback.kind, cmp::Rule::Kind::kExact);
}

TEST(CompareTolerances, ErrorsNameFileKeyAndValidValues) {
  struct Case {
    const char* text;
    const char* message;  // expected in the error, after "tol.json: "
  };
  const Case cases[] = {
      {R"([1])", "(top level): must be a JSON object with keys about, builtin_ignores, default, ref_keys_only, rules"},
      {R"({"rule": []})", "rule: unknown key; valid: about, builtin_ignores, default, ref_keys_only, rules"},
      {R"({"about": 3})", "about: must be a string"},
      {R"({"default": {"rel": -0.1}})", "default.rel: must be a finite number >= 0 (got -0.1)"},
      {R"({"default": {"ignore": true}})", "default.ignore: unknown key; valid: abs, rel, exact, why"},
      {R"({"default": {}})", "default: needs one of abs, rel (numbers >= 0), exact: true"},
      {R"({"rules": {}})", "rules: must be an array"},
      {R"({"rules": [3]})", "rules[0]: must be an object with keys match, abs, rel, exact, ignore, why"},
      {R"({"rules": [{"rel": 0.1}]})", "rules[0].match: missing"},
      {R"({"rules": [{"match": 1, "rel": 0.1}]})", "rules[0].match: must be a string"},
      {R"({"rules": [{"match": "a", "rel": 0.1}, {"match": "a..b", "rel": 0.1}]})",
       "rules[1].match: bad glob 'a..b': an empty segment"},
      {R"({"rules": [{"match": "a**", "rel": 0.1}]})", "rules[0].match: bad glob 'a**': '**' must be a whole segment"},
      {R"({"rules": [{"match": "a", "tol": 0.1}]})", "rules[0].tol: unknown key; valid: match, abs, rel, exact, ignore, why"},
      {R"({"rules": [{"match": "a", "abs": "1"}]})", "rules[0].abs: must be a number >= 0"},
      {R"({"rules": [{"match": "a", "exact": true, "rel": 0.1}]})", "rules[0]: 'exact: true' cannot be combined"},
      {R"({"rules": [{"match": "a", "exact": "yes"}]})", "rules[0].exact: must be true or false"},
      {R"({"rules": [{"match": "a", "ignore": true, "exact": true}]})", "rules[0]: 'exact' and 'ignore' cannot both"},
      {R"({"rules": [{"match": "a"}]})", "rules[0]: needs one of abs, rel (numbers >= 0), exact: true or ignore: true"},
      {R"({"ref_keys_only": 1})", "ref_keys_only: must be true or false"},
  };
  for (const auto& c : cases) {
    try {
      tolerances(c.text);
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const tlm::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("tol.json: ") + c.message), std::string::npos)
          << c.text << "\n  gave: " << e.what();
    }
  }
}

TEST(CompareJson, IdenticalHasNoChanges) {
  const json a = json::parse(R"({"x": 1, "y": [1.5, "s"], "z": {"w": null, "b": true}, "host_time_s": 1.0})");
  json b = a;
  b["host_time_s"] = 2.0;  // ignored by default
  const auto r = cmp::compare_json(a, b, cmp::Tolerances::builtin(), "r");
  EXPECT_TRUE(r.changes.empty());
  EXPECT_EQ(r.compared, 5u);
  EXPECT_EQ(r.ignored.at("built-in **.host_*"), 1u);
  EXPECT_EQ(r.failures(), 0u);
}

TEST(CompareJson, RulesApplyInOrderFirstMatchWins) {
  const auto t = tolerances(R"({"default": {"rel": 1e-12},
      "rules": [{"match": "lat.exact", "exact": true}, {"match": "lat.*", "rel": 0.01}, {"match": "n", "abs": 2},
                {"match": "skip", "ignore": true}]})");
  const json a = json::parse(R"({"lat": {"a": 100.0, "b": 100.0, "exact": 5.0}, "n": 10, "m": 1.0, "skip": "x"})");
  const json b = json::parse(R"({"lat": {"a": 100.9, "b": 102.0, "exact": 5.0000001}, "n": 12, "m": 1.0000000000001,
                                 "skip": "y"})");
  const auto r = cmp::compare_json(a, b, t, "r");
  std::map<std::string, bool> within;
  for (const auto& c : r.changes) within[c.path] = c.within;
  EXPECT_EQ(within, (std::map<std::string, bool>{{"lat.a", true}, {"lat.b", false}, {"lat.exact", false},
                                                 {"n", true}, {"m", true}}));
  EXPECT_EQ(r.failures(), 2u);
  EXPECT_EQ(r.ignored.at("rules[3] skip"), 1u);
  // Beyond tolerance first, largest relative change first.
  ASSERT_GE(r.changes.size(), 2u);
  EXPECT_EQ(r.changes[0].path, "lat.b");
  EXPECT_EQ(r.changes[0].rule, "rules[1] lat.*");
  EXPECT_DOUBLE_EQ(*r.changes[0].delta, 2.0);
  EXPECT_DOUBLE_EQ(*r.changes[0].rel_delta, 0.02);
  EXPECT_EQ(r.changes[1].path, "lat.exact");
}

TEST(CompareJson, NonNumbersExactMissingAddedAndTypes) {
  const json a = json::parse(R"({"s": "lt", "b": true, "gone": 1, "t": 1, "nul": null, "int": 3})");
  const json b = json::parse(R"({"s": "at", "b": true, "new": [1], "t": "1", "nul": null, "int": 3.0})");
  const auto r = cmp::compare_json(a, b, tolerances(R"({"default": {"rel": 0.5}})"), "r");
  std::map<std::string, cmp::Change::Kind> kinds;
  for (const auto& c : r.changes) kinds[c.path] = c.kind;
  EXPECT_EQ(kinds, (std::map<std::string, cmp::Change::Kind>{{"s", cmp::Change::Kind::kValue},
                                                             {"gone", cmp::Change::Kind::kMissing},
                                                             {"t", cmp::Change::Kind::kType},
                                                             {"new[0]", cmp::Change::Kind::kAdded}}));
  EXPECT_EQ(r.failures(), 4u);  // 3 == 3.0: numbers compare by value
  // Only REF's keys: the added path is not looked for.
  auto t = tolerances(R"({"ref_keys_only": true})");
  EXPECT_EQ(cmp::compare_json(a, b, t, "r").failures(), 3u);
}

TEST(CompareJson, ZeroReferenceAndLargeCounters) {
  const auto r = cmp::compare_json(json::parse(R"({"z": 0, "big": 18446744073709551615})"),
                                   json::parse(R"({"z": 2, "big": 18446744073709551614})"), cmp::Tolerances::builtin(), "r");
  ASSERT_EQ(r.changes.size(), 2u);
  EXPECT_EQ(r.changes[0].path, "z");  // +inf relative: the largest change
  EXPECT_TRUE(std::isinf(*r.changes[0].rel_delta));
  EXPECT_EQ(r.changes[1].path, "big");  // one count apart is still a difference
  EXPECT_DOUBLE_EQ(*r.changes[1].delta, -1.0);
}

TEST(CompareJson, SortPutsSizelessChangesFirstThenRelativeThenAbsolute) {
  std::vector<cmp::Change> v;
  const auto num = [](std::string p, double d, double rel, bool within = false) {
    cmp::Change c;
    c.path = std::move(p);
    c.delta = d;
    c.rel_delta = rel;
    c.within = within;
    return c;
  };
  v.push_back(num("small", 1, 0.001));
  v.push_back(num("ok", 100, 10, true));
  v.push_back(num("big-abs", 1000, 0.1));
  v.push_back(num("big-rel", 1, 0.5));
  v.push_back(num("same-rel", 10, 0.1));
  cmp::Change s;
  s.path = "string";
  v.push_back(s);
  cmp::sort_changes(v);
  std::vector<std::string> order;
  for (const auto& c : v) order.push_back(c.path);
  EXPECT_EQ(order, (std::vector<std::string>{"string", "big-rel", "big-abs", "same-rel", "small", "ok"}));
}

class ComparePairs : public ::testing::Test {
 protected:
  fs::path root = fs::path(RTLM_BINARY_DIR) / "test-scratch" / "compare-pairs";
  void SetUp() override {
    fs::remove_all(root);
    for (const char* f : {"a/r1/report.json", "a/r1/verify.json", "a/r2/stats.json", "a/g/r3/report.json",
                          "b/r1/report.json", "b/r1/stats.json", "b/g/r3/report.json", "b/r4/report.json",
                          "lone.json"}) {
      fs::create_directories((root / f).parent_path());
      std::ofstream(root / f) << "{}";
    }
  }
};

TEST_F(ComparePairs, TreesPairByRelativePath) {
  const auto p = cmp::pair_up(root / "a", root / "b");
  std::vector<std::string> names;
  for (const auto& x : p) names.push_back(x.name + (x.ref.empty() ? " -REF" : "") + (x.now.empty() ? " -NEW" : ""));
  EXPECT_EQ(names, (std::vector<std::string>{"g/r3/report.json", "r1/report.json", "r1/verify.json -NEW", "r2/ -NEW",
                                             "r4/ -REF"}));
}

TEST_F(ComparePairs, FilesAndRunDirectories) {
  auto p = cmp::pair_up(root / "lone.json", root / "b" / "r1");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].now, root / "b" / "r1" / "report.json");
  p = cmp::pair_up(root / "a" / "r2", root / "b" / "r1");  // stats.json only on one side: both sides' stats.json
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].name, "stats.json");
  EXPECT_THROW(cmp::pair_up(root / "lone.json", root / "a"), tlm::ConfigError);  // a file against a tree
  EXPECT_THROW(cmp::pair_up(root / "missing", root / "a"), tlm::ConfigError);
  fs::create_directories(root / "e1");
  fs::create_directories(root / "e2");
  EXPECT_THROW(cmp::pair_up(root / "e1", root / "e2"), tlm::ConfigError);  // no runs at all
}

TEST(JunitEscape, MakesAnyTextSafeXml) {
  EXPECT_EQ(rtlm::junit::escape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
  EXPECT_EQ(rtlm::junit::escape("l1\nl2\t"), "l1&#10;l2&#9;");
  EXPECT_EQ(rtlm::junit::escape(std::string("x\x01y", 3)), "x\xEF\xBF\xBDy");
  EXPECT_EQ(rtlm::junit::escape("\xC3\xA9"), "\xC3\xA9");    // é kept
  EXPECT_EQ(rtlm::junit::escape("\xC3"), "\xEF\xBF\xBD");    // truncated sequence replaced
  EXPECT_EQ(rtlm::junit::escape("\xED\xA0\x80"), "\xEF\xBF\xBD\xEF\xBF\xBD\xEF\xBF\xBD");  // a surrogate
}

}  // namespace
