#pragma once
// The data types of the inverse-rendering network as the Mobile-PBR array runs it in IR mode
// (JSSC 2025 Sec. III: the 8x6 array as a weight-stationary INT8 systolic array, 2 MACs per
// PE, 32-bit accumulation): the tensor layout, the layers and the graph. They are the contract
// between the array model (models/mpbr/systolic.*, models/mpbr/ir_synth.*) and the firmware
// (firmware/mpbr/ir_layer.*: the reference INT8 operations the array must equal bit for bit;
// firmware/mpbr/ir_net.*: the trained weights, FP32 reference, map decoding). They live with
// the model so that the model depends on no firmware.
//
// INT8 arithmetic (symmetric, zero point 0 everywhere):
//   real activation = scale * q, q in [-128, 127]
//   real weight     = wscale[co] * w, w in [-127, 127]
//   acc (int32)     = bias[co] + sum over ci, ky, kx of w * x   (x = 0 outside the image)
//   y               = (int64(acc) * mult[co] + 2^(shift[co]-1)) >> shift[co]  (arithmetic shift)
//   y               = max(y, 0) when relu, then clamped to [-128, 127]
// so out_scale ~= in_scale * wscale[co] * 2^shift / mult[co]. Sums are in int64 and checked
// against the 32-bit accumulator's range (an overflow is an error naming the layer: the
// hardware's accumulator would wrap).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace rtlm::mpbr::ir {

// An INT8 feature map, channel-major: data[(c * h + y) * w + x]; real value = scale * q.
struct QTensor {
  int c = 0, h = 0, w = 0;
  float scale = 1.0f;
  std::vector<std::int8_t> data;
  std::size_t size() const { return static_cast<std::size_t>(c) * static_cast<std::size_t>(h) * static_cast<std::size_t>(w); }
  std::int8_t at(int ch, int y, int x) const {
    return data[(static_cast<std::size_t>(ch) * static_cast<std::size_t>(h) + static_cast<std::size_t>(y)) *
                    static_cast<std::size_t>(w) +
                static_cast<std::size_t>(x)];
  }
};

// An FP32 feature map with the same layout (the float reference).
struct FTensor {
  int c = 0, h = 0, w = 0;
  std::vector<float> data;
  std::size_t size() const { return static_cast<std::size_t>(c) * static_cast<std::size_t>(h) * static_cast<std::size_t>(w); }
};

// A k x k convolution, stride 1 or 2, zero padding `pad` on every side.
// out_h = (in_h + 2 pad - k) / stride + 1 (likewise w).
struct ConvLayer {
  std::string name;
  int cin = 0, cout = 0, k = 3, stride = 1, pad = 1;
  bool relu = true;
  // INT8 form.
  std::vector<std::int8_t> weights;  // [cout][cin][k][k]
  std::vector<std::int32_t> bias;    // [cout], in accumulator units (in_scale * wscale[co])
  std::vector<std::int32_t> mult;    // [cout], > 0
  std::vector<int> shift;            // [cout], in [1, 62]
  float in_scale = 1.0f, out_scale = 1.0f;
  // FP32 form (the reference the INT8 form was quantised from).
  std::vector<float> weights_f;  // [cout][cin][k][k]
  std::vector<float> bias_f;     // [cout]

  std::int64_t macs(int in_h, int in_w) const;  // multiply-accumulates for one input size
  int out_h(int in_h) const { return (in_h + 2 * pad - k) / stride + 1; }
  int out_w(int in_w) const { return (in_w + 2 * pad - k) / stride + 1; }
  // std::invalid_argument naming the layer and the field when sizes or ranges are wrong.
  void validate() const;
};

// The graph: nodes in topological order; node 0 is the input image.
struct Node {
  enum class Kind { Input, Conv, Upsample2x, Concat };
  Kind kind = Kind::Input;
  std::string name;
  int a = -1, b = -1;  // input node(s): Conv, Upsample2x use a; Concat uses a then b (channels of a first)
  int layer = -1;      // Conv: index into Network::layers
};

struct Network {
  std::vector<ConvLayer> layers;
  std::vector<Node> nodes;
  int output = -1;          // the node holding the output tensor
  float input_scale = 1.0f;  // scale of the quantised input image
  // std::invalid_argument naming the node or layer: bad indices, channel counts that do not
  // chain, scales that do not match (a conv's in_scale must equal its input's scale; Concat
  // inputs must share a scale), nodes out of topological order.
  void validate() const;
};

}  // namespace rtlm::mpbr::ir
