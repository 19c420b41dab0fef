#include "firmware/mpbr/ir_layer.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::mpbr::ir {

namespace {

std::size_t sz(int v) { return static_cast<std::size_t>(v); }

}  // namespace

QTensor conv_int8(const ConvLayer& L, const QTensor& in) {
  if (in.c != L.cin)
    throw std::invalid_argument(fmt::format("IR layer '{}': input has {} channels, layer takes {}", L.name, in.c, L.cin));
  QTensor out;
  out.c = L.cout;
  out.h = L.out_h(in.h);
  out.w = L.out_w(in.w);
  out.scale = L.out_scale;
  if (out.h <= 0 || out.w <= 0)
    throw std::invalid_argument(fmt::format("IR layer '{}': input {}x{} is too small", L.name, in.h, in.w));
  out.data.resize(out.size());
  constexpr std::int64_t kAccMin = std::numeric_limits<std::int32_t>::min();
  constexpr std::int64_t kAccMax = std::numeric_limits<std::int32_t>::max();
  const int k = L.k;
  for (int co = 0; co < L.cout; ++co) {
    const std::int8_t* wco = L.weights.data() + sz(co) * sz(L.cin) * sz(k) * sz(k);
    const std::int64_t m = L.mult[sz(co)];
    const int s = L.shift[sz(co)];
    const std::int64_t round = std::int64_t{1} << (s - 1);
    for (int oy = 0; oy < out.h; ++oy)
      for (int ox = 0; ox < out.w; ++ox) {
        std::int64_t acc = L.bias[sz(co)];
        const int iy0 = oy * L.stride - L.pad, ix0 = ox * L.stride - L.pad;
        for (int ci = 0; ci < L.cin; ++ci) {
          const std::int8_t* w = wco + sz(ci) * sz(k) * sz(k);
          const std::int8_t* plane = in.data.data() + sz(ci) * sz(in.h) * sz(in.w);
          for (int ky = 0; ky < k; ++ky) {
            const int iy = iy0 + ky;
            if (iy < 0 || iy >= in.h) continue;
            const std::int8_t* row = plane + sz(iy) * sz(in.w);
            for (int kx = 0; kx < k; ++kx) {
              const int ix = ix0 + kx;
              if (ix < 0 || ix >= in.w) continue;
              acc += std::int64_t{w[ky * k + kx]} * row[ix];
            }
          }
        }
        if (acc < kAccMin || acc > kAccMax)
          throw std::overflow_error(fmt::format(
              "IR layer '{}': accumulator overflow at output ({}, {}, {}): {} does not fit 32 bits", L.name, co, oy,
              ox, acc));
        std::int64_t y = (acc * m + round) >> s;
        if (L.relu) y = std::max<std::int64_t>(y, 0);
        y = std::clamp<std::int64_t>(y, -128, 127);
        out.data[(sz(co) * sz(out.h) + sz(oy)) * sz(out.w) + sz(ox)] = static_cast<std::int8_t>(y);
      }
  }
  return out;
}

QTensor upsample2x(const QTensor& in) {
  QTensor out{in.c, in.h * 2, in.w * 2, in.scale, {}};
  out.data.resize(out.size());
  for (int c = 0; c < out.c; ++c)
    for (int y = 0; y < out.h; ++y)
      for (int x = 0; x < out.w; ++x)
        out.data[(sz(c) * sz(out.h) + sz(y)) * sz(out.w) + sz(x)] = in.at(c, y / 2, x / 2);
  return out;
}

QTensor concat(const QTensor& a, const QTensor& b) {
  if (a.h != b.h || a.w != b.w)
    throw std::invalid_argument(fmt::format("IR concat: sizes differ ({}x{} and {}x{})", a.h, a.w, b.h, b.w));
  if (a.scale != b.scale)
    throw std::invalid_argument(fmt::format("IR concat: scales differ ({} and {})", a.scale, b.scale));
  QTensor out{a.c + b.c, a.h, a.w, a.scale, a.data};
  out.data.insert(out.data.end(), b.data.begin(), b.data.end());
  return out;
}

QTensor run_int8(const Network& net, const QTensor& input) {
  net.validate();
  if (input.c != 3) throw std::invalid_argument(fmt::format("IR network: input has {} channels, expected 3", input.c));
  std::vector<QTensor> t;
  t.reserve(net.nodes.size());
  t.push_back(input);
  for (std::size_t i = 1; i < net.nodes.size(); ++i) {
    const Node& n = net.nodes[i];
    switch (n.kind) {
      case Node::Kind::Conv: t.push_back(conv_int8(net.layers[sz(n.layer)], t[sz(n.a)])); break;
      case Node::Kind::Upsample2x: t.push_back(upsample2x(t[sz(n.a)])); break;
      case Node::Kind::Concat: t.push_back(concat(t[sz(n.a)], t[sz(n.b)])); break;
      case Node::Kind::Input: t.emplace_back(); break;
    }
  }
  return t[sz(net.output)];
}

}  // namespace rtlm::mpbr::ir
