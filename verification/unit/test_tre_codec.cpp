// Unit tests of the TRE codec (firmware/tre/codec.hpp), the image helpers (scenes/image.hpp,
// image_io.hpp) and the client (firmware/tre/client.hpp): the DCT's round trip, quality against
// PSNR, the run-length coder's sizes, edge tiles, count-0 pixels, the operation counts, and
// errors for corrupt streams.
#include "firmware/tre/codec.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include "firmware/tre/client.hpp"
#include "models/cell/spu_costs.hpp"
#include "scenes/image.hpp"
#include "scenes/image_io.hpp"

namespace {

using rtlm::scenes::Image;
using rtlm::tre::AccumPixel;
using rtlm::tre::Chroma;
using rtlm::tre::CodecParams;
using rtlm::tre::Stage;
using rtlm::tre::TileOps;

// A smooth, colourful test picture: gradients and low-frequency waves (what terrain under
// haze looks like to a DCT), with `count` samples accumulated per pixel.
std::vector<AccumPixel> smooth_accum(int w, int h, float count = 1.0f) {
  std::vector<AccumPixel> a(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int x = 0; x < w; ++x)
    for (int y = 0; y < h; ++y) {
      const float fx = static_cast<float>(x) / 64.0f,
                  fy = static_cast<float>(y) / 48.0f;  // any size, same smoothness
      const float r = 0.5f + 0.4f * std::sin(6.0f * fx + 1.0f) * std::cos(4.0f * fy);
      const float g = 0.2f + 0.6f * fy;
      const float b = 0.3f + 0.3f * std::cos(5.0f * (fx + fy));
      a[static_cast<std::size_t>(x) * static_cast<std::size_t>(h) + static_cast<std::size_t>(y)] = {
          r * count, g * count, b * count, count};
    }
  return a;
}

std::vector<AccumPixel> noise_accum(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<AccumPixel> a(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (auto& p : a) p = {u(rng), u(rng), u(rng), 1.0f};
  return a;
}

double max_abs_diff(const Image& a, const Image& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i)
    m = std::max(m, std::fabs(static_cast<double>(a.rgb[i]) - b.rgb[i]));
  return m;
}

// ------------------------------------------------------------------ DCT

TEST(TreCodecDct, ForwardThenInverseIsTheIdentityAndPreservesEnergy) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-128.0f, 127.0f);
  for (int trial = 0; trial < 50; ++trial) {
    float b[64], orig[64];
    double e0 = 0, e1 = 0;
    for (int i = 0; i < 64; ++i) {
      b[i] = orig[i] = u(rng);
      e0 += static_cast<double>(b[i]) * b[i];
    }
    rtlm::tre::fdct8x8(b);
    for (float c : b) e1 += static_cast<double>(c) * c;
    EXPECT_NEAR(e1, e0, 1e-4 * e0);  // orthonormal (Parseval)
    rtlm::tre::idct8x8(b);
    for (int i = 0; i < 64; ++i) EXPECT_NEAR(b[i], orig[i], 2e-4f) << i;
  }
  // A constant block is pure DC: 8 x the value (the JPEG FDCT's scaling), every AC zero.
  float c[64];
  std::fill_n(c, 64, 10.0f);
  rtlm::tre::fdct8x8(c);
  EXPECT_NEAR(c[0], 80.0f, 1e-4f);
  for (int i = 1; i < 64; ++i) EXPECT_NEAR(c[i], 0.0f, 1e-4f) << i;
}

TEST(TreCodecDct, QuantTablesFollowLibjpegScaling) {
  const auto q50 = rtlm::tre::make_quant_tables(50);
  EXPECT_EQ(q50.luma[0], 16.0f);     // Annex K table K.1 unscaled at quality 50
  EXPECT_EQ(q50.chroma[63], 99.0f);  // K.2
  const auto q100 = rtlm::tre::make_quant_tables(100);
  for (int i = 0; i < 64; ++i) {
    EXPECT_EQ(q100.luma[static_cast<std::size_t>(i)], 1.0f);
    EXPECT_EQ(q100.chroma[static_cast<std::size_t>(i)], 1.0f);
  }
  const auto q10 = rtlm::tre::make_quant_tables(10);
  EXPECT_EQ(q10.luma[0], 80.0f);  // (16 * 500 + 50) / 100
  EXPECT_THROW(rtlm::tre::make_quant_tables(0), std::invalid_argument);
  try {
    rtlm::tre::make_quant_tables(101);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("1..100"), std::string::npos) << e.what();
  }
  // The zig-zag scan is a permutation.
  std::vector<int> seen(64, 0);
  for (auto z : rtlm::tre::kZigZag) ++seen[z];
  for (int s : seen) EXPECT_EQ(s, 1);
}

// ------------------------------------------------------------------ quality

TEST(TreCodec, QualityHundredFullChromaIsNearlyExact) {
  const int w = 48, h = 32;
  const auto acc = smooth_accum(w, h);
  const Image ref = rtlm::tre::normalise_accum(acc, w, h);
  const auto s = rtlm::tre::encode_frame(acc, w, h, 0, CodecParams{100, Chroma::Full444});
  const Image dec = rtlm::tre::decode_stream(s);
  const double p = rtlm::scenes::psnr(ref, dec);
  const double m = max_abs_diff(ref, dec);
  std::printf("[measured] q100 4:4:4 smooth 48x32: PSNR %.2f dB, max error %.3f/255\n", p, m * 255);
  EXPECT_GT(p, 50.0);
  EXPECT_LT(m, 2.5 / 255.0);
  // In 8 bits (what the PNG holds) no sample is off by more than 2 levels, most are exact.
  int off = 0, total = 0;
  for (std::size_t i = 0; i < ref.rgb.size(); ++i) {
    const int d = std::abs(static_cast<int>(rtlm::scenes::quantize8(ref.rgb[i])) -
                           rtlm::scenes::quantize8(dec.rgb[i]));
    EXPECT_LE(d, 2) << i;
    off += d != 0;
    ++total;
  }
  EXPECT_LT(off, total / 2);
}

TEST(TreCodec, PsnrIsHighOnASmoothImageAndGrowsWithQuality) {
  const int w = 64, h = 48;
  const auto acc = smooth_accum(w, h);
  const Image ref = rtlm::tre::normalise_accum(acc, w, h);
  double prev = 0;
  std::size_t prev_bytes = 0;
  for (int q : {10, 30, 50, 75, 90, 100}) {
    const auto s = rtlm::tre::encode_frame(acc, w, h, 0, CodecParams{q, Chroma::Sub420});
    const double p = rtlm::scenes::psnr(ref, rtlm::tre::decode_stream(s));
    const double ratio = static_cast<double>(w * h * 16) / static_cast<double>(s.size());
    std::printf(
        "[measured] smooth 64x48 4:2:0 q%d: %zu bytes, %.1f:1 vs the float accumulation buffer, "
        "PSNR %.2f dB\n",
        q, s.size(), ratio, p);
    EXPECT_GT(p, prev) << q;
    EXPECT_GT(s.size(), prev_bytes) << q;
    if (q >= 75) {
      EXPECT_GT(p, 38.5) << q;
    }
    EXPECT_GT(p, 27.0) << q;
    prev = p;
    prev_bytes = s.size();
  }
}

TEST(TreCodec, EncodingIsDeterministicAndNormalisesByCount) {
  const auto a1 = smooth_accum(40, 36, 1.0f);
  const auto a4 = smooth_accum(40, 36, 4.0f);  // sums of 4 samples: exact powers of two
  const auto s1 = rtlm::tre::encode_frame(a1, 40, 36, 3, CodecParams{});
  EXPECT_EQ(s1, rtlm::tre::encode_frame(a1, 40, 36, 3, CodecParams{}));
  EXPECT_EQ(s1, rtlm::tre::encode_frame(a4, 40, 36, 3, CodecParams{}));
  const auto s2 = rtlm::tre::encode_frame(noise_accum(40, 36, 1), 40, 36, 3, CodecParams{});
  EXPECT_NE(s1, s2);
}

// A terrain-like frame: sky with haze towards the horizon over fractal (value-noise fBm)
// ground coloured by height (water, grass, rock, snow), sampled 1..4 times per pixel. Closer
// to what the TRE compresses than the smooth picture: detail at every scale.
std::vector<AccumPixel> terrain_accum(int w, int h) {
  auto lattice = [](int x, int y, int o) {
    std::uint32_t k = static_cast<std::uint32_t>(x) * 73856093u ^
                      static_cast<std::uint32_t>(y) * 19349663u ^
                      static_cast<std::uint32_t>(o) * 83492791u;
    k ^= k >> 13;
    k *= 0x5bd1e995u;
    k ^= k >> 15;
    return static_cast<float>(k & 0xFFFFu) / 65535.0f;
  };
  auto noise = [&](float x, float y, int o) {
    const int xi = static_cast<int>(std::floor(x)), yi = static_cast<int>(std::floor(y));
    const float fx = x - static_cast<float>(xi), fy = y - static_cast<float>(yi);
    const float sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
    const float a = lattice(xi, yi, o) + sx * (lattice(xi + 1, yi, o) - lattice(xi, yi, o));
    const float b =
        lattice(xi, yi + 1, o) + sx * (lattice(xi + 1, yi + 1, o) - lattice(xi, yi + 1, o));
    return a + sy * (b - a);
  };
  std::vector<AccumPixel> acc(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  const int horizon = h / 3;
  for (int x = 0; x < w; ++x)
    for (int y = 0; y < h; ++y) {
      float r, g, b;
      if (y < horizon) {
        const float t = static_cast<float>(y) / static_cast<float>(horizon);
        r = 0.35f + 0.45f * t;
        g = 0.55f + 0.3f * t;
        b = 0.9f - 0.05f * t;
      } else {
        const float depth =
            static_cast<float>(y - horizon) / static_cast<float>(h - horizon);  // 0 far .. 1 near
        const float scale = 0.02f + 0.1f * (1 - depth);  // farther rows are compressed
        float e = 0, amp = 0.5f;
        for (int o = 0; o < 6; ++o, amp *= 0.5f)
          e += amp *
               noise(static_cast<float>(x) * scale * static_cast<float>(1 << o) / (0.3f + depth),
                     static_cast<float>(y) * 0.05f * static_cast<float>(1 << o), o);
        // Colour by height, blended over a band at each class boundary (the renderer's 2x2
        // texture filter and multisampling leave no hard steps).
        auto band = [](float v, float lo, float hi) {
          const float t = std::clamp((v - lo) / (hi - lo), 0.0f, 1.0f);
          return t * t * (3 - 2 * t);
        };
        const float water = 1 - band(e, 0.33f, 0.37f), snow = band(e, 0.72f, 0.78f);
        const float rock = band(e, 0.57f, 0.63f) * (1 - snow);
        const float grass = (1 - water) * (1 - rock) * (1 - snow);
        r = water * 0.1f + grass * (0.2f + 0.3f * e) + rock * (0.35f + 0.4f * (e - 0.6f)) +
            snow * 0.9f;
        g = water * 0.25f + grass * (0.45f + 0.2f * e) + rock * (0.35f + 0.4f * (e - 0.6f)) +
            snow * 0.9f;
        b = water * (0.5f + 0.3f * e) + grass * 0.15f + rock * (0.35f + 0.4f * (e - 0.6f)) +
            snow * 0.9f;
        const float haze = std::pow(1 - depth, 3.0f);
        r += haze * (0.8f - r), g += haze * (0.85f - g), b += haze * (0.9f - b);
      }
      const float n = static_cast<float>(1 + (x * 5 + y * 3) % 4);
      acc[static_cast<std::size_t>(x) * static_cast<std::size_t>(h) + static_cast<std::size_t>(y)] =
          {r * n, g * n, b * n, n};
    }
  return acc;
}

void write_jpeg(const std::filesystem::path& path, const Image& img, int quality) {
  std::vector<unsigned char> px(img.rgb.size());
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = rtlm::scenes::quantize8(img.rgb[i]);
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out) << OIIO::geterror();
  OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("Compression", fmt::format("jpeg:{}", quality));
  ASSERT_TRUE(out->open(path.string(), spec)) << out->geterror();
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
  ASSERT_TRUE(out->close());
}

TEST(TreCodec, TerrainLikeFrameCompressionRatioAndPsnr) {
  const int w = 320, h = 192;
  const auto acc = terrain_accum(w, h);
  const Image ref = rtlm::tre::normalise_accum(acc, w, h);
  double prev = 0;
  for (Chroma c : {Chroma::Sub420, Chroma::Full444})
    for (int q : {50, 75, 90}) {
      const auto s = rtlm::tre::encode_frame(acc, w, h, 0, CodecParams{q, c});
      const Image d = rtlm::tre::decode_stream(s);
      const double p = rtlm::scenes::psnr(ref, d);
      const auto worst = rtlm::scenes::worst_tile(ref, d);
      std::printf(
          "[measured] terrain-like 320x192 %s q%d: %zu bytes, %.2f bits/pixel, %.1f:1 vs 24-bit "
          "RGB, "
          "%.1f:1 vs the float buffer; PSNR %.2f dB, worst tile (%d,%d) %.2f dB\n",
          rtlm::tre::to_string(c), q, s.size(), 8.0 * static_cast<double>(s.size()) / (w * h),
          3.0 * w * h / static_cast<double>(s.size()), 16.0 * w * h / static_cast<double>(s.size()),
          p, worst.x, worst.y, worst.psnr);
      EXPECT_GT(p, 24.0) << q;  // a detailed picture: see libjpeg's below
      if (c == Chroma::Sub420) {
        // libjpeg (through OpenImageIO) on the same picture at the same quality: a JPEG
        // baseline with the same tables, 4:2:0 and Huffman coding. Our PSNR must be close.
        const auto jpg =
            std::filesystem::path(RTLM_BINARY_DIR) / fmt::format("test_tre_codec_q{}.jpg", q);
        write_jpeg(jpg, ref, q);
        const double pj = rtlm::scenes::psnr(ref, rtlm::scenes::read_image(jpg));
        std::printf("[measured]   libjpeg q%d: %ju bytes, PSNR %.2f dB\n", q,
                    static_cast<std::uintmax_t>(std::filesystem::file_size(jpg)), pj);
        EXPECT_GT(p, pj - 0.5) << q;
        // Without a Huffman stage the stream is larger than a JPEG file, but within 4x.
        EXPECT_LT(static_cast<double>(s.size()),
                  4.0 * static_cast<double>(std::filesystem::file_size(jpg)))
            << q;
        EXPECT_GT(p, prev) << q;
        prev = p;
        EXPECT_LT(s.size(), static_cast<std::size_t>(w * h)) << q;  // under 8 bits/pixel
      }
    }
}

// ------------------------------------------------------------------ run-length coding

TEST(TreCodecRle, AFlatTileIsOnlyDcAndEndOfBlock) {
  // Count-0 (black) and flat-colour tiles: each block a 2-byte DC and the end-of-block byte.
  for (Chroma c : {Chroma::Sub420, Chroma::Full444}) {
    std::vector<AccumPixel> zero(256);  // count 0 everywhere
    std::vector<AccumPixel> flat(256, AccumPixel{0.25f, 0.5f, 0.75f, 1.0f});
    std::vector<std::uint8_t> out(rtlm::tre::max_tile_record_bytes(c));
    const auto q = rtlm::tre::make_quant_tables(100);
    const std::size_t n0 = rtlm::tre::encode_tile(zero.data(), 16, 0, 0, 16, 16, q, c, out);
    EXPECT_EQ(n0, rtlm::tre::kTileHeaderBytes +
                      3u * static_cast<std::size_t>(rtlm::tre::blocks_per_tile(c)));
    // Black: Y - 128 = -128, DC = 8 x -128 = -1024 at quality 100 (step 1); then 0x3F.
    EXPECT_EQ(out[6], 0x00);
    EXPECT_EQ(out[7], 0xFC);  // -1024 = 0xFC00 little-endian
    EXPECT_EQ(out[8], 0x3F);
    EXPECT_EQ(out[4] | (out[5] << 8), static_cast<int>(n0 - 6));
    EXPECT_EQ(rtlm::tre::encode_tile(flat.data(), 16, 0, 0, 16, 16, q, c, out), n0);
  }
}

TEST(TreCodecRle, NoiseAtQualityHundredNearsTheWorstCaseAndStillDecodes) {
  const int w = 16, h = 16;
  const auto acc = noise_accum(w, h, 42);
  for (Chroma c : {Chroma::Sub420, Chroma::Full444}) {
    std::vector<std::uint8_t> out(rtlm::tre::max_tile_record_bytes(c));
    const auto q = rtlm::tre::make_quant_tables(100);
    const std::size_t n = rtlm::tre::encode_tile(acc.data(), 16, 0, 0, w, h, q, c, out);
    std::printf("[measured] noise tile q100 %s: %zu of at most %zu bytes\n",
                rtlm::tre::to_string(c), n, out.size());
    EXPECT_LE(n, out.size());
    EXPECT_GT(n, out.size() * 6 / 10);  // nearly every coefficient is non-zero
    const auto s = rtlm::tre::encode_frame(acc, w, h, 0, CodecParams{100, c});
    EXPECT_EQ(s.size(), rtlm::tre::StreamHeader::kBytes + n);
    const Image dec = rtlm::tre::decode_stream(s);
    const Image ref = rtlm::tre::normalise_accum(acc, w, h);
    if (c == Chroma::Full444) {
      EXPECT_GT(rtlm::scenes::psnr(ref, dec), 45.0);
    }
  }
  // Too little room for the worst case is refused up front.
  std::vector<std::uint8_t> small(100);
  EXPECT_THROW(rtlm::tre::encode_tile(acc.data(), 16, 0, 0, 16, 16,
                                      rtlm::tre::make_quant_tables(50), Chroma::Sub420, small),
               std::length_error);
}

TEST(TreCodecRle, LargeLevelsUseSixteenBitTokens) {
  // A black/white checkerboard at quality 100: the highest-frequency coefficient is far above
  // 127 and needs a 16-bit level (tag 1); the round trip stays close.
  const int w = 16, h = 16;
  std::vector<AccumPixel> a(256);
  for (int x = 0; x < w; ++x)
    for (int y = 0; y < h; ++y) {
      const float v = ((x + y) & 1) ? 1.0f : 0.0f;
      a[static_cast<std::size_t>(x * h + y)] = {v, v, v, 1.0f};
    }
  const auto s = rtlm::tre::encode_frame(a, w, h, 0, CodecParams{100, Chroma::Full444});
  bool tag1 = false;
  for (std::size_t i = rtlm::tre::StreamHeader::kBytes + 6; i < s.size(); ++i)
    tag1 |= (s[i] & 0xC0) == 0x40;
  EXPECT_TRUE(tag1);
  EXPECT_GT(rtlm::scenes::psnr(rtlm::tre::normalise_accum(a, w, h), rtlm::tre::decode_stream(s)),
            40.0);
}

// ------------------------------------------------------------------ edges and holes

TEST(TreCodec, PartialEdgeTilesDecodeToTheImageSize) {
  for (auto [w, h] : {std::pair{40, 36}, std::pair{1, 1}, std::pair{17, 5}, std::pair{16, 16},
                      std::pair{33, 47}}) {
    const auto acc = smooth_accum(w, h);
    const auto s = rtlm::tre::encode_frame(acc, w, h, 9, CodecParams{90, Chroma::Sub420});
    const auto d = rtlm::tre::decode_frame(s);
    EXPECT_EQ(d.header.width, w);
    EXPECT_EQ(d.header.height, h);
    EXPECT_EQ(d.header.frame, 9u);
    EXPECT_EQ(d.header.tiles, static_cast<std::uint32_t>(((w + 15) / 16) * ((h + 15) / 16)));
    ASSERT_EQ(d.image.width, w);
    ASSERT_EQ(d.image.height, h);
    const Image ref = rtlm::tre::normalise_accum(acc, w, h);
    const auto worst = rtlm::scenes::worst_tile(ref, d.image);
    std::printf("[measured] %dx%d q90: PSNR %.2f dB, worst tile (%d,%d) %dx%d %.2f dB\n", w, h,
                rtlm::scenes::psnr(ref, d.image), worst.x, worst.y, worst.w, worst.h, worst.psnr);
    EXPECT_GT(worst.psnr, 37.0) << w << "x" << h;
  }
}

TEST(TreCodec, PixelsWithoutSamplesDecodeToBlack) {
  const int w = 32, h = 32;
  auto acc = smooth_accum(w, h);
  // The whole tile (1, 0) has no samples; inside tile (0, 1) one pixel has none.
  for (int x = 16; x < 32; ++x)
    for (int y = 0; y < 16; ++y)
      acc[static_cast<std::size_t>(x * h + y)] = AccumPixel{5.0f, 5.0f, 5.0f, 0.0f};
  acc[static_cast<std::size_t>(3 * h + 20)] = AccumPixel{};
  const Image ref = rtlm::tre::normalise_accum(acc, w, h);
  EXPECT_EQ(ref.at(3, 20, 0), 0.0f);
  EXPECT_EQ(ref.at(20, 5, 1), 0.0f);
  const Image dec = rtlm::tre::decode_stream(
      rtlm::tre::encode_frame(acc, w, h, 0, CodecParams{100, Chroma::Full444}));
  for (int x = 16; x < 32; ++x)
    for (int y = 0; y < 16; ++y)
      for (int c = 0; c < 3; ++c) EXPECT_LE(dec.at(x, y, c), 1.0f / 255.0f) << x << "," << y;
  for (int c = 0; c < 3; ++c) EXPECT_LE(dec.at(3, 20, c), 3.0f / 255.0f);
  // Over-bright and NaN colours clamp (NaN to 0) instead of wrapping.
  std::vector<AccumPixel> odd = {{3.0f, -1.0f, NAN, 1.0f}};
  const Image o = rtlm::tre::normalise_accum(odd, 1, 1);
  EXPECT_EQ(o.at(0, 0, 0), 1.0f);
  EXPECT_EQ(o.at(0, 0, 1), 0.0f);
  EXPECT_EQ(o.at(0, 0, 2), 0.0f);
}

// ------------------------------------------------------------------ operation counts

TEST(TreCodecOps, CountsFollowTheTileAndItsContent) {
  const auto q = rtlm::tre::make_quant_tables(75);
  std::vector<std::uint8_t> out(rtlm::tre::max_tile_record_bytes(Chroma::Full444));
  const auto flat = std::vector<AccumPixel>(256, AccumPixel{0.5f, 0.5f, 0.5f, 1.0f});
  const auto noise = noise_accum(16, 16, 3);
  TileOps f, e, n, f444;
  rtlm::tre::encode_tile(flat.data(), 16, 0, 0, 16, 16, q, Chroma::Sub420, out, &f);
  rtlm::tre::encode_tile(flat.data(), 16, 0, 0, 8, 4, q, Chroma::Sub420, out, &e);
  rtlm::tre::encode_tile(noise.data(), 16, 0, 0, 16, 16, q, Chroma::Sub420, out, &n);
  rtlm::tre::encode_tile(flat.data(), 16, 0, 0, 16, 16, q, Chroma::Full444, out, &f444);
  // DCT: 6 blocks x 256 float4 fma (4:2:0), 12 x 256 (4:4:4), independent of content and size.
  EXPECT_EQ(f[Stage::Dct].sp_float, 6u * 256);
  EXPECT_EQ(f444[Stage::Dct].sp_float, 12u * 256);
  EXPECT_EQ(n[Stage::Dct], f[Stage::Dct]);
  EXPECT_EQ(e[Stage::Dct], f[Stage::Dct]);
  // Normalise: 7 float ops per valid pixel.
  EXPECT_EQ(f[Stage::Normalise].sp_float, 7u * 256);
  EXPECT_EQ(e[Stage::Normalise].sp_float, 7u * 32);
  // RLE: noise has many more non-zero coefficients, so more work and mispredicts.
  EXPECT_GT(n[Stage::Rle].fixed, f[Stage::Rle].fixed);
  EXPECT_GT(n[Stage::Rle].branch_miss, 10 * f[Stage::Rle].branch_miss);
  EXPECT_EQ(f[Stage::Rle].branch_miss, 6u);  // flat: only the six loop exits
  // Counts add up.
  TileOps sum = f;
  sum += n;
  auto t = f.total();
  t += n.total();
  EXPECT_EQ(sum.total(), t);
  // SPU cycles per stage with the default cost table (what the kernel charges).
  const rtlm::cell::SpuCostTable costs;
  auto cycles = [&](const rtlm::tre::OpCounts& o) {
    using rtlm::cell::SpuOp;
    return static_cast<double>(o.sp_float) * costs.throughput_cycles(SpuOp::SpFloat) +
           static_cast<double>(o.fixed) * costs.throughput_cycles(SpuOp::FixedSimple) +
           static_cast<double>(o.shuffle) * costs.throughput_cycles(SpuOp::Shuffle) +
           static_cast<double>(o.load_store) * costs.throughput_cycles(SpuOp::LoadStore) +
           static_cast<double>(o.branch_miss) * costs.throughput_cycles(SpuOp::BranchMiss);
  };
  for (const TileOps* o : {&f, &n})
    std::printf(
        "[measured] %s tile SPU cycles: normalise %.0f colour %.0f dct %.0f quantise %.0f rle %.0f "
        "total %.0f\n",
        o == &f ? "flat" : "noise", cycles((*o)[Stage::Normalise]),
        cycles((*o)[Stage::ColourConvert]), cycles((*o)[Stage::Dct]), cycles((*o)[Stage::Quantise]),
        cycles((*o)[Stage::Rle]), cycles(o->total()));
  std::printf(
      "[measured] full flat tile ops: float %llu fixed %llu shuffle %llu ls %llu miss %llu\n",
      static_cast<unsigned long long>(f.total().sp_float),
      static_cast<unsigned long long>(f.total().fixed),
      static_cast<unsigned long long>(f.total().shuffle),
      static_cast<unsigned long long>(f.total().load_store),
      static_cast<unsigned long long>(f.total().branch_miss));
}

// ------------------------------------------------------------------ corrupt streams

void expect_stream_error(const std::vector<std::uint8_t>& s, const std::string& part) {
  try {
    rtlm::tre::decode_stream(s);
    FAIL() << "no error; expected " << part;
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("byte offset"), std::string::npos) << msg;
    EXPECT_NE(msg.find(part), std::string::npos) << msg;
  }
}

TEST(TreCodecStream, CorruptOrTruncatedStreamsNameTheByteOffset) {
  const auto good = rtlm::tre::encode_frame(smooth_accum(40, 36), 40, 36, 0, CodecParams{});
  ASSERT_NO_THROW(rtlm::tre::decode_stream(good));
  auto bad = good;
  bad[0] = 'X';
  expect_stream_error(bad, "byte offset 0: bad magic");
  bad = good;
  bad[4] = 2;
  expect_stream_error(bad, "version");
  bad = good;
  bad[6] = 0;
  expect_stream_error(bad, "quality");
  bad = good;
  bad[16] = 5;
  expect_stream_error(bad, "tile count");
  bad = good;
  bad[20] = 1;  // first record claims tile (1, 0)
  expect_stream_error(bad, "byte offset 20: tile record 0 of 9 is tile (1, 0)");
  bad = good;
  bad[24] = static_cast<std::uint8_t>(bad[24] + 1);  // payload length one longer than the blocks
  expect_stream_error(bad, "");
  bad = good;
  bad.push_back(0);
  expect_stream_error(bad, "1 trailing bytes");
  bad = good;
  bad[28] = 0xFF;  // first AC token of block 0: tag 3 is invalid
  expect_stream_error(bad, "byte offset 28: tile (0, 0) block 0: invalid token 0xff");
  // Every truncation is an error naming an offset, never a crash or a silent image.
  for (std::size_t n = 0; n < good.size(); ++n) {
    std::vector<std::uint8_t> t(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    expect_stream_error(t, "byte offset");
  }
  // Random byte corruption: an error or an image, never a crash (run under the sanitizers).
  std::mt19937 rng(5);
  int errors = 0;
  for (int i = 0; i < 300; ++i) {
    auto c = good;
    c[rng() % c.size()] ^= static_cast<std::uint8_t>(1 + rng() % 255);
    try {
      rtlm::tre::decode_stream(c);
    } catch (const std::runtime_error&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 0);
}

TEST(TreCodecStream, TilesDecodeOneByOneAsTheStreamArrives) {
  const auto acc = smooth_accum(40, 36);
  const auto s = rtlm::tre::encode_frame(acc, 40, 36, 2, CodecParams{});
  const auto whole = rtlm::tre::decode_frame(s);
  const auto h = rtlm::tre::parse_header(s);
  const auto q = rtlm::tre::make_quant_tables(h.quality);
  Image img(h.width, h.height);
  std::size_t off = rtlm::tre::StreamHeader::kBytes;
  std::vector<std::size_t> ends;
  for (std::uint32_t t = 0; t < h.tiles; ++t) {
    off = rtlm::tre::decode_tile(s, off, h, t, q, img);
    ends.push_back(off);
  }
  EXPECT_EQ(off, s.size());
  EXPECT_EQ(img.rgb, whole.image.rgb);
  // Only the first four records have arrived: they decode, the fifth is reported truncated.
  const std::span<const std::uint8_t> part(s.data(), ends[3] + 3);
  Image p(h.width, h.height);
  off = rtlm::tre::StreamHeader::kBytes;
  for (std::uint32_t t = 0; t < 4; ++t) off = rtlm::tre::decode_tile(part, off, h, t, q, p);
  EXPECT_THROW(rtlm::tre::decode_tile(part, off, h, 4, q, p), std::runtime_error);
  EXPECT_THROW(rtlm::tre::decode_tile(s, off, h, 99, q, p), std::invalid_argument);
  EXPECT_THROW(rtlm::tre::decode_tile(s, off, h, 4, rtlm::tre::make_quant_tables(50), p),
               std::invalid_argument);
}

// ------------------------------------------------------------------ images, files, client

TEST(TreImage, PsnrAndWorstTile) {
  Image a(40, 20, 0.5f, 0.5f, 0.5f);
  Image b = a;
  EXPECT_TRUE(std::isinf(rtlm::scenes::psnr(a, b)));
  for (auto& v : b.rgb) v += 0.1f;  // MSE 0.01 -> 20 dB
  EXPECT_NEAR(rtlm::scenes::psnr(a, b), 20.0, 1e-4);
  Image c = a;
  c.at(35, 18, 1) = 1.0f;  // in the partial tile at (32, 16), 8x4 pixels
  const auto w = rtlm::scenes::worst_tile(a, c);
  EXPECT_EQ(w.x, 32);
  EXPECT_EQ(w.y, 16);
  EXPECT_EQ(w.w, 8);
  EXPECT_EQ(w.h, 4);
  EXPECT_NEAR(w.psnr, 10 * std::log10(8 * 4 * 3 / 0.25), 1e-6);
  EXPECT_LT(w.psnr, rtlm::scenes::psnr(a, c));
  EXPECT_THROW(rtlm::scenes::psnr(a, Image(4, 4)), std::invalid_argument);
  EXPECT_THROW(Image(-1, 3), std::invalid_argument);
}

// scenes::ssim against verification/bench/mpbr_widths.py's numpy SSIM on the same two images
// (0.933711453658904 there: 8-bit luminance, 7x7 Gaussian sigma 1.5, mirrored edges).
TEST(TreImage, SsimMatchesTheNumpyReference) {
  const int w = 24, h = 16;
  Image a(w, h), b(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        const double v = ((x * 7 + y * 3 + c * 11) % 32) / 31.0;
        a.at(x, y, c) = static_cast<float>(v);
        b.at(x, y, c) = static_cast<float>(std::clamp(v + 0.1 * std::sin(x * 0.9 + y * 1.7 + c), 0.0, 1.0));
      }
  EXPECT_NEAR(rtlm::scenes::ssim(a, b), 0.933711453658904, 1e-5);
  EXPECT_NEAR(rtlm::scenes::ssim(b, a), rtlm::scenes::ssim(a, b), 1e-12);
  EXPECT_DOUBLE_EQ(rtlm::scenes::ssim(a, a), 1.0);
  EXPECT_THROW(rtlm::scenes::ssim(a, Image(w, h + 1)), std::invalid_argument);
  EXPECT_THROW(rtlm::scenes::ssim(Image(3, 3), Image(3, 3)), std::invalid_argument);
}

TEST(TreImage, PngRoundTripAndClearFileErrors) {
  const auto dir = std::filesystem::path(RTLM_BINARY_DIR) / "test_tre_codec_png";
  std::filesystem::create_directories(dir);
  Image img(7, 5);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x) img.set(x, y, x / 6.0f, y / 4.0f, (x * y) % 3 / 2.0f);
  img.at(0, 0, 0) = 1.7f;  // clamped
  rtlm::scenes::write_png(dir / "t.png", img);
  const Image back = rtlm::scenes::read_image(dir / "t.png");
  ASSERT_EQ(back.width, 7);
  ASSERT_EQ(back.height, 5);
  for (std::size_t i = 0; i < img.rgb.size(); ++i)
    EXPECT_NEAR(back.rgb[i], rtlm::scenes::quantize8(img.rgb[i]) / 255.0f, 1e-6f) << i;
  try {
    rtlm::scenes::read_image(dir / "missing.png");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.png"), std::string::npos) << e.what();
  }
  try {
    rtlm::scenes::write_png(dir / "no-such-dir" / "x.png", img);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("x.png"), std::string::npos) << e.what();
  }
  EXPECT_THROW(rtlm::scenes::write_png(dir / "empty.png", Image()), std::runtime_error);
}

TEST(TreClient, DecodesStreamsIntoNumberedPngs) {
  const auto dir = std::filesystem::path(RTLM_BINARY_DIR) / "test_tre_client";
  std::filesystem::remove_all(dir);
  rtlm::tre::Client client(dir);
  const auto acc = smooth_accum(40, 36);
  const auto s = rtlm::tre::encode_frame(acc, 40, 36, 7, CodecParams{});
  // The stream placed in a "memory" at EA 0x1000 + 64.
  std::vector<std::uint8_t> mem(0x1000 + s.size() + 64);
  std::copy(s.begin(), s.end(), mem.begin() + 64);
  const auto d = client.receive_from_memory(mem, 0x1000 - 0, 0x1000 + 64,
                                            static_cast<std::uint32_t>(s.size()));
  EXPECT_EQ(d.header.frame, 7u);
  ASSERT_EQ(client.written().size(), 1u);
  EXPECT_EQ(client.written()[0].filename(), "frame_0007.png");
  const Image png = rtlm::scenes::read_image(dir / "frame_0007.png");
  for (std::size_t i = 0; i < png.rgb.size(); ++i)
    ASSERT_NEAR(png.rgb[i], rtlm::scenes::quantize8(d.image.rgb[i]) / 255.0f, 1e-6f);
  EXPECT_THROW(
      client.receive_from_memory(mem, 0x1000, 0x1000 + 64, static_cast<std::uint32_t>(mem.size())),
      std::out_of_range);
  EXPECT_THROW(client.receive_from_memory(mem, 0x1000, 0x10, 16), std::out_of_range);
  EXPECT_EQ(rtlm::tre::Client::frame_file_name(12), "frame_0012.png");
}

}  // namespace
