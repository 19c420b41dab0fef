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

ArrayResult start(const ArrayConfig& cfg, const char* level) {
  ArrayResult r;
  r.rttc_level = level;
  r.clock_hz = cfg.clock_hz;
  r.pe_busy.assign(cfg.pes(), 0);
  r.pe_last_end.assign(cfg.pes(), 0);
  return r;
}

void add_task(ArrayResult& r, const RayTask& t, const TaskCost& c) {
  ++r.tasks;
  r.account_busy[account_index(t)] += c.cycles;  // no waits: every request costs its latency
  r.compute_cycles += c.cycles - c.mem_cycles;
  r.mem_requests += c.requests;
  r.mem_access_cycles += c.mem_cycles;
  r.write_access_cycles += c.write_cycles;
}

[[noreturn]] void stuck() {
  throw tlm::SimulationError("mpbr array: the task source is not drained but has no task ready and no PE running");
}

// GRTS without the RTTC: the earliest-free PE (ties to the lower PE) releases its task and
// takes the next ready one refresh cycles later; PEs that found nothing wait for the next
// release, in PE order. `run(pe, task, start)` returns the task's length.
template <class Run>
std::uint64_t list_dispatch(const ArrayConfig& cfg, TaskSource& src, Run&& run) {
  const std::uint32_t pes = cfg.pes();
  const std::uint64_t refresh = cfg.sched.refresh_latency;
  using Slot = std::pair<std::uint64_t, std::uint32_t>;
  std::priority_queue<Slot, std::vector<Slot>, std::greater<>> busy;
  std::vector<char> held(pes, 0), waiting(pes, 0);
  std::uint64_t last = 0;
  auto give = [&](std::uint32_t pe, std::uint64_t at) {
    const RayTask* t = src.take(pe, at);
    if (t == nullptr) return false;
    held[pe] = 1;
    waiting[pe] = 0;
    const std::uint64_t end = at + refresh + run(pe, *t, at + refresh);
    last = std::max(last, end);
    busy.emplace(end, pe);
    return true;
  };
  for (std::uint32_t pe = 0; pe < pes; ++pe)
    if (!give(pe, 0)) waiting[pe] = 1;
  while (!busy.empty()) {
    const auto [at, pe] = busy.top();
    busy.pop();
    held[pe] = 0;
    src.release(pe, at);
    if (!give(pe, at)) waiting[pe] = 1;
    for (std::uint32_t w = 0; w < pes; ++w)
      if (waiting[w] && !give(w, at)) break;
  }
  if (!src.drained()) stuck();
  return last;
}

void finish(ArrayResult& r) {
  r.pe_idle.resize(r.pe_busy.size());
  for (std::size_t i = 0; i < r.pe_busy.size(); ++i)
    r.pe_idle[i] = r.total_cycles > r.pe_busy[i] ? r.total_cycles - r.pe_busy[i] : 0;
}

}  // namespace

ArrayResult lt_schedule(const ArrayConfig& cfg, const Workload& wl) {
  WorkloadSource src(wl);
  return lt_schedule(cfg, src);
}

ArrayResult functional_schedule(const ArrayConfig& cfg, const Workload& wl) {
  WorkloadSource src(wl);
  return functional_schedule(cfg, src);
}

ArrayResult lt_schedule(const ArrayConfig& cfg, TaskSource& src) {
  const auto t0 = std::chrono::steady_clock::now();
  ArrayResult r = start(cfg, "lt");
  const std::uint32_t pes = cfg.pes();
  const std::uint64_t refresh = cfg.sched.refresh_latency;
  if (cfg.sched.grts) {
    r.total_cycles = list_dispatch(cfg, src, [&](std::uint32_t pe, const RayTask& t, std::uint64_t s) {
      const TaskCost c = cost(cfg.sched, t);
      r.pe_busy[pe] += c.cycles;
      r.pe_last_end[pe] = s + c.cycles;
      add_task(r, t, c);
      return c.cycles;
    });
    r.rounds = 1;
  } else {
    // Barrier rounds: one task per PE, the next round after the slowest; the round start
    // releases the last round's tasks (their children join the queue).
    std::uint64_t now = 0;
    std::vector<char> held(pes, 0);
    for (;;) {
      for (std::uint32_t pe = 0; pe < pes; ++pe)
        if (held[pe]) {
          held[pe] = 0;
          src.release(pe, now);
        }
      std::uint64_t longest = 0;
      std::uint32_t n = 0;
      for (; n < pes; ++n) {
        const RayTask* t = src.take(n, now);
        if (t == nullptr) break;
        held[n] = 1;
        const TaskCost c = cost(cfg.sched, *t);
        r.pe_busy[n] += c.cycles;
        r.pe_last_end[n] = now + refresh + c.cycles;
        add_task(r, *t, c);
        longest = std::max(longest, c.cycles);
      }
      if (n == 0) {
        if (!src.drained()) stuck();
        break;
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

ArrayResult functional_schedule(const ArrayConfig& cfg, TaskSource& src) {
  const auto t0 = std::chrono::steady_clock::now();
  ArrayResult r = start(cfg, "functional");
  std::uint64_t sum = 0, longest = 0;
  // The tasks are drawn in lt's GRTS order (a program's costs depend on which PE runs what);
  // the frame time is the ideal balance of their lengths.
  list_dispatch(cfg, src, [&](std::uint32_t, const RayTask& t, std::uint64_t) {
    const TaskCost c = cost(cfg.sched, t);
    sum += c.cycles;
    longest = std::max(longest, c.cycles);
    add_task(r, t, c);
    return c.cycles;
  });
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
