#pragma once
// Mobile-PBR's background processing (JSSC 2025 Sec. II-A, Fig. 5(a)-(b)), host side:
//   1. the lighting threshold t: "threshold per-pixel lighting is applied to skip the lighting
//      mapping step for pixels that are dark or lack a light source, using a programmable
//      threshold value t";
//   2. the 3-D lighting map: "the 2-D lighting map and depth map are used to construct a 3-D
//      lighting map": every pixel at or above t is back-projected with its depth into a light
//      sample, and 4-connected groups of samples become the lights the shading uses;
//   3. background clustering "based on the similarity of neighbor pixel values of the 2-D
//      background map by applying an average filter": one grid of clusters (x offsets and y
//      offsets, the form models/mpbr/ppcd_uac.hpp's PPCD decodes) shared by the four maps, and
//      one entry per cluster per map packed into a PAMEM image at the addresses the UAC
//      computes (rtlm::mpbr::Uac::pack), with the storage it needs against PAMEM's size.
// docs/mpbr-scenes.md describes the choices (the split rule, the entry encodings).
#include <array>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "models/mpbr/ppcd_uac.hpp"
#include "scenes/mpbr/background.hpp"

namespace rtlm::scenes::mpbr {

struct ProcessingParams {
  // Lighting threshold t on a pixel's brightest lighting channel (assumed 8: not published; it
  // passes the synthetic scene's emitters, radiance >= 30, and no lit surface, shading <= ~3).
  float light_threshold = 8.0f;
  // Clustering tolerances: a new cluster starts where the average-filtered column (row) differs
  // from the current cluster's mean column (row) by more than this RMS over the other axis.
  // Assumed defaults, about one 8-bit step of each map's encoding x 8; they are scaled up
  // (the same factor for every map, separately per axis) until the clusters fit the PPCD's
  // comparators.
  float albedo_tol = 0.03f;       // albedo units
  float normal_tol = 0.05f;       // normal components
  float depth_log_tol = 0.03f;    // ln(depth): 3 % relative
  float lighting_log_tol = 0.1f;  // ln(lighting + 0.01)
  int filter_taps = 3;            // average filter width along the axis (odd, >= 1)
  // Map size, comparators per axis and PAMEM entry sizes: the PPCD/UAC model's parameters.
  rtlm::mpbr::PpcdParams ppcd;
  // PAMEM capacity: rtlm::mpbr::SramParams::defaults(SramKind::Pamem).bytes (64 kB, assumed in
  // models/mpbr/sram.cpp; the paper gives only the 296 kB total).
  std::uint64_t pamem_bytes = 64 * 1024;
  // Metres per depth LSB (16-bit entries); 0 = max depth / 65535.
  float depth_unit = 0.0f;
};

// ---- Threshold and 3-D lighting map.
struct LightSample {
  int x = 0, y = 0;
  glm::dvec3 position{0.0}, normal{0.0};  // camera frame
  glm::dvec3 radiance{0.0};               // the lighting map's value
  double area = 0.0;                      // the pixel's footprint on the surface (m^2)
};
struct Light3D {
  glm::dvec3 position{0.0};   // area-weighted centroid of its samples
  glm::dvec3 normal{0.0};     // area-weighted mean normal (unit)
  glm::dvec3 intensity{0.0};  // sum of radiance x area: radiant intensity along the normal
  double area = 0.0;
  int pixels = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // pixel bounding box, inclusive
};
struct LightingMap3D {
  int width = 0, height = 0;
  float threshold = 0.0f;
  std::vector<std::uint8_t> lit;     // width * height: 1 = at or above t
  std::vector<LightSample> samples;  // the lit pixels, row-major order
  std::vector<Light3D> lights;       // 4-connected groups, in order of their first pixel
  std::size_t skipped = 0;           // dark pixels (below t): no lighting mapping
};
// std::invalid_argument for a negative or non-finite threshold or invalid maps.
LightingMap3D build_lighting_map(const BackgroundMaps& maps, float threshold);

// ---- Clustering and PAMEM image.
struct StorageReport {
  std::uint32_t nx = 0, ny = 0;
  std::uint64_t clusters = 0;
  std::array<std::uint64_t, rtlm::mpbr::kPaMaps> map_bytes{};  // clustered, per map
  std::uint64_t compressed_bytes = 0;                          // all four maps in PAMEM
  std::uint64_t raw_bytes = 0;  // one entry per pixel, same encodings
  std::uint64_t pamem_bytes = 0;
  double ratio = 0.0;  // raw / compressed
  bool fits = false;
  std::uint64_t program_words = 0;      // scan-I/O words to program PPCD/UAC: nx + ny + 4
  double x_scale = 1.0, y_scale = 1.0;  // tolerance factor each axis needed to fit
  // Mean absolute error of the clustered (decoded) maps against the originals: albedo and
  // normal components, depth (m), lighting (relative: |L' - L| / (L + 0.01)).
  std::array<double, rtlm::mpbr::kPaMaps> mean_abs_error{};
  double shading_psnr_db = 0.0;  // sRGB(albedo x lighting), clustered vs original
};

struct CompressedMaps {
  int width = 0, height = 0;
  rtlm::mpbr::ClusterProgram program;  // offsets for Ppcd::program / PamemPath::program
  rtlm::mpbr::UacLayout layout;        // Uac::pack of the program's clusters
  std::vector<std::uint8_t> pamem;     // layout.total_bytes bytes, loaded at PAMEM address 0
  float depth_unit = 0.0f;             // metres per depth LSB
  StorageReport storage;
};

// The cluster program alone (the split rule above), and the per-axis tolerance factors used.
struct ClusterFit {
  rtlm::mpbr::ClusterProgram program;
  double x_scale = 1.0, y_scale = 1.0;
};
ClusterFit fit_clusters(const BackgroundMaps& maps, const ProcessingParams& p);

// Clusters the maps and packs the PAMEM image. The report's `fits` says whether it fits
// p.pamem_bytes (it always does with the default 64 comparators per axis and 64 kB).
// tlm::ConfigError when an entry size is too small for its encoding, the maps are not the
// PPCD's map size, or a depth exceeds 65535 depth units; std::invalid_argument for invalid
// maps or parameters.
CompressedMaps compress_background(const BackgroundMaps& maps, const ProcessingParams& p = {});

// Entry encodings (little-endian, padded with zeros to the entry size):
//   albedo   R, G, B as round(255 v), v clamped to [0, 1]                      3 bytes
//   normal   x, y, z as int8 round(127 n) of the renormalised cluster mean     3 bytes
//   depth    uint16 round(d / depth_unit), at least 1                           2 bytes
//   lighting RGBE (Ward 1991): 8-bit mantissas with a shared exponent           4 bytes
inline constexpr std::array<int, rtlm::mpbr::kPaMaps> kEncodedBytes{3, 3, 2, 4};
void encode_entry(rtlm::mpbr::PaMap m, const glm::vec3& value, float depth_unit, std::uint8_t* out);
// Decodes one entry (depth in .x, the other components 0).
glm::vec3 decode_entry(rtlm::mpbr::PaMap m, const std::uint8_t* in, float depth_unit);

// The clustered maps per pixel, decoded from the PAMEM image with a direct cluster lookup
// (independent of the PPCD/UAC model, so tests can compare the two).
BackgroundMaps expand(const CompressedMaps& c, const CameraIntrinsics& camera = {});

// Both steps.
struct ProcessedBackground {
  LightingMap3D lighting;
  CompressedMaps maps;
};
ProcessedBackground process_background(const BackgroundMaps& maps, const ProcessingParams& p = {});

}  // namespace rtlm::scenes::mpbr
