#pragma once
// The TRE's compression SPE program (Minor et al. 2005, "Image Compression Kernel"): one SPE
// reads the finished accumulation buffer in 16x16 tiles by DMA list, encodes each tile with the
// codec (codec.hpp: normalise, colour conversion, DCT, quantisation, run-length encoding) into
// a holding buffer in its local store that is written to main memory when full, and puts a
// tile of zeros back into the accumulation buffer (the clear).
//
// Protocol (the PPE side writes the SPE's inbound mailbox):
//   word 1 (kCompressFrame), then a second word: the effective address (< 4 GiB, 128-byte
//          aligned) of a CompressJob in main memory. The SPE compresses the frame and writes
//          the stream's byte count to its outbound mailbox.
//   word 0 (kExit): the program ends.
// Any other command word is a CompressError.
//
// Per frame: the descriptor is DMA'd in (tag 6); tile n+1's columns arrive (getl, tags 0/1)
// while tile n is encoded; each tile's clear is a putl of a zero buffer through the same list
// (tags 2/3); the holding buffers alternate (puts on tags 4/5). Tiles go in column-major order
// (the stream's order). Compute is charged from the codec's operation counts, one
// spe.compute() per SPU operation class per tile.
#include <cstdint>
#include <string>
#include <vector>

#include "firmware/tre/codec.hpp"
#include "models/cell/spe.hpp"
#include "tlm/config.hpp"
#include "tlm/stats.hpp"

namespace rtlm::tre {

inline constexpr std::uint32_t kCompressExit = 0;
inline constexpr std::uint32_t kCompressFrame = 1;

// The job descriptor in main memory (128-byte aligned; 48 bytes).
struct CompressJob {
  std::uint64_t accum_ea = 0;   // accumulation buffer, column-major AccumPixel, 16-byte aligned
  std::uint64_t stream_ea = 0;  // where the stream goes, 16-byte aligned
  std::uint32_t width = 0, height = 0;  // pixels, 1..65535
  std::uint32_t stream_capacity = 0;    // bytes at stream_ea, a multiple of 16
  std::uint32_t quality = 75;           // 1..100
  std::uint32_t frame = 0;              // frame number, written into the stream header
  std::uint32_t pad[3] = {0, 0, 0};
};
static_assert(sizeof(CompressJob) == 48 && sizeof(CompressJob) % 16 == 0);

// A job the kernel cannot do: a bad descriptor, an unknown command, a stream that does not fit
// its capacity. The message names the SPE, the frame and what is wrong.
class CompressError : public tlm::SimulationError {
 public:
  using tlm::SimulationError::SimulationError;
};

// What one frame cost.
struct CompressFrameStats {
  std::uint32_t frame = 0;
  std::uint32_t tiles = 0;
  std::uint64_t bytes_in = 0;        // accumulation-buffer bytes read (and cleared)
  std::uint64_t bytes_out = 0;       // stream bytes (the mailbox value)
  std::uint64_t dma_put_bytes = 0;   // stream bytes put, with the last put's padding to 16
  std::uint64_t compute_cycles = 0;  // SPU cycles charged during the frame
  tlm::Time start, end;              // mailbox command read .. byte count written
  TileOps ops;                       // operation counts by stage, all tiles
};

class CompressKernel {
 public:
  struct Params {
    // Holding buffer, two of them: one full 16 KB DMA each (the MFC's largest transfer,
    // published.json cell.mfc.max_transfer_bytes). A multiple of 128 bytes; larger ones are
    // written in 16 KB puts.
    std::uint32_t hold_bytes = 16384;
    // Code and stack: not published for this kernel. Assumed 16 KB of code and 4 KB of stack,
    // a little below the ray kernel's 30 KB / 5 KB (Minor et al. 2005): one small loop nest.
    std::uint32_t code_bytes = 16 * 1024;
    std::uint32_t stack_bytes = 4 * 1024;
    Chroma chroma = Chroma::Sub420;
  };
  // Declares the parameters under `prefix` (tre.compress.hold_bytes, .code_bytes,
  // .stack_bytes, .chroma) and returns them.
  static Params declare(tlm::ParamRegistry& reg, const std::string& prefix = "tre.compress");

  // `stats`, when given, is the root the kernel registers "<spe>.compress.*" counters under.
  CompressKernel(cell::Spe& spe, const Params& p, tlm::StatGroup* stats = nullptr);
  explicit CompressKernel(cell::Spe& spe) : CompressKernel(spe, Params{}) {}

  // Starts the program on the SPE (process "<spe>.compress"); the local store is laid out
  // when it starts (LocalStoreOverflow if it does not fit).
  tlm::Process& start();
  // The program itself, for firmware that wants to await it.
  tlm::Co<void> run();

  const Params& params() const { return prm_; }
  cell::Spe& spe() { return spe_; }
  // One entry per frame compressed, in order.
  const std::vector<CompressFrameStats>& frames() const { return frames_; }

  // LS addresses of the layout (valid once the program started).
  struct Layout {
    std::uint32_t code = 0, job = 0, tile[2] = {0, 0}, list[2] = {0, 0}, zero = 0, record = 0,
                  hold[2] = {0, 0}, stack = 0;
  };
  const Layout& layout() const { return ls_; }

  static constexpr std::uint32_t kTagGet0 = 0, kTagClear0 = 2, kTagHold0 = 4, kTagJob = 6;

 private:
  void layout_store();
  tlm::Co<void> frame(std::uint32_t job_ea);
  // Builds the DMA list for tile (tx, ty) in list buffer b and issues its getl.
  tlm::Co<void> fetch(const CompressJob& job, int t, int b);
  // Appends bytes to the holding buffers, putting a buffer to the stream when full.
  tlm::Co<void> append(const CompressJob& job, const std::uint8_t* bytes, std::uint32_t n);
  tlm::Co<void> flush(const CompressJob& job, std::uint32_t bytes);
  tlm::Co<void> charge(const OpCounts& ops);
  [[noreturn]] void fail(const std::string& what) const;

  cell::Spe& spe_;
  Params prm_;
  Layout ls_;
  bool laid_out_ = false;
  std::vector<CompressFrameStats> frames_;

  // Per-frame state.
  std::uint32_t frame_no_ = 0;
  bool in_frame_ = false;        // the descriptor of frame_no_ has been read
  int hold_cur_ = 0;             // holding buffer being filled
  std::uint32_t hold_fill_ = 0;  // bytes in it
  std::uint64_t flushed_ = 0;    // stream bytes put so far
  std::uint64_t stream_bytes_ = 0;
  std::uint64_t put_bytes_ = 0;
  int tiles_y_ = 0;

  tlm::Counter* st_frames_ = nullptr;
  tlm::Counter* st_tiles_ = nullptr;
  tlm::Counter* st_in_ = nullptr;
  tlm::Counter* st_out_ = nullptr;
  tlm::Counter* st_cycles_ = nullptr;
};

}  // namespace rtlm::tre
