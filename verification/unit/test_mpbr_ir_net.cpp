// firmware/mpbr/ir_net: the weight file loader's errors, the committed network's INT8 inference
// against the script's bit-exact record and against the FP32 reference, determinism, and the
// decoded maps.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "firmware/mpbr/ir_net.hpp"
#include "scenes/mpbr/background.hpp"
#include "verification/support/expect_error.hpp"

namespace {

namespace ir = rtlm::mpbr::ir;
using nlohmann::json;
using rtlm::testing::expect_error;

const std::string kWeights = std::string(RTLM_SOURCE_DIR) + "/firmware/mpbr/ir_weights/ir_net.json";

const ir::IrNet& committed() {
  static const ir::IrNet net = ir::load_ir_net(kWeights);
  return net;
}

std::string b64(const std::string& bytes) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
  }
  if (bytes.size() - i == 1) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (bytes.size() - i == 2) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

// input -> conv (3 -> 10, 1x1, stride 2) -> upsample2x; weights 1 on the diagonal.
json tiny() {
  std::string wq(30, '\0'), wf(120, '\0');
  for (int c = 0; c < 3; ++c) {
    wq[static_cast<std::size_t>(c * 3 + c)] = 100;
    const float one = 1.0f;
    std::memcpy(&wf[static_cast<std::size_t>(4 * (c * 3 + c))], &one, 4);
  }
  json layer = {{"name", "c"}, {"cin", 3}, {"cout", 10}, {"k", 1}, {"stride", 2}, {"pad", 0}, {"relu", false},
                {"in_scale", 0.5}, {"out_scale", 0.25}, {"bias_int32", std::vector<int>(10, 0)},
                {"mult", std::vector<int>(10, 1)}, {"shift", std::vector<int>(10, 1)},
                {"bias_f32", std::vector<double>(10, 0.0)}, {"weights_int8", b64(wq)}, {"weights_f32", b64(wf)}};
  return {{"format", "rtlm-mpbr-ir-net"},
          {"version", 1},
          {"input", {{"channels", 3}, {"scale", 0.5}}},
          {"output", {{"channels", 10}, {"offset", std::vector<double>(10, 0.0)}, {"gain", std::vector<double>(10, 1.0)}}},
          {"nodes", json::array({{{"name", "in"}, {"kind", "input"}},
                                 {{"name", "c"}, {"kind", "conv"}, {"a", 0}, {"layer", 0}},
                                 {{"name", "up"}, {"kind", "upsample2x"}, {"a", 1}}})},
          {"output_node", 2},
          {"layers", json::array({layer})}};
}

void expect_load_error(const json& j, std::initializer_list<std::string> parts) {
  expect_error<std::runtime_error>([&] { ir::parse_ir_net(j.dump(), "t.json"); }, parts);
}

TEST(IrNet, TinyFileLoads) {
  const auto net = ir::parse_ir_net(tiny().dump(), "t.json");
  EXPECT_EQ(net.net.layers.size(), 1u);
  EXPECT_EQ(net.downsample, 2);
  EXPECT_EQ(net.macs(4, 6), 2 * 3 * 10 * 3);
  EXPECT_EQ(net.net.layers[0].weights[4], 100);
  EXPECT_FLOAT_EQ(net.net.layers[0].weights_f[8], 1.0f);
  EXPECT_FLOAT_EQ(net.net.layers[0].weights_f[1], 0.0f);
}

TEST(IrNet, LoaderErrorsNameFileAndField) {
  expect_error<std::runtime_error>([] { ir::load_ir_net("/nonexistent/ir.json"); },
                                   {"IR weights: cannot read '/nonexistent/ir.json'", "no such file"});
  expect_error<std::runtime_error>([] { ir::parse_ir_net("{\"format\": ", "t.json"); }, {"'t.json'", "JSON"});
  json j = tiny();
  j["format"] = "onnx";
  expect_load_error(j, {"$.format", "expected \"rtlm-mpbr-ir-net\", got \"onnx\""});
  j = tiny();
  j["version"] = 2;
  expect_load_error(j, {"$.version", "expected 1, got 2"});
  j = tiny();
  j["layers"][0].erase("mult");
  expect_load_error(j, {"'t.json'", "$.layers[0].mult", "missing"});
  j = tiny();
  j["layers"][0]["shift"] = std::vector<int>(9, 1);
  expect_load_error(j, {"$.layers[0].shift", "expected 10 entries (cout), got 9"});
  j = tiny();
  j["layers"][0]["k"] = "3";
  expect_load_error(j, {"$.layers[0].k", "expected an integer, got string"});
  j = tiny();
  j["layers"][0]["stride"] = 3;
  expect_load_error(j, {"$.layers[0].stride", "3 outside 1..2"});
  j = tiny();
  j["layers"][0]["weights_int8"] = b64(std::string(29, '\1'));
  expect_load_error(j, {"$.layers[0].weights_int8", "expected 30 bytes (cout*cin*k*k), got 29"});
  j = tiny();
  j["layers"][0]["weights_f32"] = "AAA*";
  expect_load_error(j, {"$.layers[0].weights_f32", "not base64"});
  j = tiny();
  j["layers"][0]["mult"][3] = 0;
  expect_load_error(j, {"$.layers[0]", "mult[3] = 0"});
  j = tiny();
  j["nodes"][2]["kind"] = "maxpool";
  expect_load_error(j, {"$.nodes[2].kind", "got \"maxpool\""});
  j = tiny();
  j["layers"][0]["in_scale"] = 0.25;
  expect_load_error(j, {"graph", "in_scale 0.25 != its input's scale 0.5"});
  j = tiny();
  j["output"]["gain"][4] = -1.0;
  expect_load_error(j, {"$.output.gain[4]", "must be > 0"});
  j = tiny();
  j["output_node"] = 0;
  expect_load_error(j, {"$.output_node", "0 outside 1..2"});
  j = tiny();
  j["output"]["channels"] = 4;
  expect_load_error(j, {"$.output.channels", "4 outside 10..10"});
}

TEST(IrNet, InputQuantisationAndDecoding) {
  rtlm::scenes::Image im(2, 1);
  im.set(0, 0, 0.0f, 1.0f, 0.5f);
  im.set(1, 0, -0.2f, 2.0f, 0.25f);
  const auto q = ir::quantise_input(im, 1.0f / 127.0f);
  // CHW: r (0, 0), g (127, 127), b (64, 32): 0.5 * 127 = 63.5 rounds up, 31.75 -> 32.
  const std::vector<int> got(q.data.begin(), q.data.end());
  EXPECT_EQ(got, (std::vector<int>{0, 0, 127, 127, 64, 32}));
  // Decoding: a zero normal faces the camera; logs are exponentiated; albedo clamped.
  const auto net = ir::parse_ir_net(tiny().dump(), "t.json");
  ir::FTensor out{10, 1, 2, std::vector<float>(20, 0.0f)};
  out.data[0] = 1.5f;                                  // albedo r of pixel 0
  out.data[6 * 2 + 1] = std::log(3.0f);                // depth of pixel 1
  out.data[7 * 2 + 0] = 2.0f;                          // lighting r of pixel 0
  for (int c = 3; c < 6; ++c) out.data[static_cast<std::size_t>(c * 2 + 1)] = 2.0f;  // normal of pixel 1
  const auto m = ir::decode_maps(net, out);
  EXPECT_NO_THROW(m.validate());
  EXPECT_FLOAT_EQ(m.albedo.at(0, 0, 0), 1.0f);
  EXPECT_FLOAT_EQ(m.normal.at(0, 0, 2), 1.0f);
  EXPECT_NEAR(m.normal.at(1, 0, 0), 1.0 / std::sqrt(3.0), 1e-6);
  EXPECT_NEAR(m.depth_at(1, 0), 3.0, 1e-5);
  EXPECT_NEAR(m.depth_at(0, 0), 1.0, 1e-6);
  EXPECT_NEAR(m.lighting.at(0, 0, 0), std::exp(2.0), 1e-4);
}

TEST(IrNet, CommittedWeightsMatchTheScriptsInt8Record) {
  const auto& net = committed();
  std::ifstream f(kWeights);
  const json check = json::parse(f)["check"];
  const int h = check["height"], w = check["width"];
  ir::QTensor in{3, h, w, net.net.input_scale, {}};
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) in.data.push_back(static_cast<std::int8_t>((7 * c + 13 * y + 29 * x) % 128));
  const auto out = ir::run_int8(net.net, in);
  ASSERT_EQ(out.c, ir::kOutputChannels);
  ASSERT_EQ(out.h, h);
  ASSERT_EQ(out.w, w);
  std::int64_t sum = 0, weighted = 0;
  for (std::size_t i = 0; i < out.data.size(); ++i) {
    sum += out.data[i];
    weighted += std::int64_t{out.data[i]} * static_cast<std::int64_t>(i % 251 + 1);
  }
  EXPECT_EQ(sum, check["output_sum"].get<std::int64_t>());
  EXPECT_EQ(weighted, check["output_weighted_sum"].get<std::int64_t>());
  for (std::size_t i = 0; i < check["output_first"].size(); ++i)
    EXPECT_EQ(out.data[i], check["output_first"][i].get<int>()) << i;
}

struct Small {
  rtlm::scenes::mpbr::SyntheticScene scene;
  rtlm::scenes::mpbr::BackgroundMaps fp, q;
};

const Small& small() {
  static const Small s = [] {
    rtlm::scenes::mpbr::SyntheticParams p;
    p.seed = 9001;  // held out (training used 1000-1159)
    p.width = 128;
    p.height = 96;
    Small r;
    r.scene = rtlm::scenes::mpbr::synthetic_indoor(p);
    r.fp = ir::infer_fp32(committed(), r.scene.camera_image, p.camera);
    r.q = ir::infer_int8(committed(), r.scene.camera_image, p.camera);
    return r;
  }();
  return s;
}

TEST(IrNet, Int8AgreesWithFp32OnASmallImage) {
  const auto& s = small();
  const auto e = ir::map_errors(s.q, s.fp);
  // Bounds: about 1.5x what this image measured with the committed weights (albedo 2.50 %,
  // normal 4.11 %, depth 1.02 %, lighting 12.3 %, 5.8 degrees; docs/mpbr-ir-net.md).
  EXPECT_LT(e.albedo, 4.0);
  EXPECT_LT(e.normal, 6.0);
  EXPECT_LT(e.depth, 3.0);
  EXPECT_LT(e.lighting, 18.0);
  EXPECT_LT(e.normal_angle_deg, 9.0);
  EXPECT_GT(e.albedo + e.normal + e.depth + e.lighting, 0.0);  // INT8 is not the FP32 path
  // INT8 is closer to FP32 than FP32 is to the truth, map by map.
  const auto t = ir::map_errors(s.fp, s.scene.maps);
  EXPECT_LT(e.albedo, t.albedo);
  EXPECT_LT(e.normal, t.normal);
  EXPECT_LT(e.depth, t.depth);
  EXPECT_LT(e.lighting, t.lighting);
}

TEST(IrNet, DecodedMapsAreValidAndDeterministic) {
  const auto& s = small();
  EXPECT_NO_THROW(s.fp.validate());
  EXPECT_NO_THROW(s.q.validate());
  EXPECT_EQ(s.q.width, 128);
  EXPECT_EQ(s.q.height, 96);
  rtlm::scenes::mpbr::SyntheticParams p;
  p.seed = 9001;
  p.width = 128;
  p.height = 96;
  const auto again = ir::infer_int8(committed(), s.scene.camera_image, p.camera);
  EXPECT_EQ(again.albedo.rgb, s.q.albedo.rgb);
  EXPECT_EQ(again.normal.rgb, s.q.normal.rgb);
  EXPECT_EQ(again.depth, s.q.depth);
  EXPECT_EQ(again.lighting.rgb, s.q.lighting.rgb);
  const auto fp2 = ir::infer_fp32(committed(), s.scene.camera_image, p.camera);
  EXPECT_EQ(fp2.depth, s.fp.depth);
}

TEST(IrNet, ImageSizeMustFitTheGraph) {
  rtlm::scenes::Image im(100, 64, 0.5f, 0.5f, 0.5f);
  expect_error<std::invalid_argument>([&] { ir::infer_int8(committed(), im); }, {"image 100x64", "multiple of 32"});
  expect_error<std::invalid_argument>([&] { ir::infer_fp32(committed(), rtlm::scenes::Image{}); }, {"image 0x0"});
}

}  // namespace
