// Unit test of the heightmap loader on real data no one here made: matplotlib's sample DEM
// jacksboro_fault_dem.npz, written as a 16-bit PNG + JSON sidecar by scripts/jacksboro_dem.py
// (the CTest fixture jacksboro_dem runs it into RTLM_BINARY_DIR/data). Checks the size, every
// texel's sum, sampled texels at known positions, the metre range and mean against the values
// the script computed from the npz, and that a crop is the same window.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "scenes/terrain/heightmap.hpp"

namespace {

using namespace rtlm::scenes;

const std::string kSidecar = std::string(RTLM_BINARY_DIR) + "/data/jacksboro_fault_dem.json";

nlohmann::json sidecar() {
  std::ifstream f(kSidecar);
  if (!f)
    throw std::runtime_error(kSidecar + " is missing: run the data_jacksboro_dem test (fixture)");
  return nlohmann::json::parse(f);
}

TEST(TreJacksboro, LoadsTheDemAsTheScriptWroteIt) {
  const nlohmann::json j = sidecar();
  const HeightmapParams p = read_heightmap_sidecar(kSidecar);
  const Terrain t = load_heightmap(p);
  // The npz's elevation array is 344 rows of 403 columns.
  EXPECT_EQ(t.info.width, 403);
  EXPECT_EQ(t.info.height, 344);
  EXPECT_EQ(t.info.width, j["width"].get<int>());
  EXPECT_EQ(t.info.height, j["height"].get<int>());
  EXPECT_DOUBLE_EQ(t.info.spacing_m, j["spacing_m"].get<double>());
  EXPECT_GT(t.info.spacing_m, 70.0);  // 3 arc-seconds: 74 m x 93 m at 36.6 N
  EXPECT_LT(t.info.spacing_m, 95.0);
  EXPECT_DOUBLE_EQ(t.info.height_scale_m, j["height_scale_m"].get<double>());

  long long sum = 0;
  double min_m = 1e300, max_m = -1e300, mean = 0;
  for (Texel x : t.texels) {
    const double m = texel_height(x) * t.info.height_scale_m;
    sum += texel_height(x);
    min_m = std::min(min_m, m);
    max_m = std::max(max_m, m);
    mean += m;
  }
  mean /= static_cast<double>(t.texels.size());
  EXPECT_EQ(sum, j["units_sum"].get<long long>());
  const double half_unit = 0.5 * t.info.height_scale_m;
  EXPECT_NEAR(min_m, j["min_m"].get<double>(), half_unit);
  EXPECT_NEAR(max_m, j["max_m"].get<double>(), half_unit);
  EXPECT_NEAR(mean, j["mean_m"].get<double>(), half_unit);
  EXPECT_NEAR(min_m, 236.0, half_unit);  // the DEM's published range in matplotlib's file
  EXPECT_NEAR(max_m, 1076.0, half_unit);
  for (const auto& s : j["samples"])
    EXPECT_EQ(texel_height(t.at(s["x"].get<int>(), s["y"].get<int>())), s["units"].get<int>())
        << s.dump();
}

TEST(TreJacksboro, CropIsTheWindow) {
  HeightmapParams p = read_heightmap_sidecar(kSidecar);
  const Terrain full = load_heightmap(p);
  p.crop = {100, 50, 128, 96};
  const Terrain c = load_heightmap(p);
  ASSERT_EQ(c.texels.size(), 128u * 96u);
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 128; ++x) ASSERT_EQ(c.at(x, y), full.at(x + 100, y + 50));
}

}  // namespace
