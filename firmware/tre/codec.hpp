#pragma once
// The TRE's image codec as pure functions (Minor et al. 2005, "Image Compression Kernel": per
// 16x16 tile of the accumulation buffer, normalise by the sample count, convert the colour,
// DCT, quantise, run-length encode). The compression SPE (compress_kernel.hpp) runs exactly
// these functions on its local store; the client (client.hpp) runs decode_stream. The format
// and the choices are in docs/tre-compression.md.
//
// Choices (the paper names the stages, not the details):
//   colour      JFIF YCbCr (ITU-T T.871), 8-bit scale (x 255), Y level-shifted by -128
//   chroma      4:2:0 (2x2 average, 6 blocks of 8x8 per tile: 4 Y, Cb, Cr) by default, or 4:4:4
//               (12 blocks); the decoder interpolates 4:2:0 chroma bilinearly within the tile
//   DCT         separable orthonormal 8x8 DCT-II in float (the JPEG FDCT's scaling)
//   quantiser   the JPEG Annex K tables scaled by quality 1..100 as libjpeg does (quality 100:
//               every step 1)
//   entropy     zig-zag, then byte-aligned (run, level) tokens; no Huffman stage (the paper
//               lists run-length encoding as the last stage)
//   count 0     a pixel no sample reached is black (0, 0, 0); a colour outside [0, 1] after
//               normalisation (or NaN) is clamped to [0, 1] (NaN -> 0)
//   edge tiles  pixels beyond the image replicate the last column / row (they are encoded but
//               never decoded into the image)
//
// Stream (all integers little-endian):
//   frame header, 20 bytes:
//     0  u32 magic 0x43455254 ("TREC")    4  u8 version (1)   5  u8 chroma (0 4:2:0, 1 4:4:4)
//     6  u8 quality (1..100)  7  u8 reserved (0)   8  u16 width  10  u16 height
//     12 u32 frame number    16 u32 tile count = ceil(width/16) * ceil(height/16)
//   then one record per tile, tiles in column-major order (tile t: tx = t / tiles_y,
//   ty = t % tiles_y, the accumulation buffer's order):
//     u16 tx, u16 ty, u16 payload bytes, then the payload: the tile's blocks (Y top-left,
//     top-right, bottom-left, bottom-right; then Cb, then Cr; 4:4:4 has four of each, same
//     order), each block:
//       i16 DC (quantised), then AC tokens in zig-zag order 1..63: a byte T = tag << 6 | run,
//       run 0..62 zeros skipped, tag 0: an i8 level follows, tag 1: an i16 level follows
//       (levels are never 0); T = 0x3F ends the block early (end of block). A block whose
//       last coefficient (63) is non-zero has no end-of-block byte.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "firmware/tre/layout.hpp"
#include "scenes/image.hpp"

namespace rtlm::tre {

enum class Chroma : std::uint8_t { Sub420 = 0, Full444 = 1 };
const char* to_string(Chroma c);  // "4:2:0", "4:4:4"

// Quality 1..100 (libjpeg's scale); std::invalid_argument naming the valid range otherwise.
void check_quality(int quality);

// Blocks of 8x8 per 16x16 tile: 6 (4:2:0) or 12 (4:4:4).
constexpr int blocks_per_tile(Chroma c) {
  return c == Chroma::Sub420 ? 6 : 12;
}

// ---- Stream layout -------------------------------------------------------------------------
struct StreamHeader {
  static constexpr std::uint32_t kMagic = 0x43455254u;  // "TREC" in little-endian byte order
  static constexpr std::uint8_t kVersion = 1;
  static constexpr std::size_t kBytes = 20;
  int width = 0, height = 0;
  int quality = 75;
  Chroma chroma = Chroma::Sub420;
  std::uint32_t frame = 0;
  std::uint32_t tiles = 0;
};
inline constexpr std::size_t kTileHeaderBytes = 6;
// Worst-case bytes of one block (2 DC + 63 tokens of 3) and of one tile record.
inline constexpr std::size_t kMaxBlockBytes = 2 + 63 * 3;
constexpr std::size_t max_tile_record_bytes(Chroma c) {
  return kTileHeaderBytes + static_cast<std::size_t>(blocks_per_tile(c)) * kMaxBlockBytes;
}
constexpr int tiles_along(int pixels) {
  return (pixels + kTile - 1) / kTile;
}

// Writes the 20-byte header into out[0..20); std::invalid_argument for a size outside 1..65535,
// a bad quality or tile count, std::length_error when `out` is shorter than 20 bytes.
void write_header(const StreamHeader& h, std::span<std::uint8_t> out);
// Parses and checks a header; std::runtime_error naming the byte offset and the field.
StreamHeader parse_header(std::span<const std::uint8_t> stream);

// ---- Quantisation ----------------------------------------------------------------------------
// Step sizes (natural order, index v * 8 + u) for luma and chroma at `quality`, and their
// reciprocals (the encoder multiplies, as the SPU would).
struct QuantTables {
  int quality = 0;
  std::array<float, 64> luma{}, chroma{}, luma_inv{}, chroma_inv{};
};
QuantTables make_quant_tables(int quality);
// The zig-zag scan: kZigZag[i] is the natural index of the i-th coefficient in scan order.
extern const std::array<std::uint8_t, 64> kZigZag;

// ---- DCT -------------------------------------------------------------------------------------
// Orthonormal 8x8 DCT-II and its inverse, in place, block[y * 8 + x] <-> coef[v * 8 + u].
void fdct8x8(float* block);
void idct8x8(float* coef);

// ---- Operation counts ------------------------------------------------------------------------
// SPU operations a tile costs, per stage, counted from the arithmetic the SPU code does (one
// 4-wide SIMD instruction per 4 floats; the derivation is in docs/tre-compression.md and next
// to the counting code in codec.cpp). The compression kernel charges them with spe.compute().
struct OpCounts {
  std::uint64_t sp_float = 0, fixed = 0, shuffle = 0, load_store = 0, branch_miss = 0;
  OpCounts& operator+=(const OpCounts& o);
  std::uint64_t instructions() const { return sp_float + fixed + shuffle + load_store; }
  bool operator==(const OpCounts&) const = default;
};
enum class Stage : std::uint8_t { Normalise, ColourConvert, Dct, Quantise, Rle };
inline constexpr std::size_t kStages = 5;
const char* to_string(Stage s);
struct TileOps {
  std::array<OpCounts, kStages> stage{};
  OpCounts& operator[](Stage s) { return stage[static_cast<std::size_t>(s)]; }
  const OpCounts& operator[](Stage s) const { return stage[static_cast<std::size_t>(s)]; }
  OpCounts total() const;
  TileOps& operator+=(const TileOps& o);
};

// ---- Encoding --------------------------------------------------------------------------------
// One tile: pixel (x, y) of the tile, 0 <= x < w <= 16, 0 <= y < h <= 16, is
// tile[x * col_stride + y] (column-major, as the accumulation buffer and the SPE's DMA list
// lay it out; col_stride >= h). (tx, ty) is the tile's index, written into the record.
// Writes the record into `out` (at least max_tile_record_bytes(chroma) bytes, else
// std::length_error) and returns its size. Adds the tile's operation counts to *ops.
std::size_t encode_tile(const AccumPixel* tile, std::size_t col_stride, int tx, int ty, int w,
                        int h, const QuantTables& q, Chroma chroma, std::span<std::uint8_t> out,
                        TileOps* ops = nullptr);

struct CodecParams {
  int quality = 75;  // libjpeg's customary default
  Chroma chroma = Chroma::Sub420;
};

// A whole frame from an accumulation buffer of width x height pixels (column-major,
// accum[x * height + y]): header and every tile record. std::invalid_argument for a size
// outside 1..65535, a buffer of the wrong length or a bad quality.
std::vector<std::uint8_t> encode_frame(std::span<const AccumPixel> accum, int width, int height,
                                       std::uint32_t frame, const CodecParams& p,
                                       TileOps* ops = nullptr);

// ---- Decoding --------------------------------------------------------------------------------
struct DecodedFrame {
  StreamHeader header;
  scenes::Image image;
};
// Decodes a whole stream (exactly: trailing bytes are an error). std::runtime_error naming the
// byte offset for a corrupt or truncated stream.
DecodedFrame decode_frame(std::span<const std::uint8_t> stream);
// One tile record, for a client decoding tile by tile as the stream arrives: the record of tile
// t (column-major order) starts at stream[offset]; its pixels are written into `out` (the
// header's size, tables from make_quant_tables(header.quality)). Returns the offset of the next
// record. std::runtime_error naming the byte offset for a corrupt or truncated record,
// std::invalid_argument when t, out or q do not match the header.
std::size_t decode_tile(std::span<const std::uint8_t> stream, std::size_t offset,
                        const StreamHeader& header, std::uint32_t t, const QuantTables& q,
                        scenes::Image& out);
scenes::Image decode_stream(std::span<const std::uint8_t> stream);

// The image the encoder sees: each pixel normalised by its count (count 0 -> black), clamped
// to [0, 1]. For comparisons against the decoded image.
scenes::Image normalise_accum(std::span<const AccumPixel> accum, int width, int height);

}  // namespace rtlm::tre
