// firmware/tre/codec.hpp: the TRE's tile codec (encoder run by the compression SPE, decoder run
// by the client). See docs/tre-compression.md for the format, the choices and the op counts.
#include "firmware/tre/codec.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace rtlm::tre {

const char* to_string(Chroma c) {
  return c == Chroma::Sub420 ? "4:2:0" : "4:4:4";
}

const char* to_string(Stage s) {
  switch (s) {
    case Stage::Normalise:
      return "normalise";
    case Stage::ColourConvert:
      return "colour_convert";
    case Stage::Dct:
      return "dct";
    case Stage::Quantise:
      return "quantise";
    case Stage::Rle:
      return "rle";
  }
  return "?";
}

void check_quality(int quality) {
  if (quality < 1 || quality > 100)
    throw std::invalid_argument(
        fmt::format("TRE codec: quality {} is out of range (valid 1..100)", quality));
}

OpCounts& OpCounts::operator+=(const OpCounts& o) {
  sp_float += o.sp_float;
  fixed += o.fixed;
  shuffle += o.shuffle;
  load_store += o.load_store;
  branch_miss += o.branch_miss;
  return *this;
}

OpCounts TileOps::total() const {
  OpCounts t;
  for (const auto& s : stage) t += s;
  return t;
}

TileOps& TileOps::operator+=(const TileOps& o) {
  for (std::size_t i = 0; i < kStages; ++i) stage[i] += o.stage[i];
  return *this;
}

// The zig-zag scan of JPEG (ITU-T T.81, figure 5).
const std::array<std::uint8_t, 64> kZigZag = {
    0,  1,  8,  16, 9,  2,  3,  10, 17, 24, 32, 25, 18, 11, 4,  5,  12, 19, 26, 33, 40, 48,
    41, 34, 27, 20, 13, 6,  7,  14, 21, 28, 35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23,
    30, 37, 44, 51, 58, 59, 52, 45, 38, 31, 39, 46, 53, 60, 61, 54, 47, 55, 62, 63};

namespace {

// ITU-T T.81 Annex K, tables K.1 (luminance) and K.2 (chrominance), natural order.
constexpr std::array<int, 64> kLumaBase = {
    16, 11, 10, 16, 24,  40,  51,  61,  12, 12, 14, 19, 26,  58,  60,  55,
    14, 13, 16, 24, 40,  57,  69,  56,  14, 17, 22, 29, 51,  87,  80,  62,
    18, 22, 37, 56, 68,  109, 103, 77,  24, 35, 55, 64, 81,  104, 113, 92,
    49, 64, 78, 87, 103, 121, 120, 101, 72, 92, 95, 98, 112, 100, 103, 99};
constexpr std::array<int, 64> kChromaBase = {
    17, 18, 24, 47, 99, 99, 99, 99, 18, 21, 26, 66, 99, 99, 99, 99, 24, 26, 56, 99, 99, 99,
    99, 99, 47, 66, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99,
    99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99};

// JFIF YCbCr (ITU-T T.871, section 7) on the 8-bit scale: the coefficients times 255.
constexpr float kYr = 0.299f * 255, kYg = 0.587f * 255, kYb = 0.114f * 255;
constexpr float kCbR = -0.168736f * 255, kCbG = -0.331264f * 255, kCbB = 0.5f * 255;
constexpr float kCrR = 0.5f * 255, kCrG = -0.418688f * 255, kCrB = -0.081312f * 255;
constexpr float kLevelShift = 128.0f;

// The orthonormal DCT-II basis: kDct.c[u][x] = a(u) cos((2x + 1) u pi / 16).
struct DctBasis {
  float c[8][8];
  DctBasis() {
    const double pi = 3.14159265358979323846;
    for (int u = 0; u < 8; ++u)
      for (int x = 0; x < 8; ++x) {
        const double a = u == 0 ? std::sqrt(1.0 / 8.0) : std::sqrt(2.0 / 8.0);
        c[u][x] = static_cast<float>(a * std::cos((2.0 * x + 1.0) * u * pi / 16.0));
      }
  }
};
const DctBasis kDct;

float clamp01(float v) {
  return v > 0.0f ? (v < 1.0f ? v : 1.0f) : 0.0f;
}  // NaN -> 0

void put16(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFFu);
  p[1] = static_cast<std::uint8_t>((v >> 8) & 0xFFu);
}
void put32(std::uint8_t* p, std::uint32_t v) {
  put16(p, v & 0xFFFFu);
  put16(p + 2, v >> 16);
}
std::uint32_t get16(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8);
}
std::uint32_t get32(const std::uint8_t* p) {
  return get16(p) | (get16(p + 2) << 16);
}

// The normalised pixel (x, y) of a tile: colour / count, clamped; count 0 (or negative, NaN)
// is black.
void normalised(const AccumPixel& a, float rgb[3]) {
  if (a.count > 0.0f) {
    const float inv = 1.0f / a.count;
    rgb[0] = clamp01(a.r * inv);
    rgb[1] = clamp01(a.g * inv);
    rgb[2] = clamp01(a.b * inv);
  } else {
    rgb[0] = rgb[1] = rgb[2] = 0.0f;
  }
}

// Writes one quantised block (natural order) as DC + AC tokens; returns the bytes written.
// Counts the non-zero AC coefficients into *nonzero.
std::size_t rle_block(const std::int16_t* q, std::uint8_t* out, std::uint64_t* nonzero) {
  std::uint8_t* p = out;
  put16(p, static_cast<std::uint16_t>(q[0]));
  p += 2;
  int last = 0;  // scan index of the last non-zero AC coefficient
  for (int i = 63; i >= 1; --i)
    if (q[kZigZag[static_cast<std::size_t>(i)]] != 0) {
      last = i;
      break;
    }
  int run = 0;
  for (int i = 1; i <= last; ++i) {
    const int v = q[kZigZag[static_cast<std::size_t>(i)]];
    if (v == 0) {
      ++run;
      continue;
    }
    ++*nonzero;
    if (v >= -128 && v <= 127) {
      *p++ = static_cast<std::uint8_t>(run);
      *p++ = static_cast<std::uint8_t>(static_cast<std::int8_t>(v));
    } else {
      *p++ = static_cast<std::uint8_t>(0x40 | run);
      put16(p, static_cast<std::uint16_t>(static_cast<std::int16_t>(v)));
      p += 2;
    }
    run = 0;
  }
  if (last < 63) *p++ = 0x3F;  // end of block
  return static_cast<std::size_t>(p - out);
}

void check_size(int width, int height, const char* what) {
  if (width < 1 || width > 65535 || height < 1 || height > 65535)
    throw std::invalid_argument(fmt::format(
        "{}: image size {}x{} is out of range (valid 1..65535 each way)", what, width, height));
}

}  // namespace

QuantTables make_quant_tables(int quality) {
  check_quality(quality);
  // libjpeg jcparam.c jpeg_quality_scaling / jpeg_add_quant_table (baseline: steps 1..255).
  const int scale = quality < 50 ? 5000 / quality : 200 - 2 * quality;
  QuantTables t;
  t.quality = quality;
  for (std::size_t i = 0; i < 64; ++i) {
    const int l = std::clamp((kLumaBase[i] * scale + 50) / 100, 1, 255);
    const int c = std::clamp((kChromaBase[i] * scale + 50) / 100, 1, 255);
    t.luma[i] = static_cast<float>(l);
    t.chroma[i] = static_cast<float>(c);
    t.luma_inv[i] = 1.0f / t.luma[i];
    t.chroma_inv[i] = 1.0f / t.chroma[i];
  }
  return t;
}

void fdct8x8(float* b) {
  float r[64];
  // Rows: r[y][u] = sum_x c[u][x] b[y][x].
  for (int y = 0; y < 8; ++y)
    for (int u = 0; u < 8; ++u) {
      float s = 0;
      for (int x = 0; x < 8; ++x) s += kDct.c[u][x] * b[y * 8 + x];
      r[y * 8 + u] = s;
    }
  // Columns: F[v][u] = sum_y c[v][y] r[y][u].
  for (int v = 0; v < 8; ++v)
    for (int u = 0; u < 8; ++u) {
      float s = 0;
      for (int y = 0; y < 8; ++y) s += kDct.c[v][y] * r[y * 8 + u];
      b[v * 8 + u] = s;
    }
}

void idct8x8(float* f) {
  float r[64];
  // Columns: r[y][u] = sum_v c[v][y] F[v][u].
  for (int y = 0; y < 8; ++y)
    for (int u = 0; u < 8; ++u) {
      float s = 0;
      for (int v = 0; v < 8; ++v) s += kDct.c[v][y] * f[v * 8 + u];
      r[y * 8 + u] = s;
    }
  // Rows: b[y][x] = sum_u c[u][x] r[y][u].
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      float s = 0;
      for (int u = 0; u < 8; ++u) s += kDct.c[u][x] * r[y * 8 + u];
      f[y * 8 + x] = s;
    }
}

void write_header(const StreamHeader& h, std::span<std::uint8_t> out) {
  check_size(h.width, h.height, "TRE stream header");
  check_quality(h.quality);
  const std::uint32_t tiles = static_cast<std::uint32_t>(tiles_along(h.width)) *
                              static_cast<std::uint32_t>(tiles_along(h.height));
  if (h.tiles != tiles)
    throw std::invalid_argument(
        fmt::format("TRE stream header: tile count {} does not match {}x{} ({} tiles)", h.tiles,
                    h.width, h.height, tiles));
  if (out.size() < StreamHeader::kBytes)
    throw std::length_error(fmt::format("TRE stream header: {} bytes of room, needs {}", out.size(),
                                        StreamHeader::kBytes));
  std::uint8_t* p = out.data();
  put32(p, StreamHeader::kMagic);
  p[4] = StreamHeader::kVersion;
  p[5] = static_cast<std::uint8_t>(h.chroma);
  p[6] = static_cast<std::uint8_t>(h.quality);
  p[7] = 0;
  put16(p + 8, static_cast<std::uint32_t>(h.width));
  put16(p + 10, static_cast<std::uint32_t>(h.height));
  put32(p + 12, h.frame);
  put32(p + 16, h.tiles);
}

StreamHeader parse_header(std::span<const std::uint8_t> s) {
  if (s.size() < StreamHeader::kBytes)
    throw std::runtime_error(
        fmt::format("TRE stream: truncated at byte offset {}: the frame header needs {} bytes",
                    s.size(), StreamHeader::kBytes));
  const std::uint8_t* p = s.data();
  if (get32(p) != StreamHeader::kMagic)
    throw std::runtime_error(
        fmt::format("TRE stream: byte offset 0: bad magic 0x{:08x} (expected 0x{:08x}, \"TREC\")",
                    get32(p), StreamHeader::kMagic));
  if (p[4] != StreamHeader::kVersion)
    throw std::runtime_error(fmt::format("TRE stream: byte offset 4: version {} (expected {})",
                                         p[4], StreamHeader::kVersion));
  if (p[5] > 1)
    throw std::runtime_error(fmt::format(
        "TRE stream: byte offset 5: chroma mode {} (valid 0 = 4:2:0, 1 = 4:4:4)", p[5]));
  if (p[6] < 1 || p[6] > 100)
    throw std::runtime_error(
        fmt::format("TRE stream: byte offset 6: quality {} (valid 1..100)", p[6]));
  StreamHeader h;
  h.chroma = static_cast<Chroma>(p[5]);
  h.quality = p[6];
  h.width = static_cast<int>(get16(p + 8));
  h.height = static_cast<int>(get16(p + 10));
  h.frame = get32(p + 12);
  h.tiles = get32(p + 16);
  if (h.width == 0 || h.height == 0)
    throw std::runtime_error(
        fmt::format("TRE stream: byte offset 8: image size {}x{} (valid 1..65535 each way)",
                    h.width, h.height));
  const std::uint32_t tiles = static_cast<std::uint32_t>(tiles_along(h.width)) *
                              static_cast<std::uint32_t>(tiles_along(h.height));
  if (h.tiles != tiles)
    throw std::runtime_error(
        fmt::format("TRE stream: byte offset 16: tile count {} (a {}x{} frame has {})", h.tiles,
                    h.width, h.height, tiles));
  return h;
}

std::size_t encode_tile(const AccumPixel* tile, std::size_t col_stride, int tx, int ty, int w,
                        int h, const QuantTables& q, Chroma chroma, std::span<std::uint8_t> out,
                        TileOps* ops) {
  if (w < 1 || w > kTile || h < 1 || h > kTile || col_stride < static_cast<std::size_t>(h))
    throw std::invalid_argument(fmt::format(
        "encode_tile: tile {}x{} with column stride {} (valid 1..16 each way, stride >= height)", w,
        h, col_stride));
  if (tx < 0 || tx > 0xFFFF || ty < 0 || ty > 0xFFFF)
    throw std::invalid_argument(
        fmt::format("encode_tile: tile index ({}, {}) out of range 0..65535", tx, ty));
  if (out.size() < max_tile_record_bytes(chroma))
    throw std::length_error(
        fmt::format("encode_tile: {} bytes of room, a tile record needs up to {}", out.size(),
                    max_tile_record_bytes(chroma)));
  // 1. Normalise (edge pixels replicate the last valid column / row).
  float rgb[kTile][kTile][3];  // [y][x][c]
  for (int x = 0; x < kTile; ++x)
    for (int y = 0; y < kTile; ++y) {
      const int sx = std::min(x, w - 1), sy = std::min(y, h - 1);
      if (sx == x && sy == y)
        normalised(tile[static_cast<std::size_t>(x) * col_stride + static_cast<std::size_t>(y)],
                   rgb[y][x]);
      else
        std::copy_n(rgb[sy][sx], 3, rgb[y][x]);
    }
  // 2. Colour conversion (and 4:2:0 subsampling) into 8x8 blocks.
  const int nblocks = blocks_per_tile(chroma);
  float blk[12][64];
  float cb[kTile][kTile], cr[kTile][kTile];
  for (int y = 0; y < kTile; ++y)
    for (int x = 0; x < kTile; ++x) {
      const float r = rgb[y][x][0], g = rgb[y][x][1], b = rgb[y][x][2];
      const float yy = kYr * r + kYg * g + kYb * b - kLevelShift;
      cb[y][x] = kCbR * r + kCbG * g + kCbB * b;
      cr[y][x] = kCrR * r + kCrG * g + kCrB * b;
      blk[(y / 8) * 2 + x / 8][(y % 8) * 8 + x % 8] = yy;
    }
  if (chroma == Chroma::Sub420) {
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 8; ++x) {
        blk[4][y * 8 + x] = 0.25f * (cb[2 * y][2 * x] + cb[2 * y][2 * x + 1] +
                                     cb[2 * y + 1][2 * x] + cb[2 * y + 1][2 * x + 1]);
        blk[5][y * 8 + x] = 0.25f * (cr[2 * y][2 * x] + cr[2 * y][2 * x + 1] +
                                     cr[2 * y + 1][2 * x] + cr[2 * y + 1][2 * x + 1]);
      }
  } else {
    for (int y = 0; y < kTile; ++y)
      for (int x = 0; x < kTile; ++x) {
        blk[4 + (y / 8) * 2 + x / 8][(y % 8) * 8 + x % 8] = cb[y][x];
        blk[8 + (y / 8) * 2 + x / 8][(y % 8) * 8 + x % 8] = cr[y][x];
      }
  }
  // 3. DCT, 4. quantise, 5. run-length encode.
  std::uint8_t* p = out.data();
  put16(p, static_cast<std::uint32_t>(tx));
  put16(p + 2, static_cast<std::uint32_t>(ty));
  std::size_t n = kTileHeaderBytes;
  std::uint64_t nonzero = 0;
  for (int k = 0; k < nblocks; ++k) {
    fdct8x8(blk[k]);
    const bool luma = k < 4;
    const float* inv = luma ? q.luma_inv.data() : q.chroma_inv.data();
    std::int16_t qc[64];
    for (int i = 0; i < 64; ++i) {
      const float v = std::nearbyint(blk[k][i] * inv[i]);
      qc[i] = static_cast<std::int16_t>(std::clamp(v, -32767.0f, 32767.0f));
    }
    n += rle_block(qc, p + n, &nonzero);
  }
  put16(p + 4, static_cast<std::uint32_t>(n - kTileHeaderBytes));

  if (ops) {
    // SPU operation counts (docs/tre-compression.md, "Cost derivation"). One SIMD instruction
    // handles a float4: an accumulation pixel (r, g, b, count) in the normalise stage, four
    // pixels of one channel after the colour conversion's AoS -> SoA transpose.
    const std::uint64_t P = static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h);
    const std::uint64_t T = kTile * kTile, B = static_cast<std::uint64_t>(nblocks), groups = T / 4;
    OpCounts& nz = (*ops)[Stage::Normalise];
    // Per valid pixel: lqd + stqd; splat of count; reciprocal estimate (frest, fi) and one
    // Newton step (fnms, fma), the multiply, two compares for the [0, 1] clamp; three selects
    // (count > 0, clamp low, clamp high). Per padding pixel: lqd + stqd of the replicated one.
    nz.load_store += 2 * P + 2 * (T - P);
    nz.shuffle += P;
    nz.sp_float += 7 * P;
    nz.fixed += 3 * P;
    OpCounts& cc = (*ops)[Stage::ColourConvert];
    // Per 4 pixels: 4 lqd, a 4x4 transpose (8 shufb), the 3x3 matrix (3 fm + 6 fma), the Y
    // level shift (fa), 3 stqd.
    cc.load_store += 7 * groups;
    cc.shuffle += 8 * groups;
    cc.sp_float += 10 * groups;
    if (chroma == Chroma::Sub420) {
      // Per output float4 of one chroma plane (32 of them): 4 lqd, 2 shufb pairing horizontal
      // neighbours, 3 fa + 1 fm, 1 stqd.
      cc.load_store += 32 * 5;
      cc.shuffle += 32 * 2;
      cc.sp_float += 32 * 4;
    }
    OpCounts& dc = (*ops)[Stage::Dct];
    // Per block: row pass 8 rows x 2 output float4 x 8 fma plus 8 splats per row; column pass
    // 8 x 2 x 8 fma with the basis splatted in registers; 16 lqd + 16 stqd.
    dc.sp_float += 256 * B;
    dc.shuffle += 64 * B;
    dc.load_store += 32 * B;
    OpCounts& qn = (*ops)[Stage::Quantise];
    // Per block, 16 float4: fm by the reciprocal step, fa of a signed 0.5, cflts; the sign
    // select; lqd + stqd; 8 shufb packing to 16 bits.
    qn.sp_float += 48 * B;
    qn.fixed += 16 * B;
    qn.load_store += 32 * B;
    qn.shuffle += 8 * B;
    OpCounts& rl = (*ops)[Stage::Rle];
    // Per block: 63 AC coefficients gathered in zig-zag order (lqd + rotqby through a table, a
    // compare and a run increment each), the DC (2), a loop-exit mispredict. Per non-zero
    // coefficient: 4 fixed (size test, token, run reset, pointer) and a mispredict (whether a
    // coefficient is zero is data-dependent). Per output byte: a shufb insert and a pointer
    // increment; one stqd per 16 bytes.
    rl.load_store += 63 * B + (n + 15) / 16;
    rl.shuffle += 63 * B + n;
    rl.fixed += (2 * 63 + 2) * B + 4 * nonzero + n;
    rl.branch_miss += B + nonzero;
  }
  return n;
}

std::vector<std::uint8_t> encode_frame(std::span<const AccumPixel> accum, int width, int height,
                                       std::uint32_t frame, const CodecParams& prm, TileOps* ops) {
  check_size(width, height, "encode_frame");
  check_quality(prm.quality);
  const std::size_t px = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (accum.size() != px)
    throw std::invalid_argument(
        fmt::format("encode_frame: accumulation buffer holds {} pixels, a {}x{} frame needs {}",
                    accum.size(), width, height, px));
  const int tx_n = tiles_along(width), ty_n = tiles_along(height);
  StreamHeader h;
  h.width = width;
  h.height = height;
  h.quality = prm.quality;
  h.chroma = prm.chroma;
  h.frame = frame;
  h.tiles = static_cast<std::uint32_t>(tx_n) * static_cast<std::uint32_t>(ty_n);
  std::vector<std::uint8_t> out(StreamHeader::kBytes);
  write_header(h, out);
  const QuantTables q = make_quant_tables(prm.quality);
  std::vector<std::uint8_t> rec(max_tile_record_bytes(prm.chroma));
  for (int tx = 0; tx < tx_n; ++tx)
    for (int ty = 0; ty < ty_n; ++ty) {
      const int w = std::min(kTile, width - tx * kTile), hh = std::min(kTile, height - ty * kTile);
      const AccumPixel* t =
          accum.data() + (static_cast<std::size_t>(tx) * kTile * static_cast<std::size_t>(height) +
                          static_cast<std::size_t>(ty) * kTile);
      const std::size_t n =
          encode_tile(t, static_cast<std::size_t>(height), tx, ty, w, hh, q, prm.chroma, rec, ops);
      out.insert(out.end(), rec.begin(), rec.begin() + static_cast<std::ptrdiff_t>(n));
    }
  return out;
}

namespace {

// A bounds-checked cursor over the stream: every failure names the byte offset.
class Reader {
 public:
  Reader(std::span<const std::uint8_t> s, std::size_t pos, std::size_t end)
      : s_(s), pos_(pos), end_(end) {}
  std::size_t pos() const { return pos_; }
  std::size_t left() const { return end_ - pos_; }
  void need(std::size_t n, const std::string& what) const {
    if (left() < n)
      throw std::runtime_error(
          fmt::format("TRE stream: truncated at byte offset {}: {} needs {} bytes, {} left{}", pos_,
                      what, n, left(), end_ < s_.size() ? " in the tile payload" : ""));
  }
  std::uint8_t u8(const std::string& what) {
    need(1, what);
    return s_[pos_++];
  }
  std::uint32_t u16(const std::string& what) {
    need(2, what);
    const std::uint32_t v = get16(s_.data() + pos_);
    pos_ += 2;
    return v;
  }

 private:
  std::span<const std::uint8_t> s_;
  std::size_t pos_, end_;
};

// Decodes one block's tokens into dequantised coefficients (natural order).
void decode_block(Reader& r, const float* step, float* coef, const std::string& where) {
  std::fill_n(coef, 64, 0.0f);
  coef[0] = static_cast<float>(static_cast<std::int16_t>(r.u16(where + " DC"))) * step[0];
  int k = 1;
  while (k < 64) {
    const std::size_t at = r.pos();
    const std::uint8_t t = r.u8(where + " AC token");
    if (t == 0x3F) break;
    const int tag = t >> 6, run = t & 0x3F;
    if (tag > 1 || run == 63)
      throw std::runtime_error(
          fmt::format("TRE stream: byte offset {}: {}: invalid token 0x{:02x}", at, where, t));
    k += run;
    if (k > 63)
      throw std::runtime_error(fmt::format(
          "TRE stream: byte offset {}: {}: run of {} passes coefficient 63", at, where, run));
    int level = 0;
    if (tag == 0) {
      level = static_cast<std::int8_t>(r.u8(where + " AC level"));
    } else {
      level = static_cast<std::int16_t>(r.u16(where + " AC level"));
      if (level >= -128 && level <= 127)
        throw std::runtime_error(fmt::format(
            "TRE stream: byte offset {}: {}: 16-bit level {} fits 8 bits", at, where, level));
    }
    if (level == 0)
      throw std::runtime_error(
          fmt::format("TRE stream: byte offset {}: {}: zero level", at, where));
    const std::size_t nat = kZigZag[static_cast<std::size_t>(k)];
    coef[nat] = static_cast<float>(level) * step[nat];
    ++k;
  }
}

// 4:2:0 chroma back to 16x16: bilinear between the sample centres (chroma sample i sits at
// pixel 2i + 0.5), clamped at the tile's edge so each tile decodes on its own.
void upsample_chroma(const float* cb, const float* cr, float up[2][kTile][kTile]) {
  int i0[kTile], i1[kTile];
  float f[kTile];
  for (int p = 0; p < kTile; ++p) {
    const float pos = std::clamp((static_cast<float>(p) - 0.5f) * 0.5f, 0.0f, 7.0f);
    i0[p] = static_cast<int>(pos);
    i1[p] = std::min(i0[p] + 1, 7);
    f[p] = pos - static_cast<float>(i0[p]);
  }
  const float* src[2] = {cb, cr};
  for (int c = 0; c < 2; ++c)
    for (int y = 0; y < kTile; ++y)
      for (int x = 0; x < kTile; ++x) {
        const float* s = src[c];
        const float a = s[i0[y] * 8 + i0[x]] + f[x] * (s[i0[y] * 8 + i1[x]] - s[i0[y] * 8 + i0[x]]);
        const float b = s[i1[y] * 8 + i0[x]] + f[x] * (s[i1[y] * 8 + i1[x]] - s[i1[y] * 8 + i0[x]]);
        up[c][y][x] = a + f[y] * (b - a);
      }
}

}  // namespace

std::size_t decode_tile(std::span<const std::uint8_t> s, std::size_t off, const StreamHeader& h,
                        std::uint32_t t, const QuantTables& q, scenes::Image& out) {
  if (t >= h.tiles || out.width != h.width || out.height != h.height || q.quality != h.quality)
    throw std::invalid_argument(fmt::format(
        "decode_tile: tile {} of {}, image {}x{}, tables for quality {}: do not match the header "
        "({}x{}, quality {})",
        t, h.tiles, out.width, out.height, q.quality, h.width, h.height, h.quality));
  if (off > s.size())
    throw std::runtime_error(
        fmt::format("TRE stream: truncated at byte offset {}: tile record {} of {} is missing",
                    s.size(), t, h.tiles));
  const int ty_n = tiles_along(h.height);
  const int nblocks = blocks_per_tile(h.chroma);
  const int etx = static_cast<int>(t) / ty_n, ety = static_cast<int>(t) % ty_n;
  Reader hr(s, off, s.size());
  const std::string rec = fmt::format("tile record {} of {}", t, h.tiles);
  hr.need(kTileHeaderBytes, rec + " header");
  const int tx = static_cast<int>(hr.u16(rec));
  const int ty = static_cast<int>(hr.u16(rec));
  const std::size_t len = hr.u16(rec);
  if (tx != etx || ty != ety)
    throw std::runtime_error(
        fmt::format("TRE stream: byte offset {}: {} is tile ({}, {}), expected ({}, {})", off, rec,
                    tx, ty, etx, ety));
  const std::size_t body = off + kTileHeaderBytes;
  if (len > s.size() - body)
    throw std::runtime_error(fmt::format(
        "TRE stream: truncated at byte offset {}: tile ({}, {}) payload of {} bytes, {} left", body,
        tx, ty, len, s.size() - body));
  Reader r(s, body, body + len);
  float coef[12][64];
  for (int k = 0; k < nblocks; ++k) {
    decode_block(r, k < 4 ? q.luma.data() : q.chroma.data(), coef[k],
                 fmt::format("tile ({}, {}) block {}", tx, ty, k));
    idct8x8(coef[k]);
  }
  if (r.left() != 0)
    throw std::runtime_error(
        fmt::format("TRE stream: byte offset {}: tile ({}, {}) has {} unused payload bytes",
                    r.pos(), tx, ty, r.left()));
  const int w = std::min(kTile, h.width - tx * kTile), hh = std::min(kTile, h.height - ty * kTile);
  float up[2][kTile][kTile];
  if (h.chroma == Chroma::Sub420) upsample_chroma(coef[4], coef[5], up);
  for (int y = 0; y < hh; ++y)
    for (int x = 0; x < w; ++x) {
      const float yy = coef[(y / 8) * 2 + x / 8][(y % 8) * 8 + x % 8] + kLevelShift;
      float cbv, crv;
      if (h.chroma == Chroma::Sub420) {
        cbv = up[0][y][x];
        crv = up[1][y][x];
      } else {
        cbv = coef[4 + (y / 8) * 2 + x / 8][(y % 8) * 8 + x % 8];
        crv = coef[8 + (y / 8) * 2 + x / 8][(y % 8) * 8 + x % 8];
      }
      // ITU-T T.871 section 7, the inverse transform.
      const float r8 = yy + 1.402f * crv;
      const float g8 = yy - 0.344136f * cbv - 0.714136f * crv;
      const float b8 = yy + 1.772f * cbv;
      out.set(tx * kTile + x, ty * kTile + y, clamp01(r8 / 255.0f), clamp01(g8 / 255.0f),
              clamp01(b8 / 255.0f));
    }
  return body + len;
}

DecodedFrame decode_frame(std::span<const std::uint8_t> s) {
  DecodedFrame d;
  d.header = parse_header(s);
  const StreamHeader& h = d.header;
  d.image = scenes::Image(h.width, h.height);
  const QuantTables q = make_quant_tables(h.quality);
  std::size_t off = StreamHeader::kBytes;
  for (std::uint32_t t = 0; t < h.tiles; ++t) off = decode_tile(s, off, h, t, q, d.image);
  if (off != s.size())
    throw std::runtime_error(fmt::format(
        "TRE stream: byte offset {}: {} trailing bytes after the last tile", off, s.size() - off));
  return d;
}

scenes::Image decode_stream(std::span<const std::uint8_t> stream) {
  return decode_frame(stream).image;
}

scenes::Image normalise_accum(std::span<const AccumPixel> accum, int width, int height) {
  check_size(width, height, "normalise_accum");
  if (accum.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height))
    throw std::invalid_argument(
        fmt::format("normalise_accum: {} pixels for a {}x{} frame", accum.size(), width, height));
  scenes::Image img(width, height);
  for (int x = 0; x < width; ++x)
    for (int y = 0; y < height; ++y) {
      float rgb[3];
      normalised(accum[static_cast<std::size_t>(x) * static_cast<std::size_t>(height) +
                       static_cast<std::size_t>(y)],
                 rgb);
      img.set(x, y, rgb[0], rgb[1], rgb[2]);
    }
  return img;
}

}  // namespace rtlm::tre
