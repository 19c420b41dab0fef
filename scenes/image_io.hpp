#pragma once
// Image files through OpenImageIO: PNG output of display values (8 bits per channel, the value
// quantised as round(v * 255) after clamping to [0, 1]: the values are already display
// (sRGB-encoded) values, so no transfer curve is applied), and reading any format OIIO knows
// into display values in [0, 1] (8/16-bit integers are normalised by OIIO; 1 channel is
// replicated to grey RGB, a 4th channel (alpha) is dropped).
#include <filesystem>

#include "scenes/image.hpp"

namespace rtlm::scenes {

// std::runtime_error naming the file when it cannot be written (or the image is empty).
void write_png(const std::filesystem::path& path, const Image& img);
// std::runtime_error naming the file when it is missing, unreadable or has an unsupported
// channel count.
Image read_image(const std::filesystem::path& path);

// The 8-bit value write_png stores for a display value.
inline unsigned char quantize8(float v) {
  const float c = v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v);
  return static_cast<unsigned char>(static_cast<int>(c * 255.0f + 0.5f));
}

}  // namespace rtlm::scenes
