#pragma once
// Procedural terrain for the TRE: seeded fractal height fields at any size, coloured by height
// and slope (water, sand, vegetation, rock, snow). The TRE paper rendered a 7455x8005 map at
// 10 m (Minor et al. 2005, benchmark settings); this generator makes maps of that kind.
//
// Every texel is a pure function of (params, x, y): a crop is bit for bit the same window of
// the full map, so a scene that names a window of a large map generates only that window (the
// TRE client's "map cropping"). Rows may be split over threads; the result does not depend on
// the thread count.
//
// Shape: a domain-warped ridged multifractal (Musgrave's ridged fBm, "Texturing and Modeling:
// A Procedural Approach", ch. 16) of 2-D gradient noise (Perlin 2002, quintic fade), masked by
// a low-frequency "range" field so that mountain ranges alternate with rolling lowlands and
// valleys; everything below the water level is flattened to it.
#include <cstdint>

#include "scenes/terrain/terrain.hpp"

namespace rtlm::scenes {

struct FractalParams {
  std::uint64_t seed = 1;
  int width = 1024, height = 1024;  // texels of the whole map, each in [4, 65536]
  // Metres between texels; 10 m is the TRE benchmark map's spacing (Minor et al. 2005).
  double spacing_m = 10.0;
  // Metres per 16-bit height unit: 0.1 m gives 6553.5 m of range, above any relief below.
  double height_scale_m = 0.1;
  // Shape. Design choices, not published values: peaks up to ~2200 m over valleys at a few
  // hundred metres, ranges ~12 km wide, resembles an alpine landscape (the Alps rise ~2-3 km
  // over valleys 10-20 km apart) and keeps 2048 map steps of visibility (20 km) full of ridges.
  double base_m = 50.0;             // height of the lowest point of the shape (> water floor)
  double relief_m = 2400.0;         // from the lowest to the highest possible point
  double feature_size_m = 12000.0;  // wavelength of the largest ridged octave
  int octaves = 9;                  // ridged octaves: 12 km / 2^8 = 47 m, ~5 texels at 10 m
  double lacunarity = 2.0;          // frequency ratio between octaves (the usual fBm choice)
  double gain = 0.5;                // amplitude ratio between octaves (fBm with H = 1)
  double warp = 0.35;               // domain warp, in units of feature_size_m
  double range_size_m = 40000.0;    // wavelength of the mountains-versus-lowland mask
  double lowland_relief = 0.22;     // lowland relief as a fraction of the mountains'
  // Water and snow, metres: on the 7455x8005 benchmark map (seeds 1, 2) 8 % water and 2-3 %
  // snow (docs/tre-scenes.md).
  double water_level_m = 130.0;
  double snow_line_m = 1400.0;
  int threads = 2;  // host threads that generate rows (1..64)
};

// The map's info for a crop of it (whole() = the whole map). Throws std::invalid_argument
// naming the bad parameter, or the window and the map size when the crop is not inside the map
// or smaller than 4x4 texels (the shader's 4x4 neighbourhood).
TerrainInfo fractal_info(const FractalParams& p, Window crop = {});

// Writes the crop's texels (crop.w * crop.h, or the whole map's, row-major) to `out`, which
// must hold that many (std::invalid_argument if it is null).
void generate_fractal(const FractalParams& p, Window crop, Texel* out);

// Generates the crop (default: the whole map).
Terrain generate_fractal(const FractalParams& p, Window crop = {});

// The unquantised shape: height in metres of map vertex (x, y) before the water is flattened
// (below water_level_m means under water). Exposed for tests and tools.
double fractal_height_m(const FractalParams& p, int x, int y);

// Land cover classes of the palette, in the order the palette blends them.
enum class Cover : std::uint8_t { water, sand, vegetation, rock, snow };
const char* to_string(Cover c);

// The dominant cover at a point: height in metres, slope as |grad h| (rise over run, so 1.0 is
// 45 degrees), and the water level and snow line in metres (-infinity / +infinity: none).
Cover terrain_cover(double height_m, double slope, double water_level_m, double snow_line_m);

// The palette: a 5/6/5 colour for a point, blending the covers smoothly at their boundaries.
// `variation` in [-1, 1] (any smooth noise) varies the vegetation and rock tones so large areas
// are not flat colour; 0 gives the plain tone. Used by the generator and for heightmaps loaded
// without a colour image.
std::uint16_t terrain_colour(double height_m, double slope, double water_level_m,
                             double snow_line_m, double variation = 0.0);

// A smooth noise in [-1, 1] of the map position in metres (three octaves, ~800 m and finer):
// the palette's `variation` for maps that do not bring their own (loaded heightmaps).
double palette_variation(double x_m, double y_m);

}  // namespace rtlm::scenes
