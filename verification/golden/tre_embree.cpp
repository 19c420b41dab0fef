#include "verification/golden/tre_embree.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/geometric.hpp>

namespace rtlm::golden {

EmbreeHeightfield::EmbreeHeightfield(const EmbreeDevice& dev, const scenes::TerrainInfo& info,
                                     const scenes::Texel* texels, int tile_cells)
    : dev_(dev), info_(info) {
  if (info.width < 2 || info.height < 2)
    throw std::invalid_argument(
        fmt::format("EmbreeHeightfield: the map is {}x{} texels; a height field needs at least 2x2",
                    info.width, info.height));
  if (!texels) throw std::invalid_argument("EmbreeHeightfield: no texels");
  if (tile_cells < 1 || tile_cells > 32766)
    throw std::invalid_argument(fmt::format(
        "EmbreeHeightfield: tile_cells = {} is out of range [1, 32766] (Embree grids have at most "
        "32767 vertices a side)",
        tile_cells));
  const std::size_t w = static_cast<std::size_t>(info.width),
                    h = static_cast<std::size_t>(info.height);
  const float unit = static_cast<float>(info.units_per_height());

  RTCGeometry geom = rtcNewGeometry(dev.get(), RTC_GEOMETRY_TYPE_GRID);
  dev.check("rtcNewGeometry(GRID)");
  auto* vtx = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), w * h));
  dev.check("rtcSetNewGeometryBuffer(VERTEX)");
  for (std::size_t y = 0; y < h; ++y) {
    for (std::size_t x = 0; x < w; ++x) {
      float* v = vtx + 3 * (y * w + x);
      v[0] = static_cast<float>(x);
      v[1] = static_cast<float>(y);
      v[2] = static_cast<float>(scenes::texel_height(texels[y * w + x])) * unit;
    }
  }
  vertices_ = vtx;

  const int cells_x = info.width - 1, cells_y = info.height - 1;
  for (int y0 = 0; y0 < cells_y; y0 += tile_cells)
    for (int x0 = 0; x0 < cells_x; x0 += tile_cells)
      grids_.push_back(
          {x0, y0, std::min(tile_cells, cells_x - x0), std::min(tile_cells, cells_y - y0)});
  auto* g = static_cast<RTCGrid*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_GRID, 0, RTC_FORMAT_GRID, sizeof(RTCGrid), grids_.size()));
  dev.check("rtcSetNewGeometryBuffer(GRID)");
  for (std::size_t i = 0; i < grids_.size(); ++i) {
    const GridTile& t = grids_[i];
    g[i].startVertexID =
        static_cast<unsigned>(static_cast<std::size_t>(t.y0) * w + static_cast<std::size_t>(t.x0));
    g[i].stride = static_cast<unsigned>(w);
    g[i].width = static_cast<unsigned short>(t.cells_x + 1);
    g[i].height = static_cast<unsigned short>(t.cells_y + 1);
  }
  scene_ = commit_robust_scene(dev, geom);
}

EmbreeHeightfield::~EmbreeHeightfield() {
  if (scene_) rtcReleaseScene(scene_);
}

float EmbreeHeightfield::height(int x, int y) const {
  return vertices_[3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(info_.width) +
                        static_cast<std::size_t>(x)) +
                   2];
}

glm::vec3 EmbreeHeightfield::triangle_normal(int cx, int cy, int tri) const {
  const float h00 = height(cx, cy), h10 = height(cx + 1, cy), h01 = height(cx, cy + 1),
              h11 = height(cx + 1, cy + 1);
  // Gradient of the triangle's plane: tri 0 from its edges along x at y and along y at x,
  // tri 1 from its edges along x at y+1 and along y at x+1.
  const glm::vec3 n = tri == 0 ? glm::vec3(-(h10 - h00), -(h01 - h00), 1.0f)
                               : glm::vec3(-(h11 - h01), -(h11 - h10), 1.0f);
  return glm::normalize(n);
}

std::size_t EmbreeHeightfield::buffer_bytes() const {
  return static_cast<std::size_t>(info_.width) * static_cast<std::size_t>(info_.height) * 3 *
             sizeof(float) +
         grids_.size() * sizeof(RTCGrid);
}

std::optional<EmbreeHeightfield::Hit> EmbreeHeightfield::intersect(glm::vec3 org, glm::vec3 dir,
                                                                   float tmax) const {
  const auto rh = intersect1(scene_, org, dir, 0.0f, tmax);
  if (!rh) return std::nullopt;

  // primID is the grid (tile); u, v run over [0, 1] across the tile's vertices.
  const GridTile& g = grids_.at(rh->hit.primID);
  const float lx = rh->hit.u * static_cast<float>(g.cells_x),
              ly = rh->hit.v * static_cast<float>(g.cells_y);
  const int ix = std::clamp(static_cast<int>(std::floor(lx)), 0, g.cells_x - 1);
  const int iy = std::clamp(static_cast<int>(std::floor(ly)), 0, g.cells_y - 1);
  Hit hit;
  hit.t = rh->ray.tfar;
  hit.cell_x = g.x0 + ix;
  hit.cell_y = g.y0 + iy;
  hit.u = std::clamp(lx - static_cast<float>(ix), 0.0f, 1.0f);
  hit.v = std::clamp(ly - static_cast<float>(iy), 0.0f, 1.0f);
  hit.tri = hit.u + hit.v <= 1.0f ? 0 : 1;
  hit.normal = triangle_normal(hit.cell_x, hit.cell_y, hit.tri);
  return hit;
}

}  // namespace rtlm::golden
