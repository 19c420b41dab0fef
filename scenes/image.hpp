#pragma once
// An RGB image of display values, the form in which frames leave the simulation (the TRE
// client's decoded frames) and reference renders are compared: row-major, three floats per
// pixel (red, green, blue), each in [0, 1] (display-referred, what an 8-bit PNG stores / 255).
#include <cstddef>
#include <limits>
#include <vector>

namespace rtlm::scenes {

struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;  // width * height * 3, row-major (x fastest)

  Image() = default;
  // A width x height image filled with (r, g, b); std::invalid_argument for a negative size.
  Image(int w, int h, float r = 0, float g = 0, float b = 0);

  bool empty() const { return width == 0 || height == 0; }
  std::size_t pixels() const {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
  std::size_t index(int x, int y) const {
    return (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
            static_cast<std::size_t>(x)) *
           3;
  }
  // Channel c (0 red, 1 green, 2 blue) of pixel (x, y); unchecked.
  float& at(int x, int y, int c) { return rgb[index(x, y) + static_cast<std::size_t>(c)]; }
  float at(int x, int y, int c) const { return rgb[index(x, y) + static_cast<std::size_t>(c)]; }
  float* pixel(int x, int y) { return rgb.data() + index(x, y); }
  const float* pixel(int x, int y) const { return rgb.data() + index(x, y); }
  void set(int x, int y, float r, float g, float b) {
    float* p = pixel(x, y);
    p[0] = r;
    p[1] = g;
    p[2] = b;
  }
};

// Peak signal-to-noise ratio in dB with peak 1.0 over every channel of every pixel:
// 10 log10(1 / MSE). Identical images give +infinity. std::invalid_argument when the sizes
// differ or the images are empty.
double psnr(const Image& a, const Image& b);

// The tile (default 16x16, the TRE's compression tile) with the lowest PSNR; edge tiles are
// partial. x, y are the tile's top-left pixel. Identical images give psnr = +infinity and the
// first tile.
struct TilePsnr {
  int x = 0, y = 0, w = 0, h = 0;
  double psnr = std::numeric_limits<double>::infinity();
};
TilePsnr worst_tile(const Image& a, const Image& b, int tile = 16);

// Mean structural similarity (Wang et al. 2004) of the 8-bit luminance (0.299 R + 0.587 G +
// 0.114 B of the values clamped to [0, 1] and rounded to 1/255, as a PNG holds them), 7x7
// Gaussian window with sigma 1.5, mirrored edges, C1 = (0.01 255)^2, C2 = (0.03 255)^2: the
// same measure as verification/bench/mpbr_widths.py. 1 for identical images.
// std::invalid_argument when the sizes differ, the images are empty or smaller than 4x4.
double ssim(const Image& a, const Image& b);

}  // namespace rtlm::scenes
