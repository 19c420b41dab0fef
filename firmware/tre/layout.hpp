#pragma once
// Data structures the TRE's PPE, SPEs and client share through main memory.
//
// Accumulation buffer (Minor et al. 2005, "Image Compression Kernel"): a column-major 2-D array
// of single-precision (red, green, blue, count) per pixel, 16 bytes each:
//   pixel (x, y) at  accum_ea + (x * height + y) * 16
// count is the number of samples accumulated in the pixel; the colours are sums. A 16x16 tile
// is 16 columns of 256 contiguous bytes, so one DMA list of 16 elements fetches it.
#include <cstdint>

namespace rtlm::tre {

struct AccumPixel {
  float r = 0, g = 0, b = 0, count = 0;
};
static_assert(sizeof(AccumPixel) == 16);

inline constexpr std::uint64_t accum_offset(int x, int y, int height) {
  return (static_cast<std::uint64_t>(x) * static_cast<std::uint64_t>(height) + static_cast<std::uint64_t>(y)) * 16u;
}

// Compression tiles are 16x16 pixels; image sizes need not be multiples of 16 (edge tiles are
// partial and padded by the codec).
inline constexpr int kTile = 16;

// A sample the ray kernel took, recorded for the golden check (functional runs only): the ray
// and what the kernel found. Directions are unit length; t is the distance along it in map
// units; cell is the height-field cell of the hit, tri 0 for the triangle (x,y),(x+1,y),(x,y+1)
// and 1 for (x+1,y),(x+1,y+1),(x,y+1).
struct SampleRecord {
  float org[3];
  float dir[3];
  float t;          // hit distance, or the march limit when there is no hit
  std::int32_t cell_x, cell_y;
  std::int8_t tri;  // -1: no hit within the march limit
  std::int8_t pad[3];
};

}  // namespace rtlm::tre
