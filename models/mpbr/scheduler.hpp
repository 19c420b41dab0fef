#pragma once
// The Mobile-PBR schedulers (JSSC 2025, Sec. III-B, Fig. 12) and the baseline they are
// compared with, over an abstract array of PEs running ray tasks (workload.hpp):
//   GRTS     global RT scheduler: refreshes a PE with its next ray task as soon as the RTTC
//            reports it done. Off: the barrier baseline -- every PE waits for the slowest,
//            then the next round starts on all PEs at once.
//   GMAC     global memory-access controller: memory writes wait for the RTTC to capture
//            them and are granted one at a time in RTTC (FIFO) order, only when the target
//            bank's write port is free, so no two writes ever collide. Off: the conflicting
//            baseline -- a write goes straight to its bank; when the port is already taken
//            (by an earlier access or a lower-numbered PE in the same cycle) it is a
//            conflict and the PE stalls conflict_penalty cycles before retrying.
// Reads always go straight to their bank's read port with the same conflict rule (the paper
// puts only writes under GMAC). The two mechanisms switch independently
// (mpbr.sched.grts, mpbr.sched.gmac), and share the RTTC's single FIFO.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "models/mpbr/rttc.hpp"
#include "models/mpbr/task_source.hpp"
#include "models/mpbr/workload.hpp"
#include "tlm/config.hpp"

namespace rtlm::mpbr {

struct SchedulerConfig {
  bool grts = true;
  bool gmac = true;
  std::uint32_t refresh_latency = 1;   // cycles from GRTS refresh (or round start) to task start
  std::uint32_t read_latency = 1;      // cycles a read holds its bank's read port
  std::uint32_t write_latency = 1;     // cycles a write holds its bank's write port
  std::uint32_t conflict_penalty = 8;  // baseline stall after a conflict before the retry
};
// Declares mpbr.sched.* in `reg` and returns the values to use.
SchedulerConfig declare_scheduler_params(tlm::ParamRegistry& reg);

// One PE's scheduling state.
enum class PeState : std::uint8_t { Idle, Compute, MemWait, MemAccess, Done };
const char* to_string(PeState s);
// The value of a PE's state signal in the VCD (3 bits): 0 idle, 1 BBOX evaluation, 2 triangle
// evaluation, 3 shading, 4 memory wait (port or GMAC), 5 memory access, 6 done (waiting for
// GRTS or the barrier), 7 compute not split into stages.
unsigned trace_code(PeState s, Stage stage);

// Things that happen, for the event log (the equality check between RTTC levels).
enum class EventKind : std::uint8_t {
  TaskStart,
  TaskDone,
  MemIssue,
  MemGrant,
  MemDone,
  Conflict,
  RttcCapture,
  RttcFull,
  FifoPop,
  RoundStart,
};
const char* to_string(EventKind k);

struct LogEvent {
  std::uint64_t cycle;
  std::uint32_t pe;
  EventKind kind;
  bool operator==(const LogEvent&) const = default;
};

struct PeSlot {
  PeState state = PeState::Idle;
  std::int64_t task = -1;                    // its task's number in take order, -1 when none
  const RayTask* job = nullptr;              // that task (owned by the task source)
  bool held = false;     // its task was taken and is not yet released to the source
  bool waiting = false;  // idle because GRTS had no task ready: gets the next one that is
  std::uint32_t phase = 0;                   // index into the task's phases
  Stage stage = Stage::None;                 // Compute: the current phase's stage
  std::uint64_t until = RttcTarget::kNever;  // next cycle this PE changes by itself
  std::uint64_t issued = 0;                  // MemWait/MemAccess: cycle the request was issued
  std::uint64_t task_start = 0;
  bool direct = false;     // MemWait: goes straight to the bank (not through GMAC)
  bool captured = false;   // its report is in the RTTC FIFO
  std::uint64_t busy = 0;  // cycles spent running tasks
  std::uint64_t last_end = 0;  // cycle its last task completed (0: none yet)
};

// Counters of one run.
struct SchedCounters {
  std::uint64_t tasks_done = 0;
  std::uint64_t last_done = 0;  // cycle the last task completed
  std::uint64_t compute_cycles = 0;
  std::uint64_t mem_requests = 0;
  std::uint64_t mem_access_cycles = 0;  // sum over requests of issue -> completion
  std::uint64_t write_access_cycles = 0;
  std::uint64_t read_conflicts = 0;
  std::uint64_t write_conflicts = 0;
  std::uint64_t rounds = 0;
  std::uint64_t rttc_captures = 0;
  std::uint64_t rttc_full_drops = 0;
  // By accounting class (RayTask::account): cycles from task start to done, and the cycles
  // requests waited beyond their port's latency (issue to grant: a taken port, a conflict's
  // penalty, GMAC's turn), reads and writes apart. A task's busy cycles are its compute
  // cycles + its requests' latencies + these waits.
  std::array<std::uint64_t, kAccounts> account_busy{}, account_read_wait{}, account_write_wait{};
};

// The array's scheduling state and the rules above. The RTTC clocks it (RttcTarget).
class ArrayState : public RttcTarget {
 public:
  // Tasks from `src` (which must outlive the state): GRTS's queue (task_source.hpp).
  ArrayState(std::uint32_t pes, const SchedulerConfig& cfg, TaskSource& src, std::uint32_t banks,
             bool record_log);
  // A fixed workload, handed out in order.
  ArrayState(std::uint32_t pes, const SchedulerConfig& cfg, const Workload& wl, std::uint32_t banks,
             bool record_log);

  // RttcTarget
  std::uint32_t pe_count() const override { return static_cast<std::uint32_t>(pes_.size()); }
  void step(std::uint64_t cycle, RttcFifo& fifo) override;
  void begin_event_driven() override;
  void step_due(std::uint64_t cycle, RttcFifo& fifo) override;
  std::uint64_t next_report(std::uint64_t cycle) const override;
  bool has_report(std::uint32_t pe, RttcKind* kind) const override;
  void captured(std::uint32_t pe, RttcKind kind, std::uint64_t cycle) override;
  void dropped_full(std::uint32_t pe, RttcKind kind, std::uint64_t cycle) override;
  std::uint64_t next_activity(std::uint64_t cycle, const RttcFifo& fifo) const override;
  bool finished() const override;
  void settle(std::uint64_t cycle) override;

  const std::vector<PeSlot>& pes() const { return pes_; }
  const SchedCounters& counters() const { return counters_; }
  // In cycle order; within a cycle in the reference's order of evaluation (see the order of
  // one cycle in docs/mpbr-scheduling.md), whichever level ran.
  const std::vector<LogEvent>& log() const;
  // Whether the event-skipping level runs ahead (see begin_event_driven in scheduler.cpp):
  // true unless an observer (trace) is attached.
  bool runs_ahead() const { return ahead_; }
  const SchedulerConfig& config() const { return cfg_; }
  // Writes in progress on a bank's write port at the current cycle (0 or 1 with GMAC).
  std::uint32_t writes_in_flight(std::uint32_t bank) const;

  // Observers (tracing): a PE changed state at a cycle; a task ran [start, end) on a PE.
  std::function<void(std::uint32_t pe, PeState s, Stage stage, std::uint64_t cycle)> on_state;
  std::function<void(std::uint32_t pe, std::int64_t task, std::uint64_t start, std::uint64_t end)>
      on_task;
  std::function<void(std::uint64_t cycle, std::uint64_t conflicts)> on_conflict;

 private:
  ArrayState(std::uint32_t pes, const SchedulerConfig& cfg, std::unique_ptr<WorkloadSource> own,
             std::uint32_t banks, bool record_log);
  struct Port {
    std::uint64_t busy_until = 0;  // free at cycles >= busy_until
  };
  // `rank`: the step of a cycle the event belongs to in the reference (0 PE timers, 1 direct
  // arbitration, 2 FIFO service, 3 barrier, 4 RTTC inspection); the run-ahead level logs
  // out of order and sorts by (cycle, rank, PE) at the end, which is the reference's order.
  void log(std::uint64_t c, std::uint32_t pe, EventKind k, std::uint8_t rank) {
    if (record_) [[unlikely]]
      append_log(c, pe, k, rank);
  }
  void append_log(std::uint64_t c, std::uint32_t pe, EventKind k, std::uint8_t rank);
  // The run-ahead event-driven level (scheduler.cpp).
  enum class Wake : std::uint8_t { None, Arbitrate, Report };
  struct Serve {
    std::uint64_t cycle;  // when the FIFO entry is served
    std::uint32_t pe;
    bool log_pop;  // a refresh with no task left: its pop is logged only if the run gets there
  };
  void wake(std::uint32_t pe, Wake w, std::uint64_t cycle);
  std::uint64_t pointer_at(std::uint32_t pe, std::uint64_t from) const;
  void ahead_start(std::uint32_t pe, std::uint64_t start);
  void ahead_run(std::uint32_t pe, std::uint64_t t);
  void ahead_mem_done(std::uint32_t pe, std::uint64_t t);
  void ahead_arbitrate(std::uint32_t pe, std::uint64_t c);
  void ahead_capture(std::uint32_t pe, RttcKind kind, std::uint64_t c);
  void ahead_barriers();
  void set_state(std::uint32_t pe, PeState s, std::uint64_t c, Stage stage = Stage::None);
  // Every change of a PE's own timer goes through here (indexed when event-driven).
  void set_until(std::uint32_t pe, std::uint64_t t);
  // Keeps the pending-report bitset in step with has_report().
  void update_report(std::uint32_t pe);
  void advance(std::uint32_t pe, std::uint64_t c);
  // A request of task t done after access_cycles (issue to completion): its wait by class.
  void count_wait(const RayTask& t, const TaskPhase& ph, std::uint64_t access_cycles);
  void barrier(std::uint64_t c);
  // GRTS draws the next ready task for `pe` at cycle c: false when none is ready.
  bool draw(std::uint32_t pe, std::uint64_t c);
  // The PE's last task, if not yet, is released to the source at cycle c.
  void give_back(std::uint32_t pe, std::uint64_t c);
  // Waiting PEs, in PE order, take the tasks that became ready at c (reference / run-ahead).
  void refill(std::uint64_t c);
  void ahead_refill(std::uint64_t c);
  void assign_next(std::uint32_t pe, std::uint64_t start);
  void enter_phase(std::uint32_t pe, std::uint64_t c);
  void arbitrate(std::uint32_t pe, std::uint64_t c);
  void serve_fifo(std::uint64_t c, RttcFifo& fifo);
  Port& port(const TaskPhase& ph);

  std::vector<PeSlot> pes_;
  // Event-driven index: a binary min-heap of (until << 16 | pe), stale entries dropped
  // lazily; the PEs with a pending report as a bitset.
  bool indexed_ = false;
  std::vector<std::uint64_t> heap_;
  std::vector<std::uint64_t> report_bits_;
  std::vector<std::uint32_t> due_;
  // Run-ahead state: per PE its next cycle of global interest in a tournament tree of
  // (cycle << 17 | report << 16 | pe) keys (the minimum at the root: a cycle's direct
  // requests in PE order, then its report), why, and since when its report is pending; the
  // FIFO's entries with the cycle each will be served.
  static constexpr std::uint64_t kReportBit = std::uint64_t{1} << 16;
  bool ahead_ = false;
  std::size_t tree_leaves_ = 1;
  std::vector<std::uint64_t> tree_;
  std::vector<std::uint64_t> report_from_;
  std::vector<Serve> serves_;  // ring parallel to the RTTC FIFO
  std::size_t serve_head_ = 0, serve_count_ = 0;
  std::uint64_t last_serve_ = 0;
  std::uint64_t round_max_done_ = 0;
  RttcFifo* fifo_ = nullptr;
  mutable std::vector<LogEvent> sorted_log_;
  std::uint64_t now_ = 0;     // the cycle being stepped
  std::uint32_t active_ = 0;  // PEs with a task assigned and not yet done
  SchedulerConfig cfg_;
  std::unique_ptr<WorkloadSource> own_src_;  // the fixed-workload constructor's
  TaskSource& src_;
  std::uint64_t taken_ = 0;
  std::vector<Port> read_ports_, write_ports_;
  FastMod mod_pes_, mod_banks_;
  bool round_pending_ = false;
  SchedCounters counters_;
  bool record_;
  std::vector<LogEvent> log_;
  std::vector<std::uint8_t> rank_;
};

}  // namespace rtlm::mpbr
