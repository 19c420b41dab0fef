// firmware/mpbr/ir_layer: the INT8 contract between the IR network and the systolic array, on
// hand-computed cases (requantisation rounding, ReLU, clamp, padding, stride 2, concat,
// upsample, overflow and validation errors).
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "firmware/mpbr/ir_layer.hpp"
#include "verification/support/expect_error.hpp"

namespace {

using rtlm::mpbr::ir::concat;
using rtlm::mpbr::ir::conv_int8;
using rtlm::mpbr::ir::ConvLayer;
using rtlm::mpbr::ir::Network;
using rtlm::mpbr::ir::Node;
using rtlm::mpbr::ir::QTensor;
using rtlm::mpbr::ir::run_int8;
using rtlm::mpbr::ir::upsample2x;
using rtlm::testing::expect_error;

QTensor tensor(int c, int h, int w, std::vector<int> v, float scale = 1.0f) {
  QTensor t{c, h, w, scale, {}};
  for (int x : v) t.data.push_back(static_cast<std::int8_t>(x));
  EXPECT_EQ(t.data.size(), t.size());
  return t;
}

std::vector<int> values(const QTensor& t) { return {t.data.begin(), t.data.end()}; }

// A cin -> cout k x k layer with the given weights, zero bias, mult/shift the same for every
// output channel, no ReLU.
ConvLayer layer(int cin, int cout, int k, int stride, int pad, std::vector<int> w, std::int32_t mult, int shift) {
  ConvLayer L;
  L.name = "t";
  L.cin = cin;
  L.cout = cout;
  L.k = k;
  L.stride = stride;
  L.pad = pad;
  L.relu = false;
  for (int x : w) L.weights.push_back(static_cast<std::int8_t>(x));
  L.bias.assign(static_cast<std::size_t>(cout), 0);
  L.mult.assign(static_cast<std::size_t>(cout), mult);
  L.shift.assign(static_cast<std::size_t>(cout), shift);
  return L;
}

TEST(IrLayer, RequantRoundsHalfUpWithArithmeticShift) {
  // y = (acc + 1) >> 1 for acc = x (1x1, weight 1): 1.5 -> 2, 0.5 -> 1, -0.5 -> 0, -1.5 -> -1,
  // -1 -> -1 (exact), 1 -> 1.
  const auto L = layer(1, 1, 1, 1, 0, {1}, 1, 1);
  const auto y = conv_int8(L, tensor(1, 1, 6, {3, 1, -1, -3, -2, 2}));
  EXPECT_EQ(values(y), (std::vector<int>{2, 1, 0, -1, -1, 1}));
  // mult 3, shift 2: y = (3 acc + 2) >> 2 = round_half_up(0.75 acc).
  // acc 5 -> 3.75 -> 4; 2 -> 1.5 -> 2; -2 -> -1.5 -> -1; 1 -> 0.75 -> 1; -1 -> -0.75 -> -1.
  const auto L2 = layer(1, 1, 1, 1, 0, {1}, 3, 2);
  EXPECT_EQ(values(conv_int8(L2, tensor(1, 1, 5, {5, 2, -2, 1, -1}))), (std::vector<int>{4, 2, -1, 1, -1}));
}

TEST(IrLayer, ReluAndClamp) {
  // Identity requantisation (mult 2, shift 1: (2 acc + 1) >> 1 = acc), weight 127.
  auto L = layer(1, 1, 1, 1, 0, {127}, 2, 1);
  const auto in = tensor(1, 1, 4, {1, -1, 2, 0});
  EXPECT_EQ(values(conv_int8(L, in)), (std::vector<int>{127, -127, 127, 0}));
  const auto big = tensor(1, 1, 2, {127, -128});
  EXPECT_EQ(values(conv_int8(L, big)), (std::vector<int>{127, -128}));  // 16129 / -16256 clamped
  L.relu = true;
  EXPECT_EQ(values(conv_int8(L, in)), (std::vector<int>{127, 0, 127, 0}));
  EXPECT_EQ(values(conv_int8(L, big)), (std::vector<int>{127, 0}));
}

TEST(IrLayer, ZeroPaddingOnEverySide) {
  // 3x3 box filter, pad 1, identity requantisation, on 1..9: corner sums 4 pixels, edge 6, centre 9.
  const auto L = layer(1, 1, 3, 1, 1, std::vector<int>(9, 1), 2, 1);
  const auto y = conv_int8(L, tensor(1, 3, 3, {1, 2, 3, 4, 5, 6, 7, 8, 9}));
  EXPECT_EQ(y.h, 3);
  EXPECT_EQ(y.w, 3);
  EXPECT_EQ(values(y), (std::vector<int>{12, 21, 16, 27, 45, 33, 24, 39, 28}));
  // Orientation (correlation, not flipped): only the top-left tap set, so y(r, c) = x(r-1, c-1).
  std::vector<int> tl(9, 0);
  tl[0] = 1;
  const auto L2 = layer(1, 1, 3, 1, 1, tl, 2, 1);
  EXPECT_EQ(values(conv_int8(L2, tensor(1, 3, 3, {1, 2, 3, 4, 5, 6, 7, 8, 9}))),
            (std::vector<int>{0, 0, 0, 0, 1, 2, 0, 4, 5}));
  // No padding: 3x3 valid convolution of a 3x3 image is one value.
  const auto L3 = layer(1, 1, 3, 1, 0, std::vector<int>(9, 1), 2, 1);
  EXPECT_EQ(values(conv_int8(L3, tensor(1, 3, 3, {1, 2, 3, 4, 5, 6, 7, 8, 9}))), (std::vector<int>{45}));
}

TEST(IrLayer, StrideTwo) {
  // 4x4 image 1..16, 3x3 box, stride 2, pad 1: out 2x2, windows rows/cols {-1..1, 1..3}.
  const auto L = layer(1, 1, 3, 2, 1, std::vector<int>(9, 1), 2, 1);
  std::vector<int> v;
  for (int i = 1; i <= 16; ++i) v.push_back(i);
  const auto y = conv_int8(L, tensor(1, 4, 4, v));
  EXPECT_EQ(y.h, 2);
  EXPECT_EQ(y.w, 2);
  EXPECT_EQ(values(y), (std::vector<int>{14, 30, 57, 99}));
  EXPECT_EQ(L.out_h(480), 240);
  EXPECT_EQ(L.out_w(15), 8);  // (15 + 2 - 3) / 2 + 1
  EXPECT_EQ(L.macs(4, 4), 2 * 2 * 1 * 1 * 9);
}

TEST(IrLayer, ChannelsBiasAndPerChannelRequant) {
  // cin 2, cout 2, 1x1. co 0: w (1, 2), bias 4, mult 2 shift 1 (identity);
  // co 1: w (-1, 1), bias -3, mult 1 shift 2 (acc / 4, rounded half up).
  auto L = layer(2, 2, 1, 1, 0, {1, 2, -1, 1}, 2, 1);
  L.bias = {4, -3};
  L.mult = {2, 1};
  L.shift = {1, 2};
  L.out_scale = 0.5f;
  const auto in = tensor(2, 1, 2, {10, -5, 3, 7});  // channel 0: (10, -5); channel 1: (3, 7)
  const auto y = conv_int8(L, in);
  // co 0: 4 + 10 + 6 = 20, 4 - 5 + 14 = 13; co 1: (-3 - 10 + 3) = -10 -> -2.5 -> -2,
  // (-3 + 5 + 7) = 9 -> 2.25 -> 2.
  EXPECT_EQ(values(y), (std::vector<int>{20, 13, -2, 2}));
  EXPECT_FLOAT_EQ(y.scale, 0.5f);
  EXPECT_EQ(y.at(1, 0, 1), 2);
}

TEST(IrLayer, UpsampleAndConcat) {
  const auto a = tensor(1, 2, 3, {1, 2, 3, 4, 5, 6}, 0.25f);
  const auto u = upsample2x(a);
  EXPECT_EQ(u.c, 1);
  EXPECT_EQ(u.h, 4);
  EXPECT_EQ(u.w, 6);
  EXPECT_FLOAT_EQ(u.scale, 0.25f);
  EXPECT_EQ(values(u), (std::vector<int>{1, 1, 2, 2, 3, 3, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 4, 4, 5, 5, 6, 6}));
  const auto b = tensor(2, 2, 3, {-1, -2, -3, -4, -5, -6, 7, 8, 9, 10, 11, 12}, 0.25f);
  const auto c = concat(a, b);
  EXPECT_EQ(c.c, 3);
  EXPECT_EQ(values(c), (std::vector<int>{1, 2, 3, 4, 5, 6, -1, -2, -3, -4, -5, -6, 7, 8, 9, 10, 11, 12}));
  EXPECT_EQ(c.at(2, 1, 0), 10);
  expect_error<std::invalid_argument>([&] { concat(a, tensor(1, 2, 3, {0, 0, 0, 0, 0, 0}, 0.5f)); },
                                      {"IR concat", "scales differ"});
  expect_error<std::invalid_argument>([&] { concat(a, u); }, {"IR concat", "sizes differ", "2x3", "4x6"});
}

TEST(IrLayer, AccumulatorOverflowIsAnError) {
  auto L = layer(1, 1, 1, 1, 0, {1}, 1, 1);
  L.name = "big";
  L.bias = {std::numeric_limits<std::int32_t>::max()};
  EXPECT_EQ(values(conv_int8(L, tensor(1, 1, 1, {0}))), (std::vector<int>{127}));  // fits: clamped
  expect_error<std::overflow_error>([&] { conv_int8(L, tensor(1, 1, 1, {1})); },
                                    {"IR layer 'big'", "accumulator overflow", "(0, 0, 0)", "2147483648"});
  L.bias = {std::numeric_limits<std::int32_t>::min()};
  expect_error<std::overflow_error>([&] { conv_int8(L, tensor(1, 1, 1, {-1})); }, {"-2147483649"});
}

TEST(IrLayer, LayerValidation) {
  const auto good = layer(1, 2, 3, 1, 1, std::vector<int>(18, 1), 1, 1);
  EXPECT_NO_THROW(good.validate());
  auto L = good;
  L.weights.pop_back();
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"IR layer 't'", "17 INT8 weights", "18"});
  L = good;
  L.mult[1] = 0;
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"mult[1] = 0"});
  L = good;
  L.shift[0] = 0;
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"shift[0] = 0", "1-62"});
  L.shift[0] = 63;
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"shift[0] = 63"});
  L = good;
  L.weights[5] = -128;
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"weight 5 is -128"});
  L = good;
  L.stride = 3;
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"stride = 3"});
  L = good;
  L.pad = 3;
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"pad = 3", "0-2"});
  L = good;
  L.bias.push_back(0);
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"bias/mult/shift have 3/2/2"});
  L = good;
  L.weights_f.assign(5, 0.0f);
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"5 FP32 weights", "18"});
  L = good;
  L.out_scale = 0.0f;
  expect_error<std::invalid_argument>([&] { L.validate(); }, {"out_scale = 0"});
  // conv_int8 checks the input's channels and size.
  expect_error<std::invalid_argument>([&] { conv_int8(good, tensor(2, 1, 1, {0, 0})); }, {"input has 2 channels"});
  const auto valid = layer(1, 1, 3, 1, 0, std::vector<int>(9, 1), 1, 1);
  expect_error<std::invalid_argument>([&] { conv_int8(valid, tensor(1, 2, 2, {0, 0, 0, 0})); }, {"too small"});
}

// input (3 ch, scale s) -> conv a (3 -> 2, stride 2) -> upsample -> concat with conv b
// (3 -> 1, stride 1, same scale as a) -> output.
Network small_net() {
  Network net;
  net.input_scale = 0.5f;
  auto a = layer(3, 2, 1, 2, 0, {1, 0, 0, 0, 1, 0}, 2, 1);  // picks channels 0 and 1
  a.name = "a";
  a.in_scale = 0.5f;
  a.out_scale = 0.25f;
  auto b = layer(3, 1, 1, 1, 0, {0, 0, 1}, 2, 1);  // channel 2
  b.name = "b";
  b.in_scale = 0.5f;
  b.out_scale = 0.25f;
  net.layers = {a, b};
  net.nodes = {{Node::Kind::Input, "in", -1, -1, -1},
               {Node::Kind::Conv, "a", 0, -1, 0},
               {Node::Kind::Upsample2x, "up", 1, -1, -1},
               {Node::Kind::Conv, "b", 0, -1, 1},
               {Node::Kind::Concat, "cat", 2, 3, -1}};
  net.output = 4;
  return net;
}

TEST(IrLayer, RunInt8ComposesTheGraph) {
  const Network net = small_net();
  EXPECT_NO_THROW(net.validate());
  // 3 channels of 2x2: ch0 = 1..4, ch1 = 5..8, ch2 = 9..12.
  const auto in = tensor(3, 2, 2, {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}, 0.5f);
  const auto y = run_int8(net, in);
  EXPECT_EQ(y.c, 3);
  EXPECT_EQ(y.h, 2);
  EXPECT_FLOAT_EQ(y.scale, 0.25f);
  // conv a samples pixel (0, 0) of channels 0 and 1 (1 and 5), upsampled to 2x2; then channel 2.
  EXPECT_EQ(values(y), (std::vector<int>{1, 1, 1, 1, 5, 5, 5, 5, 9, 10, 11, 12}));
  expect_error<std::invalid_argument>([&] { run_int8(net, tensor(1, 2, 2, {0, 0, 0, 0}, 0.5f)); },
                                      {"input has 1 channels, expected 3"});
}

TEST(IrLayer, NetworkValidation) {
  auto net = small_net();
  net.nodes[0].kind = Node::Kind::Conv;
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"node 0 must be the input"});
  net = small_net();
  net.output = 5;
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"output node 5", "1-4"});
  net = small_net();
  net.nodes[2].a = 3;  // a later node
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"IR node 2 'up'", "input a = 3"});
  net = small_net();
  net.nodes[4].b = 7;
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"IR node 4 'cat'", "input b = 7"});
  net = small_net();
  net.nodes[3].layer = 2;
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"layer 2 (network has 2)"});
  net = small_net();
  net.layers[1].in_scale = 0.25f;
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"layer 'b' in_scale 0.25 != its input's scale 0.5"});
  net = small_net();
  net.layers[1].out_scale = 0.125f;
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"'cat'", "concatenated scales differ"});
  net = small_net();
  net.nodes[3].a = 1;  // layer b (3 inputs) fed by a's 2 channels
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"layer 'b' takes 3 channels, its input has 2"});
  net = small_net();
  net.nodes[2].kind = Node::Kind::Input;
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"only node 0 may be the input"});
  net = small_net();
  net.layers[0].shift[0] = 99;
  expect_error<std::invalid_argument>([&] { net.validate(); }, {"IR layer 'a'", "shift[0] = 99"});
}

}  // namespace
