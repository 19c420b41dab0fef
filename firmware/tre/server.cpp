#include "firmware/tre/server.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

#include "firmware/tre/codec.hpp"

namespace rtlm::tre {

namespace {

constexpr double kPi = 3.14159265358979323846;
std::uint64_t align(std::uint64_t v, std::uint64_t a) { return (v + a - 1) / a * a; }
// A duration computed from a rate, rounded to whole femtoseconds.
tlm::Time seconds(double s) { return tlm::Time::fs(static_cast<tlm::Time::rep>(std::llround(s * 1e15))); }

}  // namespace

Layout make_layout(const scenes::TerrainInfo& map, const RenderSettings& rs, int ray_spes) {
  Layout l;
  l.map_pitch = align(static_cast<std::uint64_t>(map.width), 4);
  std::uint64_t at = 0;
  l.map_ea = at;
  at = align(at + l.map_pitch * static_cast<std::uint64_t>(map.height) * 4u + 128u, 4096);
  const std::uint64_t accum = static_cast<std::uint64_t>(rs.width) * static_cast<std::uint64_t>(rs.height) * 16u;
  for (auto& a : l.accum_ea) {
    a = at;
    at = align(at + accum, 4096);
  }
  // Cuts are at most pi * diagonal * ms_horizontal (V just outside the screen) plus padding.
  const double diag = std::hypot(rs.width, rs.height);
  const auto max_cuts = static_cast<std::uint64_t>(std::ceil(kPi * diag * rs.ms_horizontal)) + 8u * 4u * 16u +
                        static_cast<std::uint64_t>(4 * ray_spes);
  l.plan_bytes = align(sizeof(FrameHeader) + max_cuts * sizeof(WorkBlock), 128);
  for (auto& p : l.plan_ea) {
    p = at;
    at = align(at + l.plan_bytes, 4096);
  }
  // The codec's worst case (every block at its longest record, 4:4:4).
  l.stream_bytes = align(StreamHeader::kBytes + static_cast<std::uint64_t>(tiles_along(rs.width)) *
                                                    static_cast<std::uint64_t>(tiles_along(rs.height)) *
                                                    max_tile_record_bytes(Chroma::Full444),
                         4096);
  for (auto& s : l.stream_ea) {
    s = at;
    at = align(at + l.stream_bytes, 4096);
  }
  for (auto& j : l.job_ea) {
    j = at;
    at += 128;
  }
  l.total = align(at, 1 << 20);
  return l;
}

void PipelineSummary::add(const FrameRecord& r) {
  if (frames == 0) first = r;
  last = r;
  ++frames;
  latency.add((r.delivered - r.prep_begin).to_seconds());
  prep.add((r.prep_end - r.prep_begin).to_seconds());
  render.add((r.render_end - r.render_begin).to_seconds());
  compress.add((r.compress_end - r.render_end).to_seconds());
  deliver.add((r.delivered - r.compress_end).to_seconds());
}

struct TreServer::Compressor {
  std::unique_ptr<CompressKernel> kernel;
  std::unique_ptr<Client> client;
};

TreServer::TreServer(ModelContext& ctx, cell::CellSystem& cell, const MapView& map, const Layout& layout,
                     const ServerConfig& cfg, PoseFn pose)
    : ctx_(ctx),
      cell_(cell),
      map_(map),
      layout_(layout),
      cfg_(cfg),
      pose_(std::move(pose)),
      compressor_(std::make_unique<Compressor>()),
      pose_ev_(ctx.sim, "tre.pose_ready"),
      compressed_ev_(ctx.sim, "tre.compressed"),
      delivered_ev_(ctx.sim, "tre.delivered") {
  for (int c = 0; c < cell.chips(); ++c)
    for (int s = 0; s < cell.spes_per_chip(); ++s) {
      cell::Spe& spe = cell.spe(c, s);
      if (cfg.compress && c == 0 && s == cell.spes_per_chip() - 1) comp_ = &spe;
      else ray_.push_back(&spe);
    }
  if (ray_.empty())
    throw tlm::ConfigError(fmt::format(
        "the TRE needs at least one ray-kernel SPE besides the compression SPE: cell.spes = {} on {} chip(s)",
        cell.spes_per_chip(), cell.chips()));
  for (cell::Spe* s : ray_)
    kernels_.push_back(std::make_unique<RayKernel>(*s, cfg.kernel, cfg.record_samples ? &samples_ : nullptr));
  if (comp_) {
    compressor_->kernel = std::make_unique<CompressKernel>(*comp_, cfg.compress_params, &ctx.stats.child("tre").child("compress"));
    compressor_->client = std::make_unique<Client>(cfg.frames_dir, !cfg.frames_dir.empty());
  }
}

TreServer::~TreServer() = default;

void TreServer::start(int frames) {
  frames_ = frames;
  plans_.assign(3, FramePlan{});
  for (auto& k : kernels_) {
    RayKernel* kp = k.get();
    kp->spe().start("tre_ray_kernel", [kp]() -> tlm::Co<void> { co_await kp->run(); });
  }
  if (comp_) compressor_->kernel->start();
  cell::Ppe& ppe = cell_.ppe(0);
  ppe.spawn("tre_frame_prep", 0, [this]() -> tlm::Co<void> { co_await prep_thread(); });
  ppe.spawn("tre_client_comm", 1, [this]() -> tlm::Co<void> { co_await client_thread(); });
  if (comp_) ppe.spawn("tre_image_delivery", 1, [this]() -> tlm::Co<void> { co_await delivery_thread(); });
}

void TreServer::delivered(int f) {
  delivered_ = f + 1;
  summary_.add(record(f));
  if (on_delivered) on_delivered(f, record(f));
}

tlm::Co<void> TreServer::wait_count(const int& counter, int at_least, tlm::Event& ev) {
  while (counter < at_least) co_await ev;
}

tlm::Co<void> TreServer::client_thread() {
  cell::Ppe& ppe = cell_.ppe(0);
  const bool timed = cell_.fidelity() != Fidelity::Functional;
  for (int f = 0; f < frames_; ++f) {
    // The client asks for a frame once it holds the one three frames back.
    co_await wait_count(delivered_, f - 3 + 1, delivered_ev_);
    if (timed) co_await tlm::wait(seconds(64.0 / cfg_.net_bytes_per_s));
    co_await ppe.compute(static_cast<std::uint64_t>(cfg_.client_cycles));
    poses_ = f + 1;
    pose_ev_.notify();
  }
}

tlm::Co<void> TreServer::collect(int f) {
  cell::Ppe& ppe = cell_.ppe(0);
  for (cell::Spe* s : ray_) {
    const std::uint32_t done = co_await ppe.read_out_mbox(*s);
    if (done != static_cast<std::uint32_t>(f))
      throw std::logic_error(fmt::format("{} reported frame {} done, expected {}", s->name(), done, f));
  }
  FrameRecord& r = record(f);
  r.render_end = ctx_.sim.now();
  const auto* accum =
      reinterpret_cast<const AccumPixel*>(cell_.all_memory().data() + layout_.accum_ea[static_cast<std::size_t>(f % 2)]);
  const std::size_t pixels = static_cast<std::size_t>(cfg_.render.width) * static_cast<std::size_t>(cfg_.render.height);
  for (std::size_t i = 0; i < pixels; ++i)
    if (accum[i].count == 0.0f) ++r.holes;
  if (on_rendered) on_rendered(f, accum);
  if (!comp_) {
    // No compression SPE (tests of the ray kernels alone): the PPE clears the buffer itself.
    std::memset(cell_.all_memory().data() + layout_.accum_ea[static_cast<std::size_t>(f % 2)], 0, pixels * 16u);
    compressed_ = f + 1;
    compressed_ev_.notify();
    r.compress_end = r.delivered = ctx_.sim.now();
    delivered(f);
    delivered_ev_.notify();
  }
}

tlm::Co<void> TreServer::start_compression(int f) {
  if (!comp_) co_return;
  // The stream slot is free once the frame three back has been delivered.
  co_await wait_count(delivered_, f - 3 + 1, delivered_ev_);
  const auto slot = static_cast<std::size_t>(f % 3);
  CompressJob job{};
  job.accum_ea = layout_.accum_ea[static_cast<std::size_t>(f % 2)];
  job.stream_ea = layout_.stream_ea[slot];
  job.width = static_cast<std::uint32_t>(cfg_.render.width);
  job.height = static_cast<std::uint32_t>(cfg_.render.height);
  job.stream_capacity = static_cast<std::uint32_t>(layout_.stream_bytes);
  job.quality = cfg_.quality;
  job.frame = static_cast<std::uint32_t>(f);
  std::memcpy(cell_.all_memory().data() + layout_.job_ea[slot], &job, sizeof job);
  cell::Ppe& ppe = cell_.ppe(0);
  co_await ppe.write_in_mbox(*comp_, kCompressFrame);
  co_await ppe.write_in_mbox(*comp_, static_cast<std::uint32_t>(layout_.job_ea[slot]));
}

tlm::Co<void> TreServer::prep_thread() {
  cell::Ppe& ppe = cell_.ppe(0);
  const int S = ray_spes();
  std::uint8_t* mem = cell_.all_memory().data();
  for (int f = 0; f < frames_; ++f) {
    co_await wait_count(poses_, f + 1, pose_ev_);
    FrameRecord& r = record(f);
    r = FrameRecord{};  // frame f - 4's slot, delivered long ago
    r.prep_begin = ctx_.sim.now();
    const View view(pose_(f), cfg_.render.width, cfg_.render.height, cfg_.render.fov_y_deg * kPi / 180.0);
    FramePlan plan;
    try {
      plan = plan_frame(view, cfg_.render, map_, S, f, cfg_.prep);
    } catch (const ViewError& e) {
      // As the platform's up-front check says it (the frames it did not check get here).
      throw tlm::ConfigError(fmt::format("frame {}: view rejected: {}", f, e.what()));
    }
    co_await ppe.compute(plan.prep_cycles);
    const auto slot = static_cast<std::size_t>(f % 3);
    plan.header.map_ea = layout_.map_ea;
    plan.header.map_pitch = static_cast<std::int32_t>(layout_.map_pitch);
    plan.header.accum_ea = layout_.accum_ea[static_cast<std::size_t>(f % 2)];
    const std::uint64_t bytes = sizeof(FrameHeader) + plan.blocks.size() * sizeof(WorkBlock);
    if (bytes > layout_.plan_bytes)
      throw std::logic_error(fmt::format("frame {}: plan of {} bytes exceeds its {}-byte slot", f, bytes,
                                         layout_.plan_bytes));
    const std::uint64_t hea = layout_.plan_ea[slot];
    const std::uint64_t blocks_ea = hea + align(sizeof(FrameHeader), 128);
    std::memcpy(mem + hea, &plan.header, sizeof(FrameHeader));
    std::memcpy(mem + blocks_ea, plan.blocks.data(), plan.blocks.size() * sizeof(WorkBlock));
    r.prep_end = ctx_.sim.now();
    r.blocks = plan.blocks.size();
    r.blocks_in_view = plan.blocks_in_view;
    if (f >= 1) {
      co_await collect(f - 1);
      co_await start_compression(f - 1);
    }
    // Frame f reuses frame f-2's accumulation buffer: wait for its clear.
    co_await wait_count(compressed_, f - 2 + 1, compressed_ev_);
    for (int s = 0; s < S; ++s) {
      cell::Spe& spe = *ray_[static_cast<std::size_t>(s)];
      const SpeRange& rg = plan.ranges[static_cast<std::size_t>(s)];
      co_await ppe.write_in_mbox(spe, kCmdRender);
      co_await ppe.write_in_mbox(spe, static_cast<std::uint32_t>(hea));
      co_await ppe.write_in_mbox(spe, static_cast<std::uint32_t>(blocks_ea + rg.base));
      co_await ppe.write_in_mbox(spe, rg.count);
      co_await ppe.write_in_mbox(spe, rg.stride);
    }
    r.render_begin = ctx_.sim.now();
  }
  if (frames_ >= 1) {
    co_await collect(frames_ - 1);
    co_await start_compression(frames_ - 1);
  }
  for (cell::Spe* s : ray_) co_await ppe.write_in_mbox(*s, kCmdExit);
  if (comp_) {
    co_await wait_count(compressed_, frames_, compressed_ev_);
    co_await ppe.write_in_mbox(*comp_, kCompressExit);
  }
}

tlm::Co<void> TreServer::delivery_thread() {
  cell::Ppe& ppe = cell_.ppe(0);
  const bool timed = cell_.fidelity() != Fidelity::Functional;
  for (int f = 0; f < frames_; ++f) {
    const std::uint32_t bytes = co_await ppe.read_out_mbox(*comp_);
    FrameRecord& r = record(f);
    r.compress_end = ctx_.sim.now();
    r.stream_bytes = bytes;
    compressed_ = f + 1;
    compressed_ev_.notify();
    co_await ppe.compute(static_cast<std::uint64_t>(cfg_.delivery_cycles_per_kb * bytes / 1024.0));
    if (timed) co_await tlm::wait(seconds(bytes / cfg_.net_bytes_per_s));
    // The client: decode the stream into the frame (the only way images leave the model).
    const std::uint8_t* s = cell_.all_memory().data() + layout_.stream_ea[static_cast<std::size_t>(f % 3)];
    DecodedFrame d = compressor_->client->receive(std::span<const std::uint8_t>(s, bytes));
    if (d.header.frame != static_cast<std::uint32_t>(f))
      throw std::logic_error(fmt::format("client received frame {} when expecting {}", d.header.frame, f));
    if (cfg_.keep_images || f == 0) images_.push_back(std::move(d.image));
    r.delivered = ctx_.sim.now();
    delivered(f);
    delivered_ev_.notify();
  }
}

}  // namespace rtlm::tre
