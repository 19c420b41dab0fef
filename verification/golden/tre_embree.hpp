#pragma once
// The TRE height field as Embree 3 grid geometry (RTC_GEOMETRY_TYPE_GRID): the golden first
// hit of every ray the ray kernel cast.
//
// The surface (scenes/terrain/terrain.hpp): vertex (x, y, h(x, y)) per texel, heights in map
// units; cell (x, y) is the quad of vertices (x, y), (x+1, y), (x+1, y+1), (x, y+1), split along
// the diagonal from (x+1, y) to (x, y+1) into
//   tri 0 = (x, y), (x+1, y), (x, y+1)        (cell-local u + v <= 1)
//   tri 1 = (x+1, y), (x+1, y+1), (x, y+1)    (u + v > 1)
// which is how Embree triangulates a grid quad (as a quad mesh's v0 v1 v3 / v2 v3 v1; verified
// by test_tre_embree, docs/tre-golden.md).
//
// The map is cut into tiles of tile_cells x tile_cells cells, one RTCGrid each (all over one
// shared vertex buffer, so the surface is unchanged): Embree reports u/v in [0, 1] over a whole
// grid in single precision, and a 256-cell tile keeps the cell-local position good to about
// 1e-5 of a cell (a 7455-cell grid would give 4e-4); it also keeps every grid under Embree's
// 32767-vertex limit.
#include <cstddef>
#include <optional>
#include <vector>

#include <glm/vec3.hpp>

#include "scenes/terrain/terrain.hpp"
#include "verification/golden/embree_device.hpp"

namespace rtlm::golden {

class EmbreeHeightfield {
 public:
  static constexpr int kDefaultTileCells = 256;

  // Copies the heights into Embree's vertex buffer (12 bytes per texel) and builds the BVH.
  // std::invalid_argument for a map smaller than 2x2 texels, no texels, or tile_cells outside
  // [1, 32766].
  EmbreeHeightfield(const EmbreeDevice& dev, const scenes::TerrainInfo& info,
                    const scenes::Texel* texels, int tile_cells = kDefaultTileCells);
  ~EmbreeHeightfield();
  EmbreeHeightfield(const EmbreeHeightfield&) = delete;
  EmbreeHeightfield& operator=(const EmbreeHeightfield&) = delete;

  struct Hit {
    float t;             // distance along dir (map units when dir is unit)
    int cell_x, cell_y;  // the cell
    int tri;             // 0 or 1 as above
    float u, v;          // position within the cell, [0, 1]: u along x, v along y
    glm::vec3 normal;    // unit normal of the triangle hit, facing up (+z)
  };
  // The first hit with 0 <= t <= tmax, or nullopt. Thread-safe.
  std::optional<Hit> intersect(glm::vec3 org, glm::vec3 dir, float tmax) const;

  const scenes::TerrainInfo& info() const { return info_; }
  // Height of vertex (x, y) in map units (as Embree has it, single precision).
  float height(int x, int y) const;
  // The upward unit normal of triangle `tri` of cell (cx, cy).
  glm::vec3 triangle_normal(int cx, int cy, int tri) const;
  int grids() const { return static_cast<int>(grids_.size()); }
  // Bytes of the vertex and grid buffers (Embree's BVH comes on top).
  std::size_t buffer_bytes() const;

 private:
  struct GridTile {
    int x0, y0;  // first cell
    int cells_x, cells_y;
  };
  const EmbreeDevice& dev_;
  scenes::TerrainInfo info_;
  RTCScene scene_ = nullptr;
  const float* vertices_ = nullptr;  // owned by the geometry (x, y, z per texel)
  std::vector<GridTile> grids_;
};

}  // namespace rtlm::golden
