#pragma once
// Image files through OpenImageIO: PNG output of display values (8 bits per channel, the value
// quantised as round(v * 255) after clamping to [0, 1]: the values are already display
// (sRGB-encoded) values, so no transfer curve is applied), and reading any format OIIO knows
// into display values in [0, 1] (8/16-bit integers are normalised by OIIO; 1 channel is
// replicated to grey RGB, a 4th channel (alpha) is dropped).
#include <cstdint>
#include <filesystem>

#include "scenes/image.hpp"

namespace rtlm::scenes {

// std::runtime_error naming the file when it cannot be written (or the image is empty).
void write_png(const std::filesystem::path& path, const Image& img);
// std::runtime_error naming the file when it is missing, not a regular file, unreadable, has
// an unsupported channel count or declares more than the limits above.
Image read_image(const std::filesystem::path& path);

// Limits on what an image file may declare, checked from its header before any pixel memory
// is allocated (a 74-byte PNG can declare 100000 x 100000 16-bit pixels).
inline constexpr std::uint64_t kMaxImagePixels = std::uint64_t{1} << 28;  // 268 M (16 k x 16 k)
// Deflate (PNG) cannot expand data by more than about 1032:1; a PNG whose declared raw size
// exceeds this ratio times its file size (plus a small allowance) has a lying header.
inline constexpr double kPngMaxExpansion = 1032.0;

// Refuses (std::runtime_error naming `role` and the file, the declared size and the limit) an
// image header that declares more than `max_pixels` pixels (`pixels`: the part that will be
// held in memory, e.g. a crop; the whole image when 0), a non-positive size, or, for PNG
// (`format_name` "png"), more raw bytes than the file could hold compressed.
void check_image_header(const std::filesystem::path& path, const char* role, const char* format_name,
                        int width, int height, int channels, std::size_t bytes_per_value,
                        std::uint64_t file_bytes, std::uint64_t max_pixels = kMaxImagePixels,
                        std::uint64_t pixels = 0);

// Refuses (std::runtime_error naming `role` and the file) a PNG whose chunks do not fit in its
// `file_bytes`: libpng allocates each chunk's declared length before reading it, so a 60-byte
// file declaring a 1.9 GB text chunk made it ask for 1.9 GB (found by verification/fuzz). Walks
// the chunk headers only (a few bytes read per chunk); files that are not PNG pass. Call it
// before OIIO::ImageInput::open, after tlm::check_input_file (scenes/image_check.cpp).
void check_image_chunks(const std::filesystem::path& path, const char* role, std::uint64_t file_bytes);

// The 8-bit value write_png stores for a display value.
inline unsigned char quantize8(float v) {
  const float c = v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v);
  return static_cast<unsigned char>(static_cast<int>(c * 255.0f + 0.5f));
}

}  // namespace rtlm::scenes
