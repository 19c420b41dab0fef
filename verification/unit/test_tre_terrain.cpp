// Unit tests of the TRE terrain: the texel format (5/6/5 packing round trips), the fractal
// generator (determinism across runs and thread counts, a crop equal bit for bit to the same
// window of the whole map, seeds that differ, heights within the 16-bit range with flat water,
// every land cover present on a large map, the palette's classes and colours, parameter
// errors), and the heightmap loader on PNG/TIFF files written here through OpenImageIO (8- and
// 16-bit and float heights, crops, colour images, palette colouring, every error path).
#include "scenes/terrain/terrain.hpp"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "scenes/terrain/fractal.hpp"
#include "scenes/terrain/heightmap.hpp"
#include "verification/support/expect_error.hpp"

namespace {

using namespace rtlm::scenes;
using rtlm::testing::expect_error;
namespace fs = std::filesystem;

constexpr double kInf = std::numeric_limits<double>::infinity();

// The texels of window `w` of terrain `t`.
std::vector<Texel> window_of(const Terrain& t, Window w) {
  std::vector<Texel> out;
  for (int y = w.y; y < w.y + w.h; ++y)
    for (int x = w.x; x < w.x + w.w; ++x) out.push_back(t.at(x, y));
  return out;
}

// ---- texel format --------------------------------------------------------------------------

TEST(TreTexel, Pack565RoundTripsEveryColour) {
  for (unsigned c = 0; c <= 0xFFFFu; ++c) {
    float rgb[3];
    unpack565(static_cast<std::uint16_t>(c), rgb);
    ASSERT_EQ(pack565(rgb[0], rgb[1], rgb[2]), c);
  }
}

TEST(TreTexel, Pack565RoundsAndClamps) {
  EXPECT_EQ(pack565(0, 0, 0), 0u);
  EXPECT_EQ(pack565(1, 1, 1), 0xFFFFu);
  EXPECT_EQ(pack565(2.0f, -1.0f, 0.0f), 0xF800u);
  EXPECT_EQ(pack565(0.0f, 1.0f, 0.0f), 0x07E0u);
  // 0.5 * 31 = 15.5 rounds to 16; 0.5 * 63 = 31.5 rounds to 32.
  EXPECT_EQ(pack565(0.5f, 0.5f, 0.5f), (16u << 11) | (32u << 5) | 16u);
  float rgb[3];
  unpack565(0xF800u, rgb);
  EXPECT_FLOAT_EQ(rgb[0], 1.0f);
  EXPECT_FLOAT_EQ(rgb[1], 0.0f);
  EXPECT_FLOAT_EQ(rgb[2], 0.0f);
}

TEST(TreTexel, HeightAndColourInterleave) {
  const Texel t = make_texel(0x1234, 0xABCD);
  EXPECT_EQ(t, 0xABCD1234u);
  EXPECT_EQ(texel_height(t), 0x1234u);
  EXPECT_EQ(texel_color(t), 0xABCDu);
  EXPECT_EQ(texel_height(make_texel(0xFFFF, 0)), 0xFFFFu);
  EXPECT_EQ(texel_color(make_texel(0, 0xFFFF)), 0xFFFFu);
}

// ---- fractal generator ---------------------------------------------------------------------

FractalParams small_map(std::uint64_t seed = 7) {
  FractalParams p;
  p.seed = seed;
  p.width = 300;
  p.height = 260;
  return p;
}

TEST(TreFractal, DeterministicAcrossRunsAndThreadCounts) {
  FractalParams p = small_map();
  p.threads = 1;
  const Terrain a = generate_fractal(p);
  ASSERT_EQ(a.texels.size(), 300u * 260u);
  EXPECT_EQ(a.info.width, 300);
  EXPECT_EQ(a.info.height, 260);
  EXPECT_TRUE(a.info.crop.whole());
  const Terrain b = generate_fractal(p);
  EXPECT_EQ(a.texels, b.texels);
  for (int threads : {2, 3, 7}) {
    p.threads = threads;
    EXPECT_EQ(generate_fractal(p).texels, a.texels) << threads << " threads";
  }
}

TEST(TreFractal, CropIsTheSameWindowOfTheWholeMap) {
  const FractalParams p = small_map();
  const Terrain full = generate_fractal(p);
  for (Window w : {Window{0, 0, 4, 4}, Window{13, 29, 101, 57}, Window{296, 256, 4, 4},
                   Window{0, 100, 300, 9}, Window{150, 0, 150, 260}, Window{7, 8, 17, 250}}) {
    const Terrain crop = generate_fractal(p, w);
    EXPECT_EQ(crop.info.width, w.w);
    EXPECT_EQ(crop.info.height, w.h);
    EXPECT_EQ(crop.info.crop.x, w.x);
    EXPECT_EQ(crop.info.crop.y, w.y);
    EXPECT_EQ(crop.info.source_width, 300);
    EXPECT_EQ(crop.info.source_height, 260);
    EXPECT_EQ(crop.texels, window_of(full, w)) << w.x << "," << w.y << " " << w.w << "x" << w.h;
  }
  // The raw writer fills exactly w*h texels.
  std::vector<Texel> buf(20 * 10 + 1, 0xDEADBEEFu);
  generate_fractal(p, Window{5, 5, 20, 10}, buf.data());
  EXPECT_EQ(buf.back(), 0xDEADBEEFu);
  EXPECT_EQ(std::vector<Texel>(buf.begin(), buf.end() - 1), window_of(full, {5, 5, 20, 10}));
}

TEST(TreFractal, CropOfAHugeMapCostsOnlyTheCrop) {
  // 65536 x 65536 texels would be 16 GiB; a 64 x 48 corner of it is generated alone.
  FractalParams p;
  p.width = p.height = 65536;
  const Terrain c = generate_fractal(p, Window{65536 - 64, 65536 - 48, 64, 48});
  EXPECT_EQ(c.texels.size(), 64u * 48u);
  EXPECT_EQ(c.bytes(), 64u * 48u * 4u);
  EXPECT_EQ(c.info.source_width, 65536);
  // Its texels are those of the same window of any map size holding it: the map size only
  // bounds the window.
  FractalParams q = p;
  q.width = q.height = 65536;
  q.threads = 1;
  EXPECT_EQ(generate_fractal(q, Window{65536 - 64, 65536 - 48, 64, 48}).texels, c.texels);
  for (int y = 0; y < 48; y += 11)
    for (int x = 0; x < 64; x += 13) {
      const double h = fractal_height_m(p, 65536 - 64 + x, 65536 - 48 + y);
      EXPECT_NEAR(texel_height(c.at(x, y)) * p.height_scale_m, std::max(h, p.water_level_m),
                  0.5 * p.height_scale_m + 1e-9);
    }
}

TEST(TreFractal, SeedsGiveDifferentMaps) {
  const Terrain a = generate_fractal(small_map(1)), b = generate_fractal(small_map(2));
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.texels.size(); ++i)
    differ += texel_height(a.texels[i]) != texel_height(b.texels[i]);
  EXPECT_GT(differ, a.texels.size() * 8 / 10);
}

TEST(TreFractal, HeightsMatchTheShapeWithFlatWater) {
  FractalParams p = small_map();
  const Terrain t = generate_fractal(p);
  const auto water_units =
      static_cast<std::uint16_t>(std::lround(p.water_level_m / p.height_scale_m));
  for (int y = 0; y < t.info.height; y += 7)
    for (int x = 0; x < t.info.width; x += 5) {
      const double h = fractal_height_m(p, x, y);
      const std::uint16_t u = texel_height(t.at(x, y));
      if (h <= p.water_level_m) {
        ASSERT_EQ(u, water_units) << x << "," << y;
      } else {
        ASSERT_NEAR(u * p.height_scale_m, h, 0.5 * p.height_scale_m + 1e-9) << x << "," << y;
      }
    }
  EXPECT_DOUBLE_EQ(t.height_units(3, 4), texel_height(t.at(3, 4)) * 0.1 / 10.0);
}

// A large area at a coarse spacing, so whole ranges, lakes and snowfields are in one map.
struct CoverCensus {
  double fraction[5] = {};
  double min_m = kInf, max_m = -kInf;
};

CoverCensus census(const FractalParams& p, const Terrain& t) {
  CoverCensus c;
  std::size_t n = 0;
  for (int y = 1; y + 1 < t.info.height; ++y)
    for (int x = 1; x + 1 < t.info.width; ++x) {
      const double h = fractal_height_m(p, x, y);
      const double gx =
          (fractal_height_m(p, x + 1, y) - fractal_height_m(p, x - 1, y)) / (2 * p.spacing_m);
      const double gy =
          (fractal_height_m(p, x, y + 1) - fractal_height_m(p, x, y - 1)) / (2 * p.spacing_m);
      c.fraction[static_cast<int>(
          terrain_cover(h, std::hypot(gx, gy), p.water_level_m, p.snow_line_m))] += 1;
      const double m = texel_height(t.at(x, y)) * p.height_scale_m;
      c.min_m = std::min(c.min_m, m);
      c.max_m = std::max(c.max_m, m);
      ++n;
    }
  for (double& f : c.fraction) f /= static_cast<double>(n);
  return c;
}

TEST(TreFractal, LargeMapHasEveryCoverAndAlpineRelief) {
  FractalParams p;
  p.seed = 3;
  p.width = p.height = 400;
  p.spacing_m = 100.0;  // 40 km square
  const Terrain t = generate_fractal(p);
  const CoverCensus c = census(p, t);
  for (int k = 0; k < 5; ++k) EXPECT_GT(c.fraction[k], 0.0005) << to_string(static_cast<Cover>(k));
  EXPECT_GT(c.fraction[static_cast<int>(Cover::water)], 0.01);
  EXPECT_GT(c.fraction[static_cast<int>(Cover::snow)], 0.001);
  EXPECT_GT(c.fraction[static_cast<int>(Cover::vegetation)], 0.3);
  EXPECT_LT(c.fraction[static_cast<int>(Cover::water)], 0.6);
  // "A few hundred to ~2000 m of relief": the defaults span base .. base + relief.
  EXPECT_GT(c.max_m - c.min_m, 1200.0);
  EXPECT_LT(c.max_m, p.base_m + p.relief_m + 1.0);
  EXPECT_GE(c.min_m, p.water_level_m - 0.05);
}

// ---- palette -------------------------------------------------------------------------------

struct Rgb {
  float r, g, b;
};
Rgb rgb_of(std::uint16_t c) {
  float v[3];
  unpack565(c, v);
  return {v[0], v[1], v[2]};
}

TEST(TrePalette, ClassesByHeightAndSlope) {
  const double water = 100, snow = 1500;
  EXPECT_EQ(terrain_cover(50, 0.0, water, snow), Cover::water);
  EXPECT_EQ(terrain_cover(100, 0.0, water, snow), Cover::water);  // at the level: water
  EXPECT_EQ(terrain_cover(102, 0.05, water, snow), Cover::sand);
  EXPECT_EQ(terrain_cover(102, 0.8, water, snow), Cover::rock);  // a cliff at the shore
  EXPECT_EQ(terrain_cover(400, 0.1, water, snow), Cover::vegetation);
  EXPECT_EQ(terrain_cover(400, 1.0, water, snow), Cover::rock);
  EXPECT_EQ(terrain_cover(1700, 0.2, water, snow), Cover::snow);
  EXPECT_EQ(terrain_cover(1700, 2.0, water, snow), Cover::rock);  // snow slides off
  // No water level and no snow line: neither appears at any height.
  EXPECT_EQ(terrain_cover(-50, 0.0, -kInf, kInf), Cover::vegetation);
  EXPECT_EQ(terrain_cover(9000, 0.0, -kInf, kInf), Cover::vegetation);
}

TEST(TrePalette, ColoursLookLikeTheirClass) {
  const double water = 100, snow = 1500;
  for (double v : {-1.0, 0.0, 1.0}) {
    const Rgb w = rgb_of(terrain_colour(95, 0.0, water, snow, v));
    EXPECT_GT(w.b, w.r);
    EXPECT_GT(w.b, 0.25f);
    const Rgb deep = rgb_of(terrain_colour(0, 0.0, water, snow, v));
    EXPECT_LT(deep.b + deep.g, w.b + w.g);  // deeper is darker
    const Rgb s = rgb_of(terrain_colour(101, 0.0, water, snow, v));
    EXPECT_GT(s.r, s.b + 0.15f);
    const Rgb g = rgb_of(terrain_colour(400, 0.1, water, snow, v));
    EXPECT_GT(g.g, g.r);
    EXPECT_GT(g.g, g.b);
    const Rgb r = rgb_of(terrain_colour(600, 1.5, water, snow, v));
    EXPECT_LT(std::fabs(r.r - r.g), 0.12f);
    EXPECT_GT(r.r, 0.3f);
    const Rgb n = rgb_of(terrain_colour(1800, 0.1, water, snow, v));
    EXPECT_GT(std::min({n.r, n.g, n.b}), 0.85f);
  }
  // Variation changes vegetation tones, not their class.
  EXPECT_NE(terrain_colour(400, 0.1, water, snow, -1.0),
            terrain_colour(400, 0.1, water, snow, 1.0));
}

// ---- parameter errors ----------------------------------------------------------------------

TEST(TreFractal, RejectsBadParametersAndCrops) {
  FractalParams p = small_map();
  expect_error<std::invalid_argument>(
      [&] {
        fractal_info(p, {290, 10, 20, 20});
      },
      {"crop window x=290 y=10 w=20 h=20", "300x260"});
  expect_error<std::invalid_argument>(
      [&] {
        fractal_info(p, {-1, 0, 10, 10});
      },
      {"x=-1", "300x260"});
  expect_error<std::invalid_argument>([&] { fractal_info(p, {0, 0, 3, 10}); }, {"w=3", "4x4"});
  p.width = 3;
  expect_error<std::invalid_argument>([&] { generate_fractal(p); }, {"width = 3", "[4, 65536]"});
  p = small_map();
  p.relief_m = 7000;
  expect_error<std::invalid_argument>([&] { fractal_info(p); }, {"16-bit", "6553.5"});
  p = small_map();
  p.spacing_m = 0;
  expect_error<std::invalid_argument>([&] { fractal_info(p); }, {"spacing_m"});
  p = small_map();
  p.octaves = 0;
  expect_error<std::invalid_argument>([&] { fractal_info(p); }, {"octaves = 0"});
  p = small_map();
  p.threads = 0;
  expect_error<std::invalid_argument>([&] { fractal_info(p); }, {"threads = 0"});
  p = small_map();
  expect_error<std::invalid_argument>([&] { generate_fractal(p, {}, nullptr); }, {"null"});
  p.water_level_m = std::nan("");
  expect_error<std::invalid_argument>([&] { fractal_info(p); }, {"water_level_m"});
}

// ---- heightmap loader ----------------------------------------------------------------------

class TreHeightmap : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(RTLM_BINARY_DIR) / "test_tmp" / "tre_heightmap";
    fs::create_directories(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  template <class T>
  std::string write(const std::string& name, int w, int h, int nch, OIIO::TypeDesc type,
                    const std::vector<T>& data) {
    const std::string file = path(name);
    auto out = OIIO::ImageOutput::create(file);
    EXPECT_TRUE(out) << OIIO::geterror();
    OIIO::ImageSpec spec(w, h, nch, type);
    EXPECT_TRUE(out->open(file, spec)) << out->geterror();
    EXPECT_TRUE(out->write_image(type, data.data())) << out->geterror();
    out->close();
    return file;
  }

  static std::uint16_t pattern(int x, int y) {
    return static_cast<std::uint16_t>((x * 131 + y * 977 + x * y * 7) & 0xFFFF);
  }
  std::string write16(const std::string& name, int w, int h) {
    std::vector<std::uint16_t> v;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) v.push_back(pattern(x, y));
    return write(name, w, h, 1, OIIO::TypeDesc::UINT16, v);
  }

  fs::path dir_;
};

TEST_F(TreHeightmap, Loads16BitPngAndTiffExactly) {
  for (const char* name : {"h16.png", "h16.tif"}) {
    HeightmapParams p;
    p.height_file = write16(name, 37, 23);
    p.spacing_m = 30;
    p.height_scale_m = 0.5;
    const Terrain t = load_heightmap(p);
    ASSERT_EQ(t.info.width, 37) << name;
    ASSERT_EQ(t.info.height, 23);
    EXPECT_EQ(t.info.source_width, 37);
    EXPECT_EQ(t.info.source, p.height_file);
    EXPECT_DOUBLE_EQ(t.info.units_per_height(), 0.5 / 30);
    for (int y = 0; y < 23; ++y)
      for (int x = 0; x < 37; ++x)
        ASSERT_EQ(texel_height(t.at(x, y)), pattern(x, y)) << name << " " << x << "," << y;
  }
}

TEST_F(TreHeightmap, EightBitScalesToTheSixteenBitRange) {
  std::vector<std::uint8_t> v;
  for (int i = 0; i < 8 * 6; ++i) v.push_back(static_cast<std::uint8_t>(i * 5));
  HeightmapParams p;
  p.height_file = write("h8.png", 8, 6, 1, OIIO::TypeDesc::UINT8, v);
  const Terrain t = load_heightmap(p);
  for (int i = 0; i < 8 * 6; ++i)
    EXPECT_EQ(texel_height(t.texels[static_cast<std::size_t>(i)]),
              v[static_cast<std::size_t>(i)] * 257);
}

TEST_F(TreHeightmap, FloatIsMetres) {
  std::vector<float> m;
  for (int i = 0; i < 6 * 5; ++i) m.push_back(12.34f * static_cast<float>(i));
  HeightmapParams p;
  p.height_file = write("hf.tif", 6, 5, 1, OIIO::TypeDesc::FLOAT, m);
  p.height_scale_m = 0.25;
  const Terrain t = load_heightmap(p);
  for (int i = 0; i < 30; ++i)
    EXPECT_EQ(texel_height(t.texels[static_cast<std::size_t>(i)]),
              std::lround(m[static_cast<std::size_t>(i)] / 0.25));
  m[7] = -3.0f;
  p.height_file = write("hf_neg.tif", 6, 5, 1, OIIO::TypeDesc::FLOAT, m);
  expect_error<std::runtime_error>([&] { load_heightmap(p); },
                                   {"hf_neg.tif", "pixel (1, 1)", "-3"});
  m[7] = std::nanf("");
  p.height_file = write("hf_nan.tif", 6, 5, 1, OIIO::TypeDesc::FLOAT, m);
  expect_error<std::runtime_error>([&] { load_heightmap(p); }, {"hf_nan.tif", "pixel (1, 1)"});
}

TEST_F(TreHeightmap, CropReadsOnlyTheWindowAndEqualsIt) {
  HeightmapParams p;
  p.height_file = write16("crop.png", 50, 40);
  p.water_level_m = 1000;
  p.snow_line_m = 5000;
  const Terrain full = load_heightmap(p);
  for (Window w : {Window{0, 0, 4, 4}, Window{10, 7, 20, 30}, Window{46, 36, 4, 4},
                   Window{0, 39 - 4, 50, 5}}) {
    p.crop = w;
    const Terrain c = load_heightmap(p);
    EXPECT_EQ(c.info.width, w.w);
    EXPECT_EQ(c.info.crop.x, w.x);
    EXPECT_EQ(c.info.source_height, 40);
    // Heights and palette colours (slopes use the texels beyond the crop's edge).
    EXPECT_EQ(c.texels, window_of(full, w));
  }
  p.crop = {45, 0, 10, 10};
  expect_error<std::runtime_error>([&] { load_heightmap(p); }, {"crop.png", "x=45", "50x40"});
}

TEST_F(TreHeightmap, CropConvertsOnlyItsWindow) {
  // NaN metres outside the crop and its one-texel border: the whole image is rejected, the
  // crop loads, so the texels outside the window are never converted or kept.
  const int w = 40, h = 30;
  std::vector<float> m(static_cast<std::size_t>(w * h), 100.0f);
  for (int x = 0; x < w; ++x) m[static_cast<std::size_t>(2 * w + x)] = std::nanf("");   // row 2
  for (int y = 0; y < h; ++y) m[static_cast<std::size_t>(y * w + 35)] = std::nanf("");  // column 35
  HeightmapParams p;
  p.height_file = write("nan_outside.tif", w, h, 1, OIIO::TypeDesc::FLOAT, m);
  expect_error<std::runtime_error>([&] { load_heightmap(p); },
                                   {"nan_outside.tif", "pixel (35, 0)"});
  p.crop = {5, 4, 29, 25};  // columns 4..34 and rows 3..29 with the border
  const Terrain t = load_heightmap(p);
  for (Texel x : t.texels) EXPECT_EQ(texel_height(x), 1000);
  p.crop = {5, 4, 30, 25};  // the border now reaches column 35
  expect_error<std::runtime_error>([&] { load_heightmap(p); }, {"pixel (35, 3)"});
}

TEST_F(TreHeightmap, ColourImagePacksTo565) {
  const int w = 9, h = 7;
  std::vector<std::uint8_t> rgb;
  for (int i = 0; i < w * h; ++i)
    for (int k = 0; k < 3; ++k) rgb.push_back(static_cast<std::uint8_t>((i * 37 + k * 91) % 256));
  HeightmapParams p;
  p.height_file = write16("c_h.png", w, h);
  p.colour_file = write("c_rgb.png", w, h, 3, OIIO::TypeDesc::UINT8, rgb);
  p.crop = {2, 1, 5, 4};
  const Terrain t = load_heightmap(p);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x) {
      const auto i = static_cast<std::size_t>((y + 1) * w + (x + 2)) * 3;
      EXPECT_EQ(texel_color(t.at(x, y)),
                pack565(rgb[i] / 255.0f, rgb[i + 1] / 255.0f, rgb[i + 2] / 255.0f));
      EXPECT_EQ(texel_height(t.at(x, y)), pattern(x + 2, y + 1));
    }
}

TEST_F(TreHeightmap, WithoutColourThePaletteColours) {
  // A ramp 0..63 m over 64 columns; water at 20 m, so the west is water, the east land.
  std::vector<std::uint16_t> v;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 64; ++x) v.push_back(static_cast<std::uint16_t>(x * 10));
  HeightmapParams p;
  p.height_file = write("ramp.png", 64, 8, 1, OIIO::TypeDesc::UINT16, v);
  p.water_level_m = 20;
  const Terrain t = load_heightmap(p);
  const double slope = 1.0 / 10.0;  // 1 m per 10 m texel
  for (int x = 1; x < 63; ++x)
    EXPECT_EQ(texel_color(t.at(x, 3)),
              terrain_colour(x, slope, 20, kInf, palette_variation(x * 10.0, 30.0)))
        << x;
  EXPECT_EQ(terrain_cover(5, slope, 20, kInf), Cover::water);
  EXPECT_EQ(terrain_cover(60, slope, 20, kInf), Cover::vegetation);
}

TEST_F(TreHeightmap, Errors) {
  HeightmapParams p;
  p.height_file = path("no_such_file.png");
  expect_error<std::runtime_error>([&] { load_heightmap(p); },
                                   {"no_such_file.png", "height image: cannot read", "no such file"});
  {
    std::ofstream(path("garbage.png")) << "this is not a PNG";
    p.height_file = path("garbage.png");
    expect_error<std::runtime_error>([&] { load_heightmap(p); }, {"garbage.png", "cannot read"});
  }
  std::vector<std::uint16_t> rgb16(10 * 8 * 3, 100);
  p.height_file = write("rgb_height.png", 10, 8, 3, OIIO::TypeDesc::UINT16, rgb16);
  expect_error<std::runtime_error>([&] { load_heightmap(p); },
                                   {"rgb_height.png", "3 channels", "greyscale"});

  std::vector<std::int16_t> s16(10 * 8, 5);
  p.height_file = write("signed.tif", 10, 8, 1, OIIO::TypeDesc::INT16, s16);
  expect_error<std::runtime_error>([&] { load_heightmap(p); },
                                   {"signed.tif", "int16", "not supported"});

  p.height_file = write16("size_h.png", 12, 10);
  p.colour_file =
      write("size_c.png", 10, 10, 3, OIIO::TypeDesc::UINT8, std::vector<std::uint8_t>(300, 9));
  expect_error<std::runtime_error>([&] { load_heightmap(p); },
                                   {"size_c.png", "10x10", "size_h.png", "12x10"});
  p.colour_file =
      write("grey_c.png", 12, 10, 1, OIIO::TypeDesc::UINT8, std::vector<std::uint8_t>(120, 9));
  expect_error<std::runtime_error>([&] { load_heightmap(p); }, {"grey_c.png", "1 channel"});
  p.colour_file = path("missing_colour.png");
  expect_error<std::runtime_error>([&] { load_heightmap(p); },
                                   {"missing_colour.png", "colour image: cannot read", "no such file"});

  p.colour_file.clear();
  p.height_file = write16("tiny.png", 3, 10);
  expect_error<std::runtime_error>([&] { load_heightmap(p); }, {"tiny.png", "3x10"});
  p.height_file = write16("ok.png", 10, 10);
  p.spacing_m = -1;
  expect_error<std::runtime_error>([&] { load_heightmap(p); }, {"ok.png", "spacing_m"});
}

TEST_F(TreHeightmap, Sidecar) {
  write16("side.png", 8, 8);
  {
    std::ofstream(path("side.json"))
        << R"({"height_file": "side.png", "spacing_m": 25.5, "height_scale_m": 0.2, "note": 1})";
  }
  const HeightmapParams p = read_heightmap_sidecar(path("side.json"));
  EXPECT_EQ(p.height_file, path("side.png"));
  EXPECT_DOUBLE_EQ(p.spacing_m, 25.5);
  EXPECT_DOUBLE_EQ(p.height_scale_m, 0.2);
  EXPECT_TRUE(p.colour_file.empty());
  EXPECT_EQ(load_heightmap(p).info.width, 8);
  {
    std::ofstream(path("bad.json"))
        << R"({"height_file": "side.png", "spacing_m": "ten", "height_scale_m": 0.2})";
  }
  expect_error<std::runtime_error>([&] { read_heightmap_sidecar(path("bad.json")); },
                                   {"bad.json", "spacing_m"});
  { std::ofstream(path("bad2.json")) << R"({"spacing_m": 1, "height_scale_m": 0.2})"; }
  expect_error<std::runtime_error>([&] { read_heightmap_sidecar(path("bad2.json")); },
                                   {"bad2.json", "height_file"});
  expect_error<std::runtime_error>([&] { read_heightmap_sidecar(path("none.json")); },
                                   {"none.json", "heightmap sidecar: cannot read", "no such file"});
}

}  // namespace
