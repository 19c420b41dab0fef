#include "verification/golden/mpbr_embree.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/common.hpp>
#include <glm/geometric.hpp>

namespace rtlm::golden {

namespace {

bool finite3(glm::dvec3 v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

double seg_dist(glm::dvec3 p, glm::dvec3 a, glm::dvec3 b) {
  const glm::dvec3 ab = b - a;
  const double l2 = glm::dot(ab, ab);
  const double s = l2 > 0 ? std::clamp(glm::dot(p - a, ab) / l2, 0.0, 1.0) : 0.0;
  return glm::length(p - (a + s * ab));
}

struct Near {
  double vertex, edge;
};

Near near_features(const EmbreeTriangles& m, std::uint32_t prim, glm::dvec3 p) {
  const auto& t = m.triangles()[prim];
  const glm::dvec3 a(m.positions()[t[0]]), b(m.positions()[t[1]]), c(m.positions()[t[2]]);
  Near n;
  n.vertex = std::min({glm::length(p - a), glm::length(p - b), glm::length(p - c)});
  n.edge = std::min({seg_dist(p, a, b), seg_dist(p, b, c), seg_dist(p, c, a)});
  return n;
}

double abs_cos(const EmbreeTriangles& m, std::uint32_t prim, glm::dvec3 dir) {
  const auto& t = m.triangles()[prim];
  const glm::dvec3 a(m.positions()[t[0]]), b(m.positions()[t[1]]), c(m.positions()[t[2]]);
  const glm::dvec3 n = glm::cross(b - a, c - a);
  const double ln = glm::length(n), ld = glm::length(dir);
  if (ln == 0 || ld == 0) return 0.0;  // degenerate: seen edge-on from everywhere
  return std::fabs(glm::dot(n, dir)) / (ln * ld);
}

nlohmann::json kernel_json(const mpbr::RayRecord& k) {
  if (!k.hit) return nullptr;
  return {{"t", k.t}, {"prim", k.prim}};
}

nlohmann::json embree_json(const std::optional<EmbreeTriangles::Hit>& e) {
  if (!e) return nullptr;
  return {{"t", e->t}, {"prim", e->prim}, {"uv", {e->u, e->v}}};
}

}  // namespace

EmbreeTriangles::EmbreeTriangles(const EmbreeDevice& dev, std::span<const glm::vec3> positions,
                                 std::span<const std::array<std::uint32_t, 3>> triangles)
    : pos_(positions.begin(), positions.end()), tri_(triangles.begin(), triangles.end()) {
  if (tri_.empty()) throw std::invalid_argument("EmbreeTriangles: the mesh has no triangles");
  glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    if (!finite3(glm::dvec3(pos_[i])))
      throw std::invalid_argument(fmt::format("EmbreeTriangles: position {} is not finite", i));
  }
  for (std::size_t i = 0; i < tri_.size(); ++i)
    for (std::uint32_t v : tri_[i]) {
      if (v >= pos_.size())
        throw std::invalid_argument(fmt::format(
            "EmbreeTriangles: triangle {} uses vertex {}, the mesh has {} positions", i, v,
            pos_.size()));
      lo = glm::min(lo, glm::dvec3(pos_[v]));
      hi = glm::max(hi, glm::dvec3(pos_[v]));
    }
  diag_ = glm::length(hi - lo);

  RTCGeometry geom = rtcNewGeometry(dev.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
  dev.check("rtcNewGeometry(TRIANGLE)");
  auto* vtx = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), pos_.size()));
  dev.check("rtcSetNewGeometryBuffer(VERTEX)");
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    vtx[3 * i] = pos_[i].x;
    vtx[3 * i + 1] = pos_[i].y;
    vtx[3 * i + 2] = pos_[i].z;
  }
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), tri_.size()));
  dev.check("rtcSetNewGeometryBuffer(INDEX)");
  for (std::size_t i = 0; i < tri_.size(); ++i)
    for (std::size_t k = 0; k < 3; ++k) idx[3 * i + k] = tri_[i][k];
  scene_ = commit_robust_scene(dev, geom);
}

EmbreeTriangles::~EmbreeTriangles() {
  if (scene_) rtcReleaseScene(scene_);
}

std::optional<EmbreeTriangles::Hit> EmbreeTriangles::intersect(glm::dvec3 org, glm::dvec3 dir,
                                                               double tmin, double tmax) const {
  const auto rh = intersect1(scene_, glm::vec3(org), glm::vec3(dir), static_cast<float>(tmin),
                            std::isinf(tmax) ? std::numeric_limits<float>::infinity()
                                             : static_cast<float>(tmax));
  if (!rh) return std::nullopt;
  return Hit{static_cast<double>(rh->ray.tfar), rh->hit.primID, rh->hit.u, rh->hit.v};
}

std::string classify_disagreement(const EmbreeTriangles& mesh, const MpbrVerifyOptions& opt,
                                  const mpbr::RayRecord& k,
                                  const std::optional<EmbreeTriangles::Hit>& e) {
  const double d = mesh.diagonal();
  auto near_end = [&](double t) {
    return t - k.tmin <= opt.near_eps * d ||
           (std::isfinite(k.tmax) && k.tmax - t <= opt.near_eps * d);
  };
  if ((k.hit && near_end(k.t)) || (e && near_end(e->t))) return "near_threshold";
  std::vector<Near> feats;
  if (k.hit) feats.push_back(near_features(mesh, k.prim, k.org + k.t * k.dir));
  if (e) feats.push_back(near_features(mesh, e->prim, k.org + e->t * k.dir));
  for (const Near& n : feats)
    if (n.vertex <= opt.vertex_eps * d) return "vertex";
  for (const Near& n : feats)
    if (n.edge <= opt.edge_eps * d) return "edge";
  if ((k.hit && abs_cos(mesh, k.prim, k.dir) < opt.grazing_cos) ||
      (e && abs_cos(mesh, e->prim, k.dir) < opt.grazing_cos))
    return "grazing";
  if (k.hit && e && std::fabs(k.t - e->t) <= opt.coincident_eps * d) return "coincident";
  return "other";
}

MpbrVerifyResult verify_rays(const EmbreeTriangles& mesh, std::span<const mpbr::RayRecord> rays,
                             const MpbrVerifyOptions& opt) {
  MpbrVerifyResult r;
  for (const auto& c : mpbr_disagreement_classes()) r.disagreements[c] = 0;
  TErrorSamples t_err(1e-300);
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const mpbr::RayRecord& k = rays[i];
    if (!finite3(k.org) || !finite3(k.dir) || (k.dir.x == 0 && k.dir.y == 0 && k.dir.z == 0))
      throw std::invalid_argument(fmt::format(
          "verify_rays: ray {} has a non-finite origin or a non-finite or zero direction (org "
          "{} {} {}, dir {} {} {})",
          i, k.org.x, k.org.y, k.org.z, k.dir.x, k.dir.y, k.dir.z));
    if (std::isnan(k.tmin) || std::isnan(k.tmax) || k.tmin > k.tmax)
      throw std::invalid_argument(
          fmt::format("verify_rays: ray {} has [tmin, tmax] = [{}, {}]", i, k.tmin, k.tmax));
    if (k.hit && (k.prim >= mesh.triangles().size() || !std::isfinite(k.t)))
      throw std::invalid_argument(fmt::format(
          "verify_rays: ray {} hits prim {} at t = {} (the mesh has {} triangles; t finite)", i,
          k.prim, k.t, mesh.triangles().size()));
    const auto e = mesh.intersect(k.org, k.dir, k.tmin, k.tmax);
    ++r.rays;
    if (k.hit) ++r.kernel_hits;
    if (e) ++r.embree_hits;
    MpbrKindAgreement& kind = r.by_kind[mpbr::to_string(k.kind)];
    ++kind.rays;
    bool agrees = false;
    if (k.any_hit) {
      // The kernel stopped at the first triangle it found: its prim and t are not the closest.
      ++r.any_hit_rays;
      agrees = k.hit == e.has_value();
      if (agrees) ++r.occlusion_agree;
    } else if (!k.hit && !e) {
      agrees = true;
      ++r.both_miss;
    } else if (k.hit && e && k.prim == e->prim) {
      agrees = true;
      ++r.same_triangle;
      t_err.add(k.t, e->t);
    }
    if (agrees) {
      ++r.agree;
      ++kind.agree;
      continue;
    }
    const std::string cls = classify_disagreement(mesh, opt, k, e);
    ++r.disagreements[cls];
    if (static_cast<int>(r.examples.size()) < opt.max_examples)
      r.examples.push_back({i, cls, k, e});
  }
  r.agreement = r.rays ? static_cast<double>(r.agree) / static_cast<double>(r.rays) : 1.0;
  for (auto& [name, kind] : r.by_kind)
    kind.agreement = static_cast<double>(kind.agree) / static_cast<double>(kind.rays);
  r.t_error = t_err.stats();
  return r;
}

nlohmann::json to_json(const MpbrVerifyResult& r) {
  nlohmann::json j;
  j["rays"] = r.rays;
  j["agree"] = r.agree;
  j["agreement"] = r.agreement;
  j["both_miss"] = r.both_miss;
  j["same_triangle"] = r.same_triangle;
  j["any_hit_rays"] = r.any_hit_rays;
  j["occlusion_agree"] = r.occlusion_agree;
  j["kernel_hits"] = r.kernel_hits;
  j["embree_hits"] = r.embree_hits;
  j["disagreements"] = nlohmann::json::object();
  for (const auto& [k, v] : r.disagreements) j["disagreements"][k] = v;
  j["by_kind"] = nlohmann::json::object();
  for (const auto& [k, v] : r.by_kind)
    j["by_kind"][k] = {{"rays", v.rays}, {"agree", v.agree}, {"agreement", v.agreement}};
  j["t_error"] = t_error_json(r.t_error,
                              "world units; rel = |t_kernel - t_embree| / t_embree; nearest-rank "
                              "percentiles; Embree's t is single precision");
  j["examples"] = nlohmann::json::array();
  for (const auto& ex : r.examples)
    j["examples"].push_back({{"index", ex.index},
                             {"class", ex.cls},
                             {"kind", mpbr::to_string(ex.kernel.kind)},
                             {"any_hit", ex.kernel.any_hit},
                             {"org", {ex.kernel.org.x, ex.kernel.org.y, ex.kernel.org.z}},
                             {"dir", {ex.kernel.dir.x, ex.kernel.dir.y, ex.kernel.dir.z}},
                             {"tmin", ex.kernel.tmin},
                             {"tmax", std::isinf(ex.kernel.tmax) ? nlohmann::json("inf")
                                                                 : nlohmann::json(ex.kernel.tmax)},
                             {"kernel", kernel_json(ex.kernel)},
                             {"embree", embree_json(ex.embree)}});
  return j;
}

}  // namespace rtlm::golden
