#include "models/mpbr/systolic.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "models/mpbr/sram.hpp"

namespace rtlm::mpbr {

namespace {

std::size_t sz(std::int64_t v) { return static_cast<std::size_t>(v); }
std::uint64_t u64(std::int64_t v) { return static_cast<std::uint64_t>(v); }

void need(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

// A 32-bit OMEM accumulator. The value wraps as the 32-bit adder does; `wraps` counts the net
// carries out of bit 31 (the overflow detector's guard bits), so a final value with
// wraps != 0 is the sum that did not fit -- the fault ir::conv_int8 reports.
struct Acc32 {
  std::int32_t v = 0;
  int wraps = 0;
  void set(std::int32_t x) { v = x, wraps = 0; }
  void add(std::int32_t d) {
    const std::int64_t s = std::int64_t{v} + d;
    if (s > std::numeric_limits<std::int32_t>::max()) {
      ++wraps;
      v = static_cast<std::int32_t>(s - (std::int64_t{1} << 32));
    } else if (s < std::numeric_limits<std::int32_t>::min()) {
      --wraps;
      v = static_cast<std::int32_t>(s + (std::int64_t{1} << 32));
    } else {
      v = static_cast<std::int32_t>(s);
    }
  }
};

// A rectangle of output pixels: one spatial tile.
struct Tile {
  int oy0, oh, ox0, ow;
};

// Graph tensors: Input and Conv nodes are materialised (off chip); Upsample2x and Concat are
// views the input loader reads through.
class Tensors {
 public:
  Tensors(const ir::Network& net, const ir::QTensor& input)
      : net_(net), input_(input), t_(net.nodes.size()), d_(net.nodes.size(), std::array<int, 3>{0, 0, 0}) {}
  ir::QTensor& at(std::size_t i) { return t_[i]; }
  int c(int n) const { return dims(n)[0]; }
  int h(int n) const { return dims(n)[1]; }
  int w(int n) const { return dims(n)[2]; }
  void set_dims(int n, int c, int h, int w) { d_.at(sz(n)) = std::array<int, 3>{c, h, w}; }

  std::int8_t fetch(int n, int ch, int y, int x) const {
    const ir::Node& nd = net_.nodes[sz(n)];
    switch (nd.kind) {
      case ir::Node::Kind::Upsample2x:
        return fetch(nd.a, ch, y / 2, x / 2);
      case ir::Node::Kind::Concat:
        return ch < c(nd.a) ? fetch(nd.a, ch, y, x) : fetch(nd.b, ch - c(nd.a), y, x);
      default:
        return n == 0 ? input_.at(ch, y, x) : t_[sz(n)].at(ch, y, x);
    }
  }
  // Distinct off-chip bytes behind the view rectangle [c0,c1) x [y0,y1) x [x0,x1).
  std::uint64_t source_bytes(int n, int c0, int c1, int y0, int y1, int x0, int x1) const {
    if (c0 >= c1 || y0 >= y1 || x0 >= x1) return 0;
    const ir::Node& nd = net_.nodes[sz(n)];
    switch (nd.kind) {
      case ir::Node::Kind::Upsample2x:
        return source_bytes(nd.a, c0, c1, y0 / 2, (y1 - 1) / 2 + 1, x0 / 2, (x1 - 1) / 2 + 1);
      case ir::Node::Kind::Concat: {
        const int ca = c(nd.a);
        return source_bytes(nd.a, c0, std::min(c1, ca), y0, y1, x0, x1) +
               source_bytes(nd.b, std::max(c0, ca) - ca, c1 - ca, y0, y1, x0, x1);
      }
      default:
        return u64(c1 - c0) * u64(y1 - y0) * u64(x1 - x0);
    }
  }

 private:
  const std::array<int, 3>& dims(int n) const { return d_[sz(n)]; }
  const ir::Network& net_;
  const ir::QTensor& input_;
  std::vector<ir::QTensor> t_;
  std::vector<std::array<int, 3>> d_;
};

// How a conv layer is tiled onto the array and its memories.
struct ConvPlan {
  int OH = 0, OW = 0, R = 0, RT = 0, CT = 0, th = 0, tw = 0;
  std::vector<Tile> tiles;
  bool weights_fit = false;  // every weight tile fits the WMEMs at once
  int weight_chunks = 1;     // WMEM fills per layer (weights-outer order)
};

// Bytes between two channel planes of a footprint in the input memory. With `input_skew` the
// pitch is rounded up to whole rows of words across the banks plus one word, so that channel
// ci + 1 starts one bank after channel ci: lanes reading the same pixel of consecutive channels
// (a 1x1 conv, the channel step of a 3x3) fall into different banks instead of all into one
// (a plane of 2 x 640 bytes is a multiple of 8 words: every channel would start in bank 0).
std::int64_t channel_pitch(std::int64_t plane_bytes, const SystolicParams& p) {
  if (!p.input_skew) return plane_bytes;
  const std::int64_t wb = p.input_width_bits / 8;
  const std::int64_t words = (plane_bytes + wb - 1) / wb;
  return ((words + p.input_banks - 1) / p.input_banks * p.input_banks + 1) * wb;
}

std::int64_t footprint_bytes(const ir::ConvLayer& L, int th, int tw, const SystolicParams& p) {
  const std::int64_t plane = std::int64_t{(th - 1) * L.stride + L.k} * ((tw - 1) * L.stride + L.k);
  return std::int64_t{L.cin - 1} * channel_pitch(plane, p) + plane;
}

ConvPlan plan_conv(const ir::ConvLayer& L, int H, int W, const SystolicParams& p) {
  ConvPlan c;
  c.OH = L.out_h(H), c.OW = L.out_w(W);
  need(c.OH > 0 && c.OW > 0, fmt::format("IR layer '{}': input {}x{} is too small", L.name, H, W));
  c.R = L.cin * L.k * L.k;
  c.RT = (c.R + p.lanes() - 1) / p.lanes();
  c.CT = (L.cout + p.cols - 1) / p.cols;
  const std::int64_t pmax = p.acc_per_bank();
  c.tw = static_cast<int>(std::min<std::int64_t>(c.OW, pmax));
  c.th = static_cast<int>(std::min<std::int64_t>(c.OH, pmax / c.tw));
  while (footprint_bytes(L, c.th, c.tw, p) > p.input_bytes()) {
    if (c.th > 1)
      --c.th;
    else if (c.tw > 1)
      --c.tw;
    else
      throw std::invalid_argument(fmt::format(
          "IR layer '{}': one output pixel needs {} input bytes (cin {} x k {} x k), the input memory "
          "holds {} (mpbr.ir.input_banks x input_bank_bytes)",
          L.name, footprint_bytes(L, 1, 1, p), L.cin, L.k, p.input_bytes()));
  }
  for (int oy = 0; oy < c.OH; oy += c.th)
    for (int ox = 0; ox < c.OW; ox += c.tw)
      c.tiles.push_back({oy, std::min(c.th, c.OH - oy), ox, std::min(c.tw, c.OW - ox)});
  const std::int64_t wtiles = std::int64_t{c.RT} * c.CT;  // words per WMEM (one per tile per row)
  c.weights_fit = wtiles <= p.wmem_words();
  c.weight_chunks = static_cast<int>((wtiles + p.wmem_words() - 1) / p.wmem_words());
  return c;
}

// One spatial tile's input footprint as loaded into the input memory (CHW, clipped to the
// image; padding is generated as zeros, never stored).
struct Footprint {
  int fy0 = 0, fx0 = 0, fh = 0, fw = 0;
  std::int64_t pitch = 0;  // bytes between channel planes
  std::vector<std::int8_t> bytes;
};

// Per-layer execution state shared by the two fidelities.
class ConvExec {
 public:
  ConvExec(const ir::ConvLayer& L, const ConvPlan& plan, const SystolicParams& p, IrLayerStats& st)
      : L_(L), plan_(plan), p_(p), st_(st) {}

  // Input byte of reduction element j for output pixel (oy, ox); false for padding.
  bool address(const Footprint& f, int j, int oy, int ox, std::uint64_t& addr) const {
    const int kk = L_.k * L_.k;
    const int ci = j / kk, ky = (j % kk) / L_.k, kx = j % L_.k;
    const int iy = oy * L_.stride - L_.pad + ky, ix = ox * L_.stride - L_.pad + kx;
    if (iy < 0 || ix < 0 || iy >= in_h_ || ix >= in_w_) return false;
    addr = u64(ci) * u64(f.pitch) + u64(iy - f.fy0) * u64(f.fw) + u64(ix - f.fx0);
    return true;
  }
  void set_input(int h, int w) { in_h_ = h, in_w_ = w; }
  std::int8_t weight(int co, int j) const { return L_.weights[sz(co) * sz(plan_.R) + sz(j)]; }

  // Analytic pass: the same sums in the same order, the closed-form cycle count.
  void pass_lt(const Footprint& f, const Tile& t, int u, int rt, std::vector<Acc32>& acc) {
    const int P = t.oh * t.ow, lanes = p_.lanes();
    const int co0 = u * p_.cols, nc = std::min(p_.cols, L_.cout - co0);
    const int j0 = rt * lanes, nj = std::min(lanes, plan_.R - j0);
    const std::uint64_t wb = u64(p_.input_width_bits / 8);
    std::vector<std::int64_t> lane_word(sz(lanes), -1);  // each lane's one-word input buffer
    std::vector<std::int8_t> x(sz(lanes));
    for (int pi = 0; pi < P; ++pi) {
      const int oy = t.oy0 + pi / t.ow, ox = t.ox0 + pi % t.ow;
      for (int l = 0; l < nj; ++l) {
        std::uint64_t a = 0;
        if (!address(f, j0 + l, oy, ox, a)) {
          x[sz(l)] = 0;
          continue;
        }
        if (lane_word[sz(l)] != static_cast<std::int64_t>(a / wb)) {
          lane_word[sz(l)] = static_cast<std::int64_t>(a / wb);
          ++st_.pamem_reads;
        }
        x[sz(l)] = f.bytes[sz(static_cast<std::int64_t>(a))];
      }
      for (int c = 0; c < nc; ++c) {
        std::int32_t psum = 0;  // flows down column c: row 0 first
        for (int l = 0; l < nj; ++l) psum += std::int32_t{weight(co0 + c, j0 + l)} * x[sz(l)];
        accumulate(acc, c, pi, rt, psum);
      }
    }
  }

  // Cycle-stepped passes rt0..rt1-1 streamed back to back (one pass unless overlap_passes):
  // PE registers, the skewed wavefront, lane fetches over the banks. Item q of the stream is
  // pixel q % P of reduction tile rt0 + q / P; a PE uses the weights of the tile its item
  // belongs to (with overlap, shadow registers switch as the first item of a tile arrives).
  void pass_cycle(SramBanks& pamem, const Footprint& f, const Tile& t, int u, int rt0, int rt1,
                  std::vector<Acc32>& acc) {
    const int R = p_.rows, C = p_.cols, M = p_.macs_per_pe, P = t.oh * t.ow, NT = rt1 - rt0;
    const int Q = NT * P, lanes = R * M;
    const int co0 = u * C, nc = std::min(C, L_.cout - co0);
    auto j0_of = [&](int rt) { return rt * p_.lanes(); };
    auto nj_of = [&](int rt) { return std::min(p_.lanes(), plan_.R - j0_of(rt)); };
    const std::uint64_t wb = u64(p_.input_width_bits / 8);
    // Stationary weights per tile (zero where the tile is partial: those lanes are input-gated).
    std::vector<std::int8_t> w(sz(NT * R * C * M), 0);
    for (int i = 0; i < NT; ++i)
      for (int r = 0; r < R; ++r)
        for (int c = 0; c < nc; ++c)
          for (int m = 0; m < M; ++m)
            if (r * M + m < nj_of(rt0 + i))
              w[sz(((i * R + r) * C + c) * M + m)] = weight(co0 + c, j0_of(rt0 + i) + r * M + m);
    st_.cycles += u64(p_.wmem_latency);
    struct Reg {
      int item = -1;
      std::int32_t psum = 0;
      std::array<std::int8_t, 4> x{};
    };
    std::vector<Reg> cur(sz(R * C)), nxt(sz(R * C));
    // Each lane's word stream: the distinct words its items need, in order, and for every item
    // the index of its word in that stream (-1: padding or an unused lane, a generated zero).
    std::vector<std::vector<std::uint64_t>> words(sz(lanes));
    std::vector<std::vector<int>> word_of(sz(lanes), std::vector<int>(sz(Q), -1));
    std::vector<std::vector<std::uint32_t>> byte_of(sz(lanes), std::vector<std::uint32_t>(sz(Q), 0));
    for (int l = 0; l < lanes; ++l) {
      int last_rt = -1;  // a lane's buffer starts empty in every pass, as in pass_lt
      for (int q = 0; q < Q; ++q) {
        const int rt = rt0 + q / P, pi = q % P;
        std::uint64_t a = 0;
        if (l >= nj_of(rt) || !address(f, j0_of(rt) + l, t.oy0 + pi / t.ow, t.ox0 + pi % t.ow, a)) continue;
        auto& ws = words[sz(l)];
        if (ws.empty() || ws.back() != a / wb || rt != last_rt) ws.push_back(a / wb);
        last_rt = rt;
        word_of[sz(l)][sz(q)] = static_cast<int>(ws.size()) - 1;
        byte_of[sz(l)][sz(q)] = static_cast<std::uint32_t>(a % wb);
      }
    }
    // The lane FIFOs: word indices [used, fetched) are held; a lane may run `depth` words ahead.
    const int depth = p_.input_fifo_words;
    std::vector<int> fetched(sz(lanes), 0), used(sz(lanes), 0);
    std::vector<std::vector<std::array<std::uint8_t, 8>>> fifo(sz(lanes));
    for (int l = 0; l < lanes; ++l) fifo[sz(l)].resize(words[sz(l)].size());
    std::vector<SramAccess> req;
    std::vector<int> req_lane;
    auto need_of = [&](int l, std::int64_t tau) {
      const std::int64_t q = tau - l / M;  // the item lane l's row injects this step
      return (q >= 0 && q < Q) ? word_of[sz(l)][sz(q)] : -1;
    };
    const std::int64_t steps = std::int64_t{Q} + R + C - 1;
    for (std::int64_t tau = 0; tau < steps; ++tau) {
      for (;;) {
        bool ready = true;
        for (int l = 0; l < lanes; ++l) {
          const int need = need_of(l, tau);
          if (need >= 0) used[sz(l)] = need;
          if (need >= fetched[sz(l)]) ready = false;
        }
        // Every lane with room in its FIFO asks for its next word; the banks serve what they can.
        req.clear(), req_lane.clear();
        for (int l = 0; l < lanes; ++l) {
          const int nw = fetched[sz(l)];
          if (nw >= static_cast<int>(words[sz(l)].size()) || nw - used[sz(l)] >= depth) continue;
          req.push_back({l / M, words[sz(l)][sz(nw)] * wb, false});
          req_lane.push_back(l);
        }
        if (!req.empty()) {
          const SramCycleResult res = pamem.cycle(req);
          for (std::size_t i = 0; i < req.size(); ++i) {
            if (!res.served[i]) continue;
            const auto l = sz(req_lane[i]);
            auto& slot = fifo[l][sz(fetched[l])];
            for (std::uint64_t b = 0; b < wb && b < 8; ++b) slot[b] = pamem.data()[req[i].addr + b];
            ++fetched[l];
            ++st_.pamem_reads;
          }
        }
        // A word served this cycle is usable this cycle (the fetch is one pixel ahead of the MAC).
        if (!ready) {
          ready = true;
          for (int l = 0; l < lanes; ++l)
            if (need_of(l, tau) >= fetched[sz(l)]) ready = false;
        }
        if (ready) break;
        ++st_.cycles, ++st_.stall_cycles;  // the whole array holds for a cycle
      }
      // Bottom of each column: last step's sums into the OMEM accumulators.
      for (int c = 0; c < nc; ++c) {
        const Reg& b = cur[sz((R - 1) * C + c)];
        if (b.item >= 0) accumulate(acc, c, b.item % P, rt0 + b.item / P, b.psum);
      }
      // Every PE at once, from the previous step's registers.
      for (int r = 0; r < R; ++r)
        for (int c = 0; c < C; ++c) {
          Reg& n = nxt[sz(r * C + c)];
          if (c == 0) {
            const std::int64_t q = tau - r;
            n.item = (q >= 0 && q < Q) ? static_cast<int>(q) : -1;
            if (n.item >= 0)
              for (int m = 0; m < M; ++m) {
                const auto l = sz(r * M + m);
                const int wi = word_of[l][sz(n.item)];
                n.x[sz(m)] = wi >= 0 ? static_cast<std::int8_t>(fifo[l][sz(wi)][byte_of[l][sz(n.item)]]) : std::int8_t{0};
              }
          } else {
            const Reg& left = cur[sz(r * C + c - 1)];
            n.item = left.item;
            n.x = left.x;
          }
          if (n.item < 0) continue;
          std::int32_t in = 0;
          if (r > 0) {
            const Reg& up = cur[sz((r - 1) * C + c)];
            if (up.item != n.item)
              throw std::logic_error(fmt::format("systolic wavefront out of step at PE ({}, {})", r, c));
            in = up.psum;
          }
          const std::int8_t* wt = w.data() + sz(((n.item / P * R + r) * C + c) * M);
          for (int m = 0; m < M; ++m) in += std::int32_t{wt[m]} * n.x[sz(m)];
          n.psum = in;
        }
      std::swap(cur, nxt);
      ++st_.cycles;
    }
  }

  // Cycles of `n` passes of P pixels: each pays its weight load and fill/drain, or, with
  // overlap_passes, the group pays them once.
  std::uint64_t group_cycles(int P, int n) const {
    const std::uint64_t fill = u64(p_.wmem_latency) + u64(p_.rows) + u64(p_.cols) - 1;
    return p_.overlap_passes ? fill + u64(n) * u64(P) : u64(n) * (fill + u64(P));
  }



 private:
  void accumulate(std::vector<Acc32>& acc, int c, int pi, int rt, std::int32_t psum) {
    Acc32& a = acc[sz(c) * sz(p_.acc_per_bank()) + sz(pi)];
    if (rt == 0) {
      a.set(L_.bias[sz(current_co0_ + c)]);
    } else {
      ++st_.omem_reads;
    }
    a.add(psum);
    ++st_.omem_writes;
  }

 public:
  int current_co0_ = 0;

 private:
  const ir::ConvLayer& L_;
  const ConvPlan& plan_;
  const SystolicParams& p_;
  IrLayerStats& st_;
  int in_h_ = 0, in_w_ = 0;
};

void run_conv(const ir::ConvLayer& L, int src, Tensors& T, ir::QTensor& out, const SystolicParams& p, bool stepped,
              IrLayerStats& st) {
  const int H = T.h(src), W = T.w(src);
  const ConvPlan plan = plan_conv(L, H, W, p);
  st.cin = L.cin, st.cout = L.cout, st.k = L.k, st.stride = L.stride;
  st.in_h = H, st.in_w = W, st.out_h = plan.OH, st.out_w = plan.OW;
  st.macs = L.macs(H, W);
  st.spatial_tiles = static_cast<int>(plan.tiles.size());
  st.tile_h = plan.th, st.tile_w = plan.tw, st.cout_tiles = plan.CT, st.red_tiles = plan.RT;
  out.c = L.cout, out.h = plan.OH, out.w = plan.OW, out.scale = L.out_scale;
  out.data.assign(out.size(), 0);

  ConvExec ex(L, plan, p, st);
  ex.set_input(H, W);
  SramParams sp = SramParams::defaults(SramKind::Pamem);
  sp.bytes = p.input_bytes(), sp.banks = p.input_banks, sp.width_bits = p.input_width_bits, sp.ports = p.input_ports;
  sp.latency = 1;
  sp.merge_reads = p.input_merge_reads;
  SramBanks pamem(sp, "ir_input");
  std::vector<Acc32> acc(sz(p.cols) * sz(p.acc_per_bank()));
  const std::uint64_t in_word = u64(p.input_width_bits / 8);
  const std::uint64_t weight_bytes = L.weights.size() + sz(L.cout) * 9;  // + bias, mult, shift
  std::uint64_t in_once = 0;

  for (const Tile& t : plan.tiles) {
    // Load the footprint (through any upsample/concat views).
    Footprint f;
    const int iy0 = t.oy0 * L.stride - L.pad, iy1 = (t.oy0 + t.oh - 1) * L.stride - L.pad + L.k;
    const int ix0 = t.ox0 * L.stride - L.pad, ix1 = (t.ox0 + t.ow - 1) * L.stride - L.pad + L.k;
    f.fy0 = std::max(0, iy0), f.fx0 = std::max(0, ix0);
    f.fh = std::min(H, iy1) - f.fy0, f.fw = std::min(W, ix1) - f.fx0;
    f.pitch = channel_pitch(std::int64_t{f.fh} * f.fw, p);
    f.bytes.assign(sz(L.cin - 1) * sz(f.pitch) + sz(f.fh) * sz(f.fw), 0);
    for (int ci = 0; ci < L.cin; ++ci)
      for (int y = 0; y < f.fh; ++y)
        for (int x = 0; x < f.fw; ++x)
          f.bytes[sz(ci) * sz(f.pitch) + sz(y) * sz(f.fw) + sz(x)] = T.fetch(src, ci, f.fy0 + y, f.fx0 + x);
    st.pamem_writes += u64(L.cin) * ((u64(f.fh) * u64(f.fw) + in_word - 1) / in_word);
    in_once += T.source_bytes(src, 0, L.cin, f.fy0, f.fy0 + f.fh, f.fx0, f.fx0 + f.fw);
    if (stepped) std::copy(f.bytes.begin(), f.bytes.end(), reinterpret_cast<std::int8_t*>(pamem.data()));

    for (int u = 0; u < plan.CT; ++u) {
      const int co0 = u * p.cols, nc = std::min(p.cols, L.cout - co0);
      ex.current_co0_ = co0;
      for (int rt = 0; rt < plan.RT; ++rt) {
        const int nj = std::min(p.lanes(), plan.R - rt * p.lanes());
        st.wmem_reads += u64((nj + p.macs_per_pe - 1) / p.macs_per_pe);  // one word per used row
        ++st.passes;
        st.stream_cycles += u64(t.oh) * u64(t.ow);
        if (!stepped) ex.pass_lt(f, t, u, rt, acc);
      }
      if (!stepped) {
        st.cycles += ex.group_cycles(t.oh * t.ow, plan.RT);
      } else if (p.overlap_passes) {
        ex.pass_cycle(pamem, f, t, u, 0, plan.RT, acc);
      } else {
        for (int rt = 0; rt < plan.RT; ++rt) ex.pass_cycle(pamem, f, t, u, rt, rt + 1, acc);
      }
      // Requantise (the column's multiplier and shifter) and write the INT8 outputs.
      st.cycles += u64(p.requant_cycles);
      const int P = t.oh * t.ow;
      for (int c = 0; c < nc; ++c) {
        const int co = co0 + c;
        const std::int64_t m = L.mult[sz(co)];
        const int s = L.shift[sz(co)];
        for (int pi = 0; pi < P; ++pi) {
          const int oy = t.oy0 + pi / t.ow, ox = t.ox0 + pi % t.ow;
          const Acc32& a = acc[sz(c) * sz(p.acc_per_bank()) + sz(pi)];
          if (a.wraps != 0)
            throw std::overflow_error(fmt::format(
                "IR layer '{}': accumulator overflow at output ({}, {}, {}): the 32-bit OMEM accumulator "
                "wrapped {} time(s)",
                L.name, co, oy, ox, a.wraps));
          std::int64_t y = (std::int64_t{a.v} * m + (std::int64_t{1} << (s - 1))) >> s;
          if (L.relu) y = std::max<std::int64_t>(y, 0);
          y = std::clamp<std::int64_t>(y, -128, 127);
          out.data[(sz(co) * sz(out.h) + sz(oy)) * sz(out.w) + sz(ox)] = static_cast<std::int8_t>(y);
        }
        st.omem_writes += (u64(P) + 3) / 4;  // packed INT8 results, then scanned out
      }
    }
  }
  // Off-chip traffic: the cheaper of the two loop orders (results are the same: each output's
  // accumulation order is bias, then reduction tiles in order).
  const std::uint64_t n_sp = plan.tiles.size();
  const std::uint64_t spatial_outer_w = plan.weights_fit ? weight_bytes : n_sp * weight_bytes;
  const std::uint64_t weights_outer_in = u64(plan.weight_chunks) * in_once;
  if (plan.weights_fit || in_once + spatial_outer_w <= weights_outer_in + weight_bytes) {
    st.loop_order = "spatial-outer";
    st.offchip_in_bytes = in_once;
    st.offchip_weight_bytes = spatial_outer_w;
  } else {
    st.loop_order = "weights-outer";
    st.offchip_in_bytes = weights_outer_in;
    st.offchip_weight_bytes = weight_bytes;
  }
  const std::uint64_t wmem_fills = st.loop_order == "spatial-outer" && !plan.weights_fit ? n_sp : 1;
  st.wmem_writes = wmem_fills * u64(p.rows) * u64(plan.RT) * u64(plan.CT);
  st.offchip_out_bytes = out.size();
}

Activity layer_activity(const IrLayerStats& st, const SystolicParams& p) {
  Activity a;
  a.cycles = st.cycles;
  a[Unit::IrMac] = u64(st.macs);
  a[Unit::Wmem] = st.wmem_reads + st.wmem_writes;
  a[Unit::Omem] = st.omem_writes;  // a read-modify-write is one port cycle
  a[Unit::Pamem] = st.pamem_reads + st.pamem_writes;
  a[Unit::Clock] = u64(p.rows) * u64(p.cols) * st.cycles;
  return a;
}

// What IR mode would also spend without clock and input gating: the RT-only logic toggling.
Activity ungated_extra(std::uint64_t cycles, const SystolicParams& p, double activity) {
  Activity a;
  a.cycles = cycles;
  const double pes = static_cast<double>(p.rows * p.cols), cyc = static_cast<double>(cycles);
  a[Unit::Pcu] = static_cast<std::uint64_t>(activity * pes * cyc);
  a[Unit::Objmem] = static_cast<std::uint64_t>(activity * pes * cyc);
  a[Unit::Sched] = static_cast<std::uint64_t>(activity * cyc);
  return a;
}

}  // namespace

SystolicParams SystolicParams::declare(tlm::ParamRegistry& reg, const std::string& prefix, int rows, int cols) {
  SystolicParams p;
  p.rows = rows, p.cols = cols;
  const std::string pre = prefix + ".";
  auto geti = [&](const std::string& n, std::int64_t def, std::int64_t lo, std::int64_t hi, const char* unit,
                  const std::string& d) { return reg.get_int(pre + n, def, lo, hi, unit, d); };
  p.input_banks = static_cast<int>(geti("input_banks", p.input_banks, 1, 64, "banks",
                                        "PAMEM banks reused as IR input memory ('PAMEM banks are reconfigured as "
                                        "input MEM banks', Mobile-PBR JSSC 2025 Sec. III-A; count assumed, = "
                                        "mpbr.pamem.banks)"));
  p.input_bank_bytes = geti("input_bank_bytes", p.input_bank_bytes, 64, std::int64_t{1} << 24, "bytes",
                            "bytes per input bank (assumed: 64 kB PAMEM / 8 banks, docs/mpbr-pe.md)");
  p.input_width_bits = static_cast<int>(geti("input_width_bits", p.input_width_bits, 8, 64, "bits",
                                             "input bank word (assumed 32 bit, = mpbr.pamem.width_bits)"));
  p.input_ports = static_cast<int>(
      geti("input_ports", p.input_ports, 1, 8, "ports", "ports per input bank (assumed 1: single-port SRAM)"));
  p.input_merge_reads = reg.get_bool(pre + "input_merge_reads", p.input_merge_reads,
                                     "lanes that need the same input word in one cycle share one bank access (a "
                                     "broadcast; assumed: the paper's 'double input' fetch is not detailed)");
  p.input_fifo_words = static_cast<int>(geti("input_fifo_words", p.input_fifo_words, 1, 64, "words",
                                             "input FIFO per MAC lane: words fetched ahead of use (assumed 4; "
                                             "absorbs bank conflicts)"));
  p.input_skew = reg.get_bool(pre + "input_skew", p.input_skew,
                              "lay channel planes out one bank apart in the input memory so that lanes "
                              "reading consecutive channels do not collide (assumed: the layout is not "
                              "published)");
  p.wmem_bytes = geti("wmem_bytes", p.wmem_bytes, 16, std::int64_t{1} << 20, "bytes",
                      "WMEM per PE row ('each PE row shares the same WMEM', Sec. III-A; 2 kB assumed, "
                      "docs/mpbr-pe.md)");
  p.wmem_width_bits = static_cast<int>(geti("wmem_width_bits", p.wmem_width_bits, 16, 1024, "bits",
                                            "WMEM word: one row's weights for a tile (assumed 128 bit >= 6 PEs x "
                                            "2 x 8 bit)"));
  p.wmem_latency = static_cast<int>(geti("wmem_latency", p.wmem_latency, 0, 64, "cycles",
                                         "cycles to load a tile's stationary weights (assumed 1: one WMEM "
                                         "word per row, all rows at once)"));
  p.omem_bank_bytes = geti("omem_bank_bytes", p.omem_bank_bytes, 16, std::int64_t{1} << 24, "bytes",
                           "OMEM accumulator bank per column (assumed: 24 kB OMEM / 6 columns, 1R1W)");
  p.requant_cycles = static_cast<int>(geti("requant_cycles", p.requant_cycles, 0, 64, "cycles",
                                           "pipeline latency of the column requantiser (assumed 2: multiply, "
                                           "shift/clamp)"));
  p.overlap_passes = reg.get_bool(pre + "overlap_passes", p.overlap_passes,
                                  "double-buffered (shadow) weight registers: consecutive reduction-tile passes "
                                  "stream back to back (assumed off: the paper does not say)");
  p.ungated_activity = reg.get_double(pre + "ungated_activity", p.ungated_activity, 0.0, 1.0, "",
                                      "without clock/input gating, the RT-only PCU/OBJMEM/scheduler burn this "
                                      "fraction of their RT energy per cycle in IR mode (assumed; the paper "
                                      "gives only the result, ~32 % saved, Sec. IV-B)");
  p.rt_reload_bytes = geti("rt_reload_bytes", p.rt_reload_bytes, 0, std::int64_t{1} << 30, "bytes",
                           "bytes scanned into PAMEM at the IR->RT switch (assumed: all 64 kB of PAMEM; "
                           "'PA maps from IR are reloaded to PAMEM', Sec. III-B)");
  p.supply_v = reg.get_double(pre + "supply_v", p.supply_v, facts::kVddMin, facts::kVddMax, "V",
                              "supply in IR mode (0.9 V nominal, Sec. V-A)");
  p.validate();
  return p;
}

void SystolicParams::validate() const {
  need(rows >= 1 && cols >= 1, fmt::format("mpbr.ir: array {}x{} must be at least 1x1", rows, cols));
  need(macs_per_pe >= 1 && macs_per_pe <= 4, fmt::format("mpbr.ir: macs_per_pe = {} (valid 1-4)", macs_per_pe));
  need(acc_bits == 32, fmt::format("mpbr.ir: acc_bits = {} (the model implements the published 32)", acc_bits));
  need(input_banks >= 1 && input_ports >= 1, "mpbr.ir: input_banks and input_ports must be >= 1");
  need(input_fifo_words >= 1, fmt::format("mpbr.ir.input_fifo_words = {} (valid >= 1)", input_fifo_words));
  need(input_width_bits % 8 == 0 && input_width_bits >= 8 && input_width_bits <= 64,
       fmt::format("mpbr.ir.input_width_bits = {} (a multiple of 8, 8-64)", input_width_bits));
  need(wmem_width_bits >= 8 * cols * macs_per_pe,
       fmt::format("mpbr.ir.wmem_width_bits = {}: a WMEM word must hold a row's {} weights ({} bits)",
                   wmem_width_bits, cols * macs_per_pe, 8 * cols * macs_per_pe));
  need(input_bank_bytes % (input_width_bits / 8) == 0,
       fmt::format("mpbr.ir.input_bank_bytes = {} is not a whole number of {}-bit words", input_bank_bytes,
                   input_width_bits));
  need(wmem_bytes >= wmem_width_bits / 8, "mpbr.ir.wmem_bytes: smaller than one word");
  need(omem_bank_bytes >= 4, "mpbr.ir.omem_bank_bytes: smaller than one accumulator");
  need(wmem_latency >= 0 && requant_cycles >= 0, "mpbr.ir: latencies must be >= 0");
}

IrRun run_network(const ir::Network& net, const ir::QTensor& input, const SystolicParams& p, Fidelity fid) {
  p.validate();
  net.validate();
  need(input.c == 3, fmt::format("IR network: input has {} channels, expected 3", input.c));
  need(input.h > 0 && input.w > 0 && input.data.size() == input.size(),
       fmt::format("IR network: input {}x{}x{} holds {} bytes", input.c, input.h, input.w, input.data.size()));
  const bool stepped = fid == Fidelity::At || fid == Fidelity::Cycle;
  const PowerModel pm(p.power);
  // The IR clock at the supply: mpbr.clock.ir at 0.9 V, the V-f law's f_max below it.
  const double hz = std::floor(pm.max_hz(Mode::Ir, p.supply_v));
  IrRun run;
  run.fidelity = fid;
  Tensors T(net, input);
  T.set_dims(0, input.c, input.h, input.w);
  Activity total;
  for (std::size_t i = 1; i < net.nodes.size(); ++i) {
    const ir::Node& n = net.nodes[i];
    IrLayerStats st;
    st.name = n.name;
    const int ni = static_cast<int>(i);
    switch (n.kind) {
      case ir::Node::Kind::Conv: {
        st.kind = "conv";
        const ir::ConvLayer& L = net.layers[sz(n.layer)];
        run_conv(L, n.a, T, T.at(i), p, stepped, st);
        T.set_dims(ni, T.at(i).c, T.at(i).h, T.at(i).w);
        break;
      }
      case ir::Node::Kind::Upsample2x:
        st.kind = "upsample2x";
        T.set_dims(ni, T.c(n.a), T.h(n.a) * 2, T.w(n.a) * 2);
        break;
      case ir::Node::Kind::Concat:
        st.kind = "concat";
        need(T.h(n.a) == T.h(n.b) && T.w(n.a) == T.w(n.b),
             fmt::format("IR node {} '{}': concatenated sizes differ ({}x{} and {}x{})", i, n.name, T.h(n.a),
                         T.w(n.a), T.h(n.b), T.w(n.b)));
        T.set_dims(ni, T.c(n.a) + T.c(n.b), T.h(n.a), T.w(n.a));
        break;
      case ir::Node::Kind::Input:
        break;
    }
    if (st.kind != "conv") {
      st.cin = n.kind == ir::Node::Kind::Concat ? T.c(n.a) + T.c(n.b) : T.c(n.a);
      st.cout = T.c(ni), st.in_h = T.h(n.a), st.in_w = T.w(n.a), st.out_h = T.h(ni), st.out_w = T.w(ni);
      st.loop_order = "fused into the consumer's input load";
    }
    st.activity = layer_activity(st, p);
    st.seconds = static_cast<double>(st.cycles) / hz;
    st.utilisation = st.cycles ? static_cast<double>(st.macs) /
                                     (static_cast<double>(p.rows * p.cols * p.macs_per_pe) * static_cast<double>(st.cycles))
                               : 0.0;
    st.tile_fill = st.stream_cycles ? static_cast<double>(st.macs) /
                                          (static_cast<double>(p.rows * p.cols * p.macs_per_pe) *
                                           static_cast<double>(st.stream_cycles))
                                    : 0.0;
    st.energy_j = st.cycles ? pm.energy_j(st.activity, Mode::Ir, p.supply_v, hz) : 0.0;
    for (std::size_t u = 0; u < kUnits; ++u) total.events[u] += st.activity.events[u];
    total.cycles += st.cycles;
    run.macs += st.macs, run.cycles += st.cycles, run.stall_cycles += st.stall_cycles;
    run.energy_j += st.energy_j;
    run.offchip_bytes += st.offchip_bytes();
    run.layers.push_back(std::move(st));
  }
  // The output: a conv's tensor, or a view materialised through the loader's address map.
  const int o = net.output;
  if (net.nodes[sz(o)].kind == ir::Node::Kind::Conv) {
    run.output = T.at(sz(o));
  } else {
    ir::QTensor& out = run.output;
    out.c = T.c(o), out.h = T.h(o), out.w = T.w(o);
    out.scale = input.scale;
    for (int j = o; net.nodes[sz(j)].kind != ir::Node::Kind::Input;) {  // a view keeps its source's scale
      const ir::Node& nd = net.nodes[sz(j)];
      if (nd.kind == ir::Node::Kind::Conv) {
        out.scale = net.layers[sz(nd.layer)].out_scale;
        break;
      }
      j = nd.a;
    }
    out.data.resize(out.size());
    for (int c = 0; c < out.c; ++c)
      for (int y = 0; y < out.h; ++y)
        for (int x = 0; x < out.w; ++x)
          out.data[(sz(c) * sz(out.h) + sz(y)) * sz(out.w) + sz(x)] = T.fetch(o, c, y, x);
    run.offchip_bytes += T.source_bytes(o, 0, out.c, 0, out.h, 0, out.w);
  }
  run.seconds = static_cast<double>(run.cycles) / hz;
  run.utilisation = run.cycles ? static_cast<double>(run.macs) / (static_cast<double>(p.rows * p.cols * p.macs_per_pe) *
                                                                  static_cast<double>(run.cycles))
                               : 0.0;
  if (run.cycles) {
    run.power_mw = run.energy_j / run.seconds * 1e3;
    const Activity extra1 = ungated_extra(run.cycles, p, 1.0);
    double e_extra1 = 0;  // switching energy of the RT-only logic at activity 1
    for (std::size_t u = 0; u < kUnits; ++u)
      e_extra1 += static_cast<double>(extra1.events[u]) * p.power.energy_pj[u] * 1e-12;
    const double s = p.supply_v / p.power.v_nominal;
    e_extra1 *= s * s;
    const double e_ungated = run.energy_j + p.ungated_activity * e_extra1;
    run.ungated_power_mw = e_ungated / run.seconds * 1e3;
    run.gating_saving = 1.0 - run.energy_j / e_ungated;
    run.ungated_activity_for_published =
        e_extra1 > 0 ? (run.energy_j / (1.0 - facts::kIrClockGatingSaving) - run.energy_j) / e_extra1 : 0.0;
  }
  run.offchip_seconds = p.io.transfer_time(run.offchip_bytes).to_seconds();
  IrModeSwitch& ms = run.mode_switch;
  ms.out_bytes = run.output.size();
  ms.in_bytes = u64(p.rt_reload_bytes);
  ms.scan_words = p.io.words(ms.out_bytes) + p.io.words(ms.in_bytes);
  ms.seconds = p.io.transfer_time(ms.out_bytes).to_seconds() + p.io.transfer_time(ms.in_bytes).to_seconds();
  ms.ir_cycles = static_cast<std::uint64_t>(ms.seconds * hz + 0.5);
  return run;
}

nlohmann::json to_json(const IrRun& r) {
  nlohmann::json layers = nlohmann::json::array();
  for (const IrLayerStats& l : r.layers)
    layers.push_back({{"name", l.name},
                      {"kind", l.kind},
                      {"cin", l.cin},
                      {"cout", l.cout},
                      {"k", l.k},
                      {"stride", l.stride},
                      {"in", {l.in_h, l.in_w}},
                      {"out", {l.out_h, l.out_w}},
                      {"macs", l.macs},
                      {"cycles", l.cycles},
                      {"stall_cycles", l.stall_cycles},
                      {"utilisation", l.utilisation},
                      {"spatial_tiles", l.spatial_tiles},
                      {"tile", {l.tile_h, l.tile_w}},
                      {"cout_tiles", l.cout_tiles},
                      {"reduction_tiles", l.red_tiles},
                      {"passes", l.passes},
                      {"stream_cycles", l.stream_cycles},
                      {"tile_fill", l.tile_fill},
                      {"wmem_reads", l.wmem_reads},
                      {"wmem_writes", l.wmem_writes},
                      {"pamem_reads", l.pamem_reads},
                      {"pamem_writes", l.pamem_writes},
                      {"omem_reads", l.omem_reads},
                      {"omem_writes", l.omem_writes},
                      {"offchip_in_bytes", l.offchip_in_bytes},
                      {"offchip_weight_bytes", l.offchip_weight_bytes},
                      {"offchip_out_bytes", l.offchip_out_bytes},
                      {"loop_order", l.loop_order},
                      {"seconds", l.seconds},
                      {"energy_j", l.energy_j}});
  return {{"fidelity", to_string(r.fidelity)},
          {"macs", r.macs},
          {"cycles", r.cycles},
          {"stall_cycles", r.stall_cycles},
          {"seconds", r.seconds},
          {"utilisation", r.utilisation},
          {"energy_j", r.energy_j},
          {"power_mw", r.power_mw},
          {"ungated_power_mw", r.ungated_power_mw},
          {"gating_saving", r.gating_saving},
          {"ungated_activity_for_published", r.ungated_activity_for_published},
          {"offchip_bytes", r.offchip_bytes},
          {"offchip_seconds", r.offchip_seconds},
          {"mode_switch",
           {{"out_bytes", r.mode_switch.out_bytes},
            {"in_bytes", r.mode_switch.in_bytes},
            {"scan_words", r.mode_switch.scan_words},
            {"seconds", r.mode_switch.seconds},
            {"ir_cycles", r.mode_switch.ir_cycles}}},
          {"layers", layers}};
}

}  // namespace rtlm::mpbr
