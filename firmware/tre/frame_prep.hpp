#pragma once
// PPE thread 1 of the TRE: frame preparation. The view is decomposed into "vertical cuts":
// half-planes through the vertical line of the eye (Minor et al. 2005; Lee, "vertical ray
// coherence"). Each cut is a work block: the screen segment where its plane meets the view
// plane (the accumulation-buffer locations it modifies) and the ground line where it meets the
// height map (the texels it needs). The screen is split into 4 x (ray SPEs) regions of
// consecutive cuts; SPE s owns regions s, s+S, s+2S, s+3S and processes one cut per region in
// turn, so no two SPEs ever touch the same pixel and an SPE's two blocks in flight are never
// neighbours. Each SPE gets (base, count, stride) into the block array once per frame.
//
// Geometry (docs/tre.md has the derivation):
//  - Every cut's image is a line through the vanishing point V of the vertical (the image of
//    the nadir when the camera looks down, of the zenith when it looks up); with zero pitch the
//    lines are parallel. Along a cut, the rays' elevation grows monotonically from one end
//    (the block's p0, "bottom") to the other, so rays are marched bottom to top, each starting
//    from the previous hit.
//  - Cuts are spaced so that adjacent cut lines are at most 1/ms_horizontal pixels apart
//    anywhere on the screen (measured at the screen point farthest from V), so no pixel is
//    skipped even after rounding.
//  - A pixel belongs to the cut nearest its centre; its region is that cut's region.
// A view the method cannot render is rejected with ViewError (V inside the screen, eye
// outside the map or below the surface, zero visibility).
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "firmware/tre/view.hpp"
#include "scenes/terrain/terrain.hpp"

namespace rtlm::tre {

class ViewError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A map wherever it lives (a scenes::Terrain, or the simulated main memory), row pitch in texels.
struct MapView {
  scenes::TerrainInfo info;
  const scenes::Texel* texels = nullptr;
  std::size_t pitch = 0;

  MapView() = default;
  MapView(const scenes::TerrainInfo& i, const scenes::Texel* t, std::size_t p) : info(i), texels(t), pitch(p) {}
  explicit MapView(const scenes::Terrain& t)
      : info(t.info), texels(t.texels.data()), pitch(static_cast<std::size_t>(t.info.width)) {}
  scenes::Texel at(int x, int y) const {
    return texels[static_cast<std::size_t>(y) * pitch + static_cast<std::size_t>(x)];
  }
  double height_units(int x, int y) const { return scenes::texel_height(at(x, y)) * info.units_per_height(); }
};

// What a frame is rendered with (parameters tre.render.*; defaults in tre_platform.cpp).
struct RenderSettings {
  int width = 320, height = 180;   // output pixels
  double fov_y_deg = 45.0;         // vertical field of view
  double visibility_steps = 512;   // map steps to full haze: the march limit
  double ms_horizontal = 1.33;     // cuts per pixel across (the paper: 1.33 x)
  double ms_min = 2.0, ms_max = 8.0;  // samples per pixel along a cut (the paper: 2-8 dynamic)
};

// Per-frame constants every ray SPE reads once (DMA'd from main memory; 16-byte multiple).
struct FrameHeader {
  float eye[4];            // x, y, z (map units), 0
  float fwd[4], right[4], up[4];
  float tan_half, half_h;  // view-plane scale
  float vp[2];             // V in screen pixels (finite case)
  float axis[2];           // parallel case: the cut direction bottom->top; finite: the centre direction
  float k0, dk;            // cut coordinate: psi (finite, radians from axis) or offset (parallel)
  float vis;               // march limit in map units (horizontal)
  float ms_min, ms_max;    // samples per pixel along a cut
  float units_per_height;  // map units per height unit
  std::int32_t width, height;          // screen
  std::int32_t map_w, map_h;           // texels
  std::int32_t cuts, cuts_per_region;  // cut count (padded to regions), cuts per region
  std::int32_t regions, finite_vp;     // region count, 1 when V is a finite point
  std::int32_t vp_is_zenith;           // 1: V is the zenith's image (camera looks up)
  std::int32_t frame;
  std::uint64_t map_ea;                // texel (0, 0)
  std::uint64_t accum_ea;              // this frame's accumulation buffer
  std::int32_t max_footprint_bytes;    // over this frame's blocks (LS partitioning)
  std::int32_t max_footprint_rows;
  std::int32_t max_accum_pixels;
  std::int32_t max_accum_runs;
  std::int32_t map_pitch;              // texels between rows in memory (a multiple of 4)
  float sample_unit;                   // finest sample spacing along a cut (pixels)
  std::int32_t coarse_units;           // the coarsest spacing in sample units (a power of 2)
  std::int32_t pad0[3];
};
static_assert(sizeof(FrameHeader) % 16 == 0);

// One vertical cut (64 bytes in main memory).
struct WorkBlock {
  float p0[2];     // bottom end of the screen segment (pixels)
  float dir[2];    // unit screen direction bottom -> top
  float length;    // screen segment length (pixels); 0: the cut misses the screen
  float h[2];      // unit horizontal direction of the cut's rays in the map
  float ground;    // ground line length (map units): visibility, or less at the map edge
  std::int32_t cut, region;
  std::int32_t foot_y0, foot_y1;  // texel rows of the footprint (inclusive)
  std::int32_t foot_bytes;        // DMA bytes of the footprint
  std::int32_t accum_pixels;      // pixels it may touch (owned by its region)
  std::int32_t pad[2];
};
static_assert(sizeof(WorkBlock) == 64);

// One SPE's share, as the PPE mails it.
struct SpeRange {
  std::uint64_t base = 0;  // EA of its first block
  std::uint32_t count = 0;
  std::uint32_t stride = 0;  // bytes between its blocks
};

struct FramePlan {
  FrameHeader header{};
  std::vector<WorkBlock> blocks;  // in main-memory order: SPE s's i-th block at i * S + s
  std::vector<SpeRange> ranges;   // per ray SPE (EAs relative to the block array: add its EA)
  std::uint64_t blocks_in_view = 0;  // blocks whose segment meets the screen
  std::uint64_t prep_cycles = 0;     // PPE cycles the preparation costs (from the per-op costs)
};

// The PPE's frame-preparation cost model (parameters tre.ppe.*; calibration fits them).
struct PrepCosts {
  double per_frame_cycles = 20000;   // view setup, mailbox bookkeeping
  double per_block_cycles = 1500;    // clip, footprint bounds, descriptor store per cut
};

// Derived camera constants (shared by the PPE, the SPE kernel, the G5 and the checks).
FrameHeader make_header(const View& view, const RenderSettings& rs, const scenes::TerrainInfo& map, int regions);

// Plans frame `frame` for `ray_spes` SPEs. `map` must hold the map (eye height check).
// Throws ViewError for a view vertical ray coherence cannot render.
FramePlan plan_frame(const View& view, const RenderSettings& rs, const MapView& map, int ray_spes,
                     int frame, const PrepCosts& costs);

// The surface height (map units) at map point (x, y): the triangle of cell (floor x, floor y)
// containing it (split along the diagonal from (x+1, y) to (x, y+1)).
double surface_height(const MapView& map, double x, double y);

// The nearest cut's index for screen point p (fractional), and its region.
double cut_coordinate(const FrameHeader& fh, float px, float py);
int region_of_pixel(const FrameHeader& fh, int x, int y);

// The screen pixels a block's segment crosses that its region owns, as column runs
// (x, y_begin, y_end exclusive), sorted by x then y.
struct PixelRun {
  std::int32_t x, y0, y1;
};
std::vector<PixelRun> block_pixels(const FrameHeader& fh, const WorkBlock& b);

// The texels a block needs: for each texel row from foot_y0 to foot_y1 (clamped to the map),
// [x0, x1) aligned to 16 bytes (4 texels), so one DMA-list element fetches it; x0 == x1 for a
// row it does not need.
struct FootprintRow {
  std::int32_t y, x0, x1;
};
std::vector<FootprintRow> block_footprint(const FrameHeader& fh, const WorkBlock& b);

// Upper bounds for local-store planning (over every direction, for the header's visibility).
std::uint32_t footprint_bytes(const std::vector<FootprintRow>& rows);

}  // namespace rtlm::tre
