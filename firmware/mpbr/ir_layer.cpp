#include "firmware/mpbr/ir_layer.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::mpbr::ir {

namespace {

std::size_t sz(int v) { return static_cast<std::size_t>(v); }

void need(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

}  // namespace

std::int64_t ConvLayer::macs(int in_h, int in_w) const {
  return std::int64_t{out_h(in_h)} * out_w(in_w) * cout * cin * k * k;
}

void ConvLayer::validate() const {
  const std::string l = fmt::format("IR layer '{}'", name);
  need(cin > 0 && cout > 0, fmt::format("{}: cin = {}, cout = {}: both must be positive", l, cin, cout));
  need(k >= 1 && k <= 7, fmt::format("{}: k = {} (valid 1-7)", l, k));
  need(stride == 1 || stride == 2, fmt::format("{}: stride = {} (valid 1 or 2)", l, stride));
  need(pad >= 0 && pad < k, fmt::format("{}: pad = {} (valid 0-{})", l, pad, k - 1));
  const std::size_t nw = sz(cout) * sz(cin) * sz(k) * sz(k);
  need(weights.size() == nw, fmt::format("{}: {} INT8 weights, expected cout*cin*k*k = {}", l, weights.size(), nw));
  need(bias.size() == sz(cout) && mult.size() == sz(cout) && shift.size() == sz(cout),
       fmt::format("{}: bias/mult/shift have {}/{}/{} entries, expected cout = {}", l, bias.size(), mult.size(),
                   shift.size(), cout));
  for (int co = 0; co < cout; ++co) {
    need(mult[sz(co)] > 0, fmt::format("{}: mult[{}] = {} (must be > 0)", l, co, mult[sz(co)]));
    need(shift[sz(co)] >= 1 && shift[sz(co)] <= 62, fmt::format("{}: shift[{}] = {} (valid 1-62)", l, co, shift[sz(co)]));
  }
  for (std::size_t i = 0; i < weights.size(); ++i)
    need(weights[i] != -128, fmt::format("{}: weight {} is -128 (symmetric INT8 uses -127..127)", l, i));
  need(weights_f.empty() || weights_f.size() == nw,
       fmt::format("{}: {} FP32 weights, expected {}", l, weights_f.size(), nw));
  need(bias_f.empty() || bias_f.size() == sz(cout), fmt::format("{}: {} FP32 biases, expected {}", l, bias_f.size(), cout));
  need(in_scale > 0 && out_scale > 0, fmt::format("{}: in_scale = {}, out_scale = {} (must be > 0)", l, in_scale, out_scale));
}

void Network::validate() const {
  need(!nodes.empty() && nodes[0].kind == Node::Kind::Input, "IR network: node 0 must be the input");
  need(output > 0 && output < static_cast<int>(nodes.size()),
       fmt::format("IR network: output node {} (valid 1-{})", output, static_cast<int>(nodes.size()) - 1));
  // Channels and scale of every node, propagated in order.
  std::vector<int> ch{3};
  std::vector<float> sc{input_scale};
  ch.resize(nodes.size(), 0);
  sc.resize(nodes.size(), 0.0f);
  for (std::size_t i = 1; i < nodes.size(); ++i) {
    const Node& n = nodes[i];
    const std::string nm = fmt::format("IR node {} '{}'", i, n.name);
    auto input_ok = [&](int j) { return j >= 0 && static_cast<std::size_t>(j) < i; };
    need(n.kind != Node::Kind::Input, fmt::format("{}: only node 0 may be the input", nm));
    need(input_ok(n.a), fmt::format("{}: input a = {} is not an earlier node", nm, n.a));
    switch (n.kind) {
      case Node::Kind::Conv: {
        need(n.layer >= 0 && static_cast<std::size_t>(n.layer) < layers.size(),
             fmt::format("{}: layer {} (network has {})", nm, n.layer, layers.size()));
        const ConvLayer& L = layers[sz(n.layer)];
        L.validate();
        need(L.cin == ch[sz(n.a)], fmt::format("{}: layer '{}' takes {} channels, its input has {}", nm, L.name, L.cin,
                                               ch[sz(n.a)]));
        need(L.in_scale == sc[sz(n.a)], fmt::format("{}: layer '{}' in_scale {} != its input's scale {}", nm, L.name,
                                                    L.in_scale, sc[sz(n.a)]));
        ch[i] = L.cout;
        sc[i] = L.out_scale;
        break;
      }
      case Node::Kind::Upsample2x:
        ch[i] = ch[sz(n.a)];
        sc[i] = sc[sz(n.a)];
        break;
      case Node::Kind::Concat:
        need(input_ok(n.b), fmt::format("{}: input b = {} is not an earlier node", nm, n.b));
        need(sc[sz(n.a)] == sc[sz(n.b)],
             fmt::format("{}: concatenated scales differ ({} and {})", nm, sc[sz(n.a)], sc[sz(n.b)]));
        ch[i] = ch[sz(n.a)] + ch[sz(n.b)];
        sc[i] = sc[sz(n.a)];
        break;
      case Node::Kind::Input:
        break;
    }
  }
}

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
