// scenes/image.hpp: image comparison.
#include "scenes/image.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace rtlm::scenes {

Image::Image(int w, int h, float r, float g, float b) : width(w), height(h) {
  if (w < 0 || h < 0) throw std::invalid_argument(fmt::format("Image: negative size {}x{}", w, h));
  rgb.resize(pixels() * 3);
  for (std::size_t i = 0; i < pixels(); ++i) {
    rgb[3 * i] = r;
    rgb[3 * i + 1] = g;
    rgb[3 * i + 2] = b;
  }
}

namespace {

void check_same(const Image& a, const Image& b, const char* what) {
  if (a.width != b.width || a.height != b.height)
    throw std::invalid_argument(fmt::format("{}: images differ in size ({}x{} vs {}x{})", what,
                                            a.width, a.height, b.width, b.height));
  if (a.empty()) throw std::invalid_argument(fmt::format("{}: empty images", what));
  if (a.rgb.size() != a.pixels() * 3 || b.rgb.size() != b.pixels() * 3)
    throw std::invalid_argument(
        fmt::format("{}: pixel data does not match the {}x{} size", what, a.width, a.height));
}

// Sum of squared differences over a window, in double (deterministic order).
double sse(const Image& a, const Image& b, int x0, int y0, int w, int h) {
  double s = 0;
  for (int y = y0; y < y0 + h; ++y)
    for (int x = x0; x < x0 + w; ++x)
      for (int c = 0; c < 3; ++c) {
        const double d = static_cast<double>(a.at(x, y, c)) - static_cast<double>(b.at(x, y, c));
        s += d * d;
      }
  return s;
}

double to_psnr(double sse_sum, std::size_t samples) {
  if (sse_sum == 0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(static_cast<double>(samples) / sse_sum);
}

}  // namespace

double psnr(const Image& a, const Image& b) {
  check_same(a, b, "psnr");
  return to_psnr(sse(a, b, 0, 0, a.width, a.height), a.pixels() * 3);
}

TilePsnr worst_tile(const Image& a, const Image& b, int tile) {
  check_same(a, b, "worst_tile");
  if (tile < 1)
    throw std::invalid_argument(fmt::format("worst_tile: tile size {} must be >= 1", tile));
  TilePsnr worst;
  bool first = true;
  for (int ty = 0; ty < a.height; ty += tile)
    for (int tx = 0; tx < a.width; tx += tile) {
      const int w = std::min(tile, a.width - tx), h = std::min(tile, a.height - ty);
      const double p = to_psnr(sse(a, b, tx, ty, w, h),
                               static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
      if (first || p < worst.psnr) {
        worst = TilePsnr{tx, ty, w, h, p};
        first = false;
      }
    }
  return worst;
}

}  // namespace rtlm::scenes
