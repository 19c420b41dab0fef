#pragma once
// The Mobile-PBR PE array (8 x 6 by default; JSSC 2025 Fig. 11) running an abstract ray-task
// workload under a scheduler configuration (GRTS / GMAC / baselines, scheduler.hpp), clocked
// by the RTTC (rttc.hpp) at either level. The PE datapath is abstracted to the workload's
// compute phases; models/mpbr/pcu.* is the detailed PE.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "models/common/context.hpp"
#include "models/mpbr/rttc.hpp"
#include "models/mpbr/scheduler.hpp"
#include "models/mpbr/task_source.hpp"
#include "models/mpbr/workload.hpp"

namespace rtlm::mpbr {

struct ArrayConfig {
  std::uint32_t rows = 8;  // JSSC 2025 Fig. 11: 8 x 6 PEs
  std::uint32_t cols = 6;
  std::string rttc = "at";               // RTTC level: "cycle" | "at" (event-skipping)
  std::uint32_t fifo_depth = 0;          // 0 = one entry per PE (48 on the chip)
  std::uint32_t banks = 8;               // SRAM banks the requests map onto
  std::uint64_t clock_hz = 148'000'000;  // RT-mode clock, JSSC 2025 Table III
  SchedulerConfig sched;
  bool record_log = false;  // keep the (cycle, PE, kind) event log
  std::uint32_t pes() const { return rows * cols; }
};
// Declares mpbr.array.*, mpbr.rttc.* and mpbr.sched.* and returns the values to use.
ArrayConfig declare_array_params(tlm::ParamRegistry& reg);

struct ArrayResult {
  std::string rttc_level;
  std::uint64_t total_cycles = 0;       // cycle at which the last task completed
  std::uint64_t compute_cycles = 0;     // sum of compute phases (the same in every config)
  std::uint64_t mem_access_cycles = 0;  // sum over requests of issue -> completion
  std::uint64_t write_access_cycles = 0;
  std::uint64_t mem_requests = 0;
  std::uint64_t read_conflicts = 0;
  std::uint64_t write_conflicts = 0;
  std::uint64_t rounds = 0;  // baseline rounds (1 with GRTS)
  std::uint64_t rttc_captures = 0;
  std::uint64_t rttc_full_drops = 0;
  std::uint64_t fifo_max = 0;
  std::uint64_t visited_cycles = 0;  // cycles the RTTC evaluated
  std::uint64_t tasks = 0;
  std::vector<std::uint64_t> pe_busy;  // cycles running tasks, per PE
  std::vector<std::uint64_t> pe_idle;  // total_cycles - busy
  std::vector<std::uint64_t> pe_last_end;  // cycle each PE's last task completed (0: none)
  // By accounting class (RayTask::account; SchedCounters): busy cycles, and the cycles reads
  // and writes waited beyond their port latency. Summed over classes, busy is sum(pe_busy).
  std::array<std::uint64_t, kAccounts> account_busy{}, account_read_wait{}, account_write_wait{};
  std::vector<LogEvent> log;           // when ArrayConfig::record_log
  double host_seconds = 0;
  std::uint64_t clock_hz = 148'000'000;
  double seconds() const;      // simulated time at clock_hz
  double utilisation() const;  // mean busy / total
};

// Builds the array in `ctx` (its VCD / Perfetto writers, if any, get the traces) and runs
// workloads on it. Statistics under mpbr.array.* in ctx.stats sum over every run.
class ArraySim {
 public:
  // One workload: spawns the RTTC clock process here; ctx.sim.run() then runs it, and
  // result() reads the outcome.
  ArraySim(ModelContext& ctx, const ArrayConfig& cfg, const Workload& wl);
  // The same with tasks from a source (a program: firmware/mpbr/rt_program.hpp).
  ArraySim(ModelContext& ctx, const ArrayConfig& cfg, TaskSource& src);
  // Several workloads one after another (a platform's frames): co_await run(wl) for each.
  ArraySim(ModelContext& ctx, const ArrayConfig& cfg);
  ArraySim(const ArraySim&) = delete;
  ArraySim& operator=(const ArraySim&) = delete;
  // Runs `wl` (which must outlive the run) from the current simulated time until its last
  // task completes: cycle 0 is now. std::logic_error if a run is already in progress.
  tlm::Co<void> run(const Workload& wl);
  // Runs GRTS's queue from `src` (which must outlive the run) until it is drained and every
  // task completed.
  tlm::Co<void> run(TaskSource& src);
  // The last (or current) run; std::logic_error before the first.
  ArrayResult result() const;
  ArrayState& state();
  Rttc& rttc();
  std::uint64_t runs() const { return runs_; }
  const ArrayConfig& config() const { return cfg_; }
  const tlm::Clock& clock() const { return clock_; }

 private:
  void prepare(TaskSource& src);
  void finish_empty();
  tlm::Co<void> execute();

  ModelContext& ctx_;
  ArrayConfig cfg_;
  std::unique_ptr<WorkloadSource> own_src_;  // the Workload overloads'
  tlm::Clock clock_;
  std::unique_ptr<ArrayState> state_;
  std::unique_ptr<Rttc> rttc_;
  tlm::Time origin_ = tlm::Time::zero();
  bool running_ = false;
  std::uint64_t runs_ = 0;
  SchedCounters done_;                    // summed over finished runs
  const SchedCounters* live_ = nullptr;  // the run in progress
  Rttc::TraceHandles h_rttc_;
  std::vector<tlm::trace::VcdHandle> h_pe_;
  tlm::trace::VcdHandle h_conflicts_;
  std::uint64_t conflicts_before_ = 0;  // earlier runs' conflicts (the VCD count runs on)
  std::vector<int> tracks_;
};

// Convenience: a fresh simulation, no traces; host_seconds measured around the run.
ArrayResult simulate_array(const ArrayConfig& cfg, const Workload& wl);
ArrayResult simulate_array(const ArrayConfig& cfg, TaskSource& src);

}  // namespace rtlm::mpbr
