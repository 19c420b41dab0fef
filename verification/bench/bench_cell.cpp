// The Cell DMA microbenchmarks (issue: Cell BE hardware models; results in docs/cell.md). Each
// runs SPE firmware on the modelled Cell (models/cell/cell_system.hpp) at `at` and at `lt`, and
// prints the result beside the published figure, lt's error against at, and the host time:
//   1. bandwidth: one SPE, DMA get from memory, 128 B .. 16 KB, 1 .. 16 commands in flight
//   2. latency: one 128-byte get from memory on an idle system, and the DMA issue time
//   3. spe2spe: eight SPEs putting to each other's local stores: a ring, neighbour pairs, a
//      pattern where every route is six hops, and every transfer crossing one segment
//   4. memory: eight SPEs streaming gets from memory, each from its own 1 MiB region
//   5. the same at 2.4 GHz (the EIB scales, the XDR does not), and the 2-way SMP with traffic
//      across the BIF (at 3.2 GHz, and at 2.4 GHz: the TRE paper's dual-Cell configuration)
//
// usage: bench_cell [--fidelity at|lt|both] [--quick] [--json FILE] [--check] [--only N]
//                   [--set KEY=VALUE]... [--print-expect]
//   --quick         benchmark 1 on a subset of its sizes and depths; everything else is the
//                   same run as the full one, so every result has one expected value
//   --check         exit 1 when a result leaves a bound the published facts imply, drifts
//                   from its expected value (kExpect below) by more than 1 %, or lt's error
//                   against at exceeds its bound (the `timing` CTest tier runs --quick --check)
//   --print-expect  print the kExpect table for the results of this run (regenerate it
//                   deliberately, after a reviewed model change, from a full run)
//   --set           a parameter override for every simulation (calibration experiments;
//                   --check then reports drift, as it should)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "models/cell/cell_system.hpp"
#include "models/cell/facts.hpp"

using namespace rtlm;
using namespace rtlm::cell;
using tlm::Time;

namespace {

constexpr std::uint64_t k3200 = 3'200'000'000ULL;
constexpr std::uint64_t k2400 = 2'400'000'000ULL;

// One result.
struct Row {
  std::string benchmark, metric;
  double model = 0;
  double published = 0;  // the published figure to show beside it (0: none)
  std::string unit, fidelity;
  double host_s = 0;
  // Bounds that the published facts (or what follows from them) put on the result, with where
  // they come from; 0 = no bound on that side.
  double lo = 0, hi = 0;
  std::string bound_src;
  // lt's error against at that --check accepts (a bandwidth; idle latencies must agree exactly).
  double lt_bound = 0.05;
  // Benchmark 1's parameters (for the chart).
  std::uint32_t size = 0;
  int depth = 0;
  std::string key() const { return benchmark + " | " + metric; }
};

// Expected results {at, lt} of the model as it stands, from a full run (--print-expect). A
// result more than kDrift away fails --check: the model drifted. Update only with a model
// change that was meant, and the docs/cell.md table with it.
constexpr double kDrift = 0.01;
// clang-format off
const std::map<std::string, std::pair<double, double>> kExpect = {
// EXPECT-BEGIN
{"1.bandwidth | get 1024 B x 1 in flight", {9.10207, 9.10207}},
{"1.bandwidth | get 1024 B x 16 in flight", {22.9941, 22.9941}},
{"1.bandwidth | get 1024 B x 2 in flight", {13.4292, 13.4292}},
{"1.bandwidth | get 1024 B x 4 in flight", {17.6166, 17.6166}},
{"1.bandwidth | get 1024 B x 8 in flight", {20.8706, 20.8706}},
{"1.bandwidth | get 128 B x 1 in flight", {1.65161, 1.65161}},
{"1.bandwidth | get 128 B x 16 in flight", {12.6032, 12.6032}},
{"1.bandwidth | get 128 B x 2 in flight", {3.01177, 3.01177}},
{"1.bandwidth | get 128 B x 4 in flight", {5.38949, 5.38949}},
{"1.bandwidth | get 128 B x 8 in flight", {8.71494, 8.71494}},
{"1.bandwidth | get 16384 B x 1 in flight", {22.9941, 22.9941}},
{"1.bandwidth | get 16384 B x 16 in flight", {25.4189, 25.4189}},
{"1.bandwidth | get 16384 B x 2 in flight", {24.2267, 24.2267}},
{"1.bandwidth | get 16384 B x 4 in flight", {24.8939, 24.8939}},
{"1.bandwidth | get 16384 B x 8 in flight", {25.2414, 25.2414}},
{"1.bandwidth | get 2048 B x 1 in flight", {13.4292, 13.4292}},
{"1.bandwidth | get 2048 B x 16 in flight", {24.2267, 24.2267}},
{"1.bandwidth | get 2048 B x 2 in flight", {17.6166, 17.6166}},
{"1.bandwidth | get 2048 B x 4 in flight", {20.8706, 20.8706}},
{"1.bandwidth | get 2048 B x 8 in flight", {22.9941, 22.9941}},
{"1.bandwidth | get 256 B x 1 in flight", {3.10301, 3.10301}},
{"1.bandwidth | get 256 B x 16 in flight", {17.6166, 17.6166}},
{"1.bandwidth | get 256 B x 2 in flight", {5.53508, 5.53508}},
{"1.bandwidth | get 256 B x 4 in flight", {9.10207, 9.10207}},
{"1.bandwidth | get 256 B x 8 in flight", {13.4292, 13.4292}},
{"1.bandwidth | get 4096 B x 1 in flight", {17.6166, 17.6166}},
{"1.bandwidth | get 4096 B x 16 in flight", {24.8939, 24.8939}},
{"1.bandwidth | get 4096 B x 2 in flight", {20.8706, 20.8706}},
{"1.bandwidth | get 4096 B x 4 in flight", {22.9941, 22.9941}},
{"1.bandwidth | get 4096 B x 8 in flight", {24.2267, 24.2267}},
{"1.bandwidth | get 512 B x 1 in flight", {5.53508, 5.53508}},
{"1.bandwidth | get 512 B x 16 in flight", {20.8706, 20.8706}},
{"1.bandwidth | get 512 B x 2 in flight", {9.10207, 9.10207}},
{"1.bandwidth | get 512 B x 4 in flight", {13.4292, 13.4292}},
{"1.bandwidth | get 512 B x 8 in flight", {17.6166, 17.6166}},
{"1.bandwidth | get 8192 B x 1 in flight", {20.8706, 20.8706}},
{"1.bandwidth | get 8192 B x 16 in flight", {25.2414, 25.2414}},
{"1.bandwidth | get 8192 B x 2 in flight", {22.9941, 22.9941}},
{"1.bandwidth | get 8192 B x 4 in flight", {24.2267, 24.2267}},
{"1.bandwidth | get 8192 B x 8 in flight", {24.8939, 24.8939}},
{"2.latency | DMA issue", {3.125, 3.125}},
{"2.latency | one 128 B get from memory, idle", {79.375, 79.375}},
{"2.latency@2.4GHz | DMA issue", {4.16667, 4.16667}},
{"2.latency@2.4GHz | one 128 B get from memory, idle", {86.6667, 86.6667}},
{"3.spe2spe | neighbour pairs (0-2 1-3 4-6 5-7), aggregate", {201.113, 203.016}},
{"3.spe2spe | one segment (6 SPEs across SPE7-IOIF1), aggregate", {58.3408, 63.0075}},
{"3.spe2spe | opposite halves (i -> 7-i, six hops), aggregate", {102.235, 117.008}},
{"3.spe2spe | ring (SPE1>5>6>2>0>4>7>3>1), aggregate", {202.329, 202.868}},
{"3.spe2spe@2.4GHz | neighbour pairs (0-2 1-3 4-6 5-7), aggregate", {151.306, 152.226}},
{"3.spe2spe@2.4GHz | one segment (6 SPEs across SPE7-IOIF1), aggregate", {43.755, 47.2556}},
{"3.spe2spe@2.4GHz | opposite halves (i -> 7-i, six hops), aggregate", {76.6766, 87.7557}},
{"3.spe2spe@2.4GHz | ring (SPE1>5>6>2>0>4>7>3>1), aggregate", {151.789, 152.116}},
{"4.memory | 8 SPEs, 16 KB gets x 16 in flight, own 1 MiB region each", {25.5985, 25.5985}},
{"4.memory | 8 SPEs, 16 KB gets x 4 in flight, own 1 MiB region each", {25.5985, 25.5985}},
{"4.memory@2.4GHz | 8 SPEs, 16 KB gets x 16 in flight, own 1 MiB region each", {19.1991, 19.1991}},
{"4.memory@2.4GHz | 8 SPEs, 16 KB gets x 4 in flight, own 1 MiB region each", {19.1991, 19.1991}},
{"5.smp | 16 SPEs each read the other chip's memory (BIF both ways)", {51.0923, 51.1858}},
{"5.smp | 16 SPEs each read their own chip's memory", {51.194, 51.1942}},
{"5.smp | 8 SPEs of chip 0 read chip 1's memory (BIF one way)", {25.5929, 25.5929}},
{"5.smp | one 128 B get from the far chip's memory, idle", {188.125, 188.125}},
{"5.smp | the same in core cycles", {602, 602}},
{"5.smp@2.4GHz | 16 SPEs each read the other chip's memory (BIF both ways)", {38.3844, 38.3914}},
{"5.smp@2.4GHz | 16 SPEs each read their own chip's memory", {38.3963, 38.3965}},
{"5.smp@2.4GHz | 8 SPEs of chip 0 read chip 1's memory (BIF one way)", {19.1934, 19.1957}},
{"5.smp@2.4GHz | one 128 B get from the far chip's memory, idle", {204.167, 204.167}},
{"5.smp@2.4GHz | the same in core cycles", {490, 490}},
// EXPECT-END
};
// clang-format on

std::vector<std::string> g_overrides;  // --set

struct Setup {
  Fidelity fid = Fidelity::At;
  std::uint64_t hz = k3200;
  int chips = 1;
};

struct Run {
  double seconds = 0;  // simulated, from the start to the end of the last program
  double host = 0;     // host seconds for the whole simulation, construction included
};

// The firmware of one SPE: `i` is its index among the SPEs taking part; it sets `end` when done.
using Program = std::function<tlm::Co<void>(CellSystem&, Spe&, int i, Time& end)>;

// One simulation of the SPEs `who` ({chip, spe}) running `prog`.
Run simulate(const Setup& s, const std::vector<std::pair<int, int>>& who, const Program& prog) {
  const auto h0 = std::chrono::steady_clock::now();
  tlm::Simulation sim("bench");
  tlm::Config cfg;
  cfg.set("cell.clock", static_cast<std::int64_t>(s.hz));
  cfg.set("cell.chips", s.chips);
  cfg.set("cell.spes", 8);
  cfg.set("cell.memory", std::int64_t{16} << 20);
  for (const std::string& o : g_overrides) cfg.set_override(o);
  tlm::ParamRegistry reg(cfg);
  tlm::StatGroup stats;
  ModelContext ctx{sim, reg, stats, nullptr, nullptr, {}};
  CellSystem cell(ctx, s.fid);
  std::vector<Time> ends(who.size());
  for (std::size_t k = 0; k < who.size(); ++k) {
    Spe& spe = cell.spe(who[k].first, who[k].second);
    // The spawned process is this lambda; it calls the program (a std::function returning the
    // coroutine of a free function, so no coroutine frame points into a closure).
    spe.start("bench", [&cell, &spe, &prog, &ends, k]() -> tlm::Co<void> {
      co_await prog(cell, spe, static_cast<int>(k), ends[k]);
    });
  }
  sim.run();
  Time end;
  for (Time e : ends) end = std::max(end, e);
  Run r;
  r.seconds = end.to_seconds();
  r.host = std::chrono::duration<double>(std::chrono::steady_clock::now() - h0).count();
  return r;
}

std::uint32_t tag_mask(int depth) { return depth >= 32 ? 0xffff'ffffu : (1u << depth) - 1; }

// Streams `total` bytes with gets of `size` bytes from [src_ea, src_ea + region), wrapping:
// a batch of `depth` non-blocking DMAs on distinct tags, then a wait for all of them (the
// method of the published measurement: batches of non-blocking DMAs).
tlm::Co<void> stream_get(Spe& spe, std::uint64_t src_ea, std::uint64_t region, std::uint32_t size, int depth,
                         std::uint64_t total, Time& end) {
  const std::uint32_t buf = spe.alloc("stream", size * static_cast<std::uint32_t>(depth), LsKind::Buffer, 128);
  std::uint64_t moved = 0, off = 0;
  while (moved < total) {
    for (int t = 0; t < depth && moved < total; ++t) {
      co_await spe.mfc().get(buf + static_cast<std::uint32_t>(t) * size, src_ea + off, size,
                             static_cast<std::uint32_t>(t));
      moved += size;
      off = (off + size) % region;
    }
    co_await spe.mfc().wait_tags(tag_mask(depth), true);
  }
  co_await spe.sync();
  end = spe.sim().now();
}

// The same with puts to [dst_ea, dst_ea + depth * size) (a buffer in another local store).
tlm::Co<void> stream_put(Spe& spe, std::uint64_t dst_ea, std::uint32_t size, int depth, std::uint64_t total,
                         Time& end) {
  const std::uint32_t buf = spe.alloc("stream", size * static_cast<std::uint32_t>(depth), LsKind::Buffer, 128);
  std::uint64_t moved = 0;
  while (moved < total) {
    for (int t = 0; t < depth && moved < total; ++t) {
      co_await spe.mfc().put(buf + static_cast<std::uint32_t>(t) * size,
                             dst_ea + static_cast<std::uint64_t>(t) * size, size, static_cast<std::uint32_t>(t));
      moved += size;
    }
    co_await spe.mfc().wait_tags(tag_mask(depth), true);
  }
  co_await spe.sync();
  end = spe.sim().now();
}

// One 128-byte get from `ea` on an idle system: `issue` is the SPU's time to issue it, `lat`
// from the issue to the tag wait returning.
tlm::Co<void> one_get(Spe& spe, std::uint64_t ea, Time& issue, Time& lat, Time& end) {
  const std::uint32_t buf = spe.alloc("line", 128, LsKind::Buffer, 128);
  co_await spe.sync();
  const Time t0 = spe.local_time();
  co_await spe.mfc().get(buf, ea, 128, 0);
  issue = spe.local_time() - t0;
  co_await spe.mfc().wait_tags(1, true);
  co_await spe.sync();
  end = spe.sim().now();
  lat = end - t0;
}

double gbps(std::uint64_t bytes, double s) { return s > 0 ? static_cast<double>(bytes) / s / 1e9 : 0; }

Row row(const Setup& s, const std::string& bench, const std::string& metric, double model, const std::string& unit,
        const Run& r) {
  Row x;
  x.benchmark = bench;
  x.metric = metric;
  x.model = model;
  x.unit = unit;
  x.fidelity = to_string(s.fid);
  x.host_s = r.host;
  return x;
}

std::string clock_tag(const Setup& s) { return s.hz == k3200 ? "" : fmt::format("@{:.1f}GHz", s.hz / 1e9); }

// 25.6 GB/s at 3.2 GHz: one ramp port (16 B per bus cycle), which scales with the clock.
double port_gbps(const Setup& s) { return facts::kEibPortBytesPerSecondAt3200MHz / 1e9 * s.hz / 3.2e9; }

// ---- 1. bandwidth ------------------------------------------------------------------------

void bandwidth(const Setup& s, std::vector<Row>& rows, bool quick) {
  const std::uint64_t total = 1 << 20;
  const std::vector<std::uint32_t> sizes = quick ? std::vector<std::uint32_t>{128, 1024, 4096, 16384}
                                                 : std::vector<std::uint32_t>{128, 256, 512, 1024, 2048, 4096,
                                                                              8192, 16384};
  const std::vector<int> depths = quick ? std::vector<int>{1, 4, 16} : std::vector<int>{1, 2, 4, 8, 16};
  for (int d : depths)
    for (std::uint32_t sz : sizes) {
      const Run r = simulate(s, {{0, 0}}, [sz, d, total](CellSystem& c, Spe& spe, int, Time& end) {
        return stream_get(spe, c.memory_ea(0), 8 << 20, sz, d, total, end);
      });
      Row x = row(s, "1.bandwidth", fmt::format("get {} B x {} in flight", sz, d), gbps(total, r.seconds), "GB/s", r);
      x.size = sz;
      x.depth = d;
      // Nothing beats the MIC's ramp port and the XDR (both 25.6 GB/s).
      x.hi = facts::kDmaPointToPointGBps;
      x.bound_src = "port/XDR 25.6";
      if (sz >= 4096 && d >= 4) {
        // Kistler 2006: 25.6 GB/s point to point, reached with messages of a few KB in batches.
        x.published = facts::kDmaPointToPointGBps;
        x.lo = 0.85 * facts::kDmaPointToPointGBps;
        x.bound_src = "kistler: reached with few-KB batches";
      }
      rows.push_back(x);
    }
}

// ---- 2. latency --------------------------------------------------------------------------

void latency(const Setup& s, std::vector<Row>& rows) {
  Time issue, lat;
  const Run r = simulate(s, {{0, 0}}, [&issue, &lat](CellSystem& c, Spe& spe, int, Time& end) {
    return one_get(spe, c.memory_ea(0) + 4096, issue, lat, end);
  });
  const std::string b = "2.latency" + clock_tag(s);
  Row a = row(s, b, "one 128 B get from memory, idle", lat.to_ns(), "ns", r);
  Row i = row(s, b, "DMA issue", issue.to_ns(), "ns", r);
  if (s.hz == k3200) {
    // Kistler 2006, measured at 3.2 GHz: "under 100 ns"; no DRAM access is far below that.
    a.published = facts::kDmaSingleCacheLineNsBound;
    a.lo = 0.5 * a.published;
    a.hi = a.published;
    a.bound_src = "kistler: < 100";
    i.published = facts::kDmaIssueNsBound;
    i.lo = 1e-3;
    i.hi = i.published;
    i.bound_src = "kistler: < 4";
  }
  rows.push_back(a);
  rows.push_back(i);
}

// ---- 3. SPE to SPE -----------------------------------------------------------------------

// Ring positions (published.json cell.element_order_on_ring): PPE 0, SPE1 1, SPE3 2, SPE5 3,
// SPE7 4, IOIF1 5, IOIF0 6, SPE6 7, SPE4 8, SPE2 9, SPE0 10, MIC 11.
struct Pattern {
  const char* name;
  std::vector<std::pair<int, int>> flows;  // {from SPE, to SPE}
  double published;                        // at 3.2 GHz (0: none)
  double lo_frac, hi_gbps_at_3200;         // bounds: lo_frac x published, hi scaled with the clock
  const char* bound_src;
  double lt_bound = 0.05;
};

std::vector<Pattern> patterns() {
  // The logical ring SPE1 -> SPE5 -> SPE6 -> SPE2 -> SPE0 -> SPE4 -> SPE7 -> SPE3 -> SPE1, laid
  // out zig-zag on the physical ring: four hops run clockwise and four counter-clockwise and no
  // two of one direction share a segment.
  std::vector<std::pair<int, int>> ring;
  const int order[8] = {1, 5, 6, 2, 0, 4, 7, 3};
  for (int k = 0; k < 8; ++k) ring.push_back({order[k], order[(k + 1) % 8]});
  return {
      {"ring (SPE1>5>6>2>0>4>7>3>1), aggregate", ring, facts::kDmaAggregateGBps, 0.9, 204.8,
       "kistler: almost 200; peak 204.8"},
      // Pairs of ring neighbours exchanging: one hop each.
      {"neighbour pairs (0-2 1-3 4-6 5-7), aggregate",
       {{0, 2}, {2, 0}, {1, 3}, {3, 1}, {4, 6}, {6, 4}, {5, 7}, {7, 5}},
       0,
       0,
       204.8,
       "peak 204.8"},
      // Every SPE to the SPE opposite: all routes six hops, either direction.
      // lt reaches the bound that segments held for hops + beats cycles put on it (117 GB/s);
      // at's arbiter, granting whole rings to 6-hop routes either way, gets 87 % of that.
      {"opposite halves (i -> 7-i, six hops), aggregate",
       {{0, 7}, {7, 0}, {1, 6}, {6, 1}, {2, 5}, {5, 2}, {3, 4}, {4, 3}},
       0,
       0,
       204.8,
       "peak 204.8",
       0.18},
      // The worst case: every transfer crosses the segment SPE7-IOIF1, three each way. SPE0
      // and SPE1 have no shortest route across it and stay idle. lt: the same bound effect.
      {"one segment (6 SPEs across SPE7-IOIF1), aggregate",
       {{3, 6}, {5, 4}, {7, 2}, {6, 3}, {4, 5}, {2, 7}},
       0,
       0,
       4 * 25.6,
       "2 rings each way x 25.6",
       0.10},
  };
}

void spe2spe(const Setup& s, std::vector<Row>& rows, std::vector<double>& aggregate) {
  const std::uint64_t per = 2 << 20;  // bytes each sender moves
  const double scale = static_cast<double>(s.hz) / 3.2e9;
  for (const Pattern& p : patterns()) {
    std::vector<std::pair<int, int>> who;
    std::vector<int> dest;
    for (const auto& f : p.flows) {
      who.push_back({0, f.first});
      dest.push_back(f.second);
    }
    const Run r = simulate(s, who, [&dest, per](CellSystem& c, Spe& spe, int i, Time& end) {
      return stream_put(spe, c.ls_ea(0, dest[static_cast<std::size_t>(i)]) + 128 * 1024, 16384, 4, per, end);
    });
    Row x = row(s, "3.spe2spe" + clock_tag(s), p.name, gbps(per * p.flows.size(), r.seconds), "GB/s", r);
    if (s.hz == k3200) x.published = p.published;
    x.lo = p.lo_frac * p.published * scale;
    x.hi = p.hi_gbps_at_3200 * scale;
    x.bound_src = p.bound_src;
    x.lt_bound = p.lt_bound;
    rows.push_back(x);
    aggregate.push_back(x.model);
  }
}

// ---- 4. memory ---------------------------------------------------------------------------

void memory(const Setup& s, std::vector<Row>& rows) {
  const std::uint64_t per = 4 << 20;  // bytes each SPE reads, wrapping over its region
  for (int depth : {16, 4}) {
    std::vector<std::pair<int, int>> who;
    for (int i = 0; i < 8; ++i) who.push_back({0, i});
    const Run r = simulate(s, who, [per, depth](CellSystem& c, Spe& spe, int i, Time& end) {
      return stream_get(spe, c.memory_ea(0) + static_cast<std::uint64_t>(i) * (1 << 20), 1 << 20, 16384, depth,
                        per, end);
    });
    Row x = row(s, "4.memory" + clock_tag(s),
                fmt::format("8 SPEs, 16 KB gets x {} in flight, own 1 MiB region each", depth),
                gbps(per * 8, r.seconds), "GB/s", r);
    // The XDR's 25.6 GB/s (cbe_sdk), and the MIC's ramp port, which scales with the clock.
    const double xdr = static_cast<double>(facts::kXdrBytesPerSecond) / 1e9;
    x.hi = std::min(xdr, port_gbps(s));
    if (s.hz == k3200) x.published = xdr;
    if (depth == 16) x.lo = 0.95 * x.hi;  // a full MFC queue per SPE saturates it
    x.bound_src = s.hz == k3200 ? "cbe_sdk: XDR 25.6" : "MIC ramp 16 B x core/2";
    rows.push_back(x);
  }
}

// ---- 5. SMP ------------------------------------------------------------------------------

void smp(const Setup& s0, std::vector<Row>& rows) {
  Setup s = s0;
  s.chips = 2;
  const std::string b = "5.smp" + clock_tag(s);
  const std::uint64_t per = 2 << 20;
  const double link = std::min(25.6, port_gbps(s));  // BIF (assumed 25.6 per direction) and IOIF0 ramp
  auto streams = [&](const std::vector<std::pair<int, int>>& who, int home_of_chip0, int home_of_chip1,
                     const std::string& metric, double hi, double lo_frac, const std::string& src) {
    const Run r = simulate(s, who, [&who, per, home_of_chip0, home_of_chip1](CellSystem& c, Spe& spe, int i,
                                                                            Time& end) {
      const auto [chip, idx] = who[static_cast<std::size_t>(i)];
      const int home = chip == 0 ? home_of_chip0 : home_of_chip1;
      return stream_get(spe, c.memory_ea(home) + static_cast<std::uint64_t>(idx) * (1 << 20), 1 << 20, 16384, 16,
                        per, end);
    });
    Row x = row(s, b, metric, gbps(per * who.size(), r.seconds), "GB/s", r);
    x.hi = hi;
    x.lo = lo_frac * hi;
    x.bound_src = src;
    rows.push_back(x);
  };
  std::vector<std::pair<int, int>> chip0, both;
  for (int i = 0; i < 8; ++i) chip0.push_back({0, i});
  both = chip0;
  for (int i = 0; i < 8; ++i) both.push_back({1, i});
  streams(chip0, 1, 1, "8 SPEs of chip 0 read chip 1's memory (BIF one way)", link, 0.9, "BIF 25.6 (assumed), IOIF0");
  streams(both, 1, 0, "16 SPEs each read the other chip's memory (BIF both ways)", 2 * link, 0.9,
          "2 x BIF (assumed)");
  streams(both, 0, 1, "16 SPEs each read their own chip's memory", 2 * std::min(25.6, port_gbps(s)), 0.95,
          "2 x XDR 25.6");

  Time issue, lat;
  const Run r = simulate(s, {{0, 0}}, [&issue, &lat](CellSystem& c, Spe& spe, int, Time& end) {
    return one_get(spe, c.memory_ea(1) + 4096, issue, lat, end);
  });
  rows.push_back(row(s, b, "one 128 B get from the far chip's memory, idle", lat.to_ns(), "ns", r));
  // cbe_sdk: DRAM latency "approaching 1000 core cycles in SMP systems" (vague: shown, not a bound).
  Row c = row(s, b, "the same in core cycles", lat.to_seconds() * static_cast<double>(s.hz), "cycles", r);
  if (s.hz == k3200) c.published = facts::kXdrSmpLatencyCoreCyclesNote;
  rows.push_back(c);
}

// ---- report ------------------------------------------------------------------------------

const Row* at_of(const std::vector<Row>& rows, const Row& r) {
  for (const Row& a : rows)
    if (a.fidelity == "at" && a.key() == r.key()) return &a;
  return nullptr;
}

std::string fmt_bounds(const Row& r) {
  if (r.lo <= 0 && r.hi <= 0) return "-";
  if (r.lo <= 0) return fmt::format("<={:.4g}", r.hi);
  if (r.hi <= 0) return fmt::format(">={:.4g}", r.lo);
  return fmt::format("{:.4g}..{:.4g}", r.lo, r.hi);
}

}  // namespace

int main(int argc, char** argv) {
  std::string fid = "both", json_file, only;
  bool quick = false, check = false, print_expect = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--fidelity" && i + 1 < argc) fid = argv[++i];
    else if (a == "--json" && i + 1 < argc) json_file = argv[++i];
    else if (a == "--only" && i + 1 < argc) only = argv[++i];
    else if (a == "--set" && i + 1 < argc) g_overrides.push_back(argv[++i]);
    else if (a == "--quick") quick = true;
    else if (a == "--check") check = true;
    else if (a == "--print-expect") print_expect = true;
    else if (a == "-h" || a == "--help") {
      std::printf(
          "usage: bench_cell [--fidelity at|lt|both] [--quick] [--json FILE] [--check] [--only 1..5]\n"
          "                  [--set KEY=VALUE]... [--print-expect]\n");
      return 0;
    } else {
      std::fprintf(stderr, "bench_cell: unknown argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (fid != "at" && fid != "lt" && fid != "both") {
    std::fprintf(stderr, "bench_cell: --fidelity must be at, lt or both, got '%s'\n", fid.c_str());
    return 2;
  }
  std::vector<Fidelity> fids;
  if (fid != "lt") fids.push_back(Fidelity::At);
  if (fid != "at") fids.push_back(Fidelity::Lt);
  const auto h0 = std::chrono::steady_clock::now();
  std::vector<Row> rows;
  int failures = 0;
  std::vector<std::string> notes;
  try {
    for (Fidelity f : fids) {
      auto want = [&](const char* b) { return only.empty() || only == b; };
      Setup s;
      s.fid = f;
      Setup s24 = s;
      s24.hz = k2400;
      std::vector<double> agg32, agg24;
      if (want("1")) bandwidth(s, rows, quick);
      if (want("2")) latency(s, rows);
      if (want("3")) spe2spe(s, rows, agg32);
      if (want("4")) memory(s, rows);
      if (want("5")) {
        latency(s24, rows);
        spe2spe(s24, rows, agg24);
        memory(s24, rows);
        smp(s, rows);
        smp(s24, rows);
      }
      // The shape of the published result: the one-segment worst case well below the ring.
      for (const auto* agg : {&agg32, &agg24})
        if (agg->size() == 4 && !((*agg)[3] < 0.6 * (*agg)[0])) {
          notes.push_back(fmt::format("{}: one-segment worst case {:.1f} GB/s is not well below the ring's {:.1f}",
                                      to_string(f), (*agg)[3], (*agg)[0]));
          ++failures;
        }
      // At 2.4 GHz the EIB patterns scale with the clock (0.75), within 2 %.
      if (agg32.size() == 4 && agg24.size() == 4)
        for (std::size_t k = 0; k < agg32.size(); ++k)
          if (std::abs(agg24[k] / agg32[k] / 0.75 - 1) > 0.02) {
            notes.push_back(fmt::format("{}: pattern {} at 2.4 GHz is {:.3f} of 3.2 GHz, not 0.75 +- 2 %",
                                        to_string(f), k, agg24[k] / agg32[k]));
            ++failures;
          }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_cell: %s\n", e.what());
    return 1;
  }
  const double host_total = std::chrono::duration<double>(std::chrono::steady_clock::now() - h0).count();

  std::printf("%-16s %-58s %5s %9s %9s %-16s %9s %7s %7s\n", "benchmark", "metric", "level", "model", "published",
              "bounds", "expected", "lt err", "host s");
  nlohmann::json out = nlohmann::json::array();
  for (const Row& r : rows) {
    std::vector<std::string> bad;
    if ((r.lo > 0 && r.model < r.lo) || (r.hi > 0 && r.model > r.hi))
      bad.push_back(fmt::format("outside {} ({})", fmt_bounds(r), r.bound_src));
    std::string expected = "-";
    const auto e = kExpect.find(r.key());
    if (e != kExpect.end()) {
      const double x = r.fidelity == "at" ? e->second.first : e->second.second;
      expected = fmt::format("{:.4g}", x);
      if (std::abs(r.model / x - 1) > kDrift) bad.push_back(fmt::format("drifted from {:.4g} by more than 1 %", x));
    } else {
      bad.push_back("no expected value (kExpect)");
    }
    std::string err;
    double lt_err = 0;
    bool have_err = false;
    if (r.fidelity == "lt")
      if (const Row* a = at_of(rows, r); a && a->model != 0) {
        lt_err = (r.model - a->model) / a->model;
        have_err = true;
        err = fmt::format("{:+.1f}%", 100 * lt_err);
        const bool exact = r.unit != "GB/s";  // idle latencies: lt equals at
        if (exact ? std::abs(lt_err) > 1e-9 : std::abs(lt_err) > r.lt_bound)
          bad.push_back(exact ? "lt differs from at on an idle transfer"
                              : fmt::format("lt error beyond {:.0f} %", 100 * r.lt_bound));
      }
    const std::string pub = r.published > 0 ? fmt::format("{:.4g}", r.published) : "-";
    std::printf("%-16s %-58s %5s %9.2f %9s %-16s %9s %7s %7.3f %s", r.benchmark.c_str(), r.metric.c_str(),
                r.fidelity.c_str(), r.model, pub.c_str(), fmt_bounds(r).c_str(), expected.c_str(), err.c_str(),
                r.host_s, r.unit.c_str());
    for (const std::string& b : bad) std::printf("  [%s]", b.c_str());
    std::printf("\n");
    failures += static_cast<int>(bad.size());
    nlohmann::json j = {{"name", r.benchmark},
                        {"metric", r.metric},
                        {"value", r.model},
                        {"published", r.published > 0 ? nlohmann::json(r.published) : nlohmann::json(nullptr)},
                        {"unit", r.unit},
                        {"fidelity", r.fidelity},
                        {"host_s", r.host_s}};
    if (r.lo > 0) j["bound_lo"] = r.lo;
    if (r.hi > 0) j["bound_hi"] = r.hi;
    if (have_err) j["lt_error"] = lt_err;
    if (r.size != 0) {
      j["size_bytes"] = r.size;
      j["in_flight"] = r.depth;
    }
    out.push_back(j);
  }
  for (const std::string& n : notes) std::printf("%s\n", n.c_str());
  std::printf("%zu results, host %.2f s in all%s\n", rows.size(), host_total,
              failures ? fmt::format(", {} check(s) failed", failures).c_str() : "");
  if (print_expect) {
    // One entry per result key: {at, lt} (0 where that level did not run).
    std::map<std::string, std::pair<double, double>> m;
    for (const Row& r : rows) (r.fidelity == "at" ? m[r.key()].first : m[r.key()].second) = r.model;
    for (const auto& [k, v] : m) std::printf("{\"%s\", {%.6g, %.6g}},\n", k.c_str(), v.first, v.second);
  }
  if (!json_file.empty()) {
    std::FILE* f = std::fopen(json_file.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "bench_cell: cannot write %s\n", json_file.c_str());
      return 1;
    }
    // The bench schema (docs/performance.md); scripts/bench-cell adds machine, commit, date.
    const nlohmann::json doc = {{"schema", "rtlm-bench/1"},
                                {"bench", "cell"},
                                {"command", nullptr},
                                {"date", nullptr},
                                {"commit", nullptr},
                                {"machine", nlohmann::json::object()},
                                {"params", {{"fidelity", fid}, {"quick", quick}, {"only", only}, {"set", g_overrides}}},
                                {"rows", out}};
    std::fputs(doc.dump(1).c_str(), f);
    std::fputs("\n", f);
    std::fclose(f);
  }
  if (check && failures) {
    std::printf("%d check(s) failed: a model drifted or left a published bound (see above)\n", failures);
    return 1;
  }
  return 0;
}
