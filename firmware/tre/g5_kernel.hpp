#pragma once
// The TRE on the G5 baseline (the paper's rate 1): the same frame preparation, ray kernel and
// shader (cut_render.hpp), single-threaded, texels and the accumulation buffer read and written
// in main memory through the G5's caches (models/g5), no image encode. Instruction counts use
// the SPE kernel's mix (the G5 version is also 4-wide VMX), so the rates differ by clock, cpi,
// memory stalls and the number of cores, which is what the paper's table compares.
#include <cstdint>
#include <vector>

#include "firmware/tre/frame_prep.hpp"
#include "firmware/tre/layout.hpp"
#include "firmware/tre/ray_kernel.hpp"
#include "firmware/tre/shader.hpp"
#include "models/g5/g5.hpp"

namespace rtlm::tre {

struct G5Frame {
  double seconds = 0;
  double instructions = 0;
  double stall_cycles = 0;
  std::uint64_t l1_misses = 0, l2_misses = 0, accesses = 0;
  CutCounters cuts;
  std::vector<AccumPixel> accum;  // the frame it rendered (column-major, as on the Cell)
};

// Renders one frame of `view` on `core` (its caches start cold for each frame).
G5Frame run_g5_frame(const View& view, const RenderSettings& rs, const MapView& map, const ShadeParams& shade,
                     const KernelMix& mix, const PrepCosts& prep, g5::G5Core& core);

}  // namespace rtlm::tre
