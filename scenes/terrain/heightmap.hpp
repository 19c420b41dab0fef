#pragma once
// Real terrain for the TRE: a greyscale heightmap image (PNG, TIFF, anything OpenImageIO reads)
// with an optional colour image of the same size, loaded into the TRE texel format.
//
// Heights, by the image's pixel type:
//   16-bit unsigned  the value is the height in 16-bit units (metres = value * height_scale_m)
//   8-bit unsigned   value * 257, so full white is the same height as 16-bit full white
//   half/float/double  metres; divided by height_scale_m and rounded, and it is an error when
//                    a value is not finite or falls outside [0, 65535] units
//   anything else (signed or 32-bit integers) is rejected.
// The image must have one channel. Row 0 of the image is the map's y = 0 (north), column 0 is
// x = 0 (west).
//
// Colour: the first three channels of the colour image (RGB or RGBA, any pixel type; OpenImageIO
// normalises integers to [0, 1]) packed to 5/6/5 with pack565, values taken as they are (no
// colour-space conversion). Without a colour image the palette of scenes/terrain/fractal.hpp
// colours each texel from its height and slope (central differences of the loaded heights),
// its tones varied by palette_variation() of the texel's position in the source map.
//
// Cropping: only the rows of the crop window (plus one row either side for the slopes) are read,
// a few rows at a time, and only the window's columns are kept, so a crop of a large map costs
// the crop's memory. A crop is bit for bit the same window of the whole map.
#include <cstdint>
#include <limits>
#include <string>

#include "scenes/terrain/terrain.hpp"

namespace rtlm::scenes {

struct HeightmapParams {
  std::string height_file;      // greyscale heightmap (required)
  std::string colour_file;      // optional colour image of the same size ("" = palette)
  double spacing_m = 10.0;      // metres between texels (the TRE benchmark map's 10 m)
  double height_scale_m = 0.1;  // metres per 16-bit unit (0.1 m: 6553.5 m of range)
  Window crop;                  // window of the image to load (whole = all of it)
  // Palette thresholds when there is no colour image: heights at or below the water level are
  // coloured as water (the heights themselves are kept), snow above the snow line. Default:
  // neither.
  double water_level_m = -std::numeric_limits<double>::infinity();
  double snow_line_m = std::numeric_limits<double>::infinity();
};

// The most texels a heightmap load holds (the crop plus its border): 2^30, 1 G texels (the TRE
// benchmark's map is 60 M). Above it, crop the map (tre.map.crop.*). The image header is also
// checked against the file's size before any row is decoded (scenes/image_io.hpp).
inline constexpr std::uint64_t kMaxHeightmapTexels = std::uint64_t{1} << 30;

// Loads the crop of the heightmap. Throws std::runtime_error naming the file and the problem:
// missing or unreadable file, wrong channel count, unsupported pixel type, a value out of the
// 16-bit range, a colour image of another size (both sizes named), a crop outside the image,
// or bad spacing / scale.
Terrain load_heightmap(const HeightmapParams& p);

// Reads a heightmap's JSON sidecar (as scripts/jacksboro_dem.py writes): "height_file"
// (required, relative to the sidecar's folder), "spacing_m" and "height_scale_m" (required
// numbers), "colour_file" (optional). Other keys are documentation and ignored. Throws
// std::runtime_error naming the file and the key.
HeightmapParams read_heightmap_sidecar(const std::string& json_file);

}  // namespace rtlm::scenes
