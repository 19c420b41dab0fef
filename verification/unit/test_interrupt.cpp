// The stop request (SIGINT/SIGTERM) and the checkpoints of long host-side jobs
// (tlm/interrupt.hpp, docs/reliability.md: Interruptions).
#include "tlm/interrupt.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <string>
#include <thread>
#include <vector>

#include <fstream>

#include "firmware/mpbr/bbox_partition.hpp"
#include "scenes/mpbr/mesh.hpp"
#include "scenes/terrain/fractal.hpp"
#include "tlm/input_file.hpp"
#include "tlm/simulation.hpp"
#include "verification/support/rtlm_cli.hpp"

namespace {

using namespace std::chrono_literals;

// Each test starts and ends with no request pending.
class Interrupt : public ::testing::Test {
 protected:
  void SetUp() override { tlm::clear_interrupt(); }
  void TearDown() override { tlm::clear_interrupt(); }
};

TEST_F(Interrupt, FlagAndSignalHandlers) {
  EXPECT_FALSE(tlm::interrupt_requested());
  tlm::request_interrupt();
  EXPECT_TRUE(tlm::interrupt_requested());
  EXPECT_EQ(tlm::interrupt_signal(), 0);  // asked for by code, not by a signal
  EXPECT_STREQ(tlm::interrupt_signal_name(), "");
  tlm::clear_interrupt();
  tlm::install_signal_handlers();
  ASSERT_EQ(std::raise(SIGINT), 0);  // the handler only records the request: we survive
  EXPECT_TRUE(tlm::interrupt_requested());
  EXPECT_STREQ(tlm::interrupt_signal_name(), "SIGINT");
  tlm::clear_interrupt();
  tlm::install_signal_handlers();  // one-shot: installed again for the next signal
  ASSERT_EQ(std::raise(SIGTERM), 0);
  EXPECT_TRUE(tlm::interrupt_requested());
  EXPECT_STREQ(tlm::interrupt_signal_name(), "SIGTERM");
}

TEST_F(Interrupt, CheckpointThrowsOnlyWhenAsked) {
  EXPECT_NO_THROW(tlm::checkpoint("loading"));  // no HostWork, no request
  tlm::request_interrupt();
  try {
    tlm::checkpoint("partitioning", 0.5);
    FAIL() << "no Interrupted";
  } catch (const tlm::Interrupted& e) {
    EXPECT_EQ(e.job(), "partitioning");
    EXPECT_STREQ(e.what(), "interrupted while partitioning");
  }
}

TEST_F(Interrupt, StopPredicateAndProgressAreThrottled) {
  std::atomic<bool> stop{false};
  int stop_calls = 0;
  std::vector<std::pair<std::string, double>> shown;
  tlm::HostWork work(
      [&] {
        ++stop_calls;
        return stop.load();
      },
      [&](std::string_view job, double f) { shown.emplace_back(std::string(job), f); });
  EXPECT_EQ(tlm::HostWork::current(), &work);
  // Many checkpoints within 200 ms call neither callback.
  for (int i = 0; i < 100000; ++i) tlm::checkpoint("loading", 0.25);
  EXPECT_LE(stop_calls, 1);
  std::this_thread::sleep_for(250ms);
  tlm::checkpoint("loading", 0.75);
  EXPECT_GE(stop_calls, 1);
  ASSERT_FALSE(shown.empty());
  EXPECT_EQ(shown.back().first, "loading");
  EXPECT_DOUBLE_EQ(shown.back().second, 0.75);
  stop = true;
  std::this_thread::sleep_for(250ms);
  EXPECT_THROW(tlm::checkpoint("loading"), tlm::Interrupted);
  // Once stopping, every later checkpoint throws at once, without waiting for the interval.
  EXPECT_THROW(tlm::checkpoint("meshing"), tlm::Interrupted);
}

TEST_F(Interrupt, HostWorkNestsAndWorkersJoin) {
  EXPECT_EQ(tlm::HostWork::current(), nullptr);
  std::atomic<bool> stop{false};
  tlm::HostWork outer([&] { return stop.load(); }, nullptr);
  {
    tlm::HostWork inner(nullptr, nullptr);
    EXPECT_EQ(tlm::HostWork::current(), &inner);
  }
  EXPECT_EQ(tlm::HostWork::current(), &outer);
  // A worker thread sees no HostWork until it joins one; then the run's stop reaches it.
  stop = true;
  std::atomic<int> outcome{-1};
  std::thread worker([&, parent = tlm::HostWork::current()] {
    if (tlm::HostWork::current() != nullptr) return;
    tlm::HostWork::Join join(parent);
    const auto deadline = std::chrono::steady_clock::now() + 2s;
    try {
      while (std::chrono::steady_clock::now() < deadline) tlm::checkpoint("terrain");
      outcome = 0;
    } catch (const tlm::Interrupted&) {
      outcome = 1;
    }
  });
  worker.join();
  EXPECT_EQ(outcome.load(), 1);
}

TEST_F(Interrupt, SignalStopsAWorkerWithoutHostWork) {
  std::atomic<bool> started{false};
  std::atomic<int> outcome{-1};
  std::thread worker([&] {
    started = true;
    try {
      for (;;) tlm::checkpoint("terrain");
    } catch (const tlm::Interrupted&) {
      outcome = 1;
    }
  });
  while (!started) std::this_thread::yield();
  tlm::request_interrupt();
  worker.join();
  EXPECT_EQ(outcome.load(), 1);
}

// A run whose simulated time never advances (the functional level: every step is a delta
// cycle) still sees a stop request: the poll is also called every kDeltaPollInterval delta
// cycles, and says it is not between time steps then (a sampler must not sample there).
TEST_F(Interrupt, DeltaCyclesAlonePollTheStop) {
  tlm::Simulation sim("deltas");
  tlm::Event ping(sim, "ping");
  std::uint64_t turns = 0;
  sim.spawn("spinner", [&]() -> tlm::Co<void> {
    for (;;) {
      ping.notify_delta();
      co_await ping;
      ++turns;
    }
  });
  int polls = 0, between_steps = 0;
  sim.set_interrupt_poll([&] {
    ++polls;
    if (sim.polling_between_time_steps()) ++between_steps;
    return polls == 5;
  });
  sim.run();
  EXPECT_TRUE(sim.interrupted());
  EXPECT_EQ(sim.now(), tlm::Time::zero());
  EXPECT_EQ(polls, 5);
  EXPECT_EQ(between_steps, 0);  // no time step ever happened
  EXPECT_GE(turns, 4 * tlm::Simulation::kDeltaPollInterval);
  EXPECT_LE(turns, 5 * tlm::Simulation::kDeltaPollInterval + 1);
}

// The long builders stop at a request instead of finishing: the terrain generator (on its
// worker threads too), the OBJ reader and the mesh partitioner; a stop is not a fault of the
// file, so load_for_key passes it on as it is (not as a configuration error, exit 2).
TEST_F(Interrupt, LongBuildersStopAtTheRequest) {
  rtlm::scenes::FractalParams fp;
  fp.width = fp.height = 512;
  for (int threads : {1, 2}) {
    fp.threads = threads;
    tlm::request_interrupt();
    EXPECT_THROW((void)rtlm::scenes::generate_fractal(fp), tlm::Interrupted) << threads;
    tlm::clear_interrupt();
    // The embedder's stop (no signal) reaches the worker threads through HostWork::Join.
    tlm::HostWork work([] { return true; }, nullptr);
    std::this_thread::sleep_for(250ms);
    EXPECT_THROW((void)rtlm::scenes::generate_fractal(fp), tlm::Interrupted) << threads;
  }
  EXPECT_NO_THROW((void)rtlm::scenes::generate_fractal(fp));  // and nothing sticks

  // An OBJ long enough to reach a checkpoint (one every 65536 lines).
  const auto dir = rtlm::testing::scratch("interrupt");
  const auto obj = dir / "long.obj";
  {
    std::ofstream f(obj);
    const int n = 200;
    for (int y = 0; y <= n; ++y)
      for (int x = 0; x <= n; ++x) f << "v " << x << ' ' << y << " 0\n";
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const int a = y * (n + 1) + x + 1;
        f << "f " << a << ' ' << a + 1 << ' ' << a + n + 2 << "\nf " << a << ' ' << a + n + 2 << ' ' << a + n + 1
          << "\n";
      }
  }
  const auto mesh = rtlm::scenes::mpbr::load_mesh(obj);
  ASSERT_EQ(mesh.triangle_count(), 80000u);
  tlm::request_interrupt();
  EXPECT_THROW((void)rtlm::scenes::mpbr::load_mesh(obj), tlm::Interrupted);
  EXPECT_THROW(
      (void)tlm::load_for_key("mpbr.object.mesh", obj.string(), [&] { return rtlm::scenes::mpbr::load_mesh(obj); }),
      tlm::Interrupted);
  EXPECT_THROW((void)rtlm::mpbr::partition_mesh(mesh.positions, mesh.triangles, rtlm::mpbr::PartitionParams{}),
               tlm::Interrupted);
  tlm::clear_interrupt();
  EXPECT_NO_THROW((void)rtlm::mpbr::partition_mesh(mesh.positions, mesh.triangles, rtlm::mpbr::PartitionParams{}));
}

}  // namespace
