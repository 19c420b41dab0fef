// scenes/image.hpp: image comparison.
#include "scenes/image.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <vector>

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

namespace {

std::vector<double> luminance8(const Image& im) {
  std::vector<double> l(im.pixels());
  auto q = [](float v) { return std::round(std::clamp(static_cast<double>(v), 0.0, 1.0) * 255.0) / 255.0; };
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x)
      l[static_cast<std::size_t>(y) * static_cast<std::size_t>(im.width) + static_cast<std::size_t>(x)] =
          255.0 * (0.299 * q(im.at(x, y, 0)) + 0.587 * q(im.at(x, y, 1)) + 0.114 * q(im.at(x, y, 2)));
  return l;
}

// Separable 7-tap Gaussian (sigma 1.5) with mirrored edges (numpy's "reflect": no edge repeat).
std::vector<double> gauss7(const std::vector<double>& v, int w, int h) {
  constexpr int r = 3;
  std::array<double, 2 * r + 1> k{};
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[static_cast<std::size_t>(i + r)] = std::exp(-0.5 * (i / 1.5) * (i / 1.5));
  for (double& e : k) e /= sum;
  auto mirror = [](int i, int n) { return i < 0 ? -i : i >= n ? 2 * (n - 1) - i : i; };
  auto at = [w](int x, int y) { return static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x); };
  std::vector<double> tmp(v.size()), out(v.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int i = -r; i <= r; ++i) s += k[static_cast<std::size_t>(i + r)] * v[at(mirror(x + i, w), y)];
      tmp[at(x, y)] = s;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int i = -r; i <= r; ++i) s += k[static_cast<std::size_t>(i + r)] * tmp[at(x, mirror(y + i, h))];
      out[at(x, y)] = s;
    }
  return out;
}

}  // namespace

double ssim(const Image& a, const Image& b) {
  check_same(a, b, "ssim");
  if (a.width < 4 || a.height < 4)
    throw std::invalid_argument(fmt::format("ssim: {}x{} is smaller than the 4x4 the 7x7 window needs", a.width, a.height));
  const std::vector<double> la = luminance8(a), lb = luminance8(b);
  std::vector<double> aa(la.size()), bb(la.size()), ab(la.size());
  for (std::size_t i = 0; i < la.size(); ++i) {
    aa[i] = la[i] * la[i];
    bb[i] = lb[i] * lb[i];
    ab[i] = la[i] * lb[i];
  }
  const int w = a.width, h = a.height;
  const auto ma = gauss7(la, w, h), mb = gauss7(lb, w, h), saa = gauss7(aa, w, h), sbb = gauss7(bb, w, h),
             sab = gauss7(ab, w, h);
  const double c1 = (0.01 * 255) * (0.01 * 255), c2 = (0.03 * 255) * (0.03 * 255);
  double total = 0;
  for (std::size_t i = 0; i < la.size(); ++i) {
    const double va = saa[i] - ma[i] * ma[i], vb = sbb[i] - mb[i] * mb[i], cov = sab[i] - ma[i] * mb[i];
    total += ((2 * ma[i] * mb[i] + c1) * (2 * cov + c2)) / ((ma[i] * ma[i] + mb[i] * mb[i] + c1) * (va + vb + c2));
  }
  return total / static_cast<double>(la.size());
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
