// `rtlm run --stats-interval T` end to end: the CSV's counter columns sum to stats.json's
// totals, the run's results are the same with and without sampling, the file is deterministic,
// Perfetto gets the counter tracks, and a bad interval is a usage error.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "verification/support/rtlm_cli.hpp"

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using rtlm::testing::run_rtlm;
using rtlm::testing::slurp;

namespace {
fs::path scratch(const std::string& name) { return rtlm::testing::scratch("stats_interval/" + name); }

std::vector<std::string> split(const std::string& l) {
  std::vector<std::string> v;
  std::stringstream ss(l);
  std::string c;
  while (std::getline(ss, c, ',')) v.push_back(c);
  if (!l.empty() && l.back() == ',') v.emplace_back();
  return v;
}

// Column name -> its cells, in row order.
std::map<std::string, std::vector<std::string>> columns(const fs::path& csv) {
  std::ifstream f(csv);
  std::string line;
  std::getline(f, line);
  const auto head = split(line);
  std::map<std::string, std::vector<std::string>> cols;
  while (std::getline(f, line)) {
    const auto cells = split(line);
    EXPECT_EQ(cells.size(), head.size()) << line.substr(0, 200);
    for (std::size_t i = 0; i < head.size() && i < cells.size(); ++i) cols[head[i]].push_back(cells[i]);
  }
  return cols;
}

// Every counter of a stats.json tree: dotted path -> value.
void counters(const nlohmann::json& j, const std::string& prefix, std::map<std::string, std::uint64_t>& out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!it->is_object()) continue;
    const std::string p = prefix.empty() ? it.key() : prefix + "." + it.key();
    const auto kind = it->find("kind");
    if (kind != it->end() && kind->is_string()) {
      if (*kind == "counter") out[p] = it->at("value").get<std::uint64_t>();
    } else {
      counters(*it, p, out);
    }
  }
}

// The report without what legitimately differs (host times, the outputs list, the interval).
nlohmann::json comparable(nlohmann::json r) {
  for (const char* k : {"host_time_s", "host_s_per_frame", "host_build_s", "host_run_s", "host_run_s_per_frame",
                        "host_peak_rss_bytes", "outputs", "stats_interval"})
    r.erase(k);
  r["summary"].erase("host");
  return r;
}
}  // namespace

TEST(StatsIntervalCli, CounterColumnsSumToTheTotalsAndResultsDoNotChange) {
  const fs::path a = scratch("with"), b = scratch("without");
  const std::string args = "run example-contended --fidelity at --frames 2 -q";
  auto ra = run_rtlm(args + " --stats-interval '2 us' --out " + a.string(), a);
  ASSERT_EQ(ra.code, 0) << ra.err;
  auto rb = run_rtlm(args + " --out " + b.string(), b);
  ASSERT_EQ(rb.code, 0) << rb.err;

  const auto rep = nlohmann::json::parse(slurp(a / "report.json"));
  ASSERT_TRUE(rep.contains("stats_interval"));
  EXPECT_EQ(rep["stats_interval"]["interval_s"].get<double>(), 2e-6);
  EXPECT_FALSE(rep["stats_interval"]["truncated"].get<bool>());
  EXPECT_THAT(rep["outputs"].dump(), HasSubstr("stats_intervals.csv"));
  EXPECT_EQ(comparable(rep), comparable(nlohmann::json::parse(slurp(b / "report.json"))))
      << "sampling changed the run";
  EXPECT_EQ(slurp(a / "stats.json"), slurp(b / "stats.json"));

  const auto cols = columns(a / "stats_intervals.csv");
  const std::size_t rows = cols.at("interval").size();
  EXPECT_EQ(rows, rep["stats_interval"]["rows"].get<std::size_t>());
  // A run of sim_time_s, cut every 2 us, plus the last partial row.
  const double sim = rep["sim_time_s"].get<double>();
  EXPECT_EQ(rows, static_cast<std::size_t>(sim / 2e-6) + 1);
  EXPECT_NEAR(std::stod(cols.at("t_end_s").back()), sim, 1e-15);

  std::map<std::string, std::uint64_t> total;
  counters(nlohmann::json::parse(slurp(a / "stats.json")), "", total);
  ASSERT_GT(total.size(), 10u);
  for (const auto& [path, value] : total) {
    ASSERT_TRUE(cols.count(path)) << path << " has no column";
    std::uint64_t sum = 0;
    for (const auto& cell : cols.at(path)) sum += std::stoull(cell);
    EXPECT_EQ(sum, value) << path;
  }
}

TEST(StatsIntervalCli, DeterministicAndPerfettoCounterTracks) {
  const fs::path a = scratch("det_a"), b = scratch("det_b");
  const std::string args = "run example --fidelity lt --frames 1 -q --trace perfetto --stats-interval '5 us' --out ";
  ASSERT_EQ(run_rtlm(args + a.string(), a).code, 0);
  ASSERT_EQ(run_rtlm(args + b.string(), b).code, 0);
  const std::string x = slurp(a / "stats_intervals.csv");
  EXPECT_GT(x.size(), 100u);
  EXPECT_TRUE(x == slurp(b / "stats_intervals.csv"));
  EXPECT_THAT(slurp(a / "trace.json"), HasSubstr("\"stats.example.memory.reads\""));
}

TEST(StatsIntervalCli, BadIntervalsAreUsageErrors) {
  const fs::path d = scratch("bad");
  for (const char* bad : {"0 us", "ten", "-1 us", "3 furlongs"}) {
    auto r = run_rtlm(std::string("run example --frames 1 --stats-interval '") + bad + "' --out " + d.string(), d);
    EXPECT_EQ(r.code, 2) << bad << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr("--stats-interval")) << bad;
  }
}
