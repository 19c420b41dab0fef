#pragma once
// The Mobile-PBR inverse-rendering network (docs/mpbr-ir-net.md): its weight file, the input
// quantisation of the camera image, an FP32 reference inference, INT8 inference through the
// bit-exact ops of ir_layer.hpp (what the systolic array model must equal), and the decoding of
// the output tensor into the four PA maps the clustering and RT stages use.
//
// Weight file (JSON, written by scripts/train_ir_net.py; format "rtlm-mpbr-ir-net" version 1):
//   input   {channels: 3, scale}           the image's INT8 scale (q = clamp(floor(v/scale + 0.5), 0, 127))
//   output  {channels: 10, maps, offset[10], gain[10]}  map value = offset + gain * y
//   nodes   [{name, kind: input|conv|upsample2x|concat, a, b, layer}]   topological order
//   output_node                             index of the node holding the output
//   layers  [{name, cin, cout, k, stride, pad, relu, in_scale, out_scale, bias_int32[cout],
//             mult[cout], shift[cout], bias_f32[cout], weights_int8 (base64 of int8
//             [cout][cin][k][k]), weights_f32 (base64 of little-endian float32, same order)}]
//   check   {height, width, output_sum, output_weighted_sum, output_first}  run_int8 of the
//           fixed input q(c, y, x) = (7c + 13y + 29x) mod 128 as the script computed it (tests)
//   training {...}                          provenance (script, seed, times, losses); not read
// Output channels: albedo r g b (linear), normal x y z, log depth, log lighting r g b.
#include <array>
#include <filesystem>
#include <string>

#include "firmware/mpbr/ir_layer.hpp"
#include "scenes/image.hpp"
#include "scenes/mpbr/background.hpp"

namespace rtlm::mpbr::ir {

inline constexpr int kOutputChannels = 10;

struct IrNet {
  Network net;
  std::array<float, kOutputChannels> offset{}, gain{};  // map value = offset + gain * y
  std::string source;                                    // the file it was read from
  int downsample = 1;  // input height and width must be multiples of this (the graph's strides)

  // Multiply-accumulates of one h x w frame (all conv layers).
  std::int64_t macs(int h, int w) const;
};

// Reads and checks a weight file. std::runtime_error naming the file and the field with what
// was expected and what was found (missing file, bad JSON, wrong format/version, a missing or
// mistyped field, a base64 blob of the wrong length, a graph that Network::validate rejects,
// an output that is not 10 channels).
IrNet load_ir_net(const std::filesystem::path& file);
// The same from JSON text; `source` names it in errors.
IrNet parse_ir_net(const std::string& json_text, const std::string& source);

// The camera image (sRGB display values in [0, 1], Image's interleaved RGB) as the network's
// FP32 input tensor (CHW) and as its INT8 input (q = clamp(floor(v / scale + 0.5), 0, 127), in
// float arithmetic).
FTensor image_tensor(const scenes::Image& camera);
QTensor quantise_input(const scenes::Image& camera, float scale);
// Real values of an INT8 tensor (scale * q).
FTensor dequantise(const QTensor& q);

// FP32 reference inference with the layers' weights_f/bias_f (same graph, same padding,
// nearest upsampling, concatenation); returns the output node's tensor.
FTensor conv_fp32(const ConvLayer& layer, const FTensor& in);
FTensor run_fp32(const Network& net, const FTensor& input);

// The output tensor (10 channels at the image's size) as the four maps: albedo clamped to
// [0, 1], normals normalised (a zero vector becomes (0, 0, 1), facing the camera), depth and
// lighting the exp of their logs (depth so > 0). The result passes BackgroundMaps::validate().
scenes::mpbr::BackgroundMaps decode_maps(const IrNet& net, const FTensor& out,
                                         const scenes::mpbr::CameraIntrinsics& camera = {});

// Camera image -> maps. std::invalid_argument when the image's size is not a multiple of
// net.downsample or it has no pixels.
scenes::mpbr::BackgroundMaps infer_fp32(const IrNet& net, const scenes::Image& camera,
                                        const scenes::mpbr::CameraIntrinsics& intrinsics = {});
scenes::mpbr::BackgroundMaps infer_int8(const IrNet& net, const scenes::Image& camera,
                                        const scenes::mpbr::CameraIntrinsics& intrinsics = {});

// Per-map error of `pred` against `ref` (same size): the relative log-encoded L2 error in
// percent, 100 ||log(1 + P) - log(1 + R)|| / ||log(1 + R)|| over every pixel and channel, with
// normals encoded 0.5 n + 0.5 first (docs/mpbr-ir-net.md); plus plain measures.
struct MapErrors {
  double albedo = 0, normal = 0, depth = 0, lighting = 0;  // log-encoded, percent
  double albedo_rmse = 0;        // linear RGB
  double normal_angle_deg = 0;   // mean angle between normals
  double depth_abs_rel = 0;      // mean |P - R| / R
  double lighting_log_rmse = 0;  // RMSE of ln(lighting)
};
MapErrors map_errors(const scenes::mpbr::BackgroundMaps& pred, const scenes::mpbr::BackgroundMaps& ref);

}  // namespace rtlm::mpbr::ir
