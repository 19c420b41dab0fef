#include "models/mpbr/ir_types.hpp"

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

}  // namespace rtlm::mpbr::ir
