#pragma once
// Where a Mobile-PBR frame's PE-cycles go (the cycle budget, docs/mpbr-budget.md): the array's
// PEs x frame cycles split by task kind and by stage. Two sources meet here:
//   - the PE kernel's ledger (RtFrameStats::ledger): per task kind, the compute cycles it
//     charged by item and the memory requests it issued by type -- the same on every schedule;
//   - the array's schedule (ArrayResult): per task kind (RayTask::account) the busy cycles and
//     the cycles requests waited beyond their port's latency, and per PE its busy time and the
//     end of its last task.
// The identity, exact at every level:
//   busy(kind)  = compute(kind) + requests(kind) x port latency + waits(kind)   (checked against
//                 the array's own count of the kind's busy cycles)
//   PEs x frame = sum over kinds of busy + idle between tasks + idle after the last task
// where idle between tasks = sum over PEs of (last task's end - busy) and idle after the last
// task = sum over PEs of (frame - last task's end). So the split by stage and the split by kind
// each sum to PEs x frame cycles, with no category negative.
#include <array>
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "firmware/mpbr/rt_kernel.hpp"
#include "models/mpbr/array_sim.hpp"
#include "models/mpbr/scheduler.hpp"

namespace rtlm::mpbr {

// The busy stages of the budget (idle is apart: it belongs to no task).
enum class BudgetStage : std::uint8_t {
  RaySetup,     // CostItem::RaySetup
  Bbie,         // CostItem::Bbie
  Traversal,    // CostItem::Traversal
  Tie,          // CostItem::Tie
  ObjmemLoad,   // CostItem::SegmentLoad + the object-store requests' latency
  PamemRead,    // CostItem::PamemAddress + the map reads' latency
  Shading,      // CostItem::Shading
  March,        // CostItem::March
  ResultWrite,  // the result writes' latency
  ReadStall,    // reads waiting beyond their latency (a taken port, a conflict's penalty)
  WriteStall,   // writes waiting beyond their latency (GMAC's turn, a taken port, a conflict)
};
inline constexpr std::size_t kBudgetStages = 11;
const char* to_string(BudgetStage s);  // ray_setup, bbie, ..., write_stall

struct PeCycles {
  std::uint64_t pes = 0;
  std::uint64_t frame_cycles = 0;  // the RT frame (ir-rt: without the IR stage)
  // Busy PE-cycles by [TaskKind][BudgetStage].
  std::array<std::array<std::uint64_t, kBudgetStages>, kTaskKinds> kind_stage{};
  std::uint64_t idle_between_tasks = 0;    // a PE between two of its tasks (refresh, RTTC, barrier)
  std::uint64_t idle_after_last_task = 0;  // a PE past its last task, before the frame ends

  std::uint64_t total() const { return pes * frame_cycles; }
  std::uint64_t stage(BudgetStage s) const;  // over kinds
  std::uint64_t kind(TaskKind k) const;      // over stages
  std::uint64_t busy() const;
  std::uint64_t idle() const { return idle_between_tasks + idle_after_last_task; }
  PeCycles& operator+=(const PeCycles& o);  // frames one after another (same PE count)
};

// The split of one frame. std::logic_error when the two sources do not reconcile: a kind's busy
// cycles in the array differ from its ledger plus waits, busy time on a class the kernel does
// not use, or the PEs' busy time differs from the kinds'.
PeCycles pe_cycles(const RtFrameStats& kernel, const ArrayResult& array,
                   const SchedulerConfig& sched);

// {pes, frame_cycles, total, busy, idle, by_stage, by_kind, by_kind_stage}, each value divided by
// `frames` (a sum over frames: per-frame means; integers when frames is 1).
nlohmann::json to_json(const PeCycles& p, std::uint64_t frames = 1);

}  // namespace rtlm::mpbr
