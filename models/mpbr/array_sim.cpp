#include "models/mpbr/array_sim.hpp"

#include <chrono>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace rtlm::mpbr {

ArrayConfig declare_array_params(tlm::ParamRegistry& reg) {
  ArrayConfig c;
  c.rows = static_cast<std::uint32_t>(
      reg.get_int("mpbr.array.rows", 8, 1, 64, "PEs", "PE rows (JSSC 2025 Fig. 11: 8 x 6 array)"));
  c.cols = static_cast<std::uint32_t>(reg.get_int("mpbr.array.cols", 6, 1, 64, "PEs",
                                                  "PE columns (JSSC 2025 Fig. 11: 8 x 6 array)"));
  c.banks = static_cast<std::uint32_t>(reg.get_int(
      "mpbr.array.banks", 8, 1, 1024, "banks",
      "SRAM banks the ray tasks' requests map onto (assumed; PAMEM banking is not published)"));
  c.rttc = reg.get_enum("mpbr.rttc.fidelity", "at", rttc_levels(),
                        "RTTC level: cycle = stepped every cycle (reference), at = "
                        "event-skipping (identical results, tested)");
  c.fifo_depth = static_cast<std::uint32_t>(
      reg.get_int("mpbr.rttc.fifo_depth", 0, 0, 65536, "entries",
                  "RTTC FIFO depth; 0 = one per PE (JSSC 2025 Sec. III-B: 48, the PE count)"));
  c.sched = declare_scheduler_params(reg);
  return c;
}

double ArrayResult::seconds() const {
  return static_cast<double>(total_cycles) / static_cast<double>(clock_hz);
}

double ArrayResult::utilisation() const {
  if (total_cycles == 0 || pe_busy.empty()) return 0;
  double s = 0;
  for (auto b : pe_busy) s += static_cast<double>(b);
  return s / (static_cast<double>(total_cycles) * static_cast<double>(pe_busy.size()));
}

namespace {

void add(SchedCounters& a, const SchedCounters& b) {
  a.tasks_done += b.tasks_done;
  a.last_done += b.last_done;  // summed: the runs follow one another
  a.compute_cycles += b.compute_cycles;
  a.mem_requests += b.mem_requests;
  a.mem_access_cycles += b.mem_access_cycles;
  a.write_access_cycles += b.write_access_cycles;
  a.read_conflicts += b.read_conflicts;
  a.write_conflicts += b.write_conflicts;
  a.rounds += b.rounds;
  a.rttc_captures += b.rttc_captures;
  a.rttc_full_drops += b.rttc_full_drops;
  for (std::size_t i = 0; i < kAccounts; ++i) {
    a.account_busy[i] += b.account_busy[i];
    a.account_read_wait[i] += b.account_read_wait[i];
    a.account_write_wait[i] += b.account_write_wait[i];
  }
}

}  // namespace

ArraySim::ArraySim(ModelContext& ctx, const ArrayConfig& cfg)
    : ctx_(ctx), cfg_(cfg), clock_(cfg.clock_hz, "mpbr.clk") {
  if (cfg.pes() == 0) throw std::invalid_argument("mpbr array: rows and cols must be >= 1");
  (void)make_rttc(cfg.rttc, 1, 1);  // a bad level fails here, not at the first run
  const std::uint32_t n = cfg.pes();
  if (ctx.vcd != nullptr) {
    h_rttc_ = Rttc::declare_trace(*ctx.vcd);
    for (std::uint32_t pe = 0; pe < n; ++pe)
      h_pe_.push_back(ctx.vcd->declare_vector("mpbr.pe" + std::to_string(pe) + ".state", 3));
    h_conflicts_ = ctx.vcd->declare_int("mpbr.mem.conflicts");
  }
  if (ctx.perfetto != nullptr)
    for (std::uint32_t pe = 0; pe < n; ++pe)
      tracks_.push_back(ctx.perfetto->track("mpbr.pe" + std::to_string(pe)));
  // Statistics read the counters when dumped: finished runs plus the one in progress.
  tlm::StatGroup& g = ctx.stats.child("mpbr.array");
  auto sum = [this](std::uint64_t SchedCounters::*f) {
    return [this, f] {
      return static_cast<double>(done_.*f + (live_ != nullptr ? live_->*f : 0));
    };
  };
  g.formula("total_cycles", sum(&SchedCounters::last_done), "cycles",
            "cycle the last ray task completed (summed over runs)");
  g.formula("compute_cycles", sum(&SchedCounters::compute_cycles), "cycles",
            "sum of compute phases");
  g.formula("mem_access_cycles", sum(&SchedCounters::mem_access_cycles), "cycles",
            "sum over memory requests of issue to completion");
  g.formula("mem_requests", sum(&SchedCounters::mem_requests), "requests",
            "memory requests issued");
  g.formula("read_conflicts", sum(&SchedCounters::read_conflicts), "conflicts",
            "reads that found the port taken");
  g.formula("write_conflicts", sum(&SchedCounters::write_conflicts), "conflicts",
            "writes that found the port taken (0 with GMAC)");
  g.formula("rounds", sum(&SchedCounters::rounds), "rounds", "baseline rounds (1 per run with GRTS)");
  g.formula("rttc_captures", sum(&SchedCounters::rttc_captures), "entries",
            "reports pushed into the FIFO");
  g.formula("rttc_full_drops", sum(&SchedCounters::rttc_full_drops), "inspections",
            "inspections dropped because the FIFO was full");
  g.formula("tasks_done", sum(&SchedCounters::tasks_done), "tasks", "ray tasks completed");
  g.formula("runs", [this] { return static_cast<double>(runs_); }, "runs",
            "workloads run (frames)");
  // State now (gauges for --stats-interval; 0 between runs): at `at` and `cycle` the array's
  // cycle follows simulated time; at lt/functional a run is settled at once.
  g.formula("busy_pes", [this] {
    if (live_ == nullptr || !state_) return 0.0;
    double b = 0;
    for (const PeSlot& p : state_->pes()) b += (p.state != PeState::Idle && p.state != PeState::Done) ? 1 : 0;
    return b;
  }, "PEs", "PEs running a task now (compute or memory), 0 between frames");
  ctx.stats.child("mpbr.rttc").formula("fifo_occupancy", [this] {
    return live_ != nullptr && rttc_ ? static_cast<double>(rttc_->fifo().size()) : 0.0;
  }, "entries", "RTTC FIFO entries now, 0 between frames");
}

ArraySim::ArraySim(ModelContext& ctx, const ArrayConfig& cfg, const Workload& wl)
    : ArraySim(ctx, cfg) {
  own_src_ = std::make_unique<WorkloadSource>(wl);
  prepare(*own_src_);
  if (state_->finished()) {  // nothing to run: no process
    finish_empty();
    return;
  }
  ctx.sim.spawn("mpbr.rttc", [this]() { return execute(); });
}

ArraySim::ArraySim(ModelContext& ctx, const ArrayConfig& cfg, TaskSource& src)
    : ArraySim(ctx, cfg) {
  prepare(src);
  if (state_->finished()) {
    finish_empty();
    return;
  }
  ctx.sim.spawn("mpbr.rttc", [this]() { return execute(); });
}

void ArraySim::finish_empty() {
  running_ = false;
  live_ = nullptr;
  add(done_, state_->counters());
  ++runs_;
}

void ArraySim::prepare(TaskSource& src) {
  if (running_) throw std::logic_error("mpbr array: run() while a run is in progress");
  running_ = true;
  origin_ = ctx_.sim.now();
  const std::uint32_t n = cfg_.pes();
  state_ = std::make_unique<ArrayState>(n, cfg_.sched, src, cfg_.banks, cfg_.record_log);
  rttc_ = make_rttc(cfg_.rttc, cfg_.fifo_depth == 0 ? n : cfg_.fifo_depth, n);
  live_ = &state_->counters();
  if (ctx_.vcd != nullptr) {
    rttc_->trace(ctx_.vcd, &clock_, h_rttc_, origin_);
    state_->on_state = [this](std::uint32_t pe, PeState s, Stage st, std::uint64_t c) {
      ctx_.vcd->change(h_pe_[pe], origin_ + clock_.cycle_start(c), trace_code(s, st));
    };
    state_->on_conflict = [this](std::uint64_t c, std::uint64_t total) {
      ctx_.vcd->change(h_conflicts_, origin_ + clock_.cycle_start(c), conflicts_before_ + total);
    };
    ctx_.vcd->change(h_conflicts_, origin_, conflicts_before_);
    // Every PE's state from this run's cycle 0 (a new run starts from idle or its first task).
    for (std::uint32_t pe = 0; pe < n; ++pe) {
      const PeSlot& p = state_->pes()[pe];
      ctx_.vcd->change(h_pe_[pe], origin_, trace_code(p.state, p.stage));
    }
  }
  if (ctx_.perfetto != nullptr) {
    state_->on_task = [this](std::uint32_t pe, std::int64_t task, std::uint64_t s,
                             std::uint64_t e) {
      ctx_.perfetto->complete(tracks_[pe], "task " + std::to_string(task),
                              origin_ + clock_.cycle_start(s), origin_ + clock_.cycle_start(e),
                              nlohmann::json{{"task", task}, {"cycles", e - s}, {"run", runs_}});
    };
  }
}

tlm::Co<void> ArraySim::execute() {
  co_await rttc_->run(ctx_.sim, clock_, *state_);
  add(done_, state_->counters());
  conflicts_before_ += state_->counters().read_conflicts + state_->counters().write_conflicts;
  live_ = nullptr;
  running_ = false;
  ++runs_;
}

tlm::Co<void> ArraySim::run(const Workload& wl) {
  if (running_) throw std::logic_error("mpbr array: run() while a run is in progress");
  own_src_ = std::make_unique<WorkloadSource>(wl);
  co_await run(*own_src_);
}

tlm::Co<void> ArraySim::run(TaskSource& src) {
  prepare(src);
  if (state_->finished()) {
    finish_empty();
    co_return;
  }
  co_await execute();
}

ArrayState& ArraySim::state() {
  if (!state_) throw std::logic_error("mpbr array: no run yet");
  return *state_;
}

Rttc& ArraySim::rttc() {
  if (!rttc_) throw std::logic_error("mpbr array: no run yet");
  return *rttc_;
}

ArrayResult ArraySim::result() const {
  if (!state_) throw std::logic_error("mpbr array: no run yet");
  ArrayResult r;
  const SchedCounters& k = state_->counters();
  r.rttc_level = rttc_->level();
  r.clock_hz = cfg_.clock_hz;
  r.total_cycles = k.last_done;
  r.compute_cycles = k.compute_cycles;
  r.mem_access_cycles = k.mem_access_cycles;
  r.write_access_cycles = k.write_access_cycles;
  r.mem_requests = k.mem_requests;
  r.read_conflicts = k.read_conflicts;
  r.write_conflicts = k.write_conflicts;
  r.rounds = k.rounds;
  r.rttc_captures = k.rttc_captures;
  r.rttc_full_drops = k.rttc_full_drops;
  r.fifo_max = rttc_->fifo().max_size();
  r.visited_cycles = rttc_->visited_cycles();
  r.tasks = k.tasks_done;
  for (const PeSlot& p : state_->pes()) {
    r.pe_busy.push_back(p.busy);
    r.pe_idle.push_back(r.total_cycles >= p.busy ? r.total_cycles - p.busy : 0);
    r.pe_last_end.push_back(p.last_end);
  }
  r.account_busy = k.account_busy;
  r.account_read_wait = k.account_read_wait;
  r.account_write_wait = k.account_write_wait;
  r.log = state_->log();
  return r;
}

ArrayResult simulate_array(const ArrayConfig& cfg, const Workload& wl) {
  WorkloadSource src(wl);
  return simulate_array(cfg, src);
}

ArrayResult simulate_array(const ArrayConfig& cfg, TaskSource& src) {
  tlm::Simulation sim("mpbr");
  tlm::ParamRegistry params;
  tlm::StatGroup stats;
  ModelContext ctx{sim, params, stats, nullptr, nullptr, {}};
  const auto t0 = std::chrono::steady_clock::now();
  ArraySim array(ctx, cfg, src);
  sim.run();
  ArrayResult r = array.result();
  r.host_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace rtlm::mpbr
