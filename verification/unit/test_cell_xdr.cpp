// Unit tests of the MIC/XDR model alone: address interleave, idle read/write timing as the sum
// of its parts on the XDR clock, channel parallelism and serialisation, bank-busy conflicts
// with first-come-first-served order (reorder_window = 1) and with the default reordering
// window (a ready bank overtakes a busy one, within the window), streaming bandwidth bounded
// by 25.6 GB/s, streams from MiB-aligned regions, the queue depth statistics and trace, and
// parameters.
#include "models/cell/xdr.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "models/cell/facts.hpp"
#include "tlm/config.hpp"

namespace {

using rtlm::cell::Xdr;
using rtlm::cell::XdrParams;
using tlm::Time;
using Settings = std::map<std::string, std::string>;

struct XdrBench {
  tlm::Simulation sim;
  tlm::Config cfg;
  tlm::ParamRegistry reg{cfg};
  tlm::StatGroup stats;
  std::unique_ptr<tlm::trace::VcdWriter> vcd;
  std::unique_ptr<rtlm::ModelContext> ctx;
  std::unique_ptr<Xdr> xdr;

  explicit XdrBench(const Settings& set = {}, const std::string& vcd_path = "") {
    for (const auto& [k, v] : set) cfg.set_override(k + "=" + v);
    if (!vcd_path.empty()) vcd = std::make_unique<tlm::trace::VcdWriter>(vcd_path);
    ctx = std::make_unique<rtlm::ModelContext>(
        rtlm::ModelContext{sim, reg, stats, vcd.get(), nullptr, {}});
    xdr = std::make_unique<Xdr>(*ctx, "cell.chip0.xdr", XdrParams::declare(reg, "cell.xdr"));
  }
  ~XdrBench() {
    xdr.reset();
    if (vcd) vcd->close();
  }
  Time cyc(std::uint64_t n) const { return xdr->clock().cycle_start(n); }
  // Issues the requests at t = 0, each in its own process; returns completion times.
  std::vector<Time> run(const std::vector<std::pair<bool, std::uint64_t>>& reqs,
                        std::uint32_t bytes = 128) {
    auto done = std::make_shared<std::vector<Time>>(reqs.size());
    for (std::size_t i = 0; i < reqs.size(); ++i)
      sim.spawn("r" + std::to_string(i), [this, done, i, r = reqs[i], bytes]() -> tlm::Co<void> {
        co_await xdr->access(r.first, r.second, bytes);
        (*done)[i] = sim.now();
      });
    sim.run();
    return *done;
  }
  std::uint64_t counter(const std::string& k) const {
    const auto* c = dynamic_cast<const tlm::Counter*>(stats.find("cell.chip0.xdr." + k));
    return c ? c->value() : ~0ULL;
  }
};

TEST(CellXdr, DefaultsGiveThePublishedBandwidth) {
  XdrBench b;
  EXPECT_EQ(b.xdr->params().bytes_per_second(), rtlm::cell::facts::kXdrBytesPerSecond);
  EXPECT_EQ(b.xdr->params().channels, rtlm::cell::facts::kXdrChannels);
  EXPECT_EQ(b.xdr->clock().hz(), 400'000'000u);
  EXPECT_EQ(b.xdr->access_cycles(), 16u);  // 40 ns at 400 MHz
  EXPECT_EQ(b.xdr->bank_busy_cycles(), 16u);
  EXPECT_EQ(b.xdr->transfer_cycles(128), 4u);
  EXPECT_TRUE(b.reg.contains("cell.xdr.clock"));
  EXPECT_TRUE(b.reg.contains("cell.xdr.interleave"));
  EXPECT_TRUE(b.reg.contains("cell.xdr.bank_busy"));
  EXPECT_TRUE(b.reg.contains("cell.xdr.reorder_window"));
}

TEST(CellXdr, AddressesInterleaveOverChannelsThenBanks) {
  XdrBench b;
  EXPECT_EQ(b.xdr->channel_of(0), 0);
  EXPECT_EQ(b.xdr->channel_of(127), 0);
  EXPECT_EQ(b.xdr->channel_of(128), 1);
  EXPECT_EQ(b.xdr->channel_of(256), 0);
  EXPECT_EQ(b.xdr->bank_of(0), 0);
  EXPECT_EQ(b.xdr->bank_of(128), 0);
  EXPECT_EQ(b.xdr->bank_of(256), 1);
  EXPECT_EQ(b.xdr->bank_of(7 * 256), 7);
  EXPECT_EQ(b.xdr->bank_of(8 * 256), 0);
  EXPECT_EQ(b.xdr->split(64, 128), (std::vector<std::uint64_t>{64, 64}));
  EXPECT_EQ(b.xdr->split(0, 16384), (std::vector<std::uint64_t>{8192, 8192}));
  EXPECT_EQ(b.xdr->split(128, 16), (std::vector<std::uint64_t>{0, 16}));
  EXPECT_EQ(b.xdr->split(200, 400),
            (std::vector<std::uint64_t>{216, 184}));  // 56+128 on 1, 128+88 on 0
  XdrBench c(Settings{{"cell.xdr.interleave", "4096"}});
  EXPECT_EQ(c.xdr->channel_of(4095), 0);
  EXPECT_EQ(c.xdr->channel_of(4096), 1);
}

TEST(CellXdr, IdleReadIsAccessLatencyPlusTransferOnTheXdrClock) {
  XdrBench b;
  const auto t = b.run({{false, 0}});
  EXPECT_EQ(t[0], Time::ns(50));  // 16 + 4 cycles of 2.5 ns
  EXPECT_EQ(t[0], b.cyc(b.xdr->access_cycles() + b.xdr->transfer_cycles(128)));
  EXPECT_EQ(t[0], b.xdr->idle_done(Time::zero(), false, 0, 128));
  // Off an XDR edge the request waits for the next one.
  EXPECT_EQ(b.xdr->idle_done(Time::ns(1), false, 0, 128), Time::ns(52) + Time::ps(500));
}

TEST(CellXdr, WritesArePostedAndPayOnlyTheTransfer) {
  XdrBench b;
  const auto t = b.run({{true, 0}});
  EXPECT_EQ(t[0], Time::ns(10));
  EXPECT_EQ(b.counter("channel0.write_bytes"), 128u);
  EXPECT_EQ(b.counter("channel0.read_bytes"), 0u);
}

TEST(CellXdr, ChannelsRunInParallelAndDataOnAChannelSerialises) {
  XdrBench b;
  // Channel 0 bank 0, channel 1 bank 0, channel 0 bank 1.
  const auto t = b.run({{false, 0}, {false, 128}, {false, 256}});
  EXPECT_EQ(t[0], Time::ns(50));
  EXPECT_EQ(t[1], Time::ns(50));
  EXPECT_EQ(t[2], Time::ns(60));  // latency pipelines, the channel's data does not
  EXPECT_EQ(b.counter("channel0.requests"), 2u);
  EXPECT_EQ(b.counter("channel1.requests"), 1u);
  EXPECT_EQ(b.counter("channel0.bank_conflicts"), 0u);
}

TEST(CellXdr, ABusyBankDelaysItsRequestAndTheQueueBehindIt) {
  // First come first served: the MIC before its reordering window.
  XdrBench b(Settings{{"cell.xdr.reorder_window", "1"}});
  // A: channel 0 bank 0; B: channel 0 bank 0 again (2048 = 8 banks x 2 channels x 128);
  // C: channel 0 bank 1, behind B in the channel's first-come-first-served queue.
  const auto t = b.run({{false, 0}, {false, 2048}, {false, 256}});
  EXPECT_EQ(t[0], Time::ns(50));
  EXPECT_EQ(t[1], b.cyc(16 + 16 + 4));      // issues when the bank is free (40 ns), then 16 + 4
  EXPECT_EQ(t[2], b.cyc(16 + 16 + 4 + 4));  // issues with B, data after B's
  EXPECT_EQ(b.counter("channel0.bank_conflicts"), 1u);
}

TEST(CellXdr, AReadyBankOvertakesABusyOneWithinTheReorderWindow) {
  // The same three requests with the default window: C (bank 1) does not wait behind B (bank
  // 0, busy): it issues at once and takes the data slot after A's.
  XdrBench b;
  EXPECT_EQ(b.xdr->params().reorder_window, 32);
  const auto t = b.run({{false, 0}, {false, 2048}, {false, 256}});
  EXPECT_EQ(t[0], Time::ns(50));
  EXPECT_EQ(t[1], b.cyc(16 + 16 + 4));  // still waits for its bank
  EXPECT_EQ(t[2], b.cyc(16 + 4 + 4));   // overtook B: right after A's data
  EXPECT_EQ(b.counter("channel0.bank_conflicts"), 1u);
  // A fourth request on bank 2 behind them. With a window of 2 it may overtake only one older
  // request: it cannot issue before B (issued at 16), so its data follows B's.
  XdrBench w2(Settings{{"cell.xdr.reorder_window", "2"}});
  const auto u = w2.run({{false, 0}, {false, 2048}, {false, 256}, {false, 512}});
  EXPECT_EQ(u[2], w2.cyc(16 + 4 + 4));
  EXPECT_EQ(u[3], w2.cyc(16 + 16 + 4 + 4));
  // With the default window it overtakes B too: after C's data.
  XdrBench w32;
  const auto v = w32.run({{false, 0}, {false, 2048}, {false, 256}, {false, 512}});
  EXPECT_EQ(v[3], w32.cyc(16 + 4 + 4 + 4));
  EXPECT_EQ(v[1], w32.cyc(16 + 16 + 4));  // B is not delayed by those that overtook it
}

// `n` processes stream 128-byte reads over sequential addresses until `total` bytes are read.
double stream_gbps(XdrBench& b, int n, std::uint64_t total, bool write = false) {
  auto next = std::make_shared<std::uint64_t>(0);
  auto last = std::make_shared<Time>();
  for (int p = 0; p < n; ++p)
    b.sim.spawn("s" + std::to_string(p), [&b, next, last, total, write]() -> tlm::Co<void> {
      while (*next < total) {
        const std::uint64_t ea = *next;
        *next += 128;
        co_await b.xdr->access(write, ea, 128);
        *last = b.sim.now();
      }
    });
  b.sim.run();
  return static_cast<double>(total) / last->to_seconds() / 1e9;
}

TEST(CellXdr, StreamingApproachesButNeverExceeds25_6GBps) {
  XdrBench b;
  const double gbps = stream_gbps(b, 16, 1 << 20);
  EXPECT_LE(gbps, 25.6);
  EXPECT_GE(gbps, 25.4);
  EXPECT_EQ(b.counter("channel0.read_bytes"), 1u << 19);
  EXPECT_EQ(b.counter("channel1.read_bytes"), 1u << 19);
  // Too few requests in flight to cover the latency: latency-bound, not bandwidth-bound.
  XdrBench c;
  const double one = stream_gbps(c, 1, 1 << 16);
  EXPECT_NEAR(one, 128.0 / 50.0, 1e-9);  // one 128 B read per 50 ns
}

// `streams` requesters, each reading `per_stream` bytes sequentially from its own region at
// stream x `region_stride`, `depth` 128-byte reads in flight each. Their requests arrive
// interleaved, one of each stream in turn (as the EIB's command bus delivers eight SPEs').
double region_streams_gbps(XdrBench& b, int streams, int depth, std::uint64_t per_stream,
                           std::uint64_t region_stride) {
  auto last = std::make_shared<Time>();
  std::vector<std::shared_ptr<std::uint64_t>> next;
  for (int s = 0; s < streams; ++s) next.push_back(std::make_shared<std::uint64_t>(0));
  for (int d = 0; d < depth; ++d)
    for (int s = 0; s < streams; ++s) {
      const std::uint64_t base = static_cast<std::uint64_t>(s) * region_stride;
      b.sim.spawn("s" + std::to_string(s) + "d" + std::to_string(d),
                  [&b, next = next[static_cast<std::size_t>(s)], last, base,
                   per_stream]() -> tlm::Co<void> {
                    while (*next < per_stream) {
                      const std::uint64_t ea = base + *next;
                      *next += 128;
                      co_await b.xdr->access(false, ea, 128);
                      *last = std::max(*last, b.sim.now());
                    }
                  });
  }
  b.sim.run();
  return static_cast<double>(per_stream * static_cast<std::uint64_t>(streams)) /
         last->to_seconds() / 1e9;
}

TEST(CellXdr, StreamsFromMiBAlignedRegionsSaturateTheChannels) {
  // Eight requesters, each over its own 1 MiB-aligned region: they start on the same bank and
  // walk the banks in step. A programmer's natural layout; the MIC's scheduler finds ready
  // banks among the queued requests and the channels stay busy.
  XdrBench b;
  const double gbps = region_streams_gbps(b, 8, 16, 1 << 17, 1 << 20);
  EXPECT_LE(gbps, 25.6);
  EXPECT_GE(gbps, 25.4);
  // A first-come-first-served MIC serialises them on one bank at a time (bank_busy 40 ns per
  // 128 B line, the channel's data 10 ns): far below.
  XdrBench fifo(Settings{{"cell.xdr.reorder_window", "1"}});
  const double g1 = region_streams_gbps(fifo, 8, 16, 1 << 17, 1 << 20);
  std::printf("[measured] 8 streams x 16 from 1 MiB-aligned regions: %.2f GB/s, FIFO MIC %.2f GB/s\n",
              gbps, g1);
  EXPECT_LT(g1, 0.75 * gbps);
  EXPECT_GT(fifo.counter("channel0.bank_conflicts"), 1000u);
  // One stream onto a single bank is bank-bound whatever the window: 128 B per 40 ns.
  XdrBench one;
  auto last = std::make_shared<Time>();
  auto next = std::make_shared<std::uint64_t>(0);
  for (int d = 0; d < 16; ++d)
    one.sim.spawn("b" + std::to_string(d), [&one, next, last]() -> tlm::Co<void> {
      while (*next < 256) {
        const std::uint64_t ea = (*next)++ * 2048;  // channel 0, bank 0
        co_await one.xdr->access(false, ea, 128);
        *last = std::max(*last, one.sim.now());
      }
    });
  one.sim.run();
  EXPECT_NEAR(256 * 128 / last->to_seconds() / 1e9, 3.2, 0.02);
}

TEST(CellXdr, WriteStreamingIsBandwidthBoundToo) {
  XdrBench b;
  const double gbps = stream_gbps(b, 4, 1 << 20, true);
  EXPECT_LE(gbps, 25.6);
  EXPECT_GE(gbps, 25.5);
}

TEST(CellXdr, XdrClockIsAParameterOfItsOwn) {
  XdrBench b(Settings{{"cell.xdr.clock", "200000000"}});
  EXPECT_EQ(b.xdr->access_cycles(), 8u);  // 40 ns at 200 MHz
  const auto t = b.run({{false, 0}});
  EXPECT_EQ(t[0], Time::ns(60));  // (8 + 4) cycles of 5 ns
  const double gbps = stream_gbps(b, 16, 1 << 18);
  EXPECT_LE(gbps, 12.8);
  EXPECT_GE(gbps, 12.6);
}

TEST(CellXdr, QueueDepthIsCountedAndTraced) {
  const std::string path = ::testing::TempDir() + "cell_xdr_depth.vcd";
  {
    XdrBench b({}, path);
    stream_gbps(b, 8, 1 << 14);
    const auto* h = dynamic_cast<const tlm::Histogram*>(b.stats.find("cell.chip0.xdr.queue_depth"));
    ASSERT_NE(h, nullptr);
    EXPECT_EQ(h->count(), (1u << 14) / 128);
    EXPECT_GE(h->max(), 7.0);  // eight requesters keep up to seven others in the MIC
    EXPECT_LE(h->max(), 7.0);
    EXPECT_EQ(b.xdr->depth(), 0);
  }
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_NE(ss.str().find("queue_depth"), std::string::npos);
  std::remove(path.c_str());
}

TEST(CellXdr, OutOfRangeParametersAreRejected) {
  EXPECT_THROW(XdrBench(Settings{{"cell.xdr.channels", "0"}}), tlm::ConfigError);
  EXPECT_THROW(XdrBench(Settings{{"cell.xdr.interleave", "100"}}), tlm::ConfigError);
  EXPECT_THROW(XdrBench(Settings{{"cell.xdr.reorder_window", "0"}}), tlm::ConfigError);
}

}  // namespace
