// verification/golden/mpbr_background_mesh.hpp: the depth map as an Embree mesh, and the
// kernel's background rays checked against it.
#include "verification/golden/mpbr_background_mesh.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>
#include <glm/geometric.hpp>

namespace rtlm::golden {

namespace {

using Outcome = mpbr::BackgroundRayRecord::Outcome;

bool finite3(glm::dvec3 v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

DistanceStats stats_of(std::vector<double> v) {
  DistanceStats s;
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) {
    const auto r = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::clamp<std::size_t>(r, 1, v.size()) - 1];
  };
  s.median = rank(0.5);
  s.p90 = rank(0.9);
  s.max = v.back();
  return s;
}

nlohmann::json vec_json(glm::dvec3 v) { return {v.x, v.y, v.z}; }

nlohmann::json stats_json(const DistanceStats& s, const char* unit) {
  return {{"count", s.count}, {"median", s.median}, {"p90", s.p90}, {"max", s.max}, {"unit", unit}};
}

const char* outcome_name(Outcome o) {
  switch (o) {
    case Outcome::Hit: return "hit";
    case Outcome::LeftView: return "left_view";
    case Outcome::Behind: return "behind";
  }
  return "?";
}

}  // namespace

DepthMesh::DepthMesh(const scenes::mpbr::BackgroundMaps& maps, const DepthMeshOptions& opt)
    : width_(maps.width), height_(maps.height), camera_(maps.camera) {
  if (width_ < 2 || height_ < 2)
    throw std::invalid_argument(
        fmt::format("build_depth_mesh: map {}x{} is smaller than 2x2", width_, height_));
  if (maps.depth.size() != maps.pixels())
    throw std::invalid_argument(
        fmt::format("build_depth_mesh: depth map has {} values, expected {}x{}",
                    maps.depth.size(), width_, height_));
  if (!std::isfinite(opt.max_depth_ratio) || opt.max_depth_ratio < 1.0)
    throw std::invalid_argument(fmt::format(
        "build_depth_mesh: max_depth_ratio {} must be finite and >= 1", opt.max_depth_ratio));
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      const float d = maps.depth_at(x, y);
      if (!std::isfinite(d) || d <= 0.0f)
        throw std::invalid_argument(fmt::format(
            "build_depth_mesh: pixel ({}, {}) depth {} must be finite and > 0", x, y, d));
    }

  const auto w = static_cast<std::size_t>(width_);
  const auto qw = w - 1, qh = static_cast<std::size_t>(height_) - 1;
  stats_.quads = qw * qh;
  stats_.max_depth_ratio = opt.max_depth_ratio;
  skipped_.assign(stats_.quads, 0);
  constexpr auto kUnused = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> index(maps.pixels(), kUnused);  // pixel -> compacted vertex
  std::vector<glm::vec3> pos;
  std::vector<std::array<std::uint32_t, 3>> tri;
  auto vertex = [&](int x, int y) {
    std::uint32_t& i = index[static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)];
    if (i == kUnused) {
      i = static_cast<std::uint32_t>(pos.size());
      pos.emplace_back(maps.point(x, y));
    }
    return i;
  };
  for (int qy = 0; qy + 1 < height_; ++qy)
    for (int qx = 0; qx + 1 < width_; ++qx) {
      const std::array<float, 4> d{maps.depth_at(qx, qy), maps.depth_at(qx + 1, qy),
                                   maps.depth_at(qx, qy + 1), maps.depth_at(qx + 1, qy + 1)};
      const auto [lo, hi] = std::minmax_element(d.begin(), d.end());
      if (static_cast<double>(*hi) > opt.max_depth_ratio * static_cast<double>(*lo)) {
        skipped_[static_cast<std::size_t>(qy) * qw + static_cast<std::size_t>(qx)] = 1;
        ++stats_.quads_skipped;
        continue;
      }
      // a b / c e in the image (row 0 on top, +y of the camera up): a c b and b c e run
      // counter-clockwise seen from the camera.
      const std::uint32_t a = vertex(qx, qy), b = vertex(qx + 1, qy), c = vertex(qx, qy + 1),
                          e = vertex(qx + 1, qy + 1);
      tri.push_back({a, c, b});
      tri.push_back({b, c, e});
    }
  if (tri.empty())
    throw std::invalid_argument(fmt::format(
        "build_depth_mesh: all {} quads straddle a depth ratio above {}: no triangles",
        stats_.quads, opt.max_depth_ratio));
  stats_.vertices = pos.size();
  stats_.triangles = tri.size();
  device_ = std::make_unique<EmbreeDevice>();
  mesh_ = std::make_unique<EmbreeTriangles>(*device_, pos, tri);
}

bool DepthMesh::quad_skipped(int qx, int qy) const {
  if (qx < 0 || qy < 0 || qx + 1 >= width_ || qy + 1 >= height_) return false;
  return skipped_[static_cast<std::size_t>(qy) * static_cast<std::size_t>(width_ - 1) +
                  static_cast<std::size_t>(qx)] != 0;
}

glm::dvec2 DepthMesh::pixel_of(glm::dvec3 p) const {
  const double f = camera_.focal_px(height_);
  const double s = f / -p.z;
  return {p.x * s + 0.5 * width_ - 0.5, -p.y * s + 0.5 * height_ - 0.5};
}

std::optional<DepthMesh::Hit> DepthMesh::intersect(glm::dvec3 org, glm::dvec3 dir,
                                                   double tmin) const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (const auto h = mesh_->intersect(org, dir, tmin, kInf)) return Hit{org + h->t * dir, false};
  const double len = glm::length(dir);
  const glm::dvec3 u = dir / len;
  const glm::dvec3 e1 = glm::normalize(
      glm::cross(u, std::fabs(u.x) < 0.9 ? glm::dvec3(1.0, 0.0, 0.0) : glm::dvec3(0.0, 1.0, 0.0)));
  const glm::dvec3 e2 = glm::cross(u, e1);
  std::optional<Hit> best;
  double best_dist = kInf;
  for (const glm::dvec3& side : {e1, -e1, e2, -e2}) {
    const glm::dvec3 d = dir + (kPinholeTilt * len) * side;
    const auto h = mesh_->intersect(org, d, tmin, kInf);
    if (!h) continue;
    const glm::dvec3 p = org + h->t * d;
    const double dist = glm::length(p - org);
    if (dist < best_dist) best_dist = dist, best = Hit{p, true};
  }
  return best;
}

DepthMesh build_depth_mesh(const scenes::mpbr::BackgroundMaps& maps, const DepthMeshOptions& opt) {
  return DepthMesh(maps, opt);
}

BackgroundVerifyResult verify_background_rays(const DepthMesh& mesh,
                                              std::span<const mpbr::BackgroundRayRecord> rays,
                                              const BackgroundVerifyOptions& opt) {
  if (!std::isfinite(opt.tmin) || opt.tmin < 0.0 || !std::isfinite(opt.pixel_tolerance) ||
      opt.pixel_tolerance < 0.0)
    throw std::invalid_argument(fmt::format(
        "verify_background_rays: tmin {} and pixel_tolerance {} must be finite and >= 0",
        opt.tmin, opt.pixel_tolerance));
  BackgroundVerifyResult r;
  r.mesh = mesh.stats();
  r.options = opt;
  for (auto k : {mpbr::RayKind::Primary, mpbr::RayKind::Reflection, mpbr::RayKind::Refraction,
                 mpbr::RayKind::Shadow})
    r.by_kind[mpbr::to_string(k)] = {};
  std::vector<double> hit_m, hit_px, behind_m, behind_px;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const mpbr::BackgroundRayRecord& k = rays[i];
    if (!finite3(k.org) || !finite3(k.dir) || (k.dir.x == 0 && k.dir.y == 0 && k.dir.z == 0))
      throw std::invalid_argument(fmt::format(
          "verify_background_rays: record {} has a non-finite origin or a non-finite or zero "
          "direction (org {} {} {}, dir {} {} {})",
          i, k.org.x, k.org.y, k.org.z, k.dir.x, k.dir.y, k.dir.z));
    if (k.outcome != Outcome::Hit && k.outcome != Outcome::LeftView &&
        k.outcome != Outcome::Behind)
      throw std::invalid_argument(fmt::format("verify_background_rays: record {} has outcome {}",
                                              i, static_cast<int>(k.outcome)));
    const bool has_point = k.outcome != Outcome::LeftView;
    if (has_point && (!finite3(k.point) || k.px < 0 || k.py < 0 || k.px >= mesh.width() ||
                      k.py >= mesh.height()))
      throw std::invalid_argument(fmt::format(
          "verify_background_rays: record {} ({}) has point {} {} {} at pixel ({}, {}); the "
          "point must be finite and the pixel inside the {}x{} map",
          i, outcome_name(k.outcome), k.point.x, k.point.y, k.point.z, k.px, k.py, mesh.width(),
          mesh.height()));

    const auto h = mesh.intersect(k.org, glm::normalize(k.dir), opt.tmin);
    const std::optional<glm::dvec3> e = h ? std::optional<glm::dvec3>(h->point) : std::nullopt;
    if (h && h->tilted) ++r.tilted;
    BackgroundKindCounts& kind = r.by_kind[mpbr::to_string(k.kind)];
    ++r.rays;
    ++kind.rays;
    BackgroundVerifyExample ex{i, "", k, e, glm::dvec2(0.0), 0.0, 0.0};
    if (e) {
      ex.embree_pixel = mesh.pixel_of(*e);
      if (has_point) {
        ex.pixel_distance = glm::length(glm::dvec2(k.px, k.py) - ex.embree_pixel);
        ex.metres = glm::length(k.point - *e);
      }
    }
    switch (k.outcome) {
      case Outcome::Hit:
        ++r.hit;
        ++kind.hit;
        if (!e) {
          ++r.kernel_hit_embree_miss;
          ex.cls = "kernel_hit_embree_miss";
          break;
        }
        hit_m.push_back(ex.metres);
        hit_px.push_back(ex.pixel_distance);
        if (ex.pixel_distance <= opt.pixel_tolerance) {
          ++r.hit_agree;
          ++kind.hit_agree;
        } else {
          ++r.hit_far;
          ex.cls = "hit_far";
        }
        break;
      case Outcome::LeftView:
        ++r.left_view;
        ++kind.left_view;
        if (e) {
          ++r.left_view_embree_hit;
          ex.cls = "left_view_embree_hit";
        } else {
          ++r.left_view_embree_miss;
        }
        break;
      case Outcome::Behind:
        ++r.behind;
        ++kind.behind;
        if (e) {
          ++r.behind_embree_hit;
          behind_m.push_back(ex.metres);
          behind_px.push_back(ex.pixel_distance);
        } else {
          ++r.behind_embree_miss;
        }
        break;
    }
    if (!ex.cls.empty() && static_cast<int>(r.examples.size()) < opt.max_examples)
      r.examples.push_back(std::move(ex));
  }
  r.agreement = r.hit ? static_cast<double>(r.hit_agree) / static_cast<double>(r.hit) : 1.0;
  r.unanswered =
      r.rays ? static_cast<double>(r.left_view + r.behind) / static_cast<double>(r.rays) : 0.0;
  r.hit_metres = stats_of(std::move(hit_m));
  r.hit_pixels = stats_of(std::move(hit_px));
  r.behind_metres = stats_of(std::move(behind_m));
  r.behind_pixels = stats_of(std::move(behind_px));
  return r;
}

nlohmann::json to_json(const DepthMeshStats& s) {
  return {{"vertices", s.vertices},
          {"triangles", s.triangles},
          {"quads", s.quads},
          {"quads_skipped", s.quads_skipped},
          {"max_depth_ratio", s.max_depth_ratio}};
}

nlohmann::json to_json(const BackgroundVerifyResult& r) {
  nlohmann::json j;
  j["mesh"] = to_json(r.mesh);
  j["options"] = {{"tmin_m", r.options.tmin}, {"pixel_tolerance", r.options.pixel_tolerance}};
  j["rays"] = r.rays;
  j["outcomes"] = {{"hit", r.hit}, {"left_view", r.left_view}, {"behind", r.behind}};
  j["tilted"] = r.tilted;
  j["hit"] = {{"agree", r.hit_agree},
              {"far", r.hit_far},
              {"kernel_hit_embree_miss", r.kernel_hit_embree_miss},
              {"agreement", r.agreement},
              {"metres", stats_json(r.hit_metres, "m, |kernel point - Embree point|")},
              {"pixels", stats_json(r.hit_pixels, "px, kernel pixel to Embree point's pixel")}};
  j["left_view"] = {{"embree_miss", r.left_view_embree_miss},
                    {"embree_hit", r.left_view_embree_hit}};
  j["behind"] = {{"embree_miss", r.behind_embree_miss},
                 {"embree_hit", r.behind_embree_hit},
                 {"metres", stats_json(r.behind_metres, "m, |kernel point - Embree point|")},
                 {"pixels",
                  stats_json(r.behind_pixels, "px, kernel pixel to Embree point's pixel")}};
  j["unanswered"] = r.unanswered;
  j["by_kind"] = nlohmann::json::object();
  for (const auto& [name, c] : r.by_kind)
    j["by_kind"][name] = {{"rays", c.rays},
                          {"hit", c.hit},
                          {"left_view", c.left_view},
                          {"behind", c.behind},
                          {"hit_agree", c.hit_agree}};
  j["examples"] = nlohmann::json::array();
  for (const auto& ex : r.examples) {
    nlohmann::json e = {{"index", ex.index},
                        {"class", ex.cls},
                        {"kind", mpbr::to_string(ex.kernel.kind)},
                        {"outcome", outcome_name(ex.kernel.outcome)},
                        {"org", vec_json(ex.kernel.org)},
                        {"dir", vec_json(ex.kernel.dir)}};
    if (ex.kernel.outcome != Outcome::LeftView) {
      e["kernel"] = {{"point", vec_json(ex.kernel.point)}, {"pixel", {ex.kernel.px, ex.kernel.py}}};
    } else {
      e["kernel"] = nullptr;
    }
    if (ex.embree) {
      e["embree"] = {{"point", vec_json(*ex.embree)},
                     {"pixel", {ex.embree_pixel.x, ex.embree_pixel.y}}};
      if (ex.kernel.outcome != Outcome::LeftView) {
        e["pixel_distance"] = ex.pixel_distance;
        e["metres"] = ex.metres;
      }
    } else {
      e["embree"] = nullptr;
    }
    j["examples"].push_back(std::move(e));
  }
  return j;
}

}  // namespace rtlm::golden
