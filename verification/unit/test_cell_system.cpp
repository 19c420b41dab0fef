// Tests of the assembled Cell (models/cell/cell_system.hpp): SPE firmware streaming DMA through
// the MFCs, the EIB, the MIC/XDR and the BIF, at `at` and `lt`. These are the cases where the
// parts meet: eight MFCs' windows on one XDR whose regions all start on the same bank, lt's
// shares when eight MFCs compute their queues out of time order, and the MFC's lt window
// wired to the interconnect's idle latency (CellSystem).
#include "models/cell/cell_system.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "tlm/config.hpp"

namespace {

using rtlm::Fidelity;
using rtlm::ModelContext;
using rtlm::cell::CellSystem;
using rtlm::cell::LsKind;
using rtlm::cell::Spe;
using tlm::Time;
using Settings = std::map<std::string, std::string>;

// `per` bytes in gets of `size` bytes from [ea, ea + region), `depth` at a time on distinct
// tags, each batch waited for (the published method: batches of non-blocking DMAs).
tlm::Co<void> stream_get(Spe& spe, std::uint64_t ea, std::uint64_t region, std::uint32_t size, int depth,
                         std::uint64_t per, Time* end) {
  const std::uint32_t buf = spe.alloc("stream", size * static_cast<std::uint32_t>(depth), LsKind::Buffer, 128);
  std::uint64_t moved = 0, off = 0;
  while (moved < per) {
    for (int t = 0; t < depth && moved < per; ++t) {
      co_await spe.mfc().get(buf + static_cast<std::uint32_t>(t) * size, ea + off, size,
                             static_cast<std::uint32_t>(t));
      moved += size;
      off = (off + size) % region;
    }
    co_await spe.mfc().wait_tags((1u << depth) - 1, true);
  }
  co_await spe.sync();
  *end = spe.sim().now();
}

tlm::Co<void> stream_put(Spe& spe, std::uint64_t ea, std::uint32_t size, int depth, std::uint64_t per,
                         Time* end) {
  const std::uint32_t buf = spe.alloc("stream", size * static_cast<std::uint32_t>(depth), LsKind::Buffer, 128);
  std::uint64_t moved = 0;
  while (moved < per) {
    for (int t = 0; t < depth && moved < per; ++t) {
      co_await spe.mfc().put(buf + static_cast<std::uint32_t>(t) * size, ea + static_cast<std::uint64_t>(t) * size,
                             size, static_cast<std::uint32_t>(t));
      moved += size;
    }
    co_await spe.mfc().wait_tags((1u << depth) - 1, true);
  }
  co_await spe.sync();
  *end = spe.sim().now();
}

struct Machine {
  tlm::Simulation sim{"test"};
  tlm::Config cfg;
  std::unique_ptr<tlm::ParamRegistry> reg;
  tlm::StatGroup stats;
  std::unique_ptr<ModelContext> ctx;
  std::unique_ptr<CellSystem> cell;

  Machine(Fidelity f, int chips, const Settings& set = {}) {
    cfg.set("cell.chips", chips);
    cfg.set("cell.memory", std::int64_t{16} << 20);
    for (const auto& [k, v] : set) cfg.set_override(k + "=" + v);
    reg = std::make_unique<tlm::ParamRegistry>(cfg);
    ctx = std::make_unique<ModelContext>(ModelContext{sim, *reg, stats, nullptr, nullptr, {}});
    cell = std::make_unique<CellSystem>(*ctx, f);
  }
  ~Machine() { cell.reset(); }
};

// Eight SPEs of chip 0, SPE i reading its own 1 MiB region at home's memory + i MiB: the
// layout a programmer would use (every region starts on the same XDR bank). GB/s aggregate.
double eight_from_memory(Fidelity f, int depth, const Settings& set = {}, int chips = 1, int home = 0) {
  Machine m(f, chips, set);
  const std::uint64_t per = 1 << 20;
  std::vector<Time> ends(8);
  for (int i = 0; i < 8; ++i) {
    Spe& spe = m.cell->spe(0, i);
    const std::uint64_t ea = m.cell->memory_ea(home) + static_cast<std::uint64_t>(i) * (1 << 20);
    Time* end = &ends[static_cast<std::size_t>(i)];
    spe.start("stream", [&spe, ea, depth, per, end]() -> tlm::Co<void> {
      co_await stream_get(spe, ea, 1 << 20, 16384, depth, per, end);
    });
  }
  m.sim.run();
  Time last;
  for (Time e : ends) last = std::max(last, e);
  return 8.0 * static_cast<double>(per) / last.to_seconds() / 1e9;
}

TEST(CellSystem, EightSpesThroughTheMfcSaturateTheXdrAtAt) {
  const double g16 = eight_from_memory(Fidelity::At, 16);
  const double g4 = eight_from_memory(Fidelity::At, 4);
  std::printf("[measured] 8 SPEs x 16 KB gets from MiB-aligned regions: x16 %.2f GB/s, x4 %.2f GB/s (at)\n", g16, g4);
  EXPECT_LE(g16, 25.6);
  EXPECT_GE(g16, 25.4);
  EXPECT_LE(g4, 25.6);
  EXPECT_GE(g4, 25.4);
  // The same streams on a first-come-first-served MIC: every SPE's region starts on the same
  // bank and they walk the banks in step, so each bank serialises eight requests in a row
  // (benchmark 4 first gave 7.3 GB/s over 256 KB per SPE; the lockstep loosens with time).
  const double fifo = eight_from_memory(Fidelity::At, 16, {{"cell.xdr.reorder_window", "1"}});
  std::printf("[measured] the same, first-come-first-served MIC: %.2f GB/s\n", fifo);
  EXPECT_LT(fifo, 0.9 * g16);
}

TEST(CellSystem, LtNeverExceedsTheXdrWithEightSpesTimesSixteenInFlight) {
  // Each MFC computes its sixteen queued 16 KB gets at once, some microseconds ahead of the
  // other SPEs: lt must still share the XDR's 25.6 GB/s, not hand it out twice.
  for (int depth : {16, 4}) {
    const double at = eight_from_memory(Fidelity::At, depth);
    const double lt = eight_from_memory(Fidelity::Lt, depth);
    std::printf("[measured] 8 SPEs x %d in flight: at %.2f lt %.2f GB/s\n", depth, at, lt);
    EXPECT_LE(lt, 25.6) << depth;
    EXPECT_NEAR(lt, at, 0.01 * at) << depth;
  }
}

TEST(CellSystem, LtAgreesWithAtOnTheSpeToSpeRing) {
  // The logical ring SPE1 -> 5 -> 6 -> 2 -> 0 -> 4 -> 7 -> 3 -> 1 (benchmark 3): the command bus
  // and every port are full at once; lt must neither queue behind the bus nor exceed it.
  const int order[8] = {1, 5, 6, 2, 0, 4, 7, 3};
  double g[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    Machine m(k == 0 ? Fidelity::At : Fidelity::Lt, 1);
    const std::uint64_t per = 512 << 10;
    std::vector<Time> ends(8);
    for (int i = 0; i < 8; ++i) {
      Spe& spe = m.cell->spe(0, order[i]);
      const std::uint64_t ea = m.cell->ls_ea(0, order[(i + 1) % 8]) + 128 * 1024;
      Time* end = &ends[static_cast<std::size_t>(i)];
      spe.start("ring", [&spe, ea, per, end]() -> tlm::Co<void> {
        co_await stream_put(spe, ea, 16384, 4, per, end);
      });
    }
    m.sim.run();
    Time last;
    for (Time e : ends) last = std::max(last, e);
    g[k] = 8.0 * static_cast<double>(per) / last.to_seconds() / 1e9;
  }
  std::printf("[measured] ring pattern: at %.2f lt %.2f GB/s\n", g[0], g[1]);
  EXPECT_LE(g[0], 204.8);
  EXPECT_GE(g[0], 195.0);
  EXPECT_LE(g[1], 204.8);
  EXPECT_NEAR(g[1], g[0], 0.02 * g[0]);
}

TEST(CellSystem, TheMfcLtWindowUsesTheInterconnectsIdleLatency) {
  // One SPE reading the far chip's memory, 16 x 16 KB in flight: latency-bound by the MFC's
  // 16-transfer window (16 x 128 B per 178 ns idle cross-chip latency, about 11.5 GB/s).
  // CellSystem gives the MFC the interconnect's idle latency, so lt holds the slots as at does.
  double g[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    Machine m(k == 0 ? Fidelity::At : Fidelity::Lt, 2);
    Spe& spe = m.cell->spe(0, 0);
    Time end;
    Time* endp = &end;
    const std::uint64_t ea = m.cell->memory_ea(1);
    spe.start("far", [&spe, ea, endp]() -> tlm::Co<void> {
      co_await stream_get(spe, ea, 1 << 20, 16384, 16, 1 << 20, endp);
    });
    m.sim.run();
    g[k] = static_cast<double>(1 << 20) / end.to_seconds() / 1e9;
  }
  std::printf("[measured] 1 SPE from the far chip's memory x16: at %.2f lt %.2f GB/s\n", g[0], g[1]);
  EXPECT_LT(g[0], 16 * 128 / 178.0 + 0.5);  // window-bound, well below the BIF's 25.6
  EXPECT_NEAR(g[1], g[0], 0.03 * g[0]);
  // Eight SPEs starting together on the far memory, 4 in flight: every MFC but the first
  // meets queueing on its first command. Estimated from those delays, the window would hold
  // its slots for the queueing too and throttle the late SPEs (lt was 6.6 % slow).
  const double at = eight_from_memory(Fidelity::At, 4, {}, 2, 1);
  const double lt = eight_from_memory(Fidelity::Lt, 4, {}, 2, 1);
  std::printf("[measured] 8 SPEs from the far chip's memory x4: at %.2f lt %.2f GB/s\n", at, lt);
  EXPECT_NEAR(lt, at, 0.01 * at);
}

TEST(CellSystem, EightSpesReadingTheFarChipShareTheBif) {
  for (Fidelity f : {Fidelity::At, Fidelity::Lt}) {
    const double g = eight_from_memory(f, 16, {}, 2, 1);
    std::printf("[measured] 8 SPEs of chip 0 from chip 1's memory (%s): %.2f GB/s\n", rtlm::to_string(f), g);
    EXPECT_LE(g, 25.6);  // the BIF (assumed 25.6 GB/s per direction) and the IOIF0 ramp
    EXPECT_GE(g, 25.0);
  }
}

}  // namespace
