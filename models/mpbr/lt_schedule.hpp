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

}  // namespace rtlm::mpbr
