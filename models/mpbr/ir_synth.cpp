#include "models/mpbr/ir_synth.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::mpbr::ir {

ConvLayer random_conv(const std::string& name, int cin, int cout, int k, int stride, int pad, bool relu,
                      double input_rms, SplitMix64& rng) {
  ConvLayer L;
  L.name = name;
  L.cin = cin, L.cout = cout, L.k = k, L.stride = stride, L.pad = pad, L.relu = relu;
  const std::size_t nw = static_cast<std::size_t>(cout) * static_cast<std::size_t>(cin * k * k);
  L.weights.resize(nw);
  for (auto& w : L.weights) w = static_cast<std::int8_t>(static_cast<int>(rng.uniform(0, 254)) - 127);
  const double acc_rms = std::sqrt(static_cast<double>(cin * k * k)) * 73.3 * input_rms;  // 73.3 = RMS of U[-127,127]
  for (int co = 0; co < cout; ++co) {
    const auto b = static_cast<std::int64_t>(acc_rms / 4);
    L.bias.push_back(static_cast<std::int32_t>(static_cast<std::int64_t>(rng.uniform(0, static_cast<std::uint64_t>(2 * b))) - b));
    const auto m = static_cast<std::int32_t>(rng.uniform(1u << 14, (1u << 15) - 1));
    L.mult.push_back(m);
    // out = acc * m / 2^shift ~ 32 for acc ~ acc_rms (relu halves the RMS; fine for a synthetic)
    const int s = static_cast<int>(std::lround(std::log2(acc_rms * m / 32.0)));
    L.shift.push_back(std::clamp(s, 1, 62));
  }
  L.validate();
  return L;
}

QTensor random_tensor(int c, int h, int w, SplitMix64& rng, int lo, int hi) {
  QTensor t{c, h, w, 1.0f, {}};
  t.data.resize(t.size());
  for (auto& v : t.data)
    v = static_cast<std::int8_t>(static_cast<int>(rng.uniform(0, static_cast<std::uint64_t>(hi - lo))) + lo);
  return t;
}

Network make_unet(const UnetSpec& s) {
  if (s.levels < 1 || s.base < 1 || s.out_channels < 1)
    throw std::invalid_argument(fmt::format("IR U-Net: levels {}, base {}, out_channels {} must be positive",
                                            s.levels, s.base, s.out_channels));
  if (s.height % (1 << s.levels) != 0 || s.width % (1 << s.levels) != 0)
    throw std::invalid_argument(fmt::format("IR U-Net: {}x{} is not divisible by 2^levels = {}", s.height, s.width,
                                            1 << s.levels));
  SplitMix64 rng(s.seed);
  Network net;
  net.nodes.push_back({Node::Kind::Input, "image", -1, -1, -1});
  auto conv = [&](const std::string& name, int from, int cin, int cout, int k, int stride, bool relu, double rms) {
    net.layers.push_back(random_conv(name, cin, cout, k, stride, k / 2, relu, rms, rng));
    net.nodes.push_back({Node::Kind::Conv, name, from, -1, static_cast<int>(net.layers.size()) - 1});
    return static_cast<int>(net.nodes.size()) - 1;
  };
  std::vector<int> skip, skip_c;
  int cur = 0, c = 3;
  double rms = 74.0;  // U[-128, 127] input image
  for (int l = 0; l < s.levels; ++l) {
    const int co = s.base << l;
    cur = conv(fmt::format("enc{}a", l), cur, c, co, 3, 2, true, rms);
    cur = conv(fmt::format("enc{}b", l), cur, co, co, 3, 1, true, 32.0);
    rms = 32.0;
    c = co;
    skip.push_back(cur), skip_c.push_back(co);
  }
  for (int l = s.levels - 2; l >= 0; --l) {
    net.nodes.push_back({Node::Kind::Upsample2x, fmt::format("up{}", l), cur, -1, -1});
    const int up = static_cast<int>(net.nodes.size()) - 1;
    net.nodes.push_back({Node::Kind::Concat, fmt::format("cat{}", l), up, skip[static_cast<std::size_t>(l)], -1});
    const int cat = static_cast<int>(net.nodes.size()) - 1;
    cur = conv(fmt::format("dec{}", l), cat, c + skip_c[static_cast<std::size_t>(l)],
               skip_c[static_cast<std::size_t>(l)], 3, 1, true, 32.0);
    c = skip_c[static_cast<std::size_t>(l)];
  }
  net.nodes.push_back({Node::Kind::Upsample2x, "up_head", cur, -1, -1});
  cur = conv("head", static_cast<int>(net.nodes.size()) - 1, c, s.out_channels, 1, 1, false, 32.0);
  net.output = cur;
  net.input_scale = 1.0f;
  net.validate();
  return net;
}

}  // namespace rtlm::mpbr::ir
