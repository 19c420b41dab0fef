// firmware/tre/compress_kernel.hpp: the compression SPE program.
#include "firmware/tre/compress_kernel.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::tre {

using cell::LsKind;
using cell::MfcListElement;
using cell::SpuOp;

namespace {

constexpr std::uint32_t kTileBytes =
    kTile * kTile * sizeof(AccumPixel);  // 4 KB: 16 columns of 256 B
constexpr std::uint32_t kListBytes = kTile * sizeof(MfcListElement);
constexpr std::uint32_t round16(std::size_t n) {
  return static_cast<std::uint32_t>((n + 15) / 16 * 16);
}

void check_params(const CompressKernel::Params& p) {
  if (p.hold_bytes < 128 || p.hold_bytes % 128 != 0)
    throw std::invalid_argument(fmt::format(
        "tre.compress.hold_bytes = {}: must be a positive multiple of 128 bytes", p.hold_bytes));
  if (p.code_bytes == 0 || p.stack_bytes == 0)
    throw std::invalid_argument("tre.compress: code_bytes and stack_bytes must be positive");
}

}  // namespace

CompressKernel::Params CompressKernel::declare(tlm::ParamRegistry& reg, const std::string& prefix) {
  Params p;
  p.hold_bytes = static_cast<std::uint32_t>(reg.get_int(
      prefix + ".hold_bytes", p.hold_bytes, 128, 128 * 1024, "bytes",
      "each of the two holding buffers of compressed bytes in local store (multiple of 128; "
      "default one 16 KB DMA, cell.mfc.max_transfer_bytes)"));
  p.code_bytes = static_cast<std::uint32_t>(
      reg.get_int(prefix + ".code_bytes", p.code_bytes, 1, 256 * 1024, "bytes",
                  "local store taken by the kernel's code (assumed; the ray kernel's is 30 KB, "
                  "Minor et al. 2005)"));
  p.stack_bytes = static_cast<std::uint32_t>(
      reg.get_int(prefix + ".stack_bytes", p.stack_bytes, 1, 256 * 1024, "bytes",
                  "local store taken by the kernel's stack (assumed; the ray kernel's is 5 KB, "
                  "Minor et al. 2005)"));
  const std::string c =
      reg.get_enum(prefix + ".chroma", "420", {"420", "444"},
                   "chroma sampling of the stream: 420 (2x2 averaged) or 444 (full)");
  p.chroma = c == "444" ? Chroma::Full444 : Chroma::Sub420;
  check_params(p);
  return p;
}

CompressKernel::CompressKernel(cell::Spe& spe, const Params& p, tlm::StatGroup* stats)
    : spe_(spe), prm_(p) {
  check_params(p);
  if (stats) {
    tlm::StatGroup& g = stats->child(spe.name() + ".compress");
    st_frames_ = &g.counter("frames", "frames", "frames compressed");
    st_tiles_ = &g.counter("tiles", "tiles", "16x16 tiles encoded");
    st_in_ = &g.counter("bytes_in", "bytes", "accumulation-buffer bytes read (and cleared)");
    st_out_ = &g.counter("bytes_out", "bytes", "compressed stream bytes produced");
    st_cycles_ = &g.counter("cycles", "cycles", "SPU cycles charged while compressing frames");
  }
}

tlm::Process& CompressKernel::start() {
  return spe_.start("compress", [this]() -> tlm::Co<void> { co_await run(); });
}

void CompressKernel::fail(const std::string& what) const {
  if (!in_frame_) throw CompressError(fmt::format("{}: compression kernel: {}", spe_.name(), what));
  throw CompressError(
      fmt::format("{}: compression kernel, frame {}: {}", spe_.name(), frame_no_, what));
}

void CompressKernel::layout_store() {
  if (laid_out_) return;
  // Code at the bottom, stack at the top (the SPU ABI's layout), buffers between.
  ls_.code = spe_.alloc("compress.text", prm_.code_bytes, LsKind::Code, 128);
  ls_.stack = spe_.alloc("compress.stack", prm_.stack_bytes, LsKind::Stack, 16);
  ls_.job = spe_.alloc("compress.job", 128, LsKind::Buffer, 128);
  for (int b = 0; b < 2; ++b) {
    ls_.list[b] = spe_.alloc(fmt::format("compress.list{}", b), kListBytes, LsKind::Buffer, 16);
    ls_.tile[b] = spe_.alloc(fmt::format("compress.tile{}", b), kTileBytes, LsKind::Buffer, 128);
  }
  ls_.zero = spe_.alloc("compress.zero", kTileBytes, LsKind::Buffer, 128);
  ls_.record = spe_.alloc("compress.record", round16(max_tile_record_bytes(prm_.chroma)),
                          LsKind::Buffer, 16);
  for (int b = 0; b < 2; ++b)
    ls_.hold[b] =
        spe_.alloc(fmt::format("compress.hold{}", b), prm_.hold_bytes, LsKind::Buffer, 128);
  std::memset(spe_.ls_ptr<std::uint8_t>(ls_.zero, kTileBytes), 0, kTileBytes);
  laid_out_ = true;
}

tlm::Co<void> CompressKernel::run() {
  layout_store();
  for (;;) {
    const std::uint32_t cmd = co_await spe_.read_in_mbox();
    if (cmd == kCompressExit) co_return;
    if (cmd != kCompressFrame)
      fail(fmt::format("unknown mailbox command {} (valid: {} = compress frame, {} = exit)", cmd,
                       kCompressFrame, kCompressExit));
    const std::uint32_t job_ea = co_await spe_.read_in_mbox();
    co_await frame(job_ea);
  }
}

tlm::Co<void> CompressKernel::charge(const OpCounts& ops) {
  if (ops.sp_float) co_await spe_.compute(SpuOp::SpFloat, ops.sp_float);
  if (ops.fixed) co_await spe_.compute(SpuOp::FixedSimple, ops.fixed);
  if (ops.shuffle) co_await spe_.compute(SpuOp::Shuffle, ops.shuffle);
  if (ops.load_store) co_await spe_.compute(SpuOp::LoadStore, ops.load_store);
  if (ops.branch_miss) co_await spe_.compute(SpuOp::BranchMiss, ops.branch_miss);
}

tlm::Co<void> CompressKernel::fetch(const CompressJob& job, int t, int b) {
  const int tx = t / tiles_y_, ty = t % tiles_y_;
  const int w = std::min(kTile, static_cast<int>(job.width) - tx * kTile);
  const int h = std::min(kTile, static_cast<int>(job.height) - ty * kTile);
  auto* list = spe_.ls_ptr<MfcListElement>(ls_.list[b], kTile);
  for (int x = 0; x < w; ++x) {
    const std::uint64_t ea =
        job.accum_ea + accum_offset(tx * kTile + x, ty * kTile, static_cast<int>(job.height));
    list[x] =
        MfcListElement::make(static_cast<std::uint32_t>(h) * 16u, static_cast<std::uint32_t>(ea));
  }
  // Per element: the EA (an fma-free add of the column offset), the size word, one stqd.
  OpCounts lb;
  lb.fixed = 3 * static_cast<std::uint64_t>(w);
  lb.load_store = static_cast<std::uint64_t>(w);
  co_await charge(lb);
  co_await spe_.mfc().getl(ls_.tile[b], job.accum_ea, ls_.list[b],
                           static_cast<std::uint32_t>(w) * 8u,
                           kTagGet0 + static_cast<std::uint32_t>(b));
}

tlm::Co<void> CompressKernel::flush(const CompressJob& job, std::uint32_t bytes) {
  const std::uint32_t padded = round16(bytes);
  std::uint8_t* buf = spe_.ls_ptr<std::uint8_t>(ls_.hold[hold_cur_], prm_.hold_bytes);
  std::fill(buf + bytes, buf + padded, std::uint8_t{0});
  if (flushed_ + padded > job.stream_capacity)
    fail(
        fmt::format("the stream needs {} bytes at stream_ea 0x{:x}, more than stream_capacity = {}",
                    flushed_ + padded, job.stream_ea, job.stream_capacity));
  const std::uint32_t tag = kTagHold0 + static_cast<std::uint32_t>(hold_cur_);
  for (std::uint32_t off = 0; off < padded; off += cell::Mfc::kMaxTransfer) {
    const std::uint32_t n = std::min(padded - off, cell::Mfc::kMaxTransfer);
    co_await spe_.mfc().put(ls_.hold[hold_cur_] + off, job.stream_ea + flushed_ + off, n, tag);
  }
  flushed_ += padded;
  put_bytes_ += padded;
  hold_cur_ ^= 1;
  hold_fill_ = 0;
  // The other buffer's previous put must be done before it is filled again.
  co_await spe_.mfc().wait_tags(1u << (kTagHold0 + static_cast<std::uint32_t>(hold_cur_)), true);
}

tlm::Co<void> CompressKernel::append(const CompressJob& job, const std::uint8_t* bytes,
                                     std::uint32_t n) {
  if (stream_bytes_ + n > job.stream_capacity)
    fail(fmt::format(
        "the stream needs more than stream_capacity = {} bytes (at least {}, at tile {} of {})",
        job.stream_capacity, stream_bytes_ + n, frames_.empty() ? 0 : frames_.back().tiles,
        tiles_y_ * tiles_along(static_cast<int>(job.width))));
  while (n > 0) {
    const std::uint32_t k = std::min(prm_.hold_bytes - hold_fill_, n);
    std::memcpy(spe_.ls_ptr<std::uint8_t>(ls_.hold[hold_cur_] + hold_fill_, k), bytes, k);
    // Copy of unaligned bytes: per quadword an lqd, a shufb realignment and an stqd.
    OpCounts cp;
    cp.load_store = 2 * ((k + 15) / 16);
    cp.shuffle = (k + 15) / 16;
    co_await charge(cp);
    hold_fill_ += k;
    bytes += k;
    n -= k;
    stream_bytes_ += k;
    if (hold_fill_ == prm_.hold_bytes) co_await flush(job, hold_fill_);
  }
}

tlm::Co<void> CompressKernel::frame(std::uint32_t job_ea) {
  in_frame_ = false;
  if (job_ea % 128 != 0)
    fail(fmt::format("job descriptor EA 0x{:x} is not 128-byte aligned", job_ea));
  co_await spe_.mfc().get(ls_.job, job_ea, sizeof(CompressJob), kTagJob);
  co_await spe_.mfc().wait_tags(1u << kTagJob, true);
  CompressJob job;
  std::memcpy(&job, spe_.ls_ptr<std::uint8_t>(ls_.job, sizeof(CompressJob)), sizeof(CompressJob));
  frame_no_ = job.frame;
  in_frame_ = true;
  if (job.width < 1 || job.width > 65535 || job.height < 1 || job.height > 65535)
    fail(fmt::format("job at 0x{:x}: image size {}x{} out of range (valid 1..65535 each way)",
                     job_ea, job.width, job.height));
  if (job.quality < 1 || job.quality > 100)
    fail(fmt::format("job at 0x{:x}: quality {} out of range (valid 1..100)", job_ea, job.quality));
  if (job.stream_capacity % 16 != 0)
    fail(fmt::format("job at 0x{:x}: stream_capacity {} is not a multiple of 16", job_ea,
                     job.stream_capacity));
  const std::uint64_t accum_bytes =
      static_cast<std::uint64_t>(job.width) * job.height * sizeof(AccumPixel);
  if ((job.accum_ea >> 32) != ((job.accum_ea + accum_bytes - 1) >> 32))
    fail(
        fmt::format("accumulation buffer [0x{:x}, +{}) crosses a 4 GiB boundary (a DMA list has "
                    "one EA high word)",
                    job.accum_ea, accum_bytes));

  CompressFrameStats st;
  st.frame = job.frame;
  st.start = spe_.local_time();
  frames_.push_back(st);
  const std::uint64_t cycles0 = spe_.cycles();
  hold_cur_ = 0;
  hold_fill_ = 0;
  flushed_ = 0;
  stream_bytes_ = 0;
  put_bytes_ = 0;
  tiles_y_ = tiles_along(static_cast<int>(job.height));
  const int tiles_x = tiles_along(static_cast<int>(job.width));
  const int tiles = tiles_x * tiles_y_;

  // Quantiser tables: 2 x 64 steps and reciprocals, 32 float4 reciprocal estimates + Newton.
  const QuantTables q = make_quant_tables(static_cast<int>(job.quality));
  OpCounts qt;
  qt.sp_float = 32 * 4;
  qt.load_store = 32 * 2;
  co_await charge(qt);

  StreamHeader hdr;
  hdr.width = static_cast<int>(job.width);
  hdr.height = static_cast<int>(job.height);
  hdr.quality = static_cast<int>(job.quality);
  hdr.chroma = prm_.chroma;
  hdr.frame = job.frame;
  hdr.tiles = static_cast<std::uint32_t>(tiles);
  std::uint8_t hb[StreamHeader::kBytes];
  write_header(hdr, hb);
  co_await append(job, hb, StreamHeader::kBytes);

  const std::uint32_t rec_bytes = round16(max_tile_record_bytes(prm_.chroma));
  co_await fetch(job, 0, 0);
  for (int t = 0; t < tiles; ++t) {
    // At functional nothing here suspends, and awaited coroutines that complete at once nest on
    // the host stack unless the compiler turns tlm::Co's symmetric transfer into tail calls (it
    // does not under AddressSanitizer: a 1280x720 frame overflowed the stack). One delta cycle
    // per tile unwinds the chain; no simulated time passes.
    if (spe_.fidelity() == Fidelity::Functional) co_await tlm::wait(tlm::Time::zero());
    const int b = t & 1;
    if (t + 1 < tiles) {
      // List 1-b described tile t-1; its clear was issued before tile t-1 was encoded.
      co_await spe_.mfc().wait_tags(1u << (kTagClear0 + static_cast<std::uint32_t>(1 - b)), true);
      co_await fetch(job, t + 1, 1 - b);
    }
    co_await spe_.mfc().wait_tags(1u << (kTagGet0 + static_cast<std::uint32_t>(b)), true);
    const int tx = t / tiles_y_, ty = t % tiles_y_;
    const int w = std::min(kTile, static_cast<int>(job.width) - tx * kTile);
    const int h = std::min(kTile, static_cast<int>(job.height) - ty * kTile);
    // The clear: the zero tile through the same list, issued before the encode so that it
    // completes while the tile is encoded (list b is rewritten for tile t+2 only after that).
    co_await spe_.mfc().putl(ls_.zero, job.accum_ea, ls_.list[b],
                             static_cast<std::uint32_t>(w) * 8u,
                             kTagClear0 + static_cast<std::uint32_t>(b));
    const AccumPixel* px = spe_.ls_ptr<AccumPixel>(
        ls_.tile[b], static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
    std::uint8_t* rec = spe_.ls_ptr<std::uint8_t>(ls_.record, rec_bytes);
    TileOps ops;
    const std::size_t n = encode_tile(px, static_cast<std::size_t>(h), tx, ty, w, h, q, prm_.chroma,
                                      std::span<std::uint8_t>(rec, rec_bytes), &ops);
    co_await charge(ops.total());
    frames_.back().ops += ops;
    ++frames_.back().tiles;
    frames_.back().bytes_in +=
        static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h) * sizeof(AccumPixel);
    co_await append(job, rec, static_cast<std::uint32_t>(n));
  }
  if (hold_fill_ > 0) co_await flush(job, hold_fill_);
  co_await spe_.mfc().wait_tags(0x7Fu, true);

  CompressFrameStats& fs = frames_.back();
  fs.bytes_out = stream_bytes_;
  fs.dma_put_bytes = put_bytes_;
  fs.compute_cycles = spe_.cycles() - cycles0;
  if (st_frames_) {
    ++*st_frames_;
    *st_tiles_ += fs.tiles;
    *st_in_ += fs.bytes_in;
    *st_out_ += fs.bytes_out;
    *st_cycles_ += fs.compute_cycles;
  }
  co_await spe_.write_out_mbox(static_cast<std::uint32_t>(stream_bytes_));
  fs.end = spe_.local_time();
  in_frame_ = false;
}

}  // namespace rtlm::tre
