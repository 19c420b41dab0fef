#pragma once
// The TRE ray kernel: the SPE program that renders vertical cuts (Minor et al. 2005, "Ray
// Kernel": a command parser on the mailbox; load/store code that fetches work blocks and
// builds the DMA lists for the height/colour footprint and the accumulation buffer; the
// intersection search; the surface shader).
//
// Mailbox protocol (PPE -> SPE inbound mailbox, 32-bit words; every EA is below 4 GiB):
//   kCmdRender, header EA, base EA, count, stride   render `count` blocks at base + i * stride
//   kCmdExit                                        leave the program
// When a frame's blocks are all written back the SPE puts the frame number in its outbound
// mailbox.
//
// Per block, double-buffered (block n+1's data arrives while block n computes):
//   1. DMA the 64-byte WorkBlock descriptor;
//   2. build the footprint list (one element per texel row, 16-byte aligned, split at 16 KB)
//      and the accumulation list (one element per run of pixels in a column that the block's
//      region owns); getl both into the slot (tag = slot);
//   3. wait for the slot, march and shade (cut_render.hpp), accumulate into the gathered pixels;
//   4. putl the pixels back with the same list (tag = 2 + slot); the slot's next gather waits
//      for that scatter, so a later block's gather never reads stale pixels.
// Local store: code and stack are allocated once as the paper measured them (30 KB code, 5 KB
// stack), and one buffer area (212 KB) is partitioned per frame from the frame header's maxima
// (footprint bytes and rows, accumulation pixels and runs); a frame that does not fit raises
// the model's LocalStoreOverflow naming what did not fit.
#include <cstdint>
#include <vector>

#include "firmware/tre/cut_render.hpp"
#include "firmware/tre/frame_prep.hpp"
#include "firmware/tre/layout.hpp"
#include "firmware/tre/shader.hpp"
#include "models/cell/spe.hpp"
#include "scenes/terrain/terrain.hpp"
#include "tlm/coro.hpp"

namespace rtlm::tre {

inline constexpr std::uint32_t kCmdExit = 0;
inline constexpr std::uint32_t kCmdRender = 2;

// SIMD instruction counts per unit of ray-kernel work, by SPU pipeline class (docs/tre.md
// derives them from the operations in march.hpp and cut_render.hpp). The cycles they cost
// come from the cost table (cell.spu.cost.*), so the kernel's CPI follows its dual-issue rate.
struct KernelMix {
  // One lockstep march iteration of four lanes: plane at both segment ends (2 x 2 fma + 2
  // sub per lane group), sign tests and select, next crossing (3 compares, 2 selects, 1
  // reciprocal-multiply), corner heights when the cell changes (4 loads, unpack shuffles).
  double march_fp = 10, march_fx = 6, march_ls = 4, march_sh = 6;
  // Per four samples: the ray direction (9 fma), its slope and norm (reciprocal sqrt
  // estimate + Newton step), hit point and distance.
  double ray_fp = 18, ray_fx = 4, ray_ls = 2, ray_sh = 4;
  // Per sample (scalar, the scatter is not SIMD): pixel index, run lookup, 4-float add, store.
  double splat_fp = 2, splat_fx = 8, splat_ls = 3, splat_sh = 2;
  // Per footprint row / accumulation run in the DMA lists: address, size, alignment, store.
  double list_fx = 10, list_ls = 2;
  // Per work block: parse, descriptor checks, loop set-up; branch misses per block and group.
  double block_fx = 120, block_ls = 40;
  double miss_per_block = 4, miss_per_group = 0.5;
};

// One block's ray-kernel instructions by SPU pipeline class: the mix per unit of work times the
// work render_cut counted for the block (`after` - `before`), plus the shader's cost per sample.
// The SPE kernel charges each class at its cost-table price; the G5 baseline executes the sum.
struct BlockInstructions {
  double fp = 0, fx = 0, ls = 0, sh = 0;  // SpFloat, FixedSimple, LoadStore, Shuffle
  double misses = 0;                      // BranchMiss
  double total() const { return fp + fx + ls + sh + misses; }
};
BlockInstructions block_instructions(const KernelMix& k, const CutCounters& before, const CutCounters& after,
                                     const ShadeCost& terrain, const ShadeCost& sky);

struct RayKernelConfig {
  ShadeParams shade;
  scenes::TerrainInfo terrain;  // map info the shader needs
  KernelMix mix;
  std::uint32_t code_bytes = 30 * 1024;    // published.json tre.ray_kernel_local_store.code_kb
  std::uint32_t stack_bytes = 5 * 1024;    // .stack_kb
  std::uint32_t buffer_bytes = 212 * 1024;  // .buffers_kb
};

// What a ray SPE did (summed over frames).
struct RayKernelStats {
  CutCounters cuts;
  std::uint64_t instructions = 0;  // SIMD instructions charged
  std::uint64_t frames = 0;
  std::uint64_t footprint_bytes = 0, accum_bytes = 0;  // DMA bytes in (accum: each way)
  std::uint64_t list_elements = 0;
  std::uint32_t peak_buffer_bytes = 0;  // most of the buffer area a frame partitioned
};

class RayKernel {
 public:
  RayKernel(cell::Spe& spe, const RayKernelConfig& cfg, std::vector<SampleRecord>* records = nullptr);

  // The SPE program: allocates its local store, then serves the mailbox until kCmdExit.
  tlm::Co<void> run();

  const RayKernelStats& stats() const { return st_; }
  cell::Spe& spe() { return spe_; }

 private:
  struct Slot {
    std::uint32_t desc = 0, foot = 0, rows = 0, accum = 0, alist = 0, runs = 0;
    WorkBlock block{};
    std::uint32_t nrows = 0, nruns = 0, nalist = 0;
    std::int32_t row_y0 = 0;
    bool scatter_pending = false;
  };
  tlm::Co<void> render_frame(std::uint32_t header_ea, std::uint32_t base, std::uint32_t count, std::uint32_t stride);
  void partition(const FrameHeader& fh);
  tlm::Co<void> fetch(const FrameHeader& fh, std::uint64_t ea, Slot& s, std::uint32_t tag);
  tlm::Co<void> compute(const FrameHeader& fh, Slot& s);
  tlm::Co<void> charge(double fp, double fx, double ls, double sh, double misses);

  cell::Spe& spe_;
  RayKernelConfig cfg_;
  std::vector<SampleRecord>* records_;
  std::uint32_t header_lsa_ = 0, buffers_lsa_ = 0, flist_lsa_ = 0;
  std::uint32_t flist_cap_ = 0;
  Slot slots_[2];
  RayKernelStats st_;
  ShadeCost shade_terrain_, shade_sky_;
};

}  // namespace rtlm::tre
