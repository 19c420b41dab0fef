#pragma once
// The TRE server on a modelled Cell system (Minor et al. 2005, "TRE Server"): three PPE threads
// and the SPE programs, in a three-frame-deep pipeline.
//   PPE thread 1 (hardware thread 0)  frame preparation: plans frame f (frame_prep.hpp), writes
//                                     its header and work blocks to memory, collects frame f-1
//                                     from the ray SPEs and hands it to the compression SPE,
//                                     then dispatches frame f to the ray SPEs by mailbox.
//   PPE thread 2 (hardware thread 1)  image delivery: waits for each compressed frame, sends it
//                                     to the client over gigabit Ethernet.
//   PPE thread 3 (hardware thread 1)  client communication: receives the client's camera for
//                                     each frame (flow-controlled: up to three frames ahead).
//   Ray SPEs                          ray_kernel.hpp, one per SPE but the compression SPE.
//   Compression SPE (chip 0, last)    compress_kernel.hpp.
// So preparation of frame f+1, rendering of f and compression of f-1 overlap. Two
// accumulation buffers alternate (frame f renders into f % 2 while f-1 is compressed, and the
// compression's zero tiles clear it). Threads 2 and 3 share hardware thread 1, as the paper
// says they do in the uniprocessor.
//
// Main-memory layout (Layout): the map (rows padded to 16 bytes), two accumulation buffers,
// three plan slots (header + blocks), three compressed-stream slots and compression jobs.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <filesystem>

#include "firmware/tre/client.hpp"
#include "firmware/tre/compress_kernel.hpp"
#include "firmware/tre/frame_prep.hpp"
#include "firmware/tre/ray_kernel.hpp"
#include "models/cell/cell_system.hpp"
#include "models/common/context.hpp"
#include "scenes/camera.hpp"
#include "scenes/image.hpp"
#include "tlm/median_sample.hpp"

namespace rtlm::tre {

struct ServerConfig {
  RenderSettings render;
  PrepCosts prep;
  RayKernelConfig kernel;
  bool compress = true;             // the compression SPE and the client (the only image path)
  std::uint32_t quality = 80;       // codec quality
  double net_bytes_per_s = 125e6;   // gigabit Ethernet to the client (the TRE paper)
  double delivery_cycles_per_kb = 4000;  // PPE thread 2: protocol stack per KB sent
  double client_cycles = 40000;     // PPE thread 3: per client message
  bool record_samples = false;      // keep every sample's ray (functional golden checks)
  CompressKernel::Params compress_params;
  std::filesystem::path frames_dir;  // where the client writes frame_NNNN.png ("" = nowhere)
  bool keep_images = false;          // keep every decoded frame in memory (else frame 0 only)
};

struct Layout {
  std::uint64_t map_ea = 0, map_pitch = 0;
  std::uint64_t accum_ea[2] = {0, 0};
  std::uint64_t plan_ea[3] = {0, 0, 0};
  std::uint64_t plan_bytes = 0;
  std::uint64_t stream_ea[3] = {0, 0, 0};
  std::uint64_t stream_bytes = 0;
  std::uint64_t job_ea[3] = {0, 0, 0};
  std::uint64_t total = 0;
};
Layout make_layout(const scenes::TerrainInfo& map, const RenderSettings& rs, int ray_spes);

// Per frame, in simulated time.
struct FrameRecord {
  tlm::Time prep_begin, prep_end, render_begin, render_end, compress_end, delivered;
  std::uint64_t blocks = 0, blocks_in_view = 0, stream_bytes = 0;
  std::uint64_t holes = 0;  // pixels no sample reached (counted at render end)
};

// What the report says of the delivered frames, gathered as each is delivered: counts, the
// first and last delivery, frame 0's record and the stage medians (exact up to 2^16 frames,
// tlm/median_sample.hpp), so a run of any length keeps no per-frame list.
struct PipelineSummary {
  int frames = 0;
  FrameRecord first, last;
  tlm::MedianSample latency, prep, render, compress, deliver;
  void add(const FrameRecord& r);
};

class TreServer {
 public:
  using PoseFn = std::function<scenes::CameraPose(int frame)>;
  // `map` points into `cell`'s memory at layout.map_ea.
  TreServer(ModelContext& ctx, cell::CellSystem& cell, const MapView& map, const Layout& layout,
            const ServerConfig& cfg, PoseFn pose);
  ~TreServer();

  // Spawns the PPE threads and SPE programs for `frames` frames.
  void start(int frames);
  int ray_spes() const { return static_cast<int>(kernels_.size()); }
  tlm::Event& delivered_event() { return delivered_ev_; }
  int delivered() const { return delivered_; }
  // The delivered frames so far; per frame, on_delivered (tests) sees each record.
  const PipelineSummary& pipeline() const { return summary_; }
  std::function<void(int frame, const FrameRecord& record)> on_delivered;
  const std::vector<std::unique_ptr<RayKernel>>& kernels() const { return kernels_; }
  std::vector<cell::Spe*> ray_spe_list() const { return ray_; }
  cell::Spe* compression_spe() const { return comp_; }
  // Frames as the client decoded them (all with keep_images, else frame 0).
  const std::vector<scenes::Image>& images() const { return images_; }
  std::vector<SampleRecord>& samples() { return samples_; }
  const Layout& layout() const { return layout_; }
  // Called when frame f's accumulation buffer is complete (before compression), with it.
  std::function<void(int frame, const AccumPixel* accum)> on_rendered;

 private:
  tlm::Co<void> prep_thread();
  tlm::Co<void> delivery_thread();
  tlm::Co<void> client_thread();
  tlm::Co<void> collect(int f);
  tlm::Co<void> start_compression(int f);
  tlm::Co<void> wait_count(const int& counter, int at_least, tlm::Event& ev);

  ModelContext& ctx_;
  cell::CellSystem& cell_;
  MapView map_;
  Layout layout_;
  ServerConfig cfg_;
  PoseFn pose_;
  int frames_ = 0;
  std::vector<cell::Spe*> ray_;
  cell::Spe* comp_ = nullptr;
  std::vector<std::unique_ptr<RayKernel>> kernels_;
  struct Compressor;
  std::unique_ptr<Compressor> compressor_;
  // Frames in flight: prep of f waits for the delivery of f - 3, so 4 slots (f % 4) suffice.
  static constexpr int kInFlight = 4;
  std::array<FrameRecord, kInFlight> in_flight_{};
  FrameRecord& record(int f) { return in_flight_[static_cast<std::size_t>(f % kInFlight)]; }
  void delivered(int f);
  PipelineSummary summary_;
  std::vector<scenes::Image> images_;
  std::vector<SampleRecord> samples_;
  std::vector<FramePlan> plans_;  // last plan per slot (sizes)

  int poses_ = 0, compressed_ = 0, delivered_ = 0;
  tlm::Event pose_ev_, compressed_ev_, delivered_ev_;
};

}  // namespace rtlm::tre
