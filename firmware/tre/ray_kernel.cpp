#include "firmware/tre/ray_kernel.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

#include "models/cell/cell_fault.hpp"
#include "models/cell/mfc.hpp"

namespace rtlm::tre {

namespace {

using cell::LsKind;
using cell::MfcListElement;
using cell::SpuOp;

constexpr std::uint32_t kHeaderTag = 4;
constexpr std::uint32_t kMaxElement = cell::Mfc::kMaxTransfer;  // 16 KB per list element

std::uint32_t round16(std::uint64_t n) { return static_cast<std::uint32_t>((n + 15u) & ~std::uint64_t{15}); }
std::uint32_t round128(std::uint64_t n) { return static_cast<std::uint32_t>((n + 127u) & ~std::uint64_t{127}); }

// Row table entry in local store: where a texel row's fetched run starts.
struct LsRow {
  std::int32_t x0, x1;
  std::uint32_t off;  // LS address of texel x0
  std::uint32_t pad;
};
// Run table entry: a column run of gathered pixels.
struct LsRun {
  std::int32_t x, y0, y1;
  std::uint32_t off;  // LS address of pixel (x, y0)
};

std::uint32_t elements_for(std::uint32_t bytes) { return bytes == 0 ? 0 : (bytes + kMaxElement - 1) / kMaxElement; }

// The accumulation list's elements: one per run, more where a run is longer than 16 KB.
std::uint32_t accum_list_capacity(const FrameHeader& fh) {
  return static_cast<std::uint32_t>(fh.max_accum_runs) +
         elements_for(static_cast<std::uint32_t>(fh.max_accum_pixels) * 16u);
}

// Appends at list[n] the elements that move `bytes` from `ea`: 16 KB at most each, the MFC's
// largest transfer.
void append_elements(MfcListElement* list, std::uint32_t& n, std::uint64_t ea, std::uint32_t bytes) {
  while (bytes > 0) {
    const std::uint32_t piece = std::min(bytes, kMaxElement);
    list[n++] = MfcListElement::make(piece, static_cast<std::uint32_t>(ea));
    ea += piece;
    bytes -= piece;
  }
}

}  // namespace

BlockInstructions block_instructions(const KernelMix& k, const CutCounters& before, const CutCounters& after,
                                     const ShadeCost& st, const ShadeCost& ss) {
  const auto d = [&](std::uint64_t CutCounters::*m) { return static_cast<double>(after.*m - before.*m); };
  const double lock = d(&CutCounters::lockstep), groups = d(&CutCounters::groups);
  const double terr = d(&CutCounters::terrain), sky = d(&CutCounters::sky);
  const double samples4 = (terr + sky) / 4.0, splats = d(&CutCounters::splats) + d(&CutCounters::dropped);
  BlockInstructions n;
  n.fp = lock * k.march_fp + samples4 * k.ray_fp + splats * k.splat_fp + terr / 4.0 * st.sp_float +
         sky / 4.0 * ss.sp_float;
  n.fx = lock * k.march_fx + samples4 * k.ray_fx + splats * k.splat_fx + k.block_fx + terr / 4.0 * st.fixed_simple +
         sky / 4.0 * ss.fixed_simple;
  n.ls = lock * k.march_ls + samples4 * k.ray_ls + splats * k.splat_ls + k.block_ls + terr / 4.0 * st.load_store +
         sky / 4.0 * ss.load_store;
  n.sh = lock * k.march_sh + samples4 * k.ray_sh + splats * k.splat_sh + terr / 4.0 * st.shuffle +
         sky / 4.0 * ss.shuffle;
  n.misses = k.miss_per_block + groups * k.miss_per_group + terr / 4.0 * st.branch_miss + sky / 4.0 * ss.branch_miss;
  return n;
}

RayKernel::RayKernel(cell::Spe& spe, const RayKernelConfig& cfg, std::vector<SampleRecord>* records)
    : spe_(spe),
      cfg_(cfg),
      records_(records),
      shade_terrain_(shade_terrain_cost(cfg.shade)),
      shade_sky_(shade_sky_cost(cfg.shade)) {}

tlm::Co<void> RayKernel::run() {
  // The program image and stack as the paper measured them, and one buffer area.
  spe_.alloc("tre.ray.code", cfg_.code_bytes, LsKind::Code, 128);
  spe_.alloc("tre.ray.stack", cfg_.stack_bytes, LsKind::Stack, 16);
  buffers_lsa_ = spe_.alloc("tre.ray.buffers", cfg_.buffer_bytes, LsKind::Buffer, 128);
  for (;;) {
    const std::uint32_t cmd = co_await spe_.read_in_mbox();
    if (cmd == kCmdExit) break;
    if (cmd != kCmdRender)
      throw std::runtime_error(fmt::format("{}: ray kernel: unknown mailbox command {}", spe_.name(), cmd));
    const std::uint32_t header = co_await spe_.read_in_mbox();
    const std::uint32_t base = co_await spe_.read_in_mbox();
    const std::uint32_t count = co_await spe_.read_in_mbox();
    const std::uint32_t stride = co_await spe_.read_in_mbox();
    co_await render_frame(header, base, count, stride);
  }
  co_await spe_.sync();
}

void RayKernel::partition(const FrameHeader& fh) {
  const std::uint32_t foot = round128(static_cast<std::uint64_t>(fh.max_footprint_bytes));
  const std::uint32_t rows = round16(static_cast<std::uint64_t>(fh.max_footprint_rows) * sizeof(LsRow));
  const std::uint32_t accum = round128(static_cast<std::uint64_t>(fh.max_accum_pixels) * 16u);
  const std::uint32_t runs_max = accum_list_capacity(fh);
  const std::uint32_t alist = round16(static_cast<std::uint64_t>(runs_max) * sizeof(MfcListElement));
  const std::uint32_t runs = round16(static_cast<std::uint64_t>(fh.max_accum_runs) * sizeof(LsRun));
  const std::uint32_t desc = 128;
  flist_cap_ = static_cast<std::uint32_t>(fh.max_footprint_rows) +
               elements_for(static_cast<std::uint32_t>(fh.max_footprint_bytes));
  const std::uint32_t flist = round16(static_cast<std::uint64_t>(flist_cap_) * sizeof(MfcListElement));
  const std::uint32_t header = round128(sizeof(FrameHeader));
  const std::uint64_t per_slot = std::uint64_t{desc} + foot + rows + accum + alist + runs;
  const std::uint64_t need = header + 2 * per_slot + flist;
  if (need > cfg_.buffer_bytes) {
    const cell::LsUsage u = spe_.ls_usage();
    cell::LocalStoreOverflow::Info info;
    info.spe = spe_.name();
    info.request = fmt::format(
        "frame {} partition of the {}-byte ray-kernel buffer area: 2 x (footprint {} + row table {} + accumulation {} "
        "+ lists {} + run table {} + descriptor {}) + footprint list {} + header {}",
        fh.frame, cfg_.buffer_bytes, foot, rows, accum, alist, runs, desc, flist, header);
    info.bytes = static_cast<std::uint32_t>(need);
    info.kind = "buffer";
    info.align = 128;
    info.code = u.code;
    info.buffer = 0;
    info.stack = u.stack;
    info.capacity = u.code + u.stack + cfg_.buffer_bytes;
    throw cell::LocalStoreOverflow(info);
  }
  std::uint32_t at = buffers_lsa_;
  header_lsa_ = at;
  at += header;
  for (Slot& s : slots_) {
    s.desc = at;
    at += desc;
    s.foot = at;
    at += foot;
    s.rows = at;
    at += rows;
    s.accum = at;
    at += accum;
    s.alist = at;
    at += alist;
    s.runs = at;
    at += runs;
    s.scatter_pending = false;
  }
  flist_lsa_ = at;
  st_.peak_buffer_bytes = std::max(st_.peak_buffer_bytes, static_cast<std::uint32_t>(need));
}

tlm::Co<void> RayKernel::charge(double fp, double fx, double ls, double sh, double misses) {
  const auto n = [](double v) { return static_cast<std::uint64_t>(std::llround(v)); };
  const std::uint64_t c_fp = n(fp), c_fx = n(fx), c_ls = n(ls), c_sh = n(sh), c_br = n(misses);
  st_.instructions += c_fp + c_fx + c_ls + c_sh + c_br;
  if (c_fp) co_await spe_.compute(SpuOp::SpFloat, c_fp);
  if (c_fx) co_await spe_.compute(SpuOp::FixedSimple, c_fx);
  if (c_ls) co_await spe_.compute(SpuOp::LoadStore, c_ls);
  if (c_sh) co_await spe_.compute(SpuOp::Shuffle, c_sh);
  if (c_br) co_await spe_.compute(SpuOp::BranchMiss, c_br);
}

tlm::Co<void> RayKernel::fetch(const FrameHeader& fh, std::uint64_t ea, Slot& s, std::uint32_t tag) {
  cell::Mfc& mfc = spe_.mfc();
  co_await mfc.get(s.desc, ea, sizeof(WorkBlock), tag);
  co_await mfc.wait_tags(1u << tag, true);
  s.block = *spe_.ls_ptr<WorkBlock>(s.desc);
  const WorkBlock& b = s.block;
  s.nrows = s.nruns = s.nalist = 0;
  if (b.length <= 0.0f) co_return;

  // Footprint: one list element per needed texel row (split at 16 KB).
  const auto rows = block_footprint(fh, b);
  if (rows.size() > static_cast<std::size_t>(fh.max_footprint_rows))
    throw std::logic_error(fmt::format("{}: block {}: {} footprint rows > the frame's maximum {}", spe_.name(), b.cut,
                                       rows.size(), fh.max_footprint_rows));
  auto* table = spe_.ls_ptr<LsRow>(s.rows, rows.size());
  auto* fl = spe_.ls_ptr<MfcListElement>(flist_lsa_, flist_cap_);
  std::uint32_t off = 0, nel = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    table[i] = {r.x0, r.x1, s.foot + off, 0};
    const std::uint32_t bytes = static_cast<std::uint32_t>(r.x1 - r.x0) * 4u;
    const std::uint64_t src = fh.map_ea + (static_cast<std::uint64_t>(r.y) * static_cast<std::uint64_t>(fh.map_pitch) +
                                           static_cast<std::uint64_t>(r.x0)) * 4u;
    append_elements(fl, nel, src, bytes);
    off += bytes;
  }
  s.nrows = static_cast<std::uint32_t>(rows.size());
  s.row_y0 = rows.empty() ? 0 : rows.front().y;
  if (off > static_cast<std::uint32_t>(fh.max_footprint_bytes))
    throw std::logic_error(fmt::format("{}: block {}: footprint {} bytes > the frame's maximum {}", spe_.name(), b.cut,
                                       off, fh.max_footprint_bytes));
  if (nel > 0) co_await mfc.getl(s.foot, 0, flist_lsa_, nel * 8u, tag);
  st_.footprint_bytes += off;
  st_.list_elements += nel;

  // Accumulation: one element per owned column run (split at 16 KB).
  const auto runs = block_pixels(fh, b);
  auto* rt = spe_.ls_ptr<LsRun>(s.runs, std::max<std::size_t>(runs.size(), 1));
  auto* al = spe_.ls_ptr<MfcListElement>(s.alist, accum_list_capacity(fh));
  std::uint32_t aoff = 0, anel = 0;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const auto& r = runs[i];
    rt[i] = {r.x, r.y0, r.y1, s.accum + aoff};
    const std::uint32_t bytes = static_cast<std::uint32_t>(r.y1 - r.y0) * 16u;
    append_elements(al, anel, fh.accum_ea + accum_offset(r.x, r.y0, fh.height), bytes);
    aoff += bytes;
  }
  s.nruns = static_cast<std::uint32_t>(runs.size());
  s.nalist = anel;
  if (anel > 0) co_await mfc.getl(s.accum, 0, s.alist, anel * 8u, tag);
  st_.accum_bytes += aoff;
  st_.list_elements += anel;
  const KernelMix& k = cfg_.mix;
  const double lists = static_cast<double>(rows.size() + runs.size());
  co_await charge(0, lists * k.list_fx, lists * k.list_ls, 0, 0);
}

tlm::Co<void> RayKernel::compute(const FrameHeader& fh, Slot& s) {
  const WorkBlock& b = s.block;
  const LsRow* table = spe_.ls_ptr<LsRow>(s.rows, std::max<std::uint32_t>(s.nrows, 1));
  const std::uint8_t* ls = spe_.ls().data();
  const std::int32_t y0 = s.row_y0;
  const std::uint32_t nrows = s.nrows;
  auto fetch = [&](int x, int y) -> scenes::Texel {
    const auto r = static_cast<std::uint32_t>(y - y0);
    if (r >= nrows || x < table[r].x0 || x >= table[r].x1)
      throw std::logic_error(fmt::format("{}: block {}: ray kernel read texel ({}, {}) outside its fetched footprint",
                                         spe_.name(), b.cut, x, y));
    scenes::Texel t;
    std::memcpy(&t, ls + table[r].off + static_cast<std::uint32_t>(x - table[r].x0) * 4u, sizeof t);
    return t;
  };
  const LsRun* runs = spe_.ls_ptr<LsRun>(s.runs, std::max<std::uint32_t>(s.nruns, 1));
  const std::uint32_t nruns = s.nruns;
  std::uint8_t* lsw = spe_.ls().data();
  std::uint32_t hint = 0;
  auto splat = [&](int x, int y, const Rgb& c) {
    // Runs are sorted by column then row; samples mostly stay in the last run.
    if (hint >= nruns || runs[hint].x != x || y < runs[hint].y0 || y >= runs[hint].y1) {
      const LsRun* it = std::lower_bound(runs, runs + nruns, std::pair{x, y}, [](const LsRun& r, std::pair<int, int> p) {
        return r.x < p.first || (r.x == p.first && r.y1 <= p.second);
      });
      if (it == runs + nruns || it->x != x || y < it->y0 || y >= it->y1) return false;
      hint = static_cast<std::uint32_t>(it - runs);
    }
    const LsRun& r = runs[hint];
    AccumPixel p;
    const std::uint32_t at = r.off + static_cast<std::uint32_t>(y - r.y0) * 16u;
    std::memcpy(&p, lsw + at, sizeof p);
    p.r += c.r;
    p.g += c.g;
    p.b += c.b;
    p.count += 1.0f;
    std::memcpy(lsw + at, &p, sizeof p);
    return true;
  };
  const CutCounters before = st_.cuts;
  render_cut(fh, b, cfg_.shade, cfg_.terrain, fetch, splat, st_.cuts, records_);
  const BlockInstructions n = block_instructions(cfg_.mix, before, st_.cuts, shade_terrain_, shade_sky_);
  co_await charge(n.fp, n.fx, n.ls, n.sh, n.misses);
}

tlm::Co<void> RayKernel::render_frame(std::uint32_t header_ea, std::uint32_t base, std::uint32_t count,
                                      std::uint32_t stride) {
  cell::Mfc& mfc = spe_.mfc();
  // The header goes to the start of the buffer area (re-partitioned right after).
  co_await mfc.get(buffers_lsa_, header_ea, round16(sizeof(FrameHeader)), kHeaderTag);
  co_await mfc.wait_tags(1u << kHeaderTag, true);
  const FrameHeader fh = *spe_.ls_ptr<FrameHeader>(buffers_lsa_);
  partition(fh);
  if (fh.map_ea + static_cast<std::uint64_t>(fh.map_pitch) * static_cast<std::uint64_t>(fh.map_h) * 4u > 0xFFFF'FFFFull ||
      fh.accum_ea + static_cast<std::uint64_t>(fh.width) * static_cast<std::uint64_t>(fh.height) * 16u > 0xFFFF'FFFFull)
    throw std::runtime_error(fmt::format("{}: ray kernel: the map and accumulation buffer must lie below 4 GiB",
                                         spe_.name()));
  for (std::uint32_t i = 0; i < count; ++i) {
    Slot& cur = slots_[i % 2];
    if (i == 0) co_await fetch(fh, base, cur, 0);
    co_await mfc.wait_tags(1u << (i % 2), true);  // block i's footprint and pixels are in
    if (i + 1 < count) {
      Slot& nxt = slots_[(i + 1) % 2];
      if (nxt.scatter_pending) {
        co_await mfc.wait_tags(1u << (2 + (i + 1) % 2), true);
        nxt.scatter_pending = false;
      }
      co_await fetch(fh, base + static_cast<std::uint64_t>(i + 1) * stride, nxt, (i + 1) % 2);
    }
    co_await compute(fh, cur);
    if (cur.nalist > 0) {
      co_await mfc.putl(cur.accum, 0, cur.alist, cur.nalist * 8u, 2 + i % 2);
      cur.scatter_pending = true;
    }
  }
  co_await mfc.wait_tags((1u << 2) | (1u << 3), true);
  slots_[0].scatter_pending = slots_[1].scatter_pending = false;
  ++st_.frames;
  co_await spe_.write_out_mbox(static_cast<std::uint32_t>(fh.frame));
}

}  // namespace rtlm::tre
