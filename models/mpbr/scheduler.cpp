#include "models/mpbr/scheduler.hpp"

#include <algorithm>
#include <bit>
#include <functional>
#include <stdexcept>
#include <string>

namespace rtlm::mpbr {

SchedulerConfig declare_scheduler_params(tlm::ParamRegistry& reg) {
  SchedulerConfig c;
  c.grts = reg.get_bool("mpbr.sched.grts", true,
                        "GRTS refreshes a PE as soon as the RTTC reports it done (JSSC 2025 "
                        "Sec. III-B); false = the paper's barrier baseline (all PEs wait for "
                        "the slowest, then the next round)");
  c.gmac = reg.get_bool("mpbr.sched.gmac", true,
                        "GMAC serialises memory writes in RTTC order (JSSC 2025 Sec. III-B); "
                        "false = writes go straight to the bank and conflict");
  c.refresh_latency = static_cast<std::uint32_t>(reg.get_int(
      "mpbr.sched.refresh_latency", 1, 1, 1000, "cycles",
      "cycles from a GRTS refresh (or a baseline round start) to the task's first phase "
      "(assumed: one register transfer; the paper gives none)"));
  c.read_latency = static_cast<std::uint32_t>(
      reg.get_int("mpbr.sched.read_latency", 1, 1, 1000, "cycles",
                  "cycles a read holds its bank's read port (assumed: single-cycle SRAM)"));
  c.write_latency = static_cast<std::uint32_t>(
      reg.get_int("mpbr.sched.write_latency", 1, 1, 1000, "cycles",
                  "cycles a write holds its bank's write port (assumed: single-cycle SRAM)"));
  c.conflict_penalty = static_cast<std::uint32_t>(reg.get_int(
      "mpbr.sched.conflict_penalty", 8, 1, 100000, "cycles",
      "baseline: stall after a bank conflict before the retry (assumed: the paper gives no "
      "conflict cost; swept in bench_mpbr)"));
  return c;
}

const char* to_string(PeState s) {
  switch (s) {
    case PeState::Idle:
      return "idle";
    case PeState::Compute:
      return "compute";
    case PeState::MemWait:
      return "mem_wait";
    case PeState::MemAccess:
      return "mem_access";
    case PeState::Done:
      return "done";
  }
  return "?";
}

const char* to_string(EventKind k) {
  switch (k) {
    case EventKind::TaskStart:
      return "task_start";
    case EventKind::TaskDone:
      return "task_done";
    case EventKind::MemIssue:
      return "mem_issue";
    case EventKind::MemGrant:
      return "mem_grant";
    case EventKind::MemDone:
      return "mem_done";
    case EventKind::Conflict:
      return "conflict";
    case EventKind::RttcCapture:
      return "rttc_capture";
    case EventKind::RttcFull:
      return "rttc_full";
    case EventKind::FifoPop:
      return "fifo_pop";
    case EventKind::RoundStart:
      return "round_start";
  }
  return "?";
}

ArrayState::ArrayState(std::uint32_t pes, const SchedulerConfig& cfg, const Workload& wl,
                       std::uint32_t banks, bool record_log)
    : ArrayState(pes, cfg, std::make_unique<WorkloadSource>(wl), banks, record_log) {}

ArrayState::ArrayState(std::uint32_t pes, const SchedulerConfig& cfg,
                       std::unique_ptr<WorkloadSource> own, std::uint32_t banks, bool record_log)
    : ArrayState(pes, cfg, static_cast<TaskSource&>(*own), banks, record_log) {
  own_src_ = std::move(own);
}

ArrayState::ArrayState(std::uint32_t pes, const SchedulerConfig& cfg, TaskSource& src,
                       std::uint32_t banks, bool record_log)
    : pes_(pes),
      cfg_(cfg),
      src_(src),
      read_ports_(std::max(1u, banks)),
      write_ports_(std::max(1u, banks)),
      mod_pes_(std::max(1u, pes)),
      mod_banks_(std::max(1u, banks)),
      record_(record_log) {
  if (pes == 0) throw std::invalid_argument("array needs at least one PE");
  if (pes > 65535) throw std::invalid_argument("array: at most 65535 PEs");
  report_bits_.assign((pes + 63) / 64, 0);
  if (cfg.refresh_latency == 0) throw std::invalid_argument("refresh_latency must be >= 1");
  // Cycle 0: PE i starts the i-th ready task (the first round in the baseline).
  counters_.rounds = 1;
  for (std::uint32_t pe = 0; pe < pes; ++pe) {
    if (draw(pe, 0)) assign_next(pe, 0);
    else pes_[pe].waiting = true;
  }
}

bool ArrayState::draw(std::uint32_t pe, std::uint64_t c) {
  const RayTask* t = src_.take(pe, c);
  if (t == nullptr) return false;
  (void)account_index(*t);
  PeSlot& p = pes_[pe];
  p.job = t;
  p.held = true;
  p.waiting = false;
  p.task = static_cast<std::int64_t>(taken_++);
  return true;
}

void ArrayState::give_back(std::uint32_t pe, std::uint64_t c) {
  PeSlot& p = pes_[pe];
  if (!p.held) return;
  p.held = false;
  src_.release(pe, c);
}

void ArrayState::refill(std::uint64_t c) {
  for (std::uint32_t pe = 0; pe < pes_.size(); ++pe) {
    if (!pes_[pe].waiting) continue;
    if (!draw(pe, c)) return;
    assign_next(pe, c + cfg_.refresh_latency);
  }
}

void ArrayState::append_log(std::uint64_t c, std::uint32_t pe, EventKind k, std::uint8_t rank) {
  log_.push_back({c, pe, k});
  rank_.push_back(rank);
}

unsigned trace_code(PeState s, Stage stage) {
  switch (s) {
    case PeState::Idle:
      return 0;
    case PeState::Compute:
      return stage == Stage::None ? 7u : static_cast<unsigned>(stage);
    case PeState::MemWait:
      return 4;
    case PeState::MemAccess:
      return 5;
    case PeState::Done:
      return 6;
  }
  return 0;
}

void ArrayState::set_state(std::uint32_t pe, PeState s, std::uint64_t c, Stage stage) {
  PeSlot& p = pes_[pe];
  if (p.state == s && p.stage == stage) return;
  p.state = s;
  p.stage = stage;
  if (on_state) on_state(pe, s, stage, c);
}

void ArrayState::set_until(std::uint32_t pe, std::uint64_t t) {
  pes_[pe].until = t;
  // Timers for the cycle being stepped are the direct requests of its second pass.
  if (indexed_ && t != kNever && t > now_) {
    heap_.push_back(t << 16 | pe);
    std::push_heap(heap_.begin(), heap_.end(), std::greater<>());
  }
}

void ArrayState::update_report(std::uint32_t pe) {
  RttcKind k{};
  const std::uint64_t bit = std::uint64_t{1} << (pe % 64);
  if (has_report(pe, &k))
    report_bits_[pe / 64] |= bit;
  else
    report_bits_[pe / 64] &= ~bit;
}

void ArrayState::begin_event_driven() {
  indexed_ = true;
  now_ = 0;
  // Observers expect changes in time order, which only the stepping loops give.
  ahead_ = !on_state && !on_task && !on_conflict;
  if (ahead_) {
    const auto n = static_cast<std::uint32_t>(pes_.size());
    while (tree_leaves_ < n) tree_leaves_ *= 2;
    tree_.assign(2 * tree_leaves_, kNever);
    report_from_.assign(n, kNever);
    for (std::uint32_t pe = 0; pe < n; ++pe)
      if (pes_[pe].task >= 0) ahead_start(pe, pes_[pe].until);
    ahead_barriers();
    return;
  }
  heap_.clear();
  for (std::uint32_t pe = 0; pe < pes_.size(); ++pe) {
    if (pes_[pe].until != kNever) heap_.push_back(pes_[pe].until << 16 | pe);
    update_report(pe);
  }
  std::make_heap(heap_.begin(), heap_.end(), std::greater<>());
}

void ArrayState::assign_next(std::uint32_t pe, std::uint64_t start) {
  PeSlot& p = pes_[pe];
  p.phase = 0;
  p.captured = false;
  ++active_;
  set_until(pe, start);
  set_state(pe, PeState::Idle, now_);  // idle until the task starts
  update_report(pe);
}

ArrayState::Port& ArrayState::port(const TaskPhase& ph) {
  auto& ports = ph.kind == TaskPhase::Kind::Write ? write_ports_ : read_ports_;
  return ports[mod_banks_(ph.bank)];
}

void ArrayState::enter_phase(std::uint32_t pe, std::uint64_t c) {
  PeSlot& p = pes_[pe];
  const RayTask& t = (*p.job);
  if (p.phase == t.phases.size()) {
    log(c, pe, EventKind::TaskDone, 0);
    ++counters_.tasks_done;
    counters_.last_done = c;
    p.busy += c - p.task_start;
    counters_.account_busy[t.account] += c - p.task_start;
    p.last_end = c;
    if (on_task) on_task(pe, p.task, p.task_start, c);
    --active_;
    set_until(pe, kNever);
    p.captured = false;
    set_state(pe, PeState::Done, c);
    update_report(pe);
    return;
  }
  const TaskPhase& ph = t.phases[p.phase];
  if (ph.kind == TaskPhase::Kind::Compute) {
    const std::uint32_t n = std::max<std::uint32_t>(1, ph.cycles);
    counters_.compute_cycles += n;
    set_until(pe, c + n);
    set_state(pe, PeState::Compute, c, ph.stage);
    return;
  }
  ++counters_.mem_requests;
  p.issued = c;
  p.captured = false;
  log(c, pe, EventKind::MemIssue, 0);
  if (ph.kind == TaskPhase::Kind::Write && cfg_.gmac) {
    p.direct = false;
    set_until(pe, kNever);  // waits for the RTTC and GMAC
  } else {
    p.direct = true;
    set_until(pe, c);  // arbitrated in this cycle's second pass
  }
  set_state(pe, PeState::MemWait, c);
  update_report(pe);
}

void ArrayState::arbitrate(std::uint32_t pe, std::uint64_t c) {
  PeSlot& p = pes_[pe];
  const TaskPhase& ph = (*p.job).phases[p.phase];
  Port& pt = port(ph);
  if (pt.busy_until > c) {  // in use, or granted this cycle to a lower-numbered PE
    if (ph.kind == TaskPhase::Kind::Write)
      ++counters_.write_conflicts;
    else
      ++counters_.read_conflicts;
    log(c, pe, EventKind::Conflict, 1);
    set_until(pe, c + cfg_.conflict_penalty);
    if (on_conflict) on_conflict(c, counters_.read_conflicts + counters_.write_conflicts);
    return;
  }
  const std::uint32_t lat =
      ph.kind == TaskPhase::Kind::Write ? cfg_.write_latency : cfg_.read_latency;
  pt.busy_until = c + lat;
  log(c, pe, EventKind::MemGrant, 1);
  set_until(pe, c + lat);
  set_state(pe, PeState::MemAccess, c);
}

void ArrayState::serve_fifo(std::uint64_t c, RttcFifo& fifo) {
  if (fifo.empty()) return;
  const RttcEntry e = fifo.front();
  PeSlot& p = pes_[e.pe];
  if (e.kind == RttcKind::Done) {  // GRTS: refresh the PE
    fifo.pop();
    log(c, e.pe, EventKind::FifoPop, 2);
    p.captured = false;
    give_back(e.pe, c);
    if (draw(e.pe, c)) {
      assign_next(e.pe, c + cfg_.refresh_latency);
    } else {
      p.waiting = true;
      set_until(e.pe, kNever);
      set_state(e.pe, PeState::Idle, c);
      update_report(e.pe);
    }
    refill(c);  // what its completion released goes to the PEs waiting for work
    return;
  }
  // GMAC: grant the head write once its bank's write port is free (strict RTTC order).
  const TaskPhase& ph = (*p.job).phases[p.phase];
  Port& pt = port(ph);
  if (pt.busy_until > c) return;
  fifo.pop();
  log(c, e.pe, EventKind::FifoPop, 2);
  log(c, e.pe, EventKind::MemGrant, 2);
  pt.busy_until = c + cfg_.write_latency;
  p.captured = false;
  set_until(e.pe, c + cfg_.write_latency);
  set_state(e.pe, PeState::MemAccess, c);
  update_report(e.pe);
}

void ArrayState::advance(std::uint32_t pe, std::uint64_t c) {
  PeSlot& p = pes_[pe];
  switch (p.state) {
    case PeState::Idle:  // a task assigned for this cycle starts
      p.task_start = c;
      log(c, pe, EventKind::TaskStart, 0);
      enter_phase(pe, c);
      break;
    case PeState::Compute:
      ++p.phase;
      enter_phase(pe, c);
      break;
    case PeState::MemAccess: {
      log(c, pe, EventKind::MemDone, 0);
      counters_.mem_access_cycles += c - p.issued;
      const RayTask& t = (*p.job);
      const TaskPhase& ph = t.phases[p.phase];
      if (ph.kind == TaskPhase::Kind::Write) counters_.write_access_cycles += c - p.issued;
      count_wait(t, ph, c - p.issued);
      ++p.phase;
      enter_phase(pe, c);
      break;
    }
    case PeState::MemWait:  // a direct request: arbitrated in the second pass
    case PeState::Done:
      break;
  }
}

void ArrayState::count_wait(const RayTask& t, const TaskPhase& ph, std::uint64_t access_cycles) {
  const bool write = ph.kind == TaskPhase::Kind::Write;
  const std::uint64_t lat = write ? cfg_.write_latency : cfg_.read_latency;
  auto& wait = write ? counters_.account_write_wait : counters_.account_read_wait;
  wait[t.account] += access_cycles - lat;
}

void ArrayState::barrier(std::uint64_t c) {
  ++counters_.rounds;
  log(c, 0, EventKind::RoundStart, 3);
  const auto n = static_cast<std::uint32_t>(pes_.size());
  for (std::uint32_t pe = 0; pe < n; ++pe) give_back(pe, c);
  bool any = false;
  for (std::uint32_t pe = 0; pe < n; ++pe) {
    if (draw(pe, c)) {
      any = true;
      assign_next(pe, c + cfg_.refresh_latency);
    } else {
      set_until(pe, kNever);
      set_state(pe, PeState::Idle, c);
      update_report(pe);
    }
  }
  if (!any) throw tlm::SimulationError("mpbr array: the task source is not drained but has no task ready at a round start");
}

// The reference: every PE is looked at every cycle.
void ArrayState::step(std::uint64_t c, RttcFifo& fifo) {
  now_ = c;
  const auto n = static_cast<std::uint32_t>(pes_.size());
  // 1. Phases that end now.
  for (std::uint32_t pe = 0; pe < n; ++pe)
    if (pes_[pe].until == c) advance(pe, c);
  // 2. Direct memory requests, lowest PE first.
  for (std::uint32_t pe = 0; pe < n; ++pe) {
    const PeSlot& p = pes_[pe];
    if (p.state == PeState::MemWait && p.direct && p.until == c) arbitrate(pe, c);
  }
  // 3. The RTTC FIFO's consumers (GRTS refresh / GMAC grant), one entry per cycle.
  serve_fifo(c, fifo);
  // 4. Baseline barrier: when no PE has work left, the next round starts on all of them.
  if (!cfg_.grts && !src_.drained()) {
    bool all_done = true;
    for (const PeSlot& p : pes_)
      if (!(p.state == PeState::Done || (p.state == PeState::Idle && p.until == kNever))) {
        all_done = false;
        break;
      }
    if (all_done) barrier(c);
  }
}

// The same cycle, touching only the PEs whose timer is due (from the heap).
void ArrayState::step_due(std::uint64_t c, RttcFifo& fifo) {
  now_ = c;
  if (ahead_) {
    fifo_ = &fifo;
    // FIFO entries served by now leave it (their effects were applied when captured).
    while (serve_count_ > 0 && serves_[serve_head_].cycle <= c) {
      const Serve& sv = serves_[serve_head_];
      if (sv.log_pop) log(sv.cycle, sv.pe, EventKind::FifoPop, 2);
      fifo.pop();
      if (++serve_head_ == serves_.size()) serve_head_ = 0;
      --serve_count_;
    }
    // Direct requests due now, lowest PE first. A report due now sorts after them and stays
    // for this cycle's inspection (the pointer is at that PE by construction), which re-keys
    // the PE (capture or drop).
    while (tree_[1] != kNever && (tree_[1] >> 17) == c && (tree_[1] & kReportBit) == 0)
      ahead_arbitrate(static_cast<std::uint32_t>(tree_[1] & 0xFFFF), c);
    ahead_barriers();
    return;
  }
  due_.clear();
  while (!heap_.empty() && (heap_.front() >> 16) <= c) {
    const std::uint64_t e = heap_.front();
    std::pop_heap(heap_.begin(), heap_.end(), std::greater<>());
    heap_.pop_back();
    const auto pe = static_cast<std::uint32_t>(e & 0xFFFF);
    if ((e >> 16) == c && pes_[pe].until == c) due_.push_back(pe);
  }
  std::sort(due_.begin(), due_.end());
  due_.erase(std::unique(due_.begin(), due_.end()), due_.end());
  for (std::uint32_t pe : due_) advance(pe, c);
  // Direct requests due now are either retries (in due_) or were just issued by a PE in
  // due_ (a phase ended): both are in due_, already in PE order.
  for (std::uint32_t pe : due_) {
    const PeSlot& p = pes_[pe];
    if (p.state == PeState::MemWait && p.direct && p.until == c) arbitrate(pe, c);
  }
  serve_fifo(c, fifo);
  if (!cfg_.grts && active_ == 0 && !src_.drained()) barrier(c);
  // Drop stale timers so next_activity() sees a live one.
  while (!heap_.empty() && pes_[heap_.front() & 0xFFFF].until != (heap_.front() >> 16)) {
    std::pop_heap(heap_.begin(), heap_.end(), std::greater<>());
    heap_.pop_back();
  }
}

std::uint64_t ArrayState::next_report(std::uint64_t c) const {
  if (ahead_) return kNever;  // pending reports are keys of the tree (next_activity)
  if (!indexed_) return RttcTarget::next_report(c);
  const auto n = static_cast<std::uint32_t>(pes_.size());
  const auto start = static_cast<std::uint32_t>((c + 1) % n);
  // First pending PE at or after `start`, else the first one from 0 (next rotation).
  auto find_from = [&](std::uint32_t from) -> std::uint32_t {
    for (std::uint32_t w = from / 64; w < report_bits_.size(); ++w) {
      std::uint64_t bits = report_bits_[w];
      if (w == from / 64) bits &= ~std::uint64_t{0} << (from % 64);
      if (bits != 0) return w * 64 + static_cast<std::uint32_t>(std::countr_zero(bits));
    }
    return n;
  };
  std::uint32_t pe = find_from(start);
  if (pe < n) return c + 1 + (pe - start);
  pe = find_from(0);
  if (pe < n) return c + 1 + (pe + n - start);
  return kNever;
}

bool ArrayState::has_report(std::uint32_t pe, RttcKind* kind) const {
  const PeSlot& p = pes_[pe];
  if (ahead_) {
    if (report_from_[pe] > now_) return false;
    *kind = p.state == PeState::Done ? RttcKind::Done : RttcKind::Write;
    return true;
  }
  if (p.captured) return false;
  if (cfg_.grts && p.state == PeState::Done) {
    *kind = RttcKind::Done;
    return true;
  }
  if (cfg_.gmac && p.state == PeState::MemWait && !p.direct) {
    *kind = RttcKind::Write;
    return true;
  }
  return false;
}

void ArrayState::captured(std::uint32_t pe, RttcKind kind, std::uint64_t cycle) {
  if (ahead_) {
    ahead_capture(pe, kind, cycle);
    return;
  }
  pes_[pe].captured = true;
  update_report(pe);
  ++counters_.rttc_captures;
  log(cycle, pe, EventKind::RttcCapture, 4);
}

void ArrayState::dropped_full(std::uint32_t pe, RttcKind, std::uint64_t cycle) {
  ++counters_.rttc_full_drops;
  log(cycle, pe, EventKind::RttcFull, 4);
  if (ahead_) wake(pe, Wake::Report, cycle + pes_.size());  // seen again one rotation later
}

// Direct requests due before the next report: arbitrated now, in (cycle, PE) order. Only an
// arbitration's own consequences (later than itself) can create earlier events, so the order
// is the reference's; the RTTC's inspections of those cycles would find nothing to report
// (a pending report is a key of the tree, and the root is not one), and the ports they use
// are not the FIFO's (reads; writes only without GMAC).
void ArrayState::settle(std::uint64_t) {
  if (!ahead_) return;
  while (tree_[1] != kNever && (tree_[1] & kReportBit) == 0) {
    const std::uint64_t x = tree_[1] >> 17;
    now_ = x;
    ahead_arbitrate(static_cast<std::uint32_t>(tree_[1] & 0xFFFF), x);
    ahead_barriers();
  }
}

bool ArrayState::finished() const {
  if (active_ != 0 || !src_.drained()) return false;
  // Running ahead, the last task's end is known before the RTTC gets there; the run still
  // ends at that cycle, with every inspection up to it.
  return !ahead_ || now_ >= counters_.last_done;
}

const std::vector<LogEvent>& ArrayState::log() const {
  if (!ahead_) return log_;
  if (sorted_log_.size() != log_.size()) {  // the log only grows
    std::vector<std::uint32_t> order(log_.size());
    for (std::uint32_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [this](std::uint32_t a, std::uint32_t b) {
      const LogEvent& x = log_[a];
      const LogEvent& y = log_[b];
      if (x.cycle != y.cycle) return x.cycle < y.cycle;
      if (rank_[a] != rank_[b]) return rank_[a] < rank_[b];
      return x.pe < y.pe;
    });
    sorted_log_.clear();
    for (std::uint32_t i : order) sorted_log_.push_back(log_[i]);
  }
  return sorted_log_;
}

std::uint64_t ArrayState::next_activity(std::uint64_t c, const RttcFifo& fifo) const {
  std::uint64_t next = kNever;
  if (ahead_) {
    if (tree_[1] != kNever) next = tree_[1] >> 17;
    if (active_ == 0 && src_.drained() && counters_.last_done > c)
      next = std::min(next, counters_.last_done);
    return next;
  }
  if (indexed_) {
    // Stale heap entries only make the answer early (a cycle with nothing due): harmless
    // for exactness, and rare.
    if (!heap_.empty()) next = heap_.front() >> 16;
  } else {
    for (const PeSlot& p : pes_)
      if (p.until > c && p.until < next) next = p.until;
  }
  if (!fifo.empty()) {
    const RttcEntry& e = fifo.front();
    std::uint64_t t = c + 1;
    if (e.kind == RttcKind::Write) {
      const PeSlot& p = pes_[e.pe];
      const TaskPhase& ph = (*p.job).phases[p.phase];
      t = std::max(t, write_ports_[ph.bank % write_ports_.size()].busy_until);
    }
    next = std::min(next, t);
  }
  return next;
}

// ---- The run-ahead event-driven level --------------------------------------------------
// Most of what a PE does concerns only itself: a task starts, a compute phase ends, a granted
// access completes. Those transitions are computed as soon as the PE's previous global event
// is known, running ahead of the RTTC, and only the events where PEs meet are visited:
//   - a direct request (read; write without GMAC) is arbitrated at its cycle, in PE order,
//     because the port's state depends on the other PEs' requests of that cycle;
//   - a pending report (a done task under GRTS, a write under GMAC) is visited at the first
//     cycle the pointer reaches the PE, because the FIFO's occupancy then decides between
//     capture and drop.
// A capture also settles the FIFO entry's service: entries are served one per cycle in order,
// a write only once its bank's write port is free, and under GMAC that port is used by GMAC
// grants alone, so the entry's service cycle is max(previous service + 1, capture + 1, port
// free) -- known at the capture. Its effect (the next task, or the write's grant and
// completion) is applied at once; the entry itself leaves the FIFO at that cycle (step_due),
// so the FIFO's occupancy at every inspection is the reference's. The barrier (GRTS off)
// starts the next round at the latest end of the round's tasks once all are known. Every
// event is logged with the cycle the reference gives it; the log is sorted at the end.

void ArrayState::wake(std::uint32_t pe, Wake w, std::uint64_t cycle) {
  if (cycle != kNever && cycle >= std::uint64_t{1} << 47) [[unlikely]]
    throw tlm::SimulationError("mpbr array: cycle " + std::to_string(cycle) +
                               " beyond the event-skipping level's 2^47-cycle range");
  std::size_t i = tree_leaves_ + pe;
  std::uint64_t v = cycle == kNever ? kNever
                                    : (cycle << 17 | (w == Wake::Report ? kReportBit : 0) | pe);
  tree_[i] = v;
  // Every level, no early exit: a fixed trip count the branch predictor gets right, and the
  // running minimum in a register (reading back the node just stored would chain the levels
  // through store-to-load forwarding; perf put a third of this level's samples here before).
  for (; i > 1; i >>= 1) {
    v = std::min(v, tree_[i ^ 1]);
    tree_[i >> 1] = v;
  }
}

std::uint64_t ArrayState::pointer_at(std::uint32_t pe, std::uint64_t from) const {
  const std::uint64_t n = pes_.size();
  const std::uint64_t at = mod_pes_(from);
  return from + (pe >= at ? pe - at : pe + n - at);
}

void ArrayState::ahead_start(std::uint32_t pe, std::uint64_t start) {
  PeSlot& p = pes_[pe];
  p.phase = 0;
  p.task_start = start;
  p.state = PeState::Compute;
  log(start, pe, EventKind::TaskStart, 0);
  ahead_run(pe, start);
}

// From cycle t, at which `pe` enters phase p.phase, up to its next global event.
void ArrayState::ahead_run(std::uint32_t pe, std::uint64_t t) {
  PeSlot& p = pes_[pe];
  const RayTask& task = (*p.job);
  while (p.phase < task.phases.size() && task.phases[p.phase].kind == TaskPhase::Kind::Compute) {
    const std::uint32_t n = std::max<std::uint32_t>(1, task.phases[p.phase].cycles);
    counters_.compute_cycles += n;
    t += n;
    ++p.phase;
  }
  if (p.phase == task.phases.size()) {
    log(t, pe, EventKind::TaskDone, 0);
    ++counters_.tasks_done;
    counters_.last_done = std::max(counters_.last_done, t);
    p.busy += t - p.task_start;
    counters_.account_busy[task.account] += t - p.task_start;
    p.last_end = t;
    --active_;
    p.state = PeState::Done;
    if (cfg_.grts) {
      report_from_[pe] = t;
      wake(pe, Wake::Report, pointer_at(pe, t));
    } else {
      round_max_done_ = std::max(round_max_done_, t);
      wake(pe, Wake::None, kNever);
    }
    return;
  }
  const TaskPhase& ph = task.phases[p.phase];
  ++counters_.mem_requests;
  p.issued = t;
  p.state = PeState::MemWait;
  log(t, pe, EventKind::MemIssue, 0);
  if (ph.kind == TaskPhase::Kind::Write && cfg_.gmac) {
    p.direct = false;
    report_from_[pe] = t;
    wake(pe, Wake::Report, pointer_at(pe, t));
  } else {
    p.direct = true;
    wake(pe, Wake::Arbitrate, t);
  }
}

void ArrayState::ahead_mem_done(std::uint32_t pe, std::uint64_t t) {
  PeSlot& p = pes_[pe];
  log(t, pe, EventKind::MemDone, 0);
  counters_.mem_access_cycles += t - p.issued;
  const RayTask& task = (*p.job);
  const TaskPhase& ph = task.phases[p.phase];
  if (ph.kind == TaskPhase::Kind::Write) counters_.write_access_cycles += t - p.issued;
  count_wait(task, ph, t - p.issued);
  ++p.phase;
  ahead_run(pe, t);
}

void ArrayState::ahead_arbitrate(std::uint32_t pe, std::uint64_t c) {
  PeSlot& p = pes_[pe];
  const TaskPhase& ph = (*p.job).phases[p.phase];
  Port& pt = port(ph);
  if (pt.busy_until > c) {
    if (ph.kind == TaskPhase::Kind::Write)
      ++counters_.write_conflicts;
    else
      ++counters_.read_conflicts;
    log(c, pe, EventKind::Conflict, 1);
    wake(pe, Wake::Arbitrate, c + cfg_.conflict_penalty);
    return;
  }
  const std::uint32_t lat =
      ph.kind == TaskPhase::Kind::Write ? cfg_.write_latency : cfg_.read_latency;
  pt.busy_until = c + lat;
  log(c, pe, EventKind::MemGrant, 1);
  p.state = PeState::MemAccess;
  ahead_mem_done(pe, c + lat);
}

void ArrayState::ahead_capture(std::uint32_t pe, RttcKind kind, std::uint64_t c) {
  PeSlot& p = pes_[pe];
  report_from_[pe] = kNever;
  ++counters_.rttc_captures;
  log(c, pe, EventKind::RttcCapture, 4);
  std::uint64_t s = std::max(last_serve_ + 1, c + 1);
  Port* pt = nullptr;
  if (kind == RttcKind::Write) {
    pt = &port((*p.job).phases[p.phase]);
    s = std::max(s, pt->busy_until);
  }
  last_serve_ = s;
  if (serves_.size() != fifo_->depth()) serves_.resize(fifo_->depth());
  std::size_t slot = serve_head_ + serve_count_++;
  if (slot >= serves_.size()) slot -= serves_.size();
  Serve& sv = serves_[slot];
  sv = {s, pe, false};
  if (kind == RttcKind::Write) {  // GMAC grant
    log(s, pe, EventKind::FifoPop, 2);
    log(s, pe, EventKind::MemGrant, 2);
    pt->busy_until = s + cfg_.write_latency;
    p.state = PeState::MemAccess;
    ahead_mem_done(pe, s + cfg_.write_latency);
  } else {  // GRTS refresh
    give_back(pe, s);
    if (draw(pe, s)) {
      log(s, pe, EventKind::FifoPop, 2);
      ++active_;
      ahead_start(pe, s + cfg_.refresh_latency);
    } else {
      sv.log_pop = true;
      p.state = PeState::Idle;
      p.waiting = true;
      wake(pe, Wake::None, kNever);
    }
    ahead_refill(s);
  }
  ahead_barriers();
}

void ArrayState::ahead_barriers() {
  while (!cfg_.grts && active_ == 0 && !src_.drained()) {
    const std::uint64_t b = round_max_done_;
    ++counters_.rounds;
    log(b, 0, EventKind::RoundStart, 3);
    const auto n = static_cast<std::uint32_t>(pes_.size());
    for (std::uint32_t pe = 0; pe < n; ++pe) give_back(pe, b);
    std::uint32_t assigned = 0;
    for (; assigned < n && draw(assigned, b); ++assigned) ++active_;
    if (assigned == 0)
      throw tlm::SimulationError("mpbr array: the task source is not drained but has no task ready at a round start");
    for (std::uint32_t pe = assigned; pe < n; ++pe) pes_[pe].state = PeState::Idle;
    for (std::uint32_t pe = 0; pe < assigned; ++pe) ahead_start(pe, b + cfg_.refresh_latency);
  }
}

void ArrayState::ahead_refill(std::uint64_t c) {
  for (std::uint32_t pe = 0; pe < pes_.size(); ++pe) {
    if (!pes_[pe].waiting) continue;
    if (!draw(pe, c)) return;
    ++active_;
    ahead_start(pe, c + cfg_.refresh_latency);
  }
}

std::uint32_t ArrayState::writes_in_flight(std::uint32_t bank) const {
  std::uint32_t n = 0;
  for (const PeSlot& p : pes_) {
    if (p.state != PeState::MemAccess) continue;
    const TaskPhase& ph = (*p.job).phases[p.phase];
    if (ph.kind == TaskPhase::Kind::Write && ph.bank % write_ports_.size() == bank) ++n;
  }
  return n;
}

}  // namespace rtlm::mpbr
