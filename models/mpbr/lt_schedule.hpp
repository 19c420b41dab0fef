#pragma once
// The Mobile-PBR array's cheaper timing levels (docs/mpbr.md, "Fidelity levels"): the same
// ray-task workload scheduled without the RTTC's cycle-by-cycle inspection.
//   lt          list scheduling: GRTS hands the next task to the PE that frees first (refresh
//               latency included), the baseline runs barrier rounds of one task per PE; every
//               memory request costs its port latency, never a conflict or a wait for the RTTC
//               pointer. Exact when no two requests meet and the RTTC finds every finished PE
//               at once; otherwise optimistic (measured against `at` in docs/mpbr.md).
//   functional  the ideal balance: the sum of the task lengths over the PEs (or the longest task
//               if larger): the frame time a perfect scheduler with free memory would reach.
#include "models/mpbr/array_sim.hpp"

namespace rtlm::mpbr {

ArrayResult lt_schedule(const ArrayConfig& cfg, const Workload& wl);
ArrayResult functional_schedule(const ArrayConfig& cfg, const Workload& wl);
// The same over GRTS's queue from a source (task_source.hpp): lt dispatches as GRTS would
// (the earliest-free PE releases its task and takes the next ready one; the barrier releases
// a round's tasks at the next round's start); functional draws the tasks in lt's GRTS order
// and reports their ideal balance.
ArrayResult lt_schedule(const ArrayConfig& cfg, TaskSource& src);
ArrayResult functional_schedule(const ArrayConfig& cfg, TaskSource& src);

}  // namespace rtlm::mpbr
