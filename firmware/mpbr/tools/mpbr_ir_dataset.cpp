// mpbr_ir_dataset: the training and evaluation data of the inverse-rendering network
// (docs/mpbr-ir-net.md). Renders the project's synthetic indoor scenes
// (scenes/mpbr/background.hpp) for a range of seeds at one resolution and writes them as one
// NumPy .npy array, float32 little endian, shape (N, 13, H, W), channels
//   0-2 camera image (sRGB display values in [0, 1])     3-5  albedo (linear RGB)
//   6-8 normal (unit, camera frame)                       9    depth (m, along the optical axis)
//   10-12 lighting (linear RGB shading)
// The maps are the exact maps of the scene (same seed, same bits), the labels of training.
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "scenes/mpbr/background.hpp"

namespace {

using rtlm::scenes::mpbr::SyntheticParams;
using rtlm::scenes::mpbr::synthetic_indoor;

// The .npy version 1.0 header: magic, version, header length, a Python dict padded with
// spaces to a multiple of 64 bytes and ended by a newline.
std::string npy_header(std::uint64_t n, int h, int w) {
  std::string dict = fmt::format("{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, 13, {}, {}), }}", n, h, w);
  const std::size_t fixed = 10;  // magic 6 + version 2 + length 2
  std::size_t total = fixed + dict.size() + 1;
  const std::size_t padded = (total + 63) / 64 * 64;
  dict.append(padded - total, ' ');
  dict.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  const auto len = static_cast<std::uint16_t>(dict.size());
  out.push_back(static_cast<char>(len & 0xff));
  out.push_back(static_cast<char>(len >> 8));
  return out + dict;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Renders synthetic indoor scenes (camera image + exact PA maps) for a seed range as one .npy "
               "array (N, 13, H, W) float32: rgb 0-2, albedo 3-5, normal 6-8, depth 9, lighting 10-12"};
  std::uint64_t first = 1, count = 1;
  int width = 320, height = 240, samples = 4;
  std::string out;
  app.add_option("--first-seed", first, "first scene seed")->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 62));
  app.add_option("--count", count, "number of consecutive seeds")->check(CLI::Range(std::uint64_t{1}, std::uint64_t{100000}));
  app.add_option("--width", width, "image width in pixels")->check(CLI::Range(16, 8192));
  app.add_option("--height", height, "image height in pixels")->check(CLI::Range(16, 8192));
  app.add_option("--area-light-samples", samples, "n x n shadow samples of the ceiling light (SyntheticParams)")
      ->check(CLI::Range(1, 64));
  app.add_option("-o,--out", out, "output .npy file")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  std::ofstream f(out, std::ios::binary);
  if (!f) {
    std::cerr << fmt::format("mpbr_ir_dataset: cannot write '{}'\n", out);
    return 1;
  }
  f << npy_header(count, height, width);
  const std::size_t px = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  std::vector<float> buf(13 * px);
  try {
    for (std::uint64_t s = 0; s < count; ++s) {
      SyntheticParams p;
      p.seed = first + s;
      p.width = width;
      p.height = height;
      p.area_light_samples = samples;
      const auto sc = synthetic_indoor(p);
      const auto& m = sc.maps;
      for (std::size_t i = 0; i < px; ++i) {
        for (std::size_t c = 0; c < 3; ++c) {
          buf[(0 + c) * px + i] = sc.camera_image.rgb[3 * i + c];
          buf[(3 + c) * px + i] = m.albedo.rgb[3 * i + c];
          buf[(6 + c) * px + i] = m.normal.rgb[3 * i + c];
          buf[(10 + c) * px + i] = m.lighting.rgb[3 * i + c];
        }
        buf[9 * px + i] = m.depth[i];
      }
      f.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size() * sizeof(float)));
    }
  } catch (const std::exception& e) {
    std::cerr << "mpbr_ir_dataset: " << e.what() << "\n";
    return 1;
  }
  if (!f) {
    std::cerr << fmt::format("mpbr_ir_dataset: write to '{}' failed\n", out);
    return 1;
  }
  return 0;
}
