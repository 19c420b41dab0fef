// Timing tier: reference outputs diffed after filtering (SST's refFiles). Each case of
// cases.json runs rtlm, then `rtlm compare` checks the report against ref/<case>.json, which
// holds the selected fields only, under tolerances.json (only REF's keys; 1e-12 relative).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "verification/support/rtlm_cli.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
const fs::path kDir = fs::path(RTLM_SOURCE_DIR) / "verification" / "timing";

json load(const fs::path& p) {
  std::ifstream f(p);
  if (!f) throw std::runtime_error("cannot read " + p.string());
  return json::parse(f);
}

class TimingRef : public ::testing::TestWithParam<json> {};
}  // namespace

TEST_P(TimingRef, MatchesReference) {
  const json& c = GetParam();
  const std::string name = c["name"];
  const fs::path out = fs::path(RTLM_BINARY_DIR) / "test-out" / "timing" / name;
  fs::remove_all(out);
  std::string args;
  for (const auto& a : c["args"]) args += " '" + a.get<std::string>() + "'";
  const fs::path logs = rtlm::testing::scratch("timing/" + name);
  const auto run = rtlm::testing::run_rtlm(args + " --quiet --out " + out.string(), logs);
  ASSERT_EQ(run.code, 0) << "rtlm" << args << ":\n" << run.err;
  const fs::path ref_path = kDir / "ref" / (name + ".json");
  ASSERT_TRUE(fs::exists(ref_path)) << "no reference " << ref_path << ": run scripts/update-timing-refs";
  // The reference must hold exactly the fields the case selects (a field dropped from the
  // reference would silently stop being checked).
  const json ref = load(ref_path);
  std::vector<std::string> want, have;
  for (const auto& f : c["fields"]) want.push_back(f);
  for (const auto& [k, v] : ref.items()) have.push_back(k);
  std::sort(want.begin(), want.end());
  EXPECT_EQ(have, want) << ref_path << " does not hold the fields cases.json lists: run scripts/update-timing-refs";
  const auto cmp = rtlm::testing::run_rtlm(
      "compare --max-lines 0 -t " + (kDir / "tolerances.json").string() + " " + ref_path.string() + " " +
          (out / "report.json").string(),
      logs);
  EXPECT_EQ(cmp.code, 0) << name << ": the report differs from " << ref_path.filename().string() << ":\n"
                         << rtlm::testing::slurp(logs / "stdout.txt") << cmp.err
                         << "  (a deliberate timing change? regenerate with scripts/update-timing-refs and commit "
                            "the diff)";
}

INSTANTIATE_TEST_SUITE_P(Cases, TimingRef, ::testing::ValuesIn([] {
                           const json all = load(kDir / "cases.json");
                           return std::vector<json>(all["cases"].begin(), all["cases"].end());
                         }()),
                         [](const ::testing::TestParamInfo<json>& i) {
                           std::string n = i.param["name"];
                           for (char& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });
