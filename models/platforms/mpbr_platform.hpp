#pragma once
// The `mpbr` platform: the Mobile-PBR ray-tracing array (models/mpbr/array_sim.hpp) -- an
// 8 x 6 PE array clocked by the RTTC, with GRTS / GMAC or the barrier / conflicting baseline
// -- running a synthetic ray-task workload per frame, with the power model's energy per frame
// and the scan I/O time reported apart. The PE ray-tracing firmware replaces the synthetic
// tasks when its issue lands (docs/mpbr.md).
#include "models/platforms/platform.hpp"

namespace rtlm {

PlatformInfo mpbr_platform_info();

}  // namespace rtlm
