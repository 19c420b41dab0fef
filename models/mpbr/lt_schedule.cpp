// models/mpbr/lt_schedule.hpp: list scheduling and the ideal balance.
#include "models/mpbr/lt_schedule.hpp"

#include <algorithm>
#include <chrono>
#include <functional>
#include <queue>
#include <utility>

namespace rtlm::mpbr {

namespace {

struct TaskCost {
  std::uint64_t cycles = 0;  // compute + request latencies
  std::uint64_t requests = 0, mem_cycles = 0, write_cycles = 0;
};

TaskCost cost(const SchedulerConfig& s, const RayTask& t) {
  TaskCost c;
  for (const TaskPhase& p : t.phases) {
    switch (p.kind) {
      case TaskPhase::Kind::Compute: c.cycles += p.cycles; break;
      case TaskPhase::Kind::Read:
        c.cycles += s.read_latency;
        c.mem_cycles += s.read_latency;
        ++c.requests;
        break;
      case TaskPhase::Kind::Write:
        c.cycles += s.write_latency;
        c.mem_cycles += s.write_latency;
        c.write_cycles += s.write_latency;
        ++c.requests;
        break;
    }
  }
  return c;
}

ArrayResult start(const ArrayConfig& cfg, const Workload& wl, const char* level) {
  ArrayResult r;
  r.rttc_level = level;
  r.clock_hz = cfg.clock_hz;
  r.tasks = wl.tasks.size();
  r.pe_busy.assign(cfg.pes(), 0);
  r.pe_last_end.assign(cfg.pes(), 0);
  return r;
}

void finish(ArrayResult& r) {
  r.pe_idle.resize(r.pe_busy.size());
  for (std::size_t i = 0; i < r.pe_busy.size(); ++i)
    r.pe_idle[i] = r.total_cycles > r.pe_busy[i] ? r.total_cycles - r.pe_busy[i] : 0;
}

}  // namespace

ArrayResult lt_schedule(const ArrayConfig& cfg, const Workload& wl) {
  const auto t0 = std::chrono::steady_clock::now();
  ArrayResult r = start(cfg, wl, "lt");
  const std::uint32_t pes = cfg.pes();
  const std::uint64_t refresh = cfg.sched.refresh_latency;
  if (cfg.sched.grts) {
    // (free cycle, PE): the earliest-free PE takes the next task; ties to the lower PE.
    using Slot = std::pair<std::uint64_t, std::uint32_t>;
    std::priority_queue<Slot, std::vector<Slot>, std::greater<>> free;
    for (std::uint32_t i = 0; i < pes; ++i) free.emplace(0, i);
    for (const RayTask& t : wl.tasks) {
      const TaskCost c = cost(cfg.sched, t);
      auto [at, pe] = free.top();
      free.pop();
      const std::uint64_t end = at + refresh + c.cycles;
      r.pe_busy[pe] += c.cycles;
      r.pe_last_end[pe] = end;
      r.account_busy[account_index(t)] += c.cycles;  // no waits: every request costs its latency
      r.compute_cycles += c.cycles - c.mem_cycles;
      r.mem_requests += c.requests;
      r.mem_access_cycles += c.mem_cycles;
      r.write_access_cycles += c.write_cycles;
      r.total_cycles = std::max(r.total_cycles, end);
      free.emplace(end, pe);
    }
    r.rounds = 1;
  } else {
    // Barrier rounds: one task per PE, the next round after the slowest.
    std::uint64_t now = 0;
    for (std::size_t i = 0; i < wl.tasks.size(); i += pes) {
      std::uint64_t longest = 0;
      for (std::size_t j = i; j < std::min(wl.tasks.size(), i + pes); ++j) {
        const TaskCost c = cost(cfg.sched, wl.tasks[j]);
        r.pe_busy[j - i] += c.cycles;
        r.pe_last_end[j - i] = now + refresh + c.cycles;
        r.account_busy[account_index(wl.tasks[j])] += c.cycles;
        r.compute_cycles += c.cycles - c.mem_cycles;
        r.mem_requests += c.requests;
        r.mem_access_cycles += c.mem_cycles;
        r.write_access_cycles += c.write_cycles;
        longest = std::max(longest, c.cycles);
      }
      now += refresh + longest;
      ++r.rounds;
    }
    r.total_cycles = now;
  }
  finish(r);
  r.host_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

ArrayResult functional_schedule(const ArrayConfig& cfg, const Workload& wl) {
  const auto t0 = std::chrono::steady_clock::now();
  ArrayResult r = start(cfg, wl, "functional");
  std::uint64_t sum = 0, longest = 0;
  for (const RayTask& t : wl.tasks) {
    const TaskCost c = cost(cfg.sched, t);
    sum += c.cycles;
    longest = std::max(longest, c.cycles);
    r.account_busy[account_index(t)] += c.cycles;
    r.compute_cycles += c.cycles - c.mem_cycles;
    r.mem_requests += c.requests;
    r.mem_access_cycles += c.mem_cycles;
    r.write_access_cycles += c.write_cycles;
  }
  const std::uint64_t pes = cfg.pes();
  r.total_cycles = std::max(longest, (sum + pes - 1) / pes);
  // Even spread of the busy time (the ideal balance has no per-PE story).
  for (std::uint64_t i = 0; i < pes; ++i) r.pe_busy[i] = sum / pes + (i < sum % pes ? 1 : 0);
  r.pe_last_end = r.pe_busy;  // no gaps between tasks: all idle is at the end
  r.rounds = 1;
  finish(r);
  r.host_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace rtlm::mpbr
