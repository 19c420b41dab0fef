#pragma once
// Terrain maps as the TRE lays them out (Minor et al. 2005, "TRE Input Data"): a 2-D array of
// 32-bit texels, row-major (x fastest), each a 16-bit height and a 16-bit 5/6/5 colour
// interleaved so one DMA brings both.
//
//   bits  0-15  height, unsigned; metres = height * height_scale_m
//   bits 16-31  colour 5/6/5: red in bits 31-27, green 26-21, blue 20-16
//
// Map coordinates: x to the east (columns), y to the south (rows), both in texels; texel
// (x, y) is the height-field vertex at (x, y). The surface between vertices is the one Embree's
// grid geometry builds: cell (x, y) split along the diagonal from (x+1, y) to (x, y+1).
// Heights in "map units" (one unit = one texel spacing) are height * height_scale_m / spacing_m.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace rtlm::scenes {

using Texel = std::uint32_t;

constexpr std::uint16_t texel_height(Texel t) { return static_cast<std::uint16_t>(t & 0xFFFFu); }
constexpr std::uint16_t texel_color(Texel t) { return static_cast<std::uint16_t>(t >> 16); }
constexpr Texel make_texel(std::uint16_t height, std::uint16_t color565) {
  return static_cast<Texel>(height) | (static_cast<Texel>(color565) << 16);
}
// Colour channels in [0, 1] <-> 5/6/5 (rounded to nearest, clamped).
std::uint16_t pack565(float r, float g, float b);
void unpack565(std::uint16_t c, float rgb[3]);

// A window of a map in texels; w = h = 0 means the whole map.
struct Window {
  int x = 0, y = 0, w = 0, h = 0;
  bool whole() const { return w == 0 && h == 0; }
};

struct TerrainInfo {
  int width = 0, height = 0;     // texels of the loaded map (the crop, if cropped)
  double spacing_m = 10.0;       // metres between texels
  double height_scale_m = 0.1;   // metres per height unit
  Window crop;                   // the window of the source map this is (whole = not cropped)
  int source_width = 0, source_height = 0;  // the full source map
  std::string source;            // "procedural seed=..." or the file name
  // Height of a 16-bit value in map units (texel spacings).
  double units_per_height() const { return height_scale_m / spacing_m; }
};

// A map in host memory.
struct Terrain {
  TerrainInfo info;
  std::vector<Texel> texels;  // info.width * info.height, row-major

  Texel at(int x, int y) const { return texels[static_cast<std::size_t>(y) * static_cast<std::size_t>(info.width) + static_cast<std::size_t>(x)]; }
  // Height in map units at vertex (x, y).
  double height_units(int x, int y) const { return texel_height(at(x, y)) * info.units_per_height(); }
  std::size_t bytes() const { return texels.size() * sizeof(Texel); }
};

}  // namespace rtlm::scenes
