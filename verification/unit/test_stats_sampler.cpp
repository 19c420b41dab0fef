// Statistics over time (tlm/stats_sampler.hpp): exact interval boundaries, deltas that sum to
// the end-of-run totals, means per interval, gauges, resets, the row cap, Perfetto counters,
// and a run whose events and kernel statistics are the same with and without the sampler.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "tlm/simulation.hpp"
#include "tlm/stats.hpp"
#include "tlm/stats_sampler.hpp"
#include "tlm/trace/perfetto.hpp"

using namespace tlm;
using namespace tlm::literals;
namespace fs = std::filesystem;

namespace {

struct Csv {
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
};

Csv read_csv(const fs::path& p) {
  std::ifstream f(p);
  EXPECT_TRUE(f.good()) << p;
  Csv c;
  std::string line;
  auto split = [](const std::string& l) {
    std::vector<std::string> v;
    std::stringstream ss(l);
    std::string cell;
    while (std::getline(ss, cell, ',')) v.push_back(cell);
    if (!l.empty() && l.back() == ',') v.emplace_back();
    return v;
  };
  std::getline(f, line);
  c.header = split(line);
  while (std::getline(f, line)) {
    const auto cells = split(line);
    EXPECT_EQ(cells.size(), c.header.size()) << line;
    std::map<std::string, std::string> r;
    for (std::size_t i = 0; i < cells.size() && i < c.header.size(); ++i) r[c.header[i]] = cells[i];
    c.rows.push_back(r);
  }
  return c;
}

fs::path scratch(const std::string& name) {
  const fs::path d = fs::path(RTLM_BINARY_DIR) / "test-scratch" / "stats_sampler";
  fs::create_directories(d);
  return d / name;
}

// A model: one "busy" counter bumped at fixed times, latencies sampled into an Average, a
// Scalar that follows the last value. Events at 0, 5, 10 (exactly a boundary), 12, 25, 40 us.
struct Model {
  StatGroup root;
  Counter& hits = root.counter("m.hits", "", "events");
  Average& lat = root.average("m.lat", "ns", "latency");
  Scalar& level = root.scalar("m.level", "", "last level");
  Formula& twice = root.formula("m.twice", [this] { return 2.0 * static_cast<double>(hits.value()); }, "", "2 hits");

  void spawn(Simulation& sim) {
    sim.spawn("m", [this]() -> Co<void> {
      const Time at[] = {0_us, 5_us, 10_us, 12_us, 25_us, 40_us};
      Time now = 0_us;
      double x = 1;
      for (Time t : at) {
        co_await wait(t - now);
        now = t;
        ++hits;
        lat.sample(x);
        level = x;
        x *= 2;
      }
    });
  }
};

// The poll hook of rtlm run: the sampler sees every time step.
void attach(Simulation& sim, IntervalSampler& s) {
  sim.set_interrupt_poll([&] {
    s.advance(sim.now(), sim.next_event_time());
    return false;
  });
}

}  // namespace

TEST(StatsSampler, BoundariesAreExactAndDeltasSumToTotals) {
  Simulation sim;
  Model m;
  m.spawn(sim);
  const fs::path out = scratch("exact.csv");
  IntervalSampler s(m.root, 10_us, out.string());
  attach(sim, s);
  sim.run();
  s.finish(sim.now());
  EXPECT_EQ(sim.now(), 40_us);

  const Csv c = read_csv(out);
  ASSERT_EQ(c.header, (std::vector<std::string>{"interval", "t_start_s", "t_end_s", "m.hits", "m.lat.count",
                                                "m.lat.mean", "m.level", "m.twice"}));
  // Rows [0,10) [10,20) [20,30) [30,40) and the last row [40,40] holding the event at 40 us.
  ASSERT_EQ(c.rows.size(), 5u);
  const std::vector<std::string> hits{"2", "2", "1", "0", "1"};
  const std::vector<std::string> mean{"1.5", "6", "16", "", "32"};  // (1+2)/2, (4+8)/2, 16, none, 32
  const std::vector<std::string> level{"2", "8", "16", "16", "32"};
  const std::vector<std::string> t0{"0", "0.00001", "0.00002", "0.00003", "0.00004"};
  const std::vector<std::string> t1{"0.00001", "0.00002", "0.00003", "0.00004", "0.00004"};
  std::uint64_t sum = 0;
  for (std::size_t i = 0; i < c.rows.size(); ++i) {
    const auto& r = c.rows[i];
    EXPECT_EQ(r.at("interval"), std::to_string(i));
    EXPECT_EQ(r.at("t_start_s"), t0[i]) << i;
    EXPECT_EQ(r.at("t_end_s"), t1[i]) << i;
    EXPECT_EQ(r.at("m.hits"), hits[i]) << "row " << i << ": the event at exactly 10 us belongs to [10, 20)";
    EXPECT_EQ(r.at("m.lat.count"), hits[i]) << i;
    EXPECT_EQ(r.at("m.lat.mean"), mean[i]) << i;
    EXPECT_EQ(r.at("m.level"), level[i]) << i;
    sum += std::stoull(r.at("m.hits"));
  }
  EXPECT_EQ(sum, m.hits.value());
  EXPECT_EQ(c.rows.back().at("m.twice"), "12");
  EXPECT_EQ(s.rows(), 5u);
  EXPECT_FALSE(s.truncated());
  EXPECT_FALSE(fs::exists(out.string() + ".tmp"));
}

TEST(StatsSampler, TheRunIsIdenticalWithAndWithoutTheSampler) {
  auto run = [](bool sample) {
    Simulation sim;
    Model m;
    m.spawn(sim);
    std::unique_ptr<IntervalSampler> s;
    if (sample) {
      s = std::make_unique<IntervalSampler>(m.root, 3_us, scratch("same.csv").string());
      attach(sim, *s);
    } else {
      sim.set_interrupt_poll([] { return false; });
    }
    sim.run();
    if (s) s->finish(sim.now());
    return std::vector<std::uint64_t>{sim.now().value(), sim.events_triggered(), sim.delta_count(),
                                      sim.process_activations(), m.hits.value()};
  };
  EXPECT_EQ(run(true), run(false));
}

TEST(StatsSampler, ACounterResetCountsFromZeroAgain) {
  Simulation sim;
  StatGroup root;
  Counter& c = root.counter("c", "", "");
  sim.spawn("p", [&]() -> Co<void> {
    c += 5;
    co_await wait(15_us);
    root.reset();  // end of a warm-up
    c += 3;
    co_await wait(10_us);
  });
  const fs::path out = scratch("reset.csv");
  IntervalSampler s(root, 10_us, out.string());
  attach(sim, s);
  sim.run();
  s.finish(sim.now());
  const Csv csv = read_csv(out);
  ASSERT_EQ(csv.rows.size(), 3u);  // [0,10) [10,20) [20,25]
  EXPECT_EQ(csv.rows[0].at("c"), "5");
  EXPECT_EQ(csv.rows[1].at("c"), "3");  // 5 -> reset -> 3: counted from zero
  EXPECT_EQ(csv.rows[2].at("c"), "0");
}

TEST(StatsSampler, RowsAreCappedAndTheFileStaysValid) {
  Simulation sim;
  Model m;
  m.spawn(sim);
  const fs::path out = scratch("cap.csv");
  IntervalSampler s(m.root, 1_ns, out.string(), nullptr, 100);  // 40 000 boundaries
  attach(sim, s);
  sim.run();
  s.finish(sim.now());
  EXPECT_TRUE(s.truncated());
  EXPECT_LT(s.rows(), 100u);
  const Csv c = read_csv(out);
  EXPECT_EQ(c.rows.size(), s.rows());
}

TEST(StatsSampler, PerfettoCountersComeFromTheSameSamples) {
  Simulation sim;
  Model m;
  m.spawn(sim);
  const fs::path json_path = scratch("counters.json");
  {
    trace::PerfettoWriter pw(json_path.string());
    IntervalSampler s(m.root, 10_us, scratch("counters.csv").string(), &pw);
    attach(sim, s);
    sim.run();
    s.finish(sim.now());
    pw.close();
  }
  // One event per line (tlm/trace/perfetto.hpp); the counter samples of m.hits in order.
  std::ifstream f(json_path);
  std::vector<double> hits;
  for (std::string line; std::getline(f, line);) {
    if (line.find("\"ph\":\"C\"") == std::string::npos || line.find("\"stats.m.hits\"") == std::string::npos) continue;
    const std::string key = "\"value\":";
    const auto at = line.find(key);
    ASSERT_NE(at, std::string::npos) << line;
    hits.push_back(std::stod(line.substr(at + key.size())));
  }
  EXPECT_EQ(hits, (std::vector<double>{2, 2, 1, 0, 1}));
}

TEST(StatsSampler, ZeroIntervalAndUnwritableFileAreErrors) {
  StatGroup root;
  EXPECT_THROW(IntervalSampler(root, 0_us, scratch("zero.csv").string()), std::invalid_argument);
  EXPECT_THROW(IntervalSampler(root, 1_us, "/nonexistent-dir/x.csv"), std::runtime_error);
}
