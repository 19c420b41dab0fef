// Unit tests of the Mobile-PBR background: the synthetic indoor scene (valid maps, unit
// normals, positive depth, the camera image equal to sRGB(albedo x lighting), determinism, the
// floor recovered from the maps), the map files (round trip through PNG/EXR, every error), the
// lighting threshold and the 3-D lighting map (against the scene's true lights), and the
// clustering: the PAMEM image decoded through the project's PPCD/UAC model
// (rtlm::mpbr::PamemPath) gives back the clustered maps exactly, the entries are the clusters'
// means, storage against PAMEM, tolerance and step behaviour, entry encodings, errors.
#include "scenes/mpbr/background.hpp"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "models/mpbr/ppcd_uac.hpp"
#include "models/mpbr/sram.hpp"
#include "scenes/mpbr/background_processing.hpp"
#include "tlm/config.hpp"
#include "verification/support/expect_error.hpp"

namespace {

using namespace rtlm::scenes::mpbr;
using rtlm::testing::expect_error;
using rtlm::mpbr::PaMap;
using rtlm::scenes::Image;
namespace fs = std::filesystem;

fs::path out_dir(const std::string& name) {
  fs::path d = fs::path(RTLM_BINARY_DIR) / "test_output" / "mpbr_background" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// The default scene, rendered once for the file.
const SyntheticScene& scene() {
  static const SyntheticScene s = synthetic_indoor();
  return s;
}

// ---- synthetic scene ----------------------------------------------------------------------

TEST(MpbrSynthetic, MapsAreConsistent) {
  const SyntheticScene& s = scene();
  const BackgroundMaps& m = s.maps;
  ASSERT_EQ(m.width, 640);
  ASSERT_EQ(m.height, 480);
  EXPECT_NO_THROW(m.validate());
  int saturated = 0, lit_emitters = 0;
  for (int y = 0; y < m.height; ++y)
    for (int x = 0; x < m.width; ++x) {
      const float* n = m.normal.pixel(x, y);
      ASSERT_NEAR(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0f, 1e-5f);
      ASSERT_GT(m.depth_at(x, y), 0.0f);
      // Normals face the camera: the view ray and the normal point against each other.
      const glm::dvec3 d = m.camera.ray(x, y, m.width, m.height);
      ASSERT_LT(glm::dot(d, glm::dvec3(n[0], n[1], n[2])), 0.0);
      for (int c = 0; c < 3; ++c) {
        const float a = m.albedo.at(x, y, c), l = m.lighting.at(x, y, c);
        ASSERT_GE(a, 0.0f);
        ASSERT_LE(a, 1.0f);
        ASSERT_GT(l, 0.0f);
        const float lin = srgb_decode(s.camera_image.at(x, y, c));
        if (a * l >= 1.0f) {
          ++saturated;
          ASSERT_EQ(s.camera_image.at(x, y, c), 1.0f);
        } else {
          ASSERT_NEAR(lin, a * l, 1e-5f + 1e-4f * a * l) << x << "," << y;
        }
        if (l > 20.0f) ++lit_emitters;
      }
    }
  EXPECT_GT(saturated, 0);  // the lights are visible
  EXPECT_GT(lit_emitters, 30);
  EXPECT_FALSE(s.description.empty());
  ASSERT_EQ(s.lights.size(), 2u);
}

TEST(MpbrSynthetic, DeterministicPerSeed) {
  SyntheticParams p;
  p.width = 160;
  p.height = 120;
  p.seed = 7;
  const SyntheticScene a = synthetic_indoor(p), b = synthetic_indoor(p);
  EXPECT_EQ(a.maps.depth, b.maps.depth);
  EXPECT_EQ(a.maps.lighting.rgb, b.maps.lighting.rgb);
  EXPECT_EQ(a.camera_image.rgb, b.camera_image.rgb);
  p.seed = 8;
  const SyntheticScene c = synthetic_indoor(p);
  EXPECT_NE(a.maps.depth, c.maps.depth);
  p.width = 4;
  expect_error<std::invalid_argument>([&] { synthetic_indoor(p); }, {"4x120"});
}

TEST(MpbrSynthetic, PointsOnTheFloorAndTheFloorFromTheMaps) {
  const SyntheticScene& s = scene();
  const BackgroundMaps& m = s.maps;
  // Every pixel whose normal is the floor's and whose depth puts it on the floor plane lies on
  // it; the bottom row sees the floor.
  for (int x = 0; x < m.width; x += 7) {
    const glm::dvec3 p = m.point(x, m.height - 1);
    EXPECT_NEAR(s.floor.distance(p), 0.0, 1e-4) << x;
  }
  const Plane f = floor_from_maps(m);
  EXPECT_GT(glm::dot(f.normal, s.floor.normal), std::cos(0.1 * 3.14159265 / 180));
  EXPECT_NEAR(f.offset, s.floor.offset, 1e-3);
  BackgroundMaps wall = m;
  for (std::size_t i = 0; i < wall.pixels(); ++i)
    wall.normal.rgb[3 * i] = 0, wall.normal.rgb[3 * i + 1] = 0, wall.normal.rgb[3 * i + 2] = 1;
  expect_error<std::runtime_error>([&] { floor_from_maps(wall); }, {"face up"});
}

// ---- files --------------------------------------------------------------------------------

TEST(MpbrBackgroundFiles, RoundTripThroughPngAndExr) {
  const fs::path d = out_dir("roundtrip");
  const BackgroundFiles f{d / "albedo.png", d / "normal.png", d / "depth.exr", d / "lighting.exr"};
  write_background(f, scene().maps);
  const BackgroundMaps r = load_background(f);
  const BackgroundMaps& m = scene().maps;
  EXPECT_EQ(r.depth, m.depth);  // float EXR: exact
  EXPECT_EQ(r.lighting.rgb, m.lighting.rgb);
  for (std::size_t i = 0; i < m.albedo.rgb.size(); ++i)
    ASSERT_NEAR(r.albedo.rgb[i], m.albedo.rgb[i], 0.5f / 255.0f + 1e-6f);
  for (std::size_t i = 0; i < m.pixels(); ++i) {
    const glm::vec3 a(r.normal.rgb[3 * i], r.normal.rgb[3 * i + 1], r.normal.rgb[3 * i + 2]);
    const glm::vec3 b(m.normal.rgb[3 * i], m.normal.rgb[3 * i + 1], m.normal.rgb[3 * i + 2]);
    ASSERT_NEAR(glm::length(a), 1.0f, 1e-5f);
    ASSERT_GT(glm::dot(a, b), std::cos(0.01f));  // 8-bit encoding: within ~0.6 degrees
  }
}

void write_exr(const fs::path& p, int w, int h, int nc, float v, OIIO::TypeDesc t) {
  auto out = OIIO::ImageOutput::create(p.string());
  ASSERT_TRUE(out);
  OIIO::ImageSpec spec(w, h, nc, t);
  std::vector<float> px(static_cast<std::size_t>(w * h * nc), v);
  ASSERT_TRUE(out->open(p.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
  out->close();
}

TEST(MpbrBackgroundFiles, Errors) {
  const fs::path d = out_dir("errors");
  const BackgroundFiles good{d / "albedo.png", d / "normal.png", d / "depth.exr",
                             d / "lighting.exr"};
  write_background(good, scene().maps);
  BackgroundFiles f = good;
  f.depth = d / "missing.exr";
  expect_error<std::runtime_error>([&] { load_background(f); }, {"missing.exr", "no such file"});
  write_exr(d / "small.exr", 320, 240, 1, 1.0f, OIIO::TypeDesc::FLOAT);
  f = good;
  f.depth = d / "small.exr";
  expect_error<std::runtime_error>([&] { load_background(f); },
                                   {"small.exr", "320x240", "expected 640x480"});
  write_exr(d / "depth3.exr", 640, 480, 3, 1.0f, OIIO::TypeDesc::FLOAT);
  f.depth = d / "depth3.exr";
  expect_error<std::runtime_error>([&] { load_background(f); }, {"depth3.exr", "3 channels"});
  write_exr(d / "depth8.png", 640, 480, 1, 0.5f, OIIO::TypeDesc::UINT8);
  f.depth = d / "depth8.png";
  expect_error<std::runtime_error>([&] { load_background(f); }, {"depth8.png", "not float"});
  write_exr(d / "zero.exr", 640, 480, 1, 0.0f, OIIO::TypeDesc::FLOAT);
  f.depth = d / "zero.exr";
  expect_error<std::runtime_error>([&] { load_background(f); }, {"depth", "> 0"});
  f = good;
  f.lighting = d / "albedo.png";
  expect_error<std::runtime_error>([&] { load_background(f); }, {"albedo.png", "not float"});
  f = good;
  write_exr(d / "flat.exr", 640, 480, 3, 0.0f, OIIO::TypeDesc::FLOAT);
  f.normal = d / "flat.exr";
  expect_error<std::runtime_error>([&] { load_background(f); }, {"flat.exr", "not a normal"});
}

// ---- threshold and 3-D lighting map -------------------------------------------------------

TEST(MpbrLighting, ThresholdSkipsDarkPixels) {
  const BackgroundMaps& m = scene().maps;
  float mx = 0.0f;
  for (float v : m.lighting.rgb) mx = std::max(mx, v);
  std::size_t prev = m.pixels() + 1;
  for (float t : {0.0f, 0.5f, 1.0f, 2.0f, 8.0f, 50.0f, mx + 1.0f}) {
    const LightingMap3D l = build_lighting_map(m, t);
    ASSERT_EQ(l.samples.size() + l.skipped, m.pixels());
    for (int y = 0; y < m.height; ++y)
      for (int x = 0; x < m.width; ++x) {
        const float* p = m.lighting.pixel(x, y);
        const bool bright = std::max({p[0], p[1], p[2]}) >= t;
        ASSERT_EQ(l.lit[static_cast<std::size_t>(y * m.width + x)] != 0, bright);
      }
    EXPECT_LE(l.samples.size(), prev);  // a higher threshold never lights more pixels
    prev = l.samples.size();
    if (t == 0.0f) {
      EXPECT_EQ(l.skipped, 0u);
    }
  }
  EXPECT_TRUE(build_lighting_map(m, mx + 1.0f).lights.empty());
  expect_error<std::invalid_argument>([&] { build_lighting_map(m, -1.0f); }, {"threshold"});
}

TEST(MpbrLighting, LightsAtTheScenesLights) {
  const SyntheticScene& s = scene();
  const LightingMap3D l = build_lighting_map(s.maps, ProcessingParams{}.light_threshold);
  ASSERT_EQ(l.lights.size(), 2u);
  // Match each true light to the nearest recovered one.
  for (const SyntheticLight& t : s.lights) {
    const Light3D* best = nullptr;
    for (const Light3D& r : l.lights)
      if (!best || glm::length(r.position - t.position) < glm::length(best->position - t.position))
        best = &r;
    ASSERT_NE(best, nullptr);
    for (const auto& smp : l.samples)
      ASSERT_GT(glm::dot(smp.normal, -glm::normalize(smp.position)), 0.0);
    std::printf(
        "light %s: true (%.3f %.3f %.3f) radiance %.1f; recovered (%.3f %.3f %.3f) "
        "intensity %.3f area %.4f m^2 from %d pixels\n",
        t.kind == SyntheticLight::Kind::Area ? "area" : "point", t.position.x, t.position.y,
        t.position.z, t.radiance.x, best->position.x, best->position.y, best->position.z,
        best->intensity.x, best->area, best->pixels);
    if (t.kind == SyntheticLight::Kind::Area) {
      // The panel is seen whole: its centroid, facing, area and intensity L x A.
      const double area = 4.0 * glm::length(t.u) * glm::length(t.v);
      EXPECT_LT(glm::length(best->position - t.position), 0.03);
      EXPECT_GT(glm::dot(best->normal, glm::normalize(glm::cross(t.u, t.v))) *
                    glm::dot(best->normal, glm::normalize(glm::cross(t.u, t.v))),
                0.999);
      // 10 %: the panel is ~500 pixels at ~5 m, sampled at pixel centres.
      EXPECT_NEAR(best->area / area, 1.0, 0.1);
      EXPECT_NEAR(best->intensity.x / (t.radiance.x * area), 1.0, 0.1);
    } else {
      // The bulb cube (side 0.08 m, a few pixels across): centroid within the cube, intensity
      // radiance x visible surface, one to three faces' worth of the light's intensity, with
      // 20 % for sampling a cube a few pixels wide at pixel centres.
      EXPECT_LT(glm::length(best->position - t.position), 0.08);
      EXPECT_GE(best->intensity.x / t.radiance.x, 0.8);
      EXPECT_LE(best->intensity.x / t.radiance.x, 3.6);
    }
  }
}

TEST(MpbrLighting, OtherSeedsTwoLightsFloorAndFit) {
  for (std::uint64_t seed = 2; seed <= 5; ++seed) {
    SyntheticParams sp;
    sp.seed = seed;
    sp.area_light_samples = 1;
    const SyntheticScene s = synthetic_indoor(sp);
    const LightingMap3D l = build_lighting_map(s.maps, ProcessingParams{}.light_threshold);
    ASSERT_EQ(l.lights.size(), 2u) << seed;
    double nearest = 1e9;
    for (const Light3D& r : l.lights)
      nearest = std::min(nearest, glm::length(r.position - s.lights[0].position));
    EXPECT_LT(nearest, 0.02) << seed;  // the ceiling panel's centre
    const Plane f = floor_from_maps(s.maps);
    EXPECT_NEAR(f.offset, s.floor.offset, 1e-3) << seed;
    const CompressedMaps c = compress_background(s.maps);
    EXPECT_TRUE(c.storage.fits) << seed;
    EXPECT_GT(c.storage.shading_psnr_db, 30.0) << seed;
  }
}

// ---- clustering ---------------------------------------------------------------------------

rtlm::mpbr::PamemPath path_for(const CompressedMaps& c, const ProcessingParams& p) {
  rtlm::mpbr::PamemPath path(p.ppcd, p.pamem_bytes);
  path.program(c.program);
  return path;
}

TEST(MpbrClustering, PpcdUacDecodeGivesBackTheClusteredMaps) {
  const ProcessingParams p;
  // The PAMEM size the project's SRAM model uses.
  EXPECT_EQ(p.pamem_bytes,
            static_cast<std::uint64_t>(
                rtlm::mpbr::SramParams::defaults(rtlm::mpbr::SramKind::Pamem).bytes));
  const CompressedMaps c = compress_background(scene().maps, p);
  const rtlm::mpbr::PamemPath path = path_for(c, p);
  EXPECT_EQ(path.layout().total_bytes, c.pamem.size());
  const BackgroundMaps e = expand(c);
  const auto& xo = c.program.x_offsets;
  const auto& yo = c.program.y_offsets;
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x)
      for (int m = 0; m < rtlm::mpbr::kPaMaps; ++m) {
        const auto f = path.address(static_cast<PaMap>(m), static_cast<std::uint32_t>(x),
                                    static_cast<std::uint32_t>(y));
        // The channel IDs are the clusters the offsets describe.
        ASSERT_LE(xo[f.cx], static_cast<std::uint32_t>(x));
        ASSERT_TRUE(f.cx + 1 == xo.size() || xo[f.cx + 1] > static_cast<std::uint32_t>(x));
        ASSERT_LE(yo[f.cy], static_cast<std::uint32_t>(y));
        ASSERT_TRUE(f.cy + 1 == yo.size() || yo[f.cy + 1] > static_cast<std::uint32_t>(y));
        ASSERT_LT(
            f.addr + static_cast<std::uint64_t>(p.ppcd.entry_bytes[static_cast<std::size_t>(m)]),
            c.pamem.size() + 1);
        const glm::vec3 v =
            decode_entry(static_cast<PaMap>(m), c.pamem.data() + f.addr, c.depth_unit);
        switch (static_cast<PaMap>(m)) {
          case PaMap::Albedo:
            for (int k = 0; k < 3; ++k) ASSERT_EQ(v[k], e.albedo.at(x, y, k));
            break;
          case PaMap::Normal:
            for (int k = 0; k < 3; ++k) ASSERT_EQ(v[k], e.normal.at(x, y, k));
            break;
          case PaMap::Depth:
            ASSERT_EQ(v.x, e.depth_at(x, y));
            break;
          case PaMap::Lighting:
            for (int k = 0; k < 3; ++k) ASSERT_EQ(v[k], e.lighting.at(x, y, k));
            break;
        }
      }
}

TEST(MpbrClustering, EntriesAreTheClusterMeans) {
  const BackgroundMaps& m = scene().maps;
  const CompressedMaps c = compress_background(m);
  const BackgroundMaps e = expand(c);
  const auto& xo = c.program.x_offsets;
  const auto& yo = c.program.y_offsets;
  // Every 7th cluster: the mean of its pixels, computed here, within one encoding step.
  for (std::size_t cy = 0; cy < yo.size(); cy += 3)
    for (std::size_t cx = 0; cx < xo.size(); cx += 7) {
      const int x0 = static_cast<int>(xo[cx]), y0 = static_cast<int>(yo[cy]);
      const int x1 = cx + 1 < xo.size() ? static_cast<int>(xo[cx + 1]) : m.width;
      const int y1 = cy + 1 < yo.size() ? static_cast<int>(yo[cy + 1]) : m.height;
      double a = 0, d = 0, l = 0;
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x)
          a += m.albedo.at(x, y, 0), d += m.depth_at(x, y), l += m.lighting.at(x, y, 1);
      const double n = static_cast<double>((x1 - x0) * (y1 - y0));
      EXPECT_NEAR(e.albedo.at(x0, y0, 0), a / n, 0.5 / 255 + 1e-6);
      EXPECT_NEAR(e.depth_at(x0, y0), d / n, 0.5 * c.depth_unit + 1e-6);
      EXPECT_NEAR(e.lighting.at(x0, y0, 1), l / n, (l / n) / 128.0 + 1e-6);
      // Constant within the cluster.
      EXPECT_EQ(e.albedo.at(x1 - 1, y1 - 1, 0), e.albedo.at(x0, y0, 0));
    }
}

TEST(MpbrClustering, StorageAgainstPamem) {
  const CompressedMaps c = compress_background(scene().maps);
  const StorageReport& s = c.storage;
  EXPECT_LE(s.nx, 64u);
  EXPECT_LE(s.ny, 64u);
  EXPECT_GT(s.nx, 8u);
  EXPECT_GT(s.ny, 8u);
  EXPECT_EQ(s.clusters, std::uint64_t{s.nx} * s.ny);
  EXPECT_EQ(s.compressed_bytes, s.clusters * (4 + 4 + 2 + 4));
  EXPECT_EQ(s.raw_bytes, 640u * 480u * 14u);
  EXPECT_DOUBLE_EQ(s.ratio, static_cast<double>(s.raw_bytes) / s.compressed_bytes);
  EXPECT_TRUE(s.fits);
  EXPECT_LE(s.compressed_bytes, s.pamem_bytes);
  EXPECT_EQ(s.program_words, s.nx + s.ny + 4u);
  // The paper (Fig. 19(a)): clustering keeps the rendered background; here the shading image
  // stays above 20 dB and the maps close to the originals.
  EXPECT_GT(s.shading_psnr_db, 20.0);
  EXPECT_LT(s.mean_abs_error[0], 0.05);
  EXPECT_LT(s.mean_abs_error[2], 0.2);
  std::printf(
      "synthetic scene: %u x %u clusters, %llu bytes of %llu PAMEM (ratio %.1f, fits %d), "
      "scales x %.2f y %.2f, MAE albedo %.4f normal %.4f depth %.4f m lighting %.3f, shading "
      "PSNR %.2f dB\n",
      s.nx, s.ny, static_cast<unsigned long long>(s.compressed_bytes),
      static_cast<unsigned long long>(s.pamem_bytes), s.ratio, s.fits ? 1 : 0, s.x_scale, s.y_scale,
      s.mean_abs_error[0], s.mean_abs_error[1], s.mean_abs_error[2], s.mean_abs_error[3],
      s.shading_psnr_db);
  // More comparators than PAMEM can hold: reported, and the model refuses the layout.
  ProcessingParams big;
  big.ppcd.max_clusters = 200;
  big.albedo_tol = big.normal_tol = big.depth_log_tol = big.lighting_log_tol = 1e-4f;
  const CompressedMaps b = compress_background(scene().maps, big);
  EXPECT_GT(b.storage.clusters, 64u * 64u);
  EXPECT_FALSE(b.storage.fits);
  expect_error<tlm::ConfigError>([&] { path_for(b, big); }, {"PAMEM overflow"});
}

TEST(MpbrClustering, DeterministicAndTolerances) {
  const CompressedMaps a = compress_background(scene().maps);
  const CompressedMaps b = compress_background(scene().maps);
  EXPECT_EQ(a.pamem, b.pamem);
  EXPECT_EQ(a.program.x_offsets, b.program.x_offsets);
  ProcessingParams loose;
  loose.albedo_tol = loose.normal_tol = loose.depth_log_tol = loose.lighting_log_tol = 100.0f;
  const CompressedMaps l = compress_background(scene().maps, loose);
  EXPECT_EQ(l.storage.clusters, 1u);
  EXPECT_EQ(l.storage.x_scale, 1.0);
}

TEST(MpbrClustering, SplitsAtAStep) {
  // A flat map with one vertical step in albedo at x = 200 and one horizontal step in depth
  // at y = 300: exactly those clusters, with exact values.
  BackgroundMaps m;
  m.albedo = Image(640, 480, 0.2f, 0.2f, 0.2f);
  m.normal = Image(640, 480, 0.0f, 0.0f, 1.0f);
  m.lighting = Image(640, 480, 0.5f, 0.5f, 0.5f);
  m.depth.assign(m.pixels(), 2.0f);
  for (int y = 0; y < 480; ++y)
    for (int x = 200; x < 640; ++x) m.albedo.set(x, y, 0.8f, 0.8f, 0.8f);
  for (int y = 300; y < 480; ++y)
    for (int x = 0; x < 640; ++x) m.depth[static_cast<std::size_t>(y * 640 + x)] = 3.0f;
  ProcessingParams p;
  p.filter_taps = 1;
  p.depth_unit = 0.001f;
  const CompressedMaps c = compress_background(m, p);
  EXPECT_EQ(c.program.x_offsets, (std::vector<std::uint32_t>{0, 200}));
  EXPECT_EQ(c.program.y_offsets, (std::vector<std::uint32_t>{0, 300}));
  const BackgroundMaps e = expand(c);
  EXPECT_FLOAT_EQ(e.albedo.at(10, 10, 0), std::round(0.2f * 255) / 255);
  EXPECT_FLOAT_EQ(e.albedo.at(600, 10, 0), std::round(0.8f * 255) / 255);
  EXPECT_FLOAT_EQ(e.depth_at(5, 5), 2.0f);
  EXPECT_FLOAT_EQ(e.depth_at(5, 400), 3.0f);
  // With the 3-tap average filter the step is smeared over columns 199-200: the cuts all fall
  // within one pixel of it (the ramp costs up to filter_taps clusters), none elsewhere.
  p.filter_taps = 3;
  const CompressedMaps c3 = compress_background(m, p);
  ASSERT_GE(c3.program.nx(), 2u);
  ASSERT_LE(c3.program.nx(), 4u);
  for (std::size_t i = 1; i < c3.program.nx(); ++i)
    EXPECT_NEAR(c3.program.x_offsets[i], 200.0, 1.0);
  ASSERT_GE(c3.program.ny(), 2u);
  for (std::size_t i = 1; i < c3.program.ny(); ++i)
    EXPECT_NEAR(c3.program.y_offsets[i], 300.0, 1.0);
}

TEST(MpbrClustering, EncodingsAndErrors) {
  std::mt19937 g(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::uint8_t b[4];
  for (int i = 0; i < 1000; ++i) {
    const glm::vec3 l(u(g) * 100.0f, u(g) * 5.0f, u(g) * 0.01f);
    encode_entry(PaMap::Lighting, l, 0.0f, b);
    const glm::vec3 r = decode_entry(PaMap::Lighting, b, 0.0f);
    const float mx = std::max({l.r, l.g, l.b});
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(r[k], l[k], mx / 128.0f);
    const glm::vec3 a(u(g), u(g), u(g));
    encode_entry(PaMap::Albedo, a, 0.0f, b);
    const glm::vec3 ra = decode_entry(PaMap::Albedo, b, 0.0f);
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(ra[k], a[k], 0.5f / 255.0f + 1e-6f);
    const glm::vec3 n = glm::normalize(glm::vec3(u(g) - 0.5f, u(g) - 0.5f, u(g) - 0.5f));
    encode_entry(PaMap::Normal, n, 0.0f, b);
    const glm::vec3 rn = decode_entry(PaMap::Normal, b, 0.0f);
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(rn[k], n[k], 0.5f / 127.0f + 1e-6f);
  }
  encode_entry(PaMap::Depth, glm::vec3(12.3456f, 0, 0), 0.001f, b);
  EXPECT_NEAR(decode_entry(PaMap::Depth, b, 0.001f).x, 12.346f, 1e-4f);
  expect_error<tlm::ConfigError>(
      [&] { encode_entry(PaMap::Depth, glm::vec3(70.0f, 0, 0), 0.001f, b); }, {"65535"});

  ProcessingParams p;
  p.ppcd.entry_bytes[2] = 1;
  expect_error<tlm::ConfigError>([&] { compress_background(scene().maps, p); },
                                 {"depth", "1 bytes", "needs 2"});
  p = {};
  p.ppcd.map_width = 320;
  expect_error<tlm::ConfigError>([&] { compress_background(scene().maps, p); },
                                 {"640x480", "320x480"});
  p = {};
  p.filter_taps = 2;
  expect_error<std::invalid_argument>([&] { compress_background(scene().maps, p); },
                                      {"filter_taps"});
  p = {};
  p.normal_tol = 0.0f;
  expect_error<std::invalid_argument>([&] { compress_background(scene().maps, p); }, {"tolerance"});
}

TEST(MpbrClustering, ProcessBackgroundRunsBoth) {
  const ProcessedBackground pb = process_background(scene().maps);
  EXPECT_EQ(pb.lighting.lights.size(), 2u);
  EXPECT_TRUE(pb.maps.storage.fits);
}

}  // namespace
