#pragma once
// Synthetic INT8 networks for the IR-mode array model: random layers and a U-Net shaped for
// the chip (docs/mpbr-ir.md). Random weights, not a trained network: they exercise the
// mapping, the arithmetic and the cost model, not accuracy (firmware/mpbr/ir_net.* is the
// trained one). Deterministic from a seed.
#include <cstdint>
#include <string>

#include "models/mpbr/ir_types.hpp"
#include "models/mpbr/workload.hpp"

namespace rtlm::mpbr::ir {

// A conv with uniform random INT8 weights in [-127, 127], a small random bias and a
// requantiser (mult in [2^14, 2^15), shift) chosen so that inputs of RMS `input_rms` give
// outputs of RMS ~ 32 (no saturation to speak of, no overflow). Scales 1.
ConvLayer random_conv(const std::string& name, int cin, int cout, int k, int stride, int pad, bool relu,
                      double input_rms, SplitMix64& rng);
QTensor random_tensor(int c, int h, int w, SplitMix64& rng, int lo = -128, int hi = 127);

// An encoder-decoder: `levels` stride-2 stages (conv 3x3 s2 then conv 3x3 s1; channels
// base, 2 base, 4 base, ...), then per level Upsample2x, Concat with the encoder's skip, a
// 3x3 conv; the head upsamples to the input size and a 1x1 conv gives `out_channels` maps.
struct UnetSpec {
  int height = 480, width = 640;
  int base = 8, levels = 4, out_channels = 8;  // 8 = albedo 3 + normal 3 + depth 1 + lighting 1
  std::uint64_t seed = 1;
};
Network make_unet(const UnetSpec& spec);

}  // namespace rtlm::mpbr::ir
