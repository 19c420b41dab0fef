#include "verification/golden/tre_verify.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/geometric.hpp>

namespace rtlm::golden {

namespace {

bool cells_touch(int ax, int ay, int bx, int by) {
  return std::abs(ax - bx) <= 1 && std::abs(ay - by) <= 1;
}

bool valid_cell(const EmbreeHeightfield& hf, int cx, int cy, int tri) {
  return cx >= 0 && cy >= 0 && cx < hf.info().width - 1 && cy < hf.info().height - 1 &&
         (tri == 0 || tri == 1);
}

struct Sample {
  glm::vec3 org, dir;
};

std::string classify(const EmbreeHeightfield& hf, const VerifyOptions& opt,
                     const tre::SampleRecord& k, const Sample& s,
                     const std::optional<EmbreeHeightfield::Hit>& e, float limit) {
  const bool kh = k.tri >= 0;
  const float near_lim = std::isfinite(limit) ? limit * (1.0f - opt.limit_eps)
                                              : std::numeric_limits<float>::infinity();
  const glm::vec3 down{0.0f, 0.0f, opt.silhouette_eps};
  const auto grazing = [&](glm::vec3 n) { return std::fabs(glm::dot(n, s.dir)) < opt.grazing_cos; };
  const bool kcell = kh && valid_cell(hf, k.cell_x, k.cell_y, k.tri);

  if (kh && e) {
    if (cells_touch(k.cell_x, k.cell_y, e->cell_x, e->cell_y) &&
        std::fabs(k.t - e->t) <= opt.neighbour_eps)
      return "neighbour_cell";
    if (k.t >= near_lim || e->t >= near_lim) return "near_limit";
    if (k.t < e->t) {
      // The kernel stopped first: did Embree's ray just clear a ridge there?
      const auto lo = hf.intersect(s.org - down, s.dir, limit);
      if (lo && cells_touch(lo->cell_x, lo->cell_y, k.cell_x, k.cell_y)) return "silhouette";
    } else {
      // Embree stopped first: did the kernel's ray just clear the ridge Embree caught?
      const auto hi = hf.intersect(s.org + down, s.dir, limit);
      if (!hi || cells_touch(hi->cell_x, hi->cell_y, k.cell_x, k.cell_y)) return "silhouette";
    }
    if (grazing(e->normal) || (kcell && grazing(hf.triangle_normal(k.cell_x, k.cell_y, k.tri))))
      return "grazing";
    return k.t > e->t ? "overshoot" : "phantom";
  }
  if (kh) {  // Embree misses
    if (k.t >= near_lim) return "near_limit";
    const auto lo = hf.intersect(s.org - down, s.dir, limit);
    if (lo && cells_touch(lo->cell_x, lo->cell_y, k.cell_x, k.cell_y)) return "silhouette";
    if (kcell && grazing(hf.triangle_normal(k.cell_x, k.cell_y, k.tri))) return "grazing";
    return "phantom";
  }
  // The kernel misses, Embree hits.
  if (e->t >= near_lim) return "near_limit";
  const auto hi = hf.intersect(s.org + down, s.dir, limit);
  if (!hi) return "silhouette";
  if (grazing(e->normal)) return "grazing";
  return "overshoot";
}

nlohmann::json hit_json(const tre::SampleRecord& k) {
  if (k.tri < 0) return nullptr;
  return {{"t", k.t}, {"cell", {k.cell_x, k.cell_y}}, {"tri", k.tri}};
}

nlohmann::json hit_json(const std::optional<EmbreeHeightfield::Hit>& e) {
  if (!e) return nullptr;
  return {{"t", e->t},
          {"cell", {e->cell_x, e->cell_y}},
          {"tri", e->tri},
          {"uv", {e->u, e->v}},
          {"normal", {e->normal.x, e->normal.y, e->normal.z}}};
}

}  // namespace

VerifyResult verify_samples(const EmbreeHeightfield& hf, std::span<const tre::SampleRecord> samples,
                            const VerifyOptions& opt) {
  VerifyResult r;
  for (const auto& c : disagreement_classes()) r.disagreements[c] = 0;
  TErrorSamples t_err(1e-9);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const tre::SampleRecord& k = samples[i];
    const Sample s{{k.org[0], k.org[1], k.org[2]}, {k.dir[0], k.dir[1], k.dir[2]}};
    const bool finite = std::isfinite(s.org.x) && std::isfinite(s.org.y) &&
                        std::isfinite(s.org.z) && std::isfinite(s.dir.x) &&
                        std::isfinite(s.dir.y) && std::isfinite(s.dir.z);
    if (!finite || std::fabs(glm::length(s.dir) - 1.0f) > 1e-3f)
      throw std::invalid_argument(fmt::format(
          "verify_samples: sample {} has a non-finite ray or a direction that is not unit length "
          "(org {} {} {}, dir {} {} {})",
          i, k.org[0], k.org[1], k.org[2], k.dir[0], k.dir[1], k.dir[2]));
    if (std::isnan(k.t) || k.t < 0.0f || (k.tri >= 0 && !std::isfinite(k.t)) || k.tri > 1 ||
        k.tri < -1)
      throw std::invalid_argument(
          fmt::format("verify_samples: sample {} has t = {} and tri = {} (t >= 0, finite for a "
                      "hit; tri -1, 0 or 1)",
                      i, k.t, static_cast<int>(k.tri)));
    const float limit = k.tri < 0 ? k.t : opt.march_limit;
    const auto e = hf.intersect(s.org, s.dir, limit);
    ++r.rays;
    const bool kh = k.tri >= 0;
    if (!kh && !e) {
      ++r.agree;
      ++r.both_miss;
      continue;
    }
    if (kh && e && k.cell_x == e->cell_x && k.cell_y == e->cell_y) {
      ++r.agree;
      ++r.both_hit;
      if (k.tri == e->tri) ++r.tri_agree;
      t_err.add(k.t, e->t);
      continue;
    }
    const std::string cls = classify(hf, opt, k, s, e, limit);
    ++r.disagreements[cls];
    if (static_cast<int>(r.examples.size()) < opt.max_examples)
      r.examples.push_back({i, cls, k, e, limit});
  }
  r.agreement = r.rays ? static_cast<double>(r.agree) / static_cast<double>(r.rays) : 1.0;
  r.t_error = t_err.stats();
  return r;
}

nlohmann::json to_json(const VerifyResult& r) {
  nlohmann::json j;
  j["rays"] = r.rays;
  j["agree"] = r.agree;
  j["agreement"] = r.agreement;
  j["both_miss"] = r.both_miss;
  j["both_hit_same_cell"] = r.both_hit;
  j["same_triangle"] = r.tri_agree;
  j["disagreements"] = nlohmann::json::object();
  for (const auto& [k, v] : r.disagreements) j["disagreements"][k] = v;
  j["t_error"] = t_error_json(
      r.t_error, "map units; rel = |t_kernel - t_embree| / t_embree; nearest-rank percentiles");
  j["examples"] = nlohmann::json::array();
  for (const auto& ex : r.examples) {
    j["examples"].push_back({{"index", ex.index},
                             {"class", ex.cls},
                             {"org", {ex.kernel.org[0], ex.kernel.org[1], ex.kernel.org[2]}},
                             {"dir", {ex.kernel.dir[0], ex.kernel.dir[1], ex.kernel.dir[2]}},
                             {"limit", ex.limit},
                             {"kernel", hit_json(ex.kernel)},
                             {"embree", hit_json(ex.embree)}});
  }
  return j;
}

}  // namespace rtlm::golden
