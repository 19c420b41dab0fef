#include "firmware/mpbr/bbox_partition.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/common.hpp>

#include "tlm/interrupt.hpp"

namespace rtlm::mpbr {

namespace {

using Tri = std::array<std::uint32_t, 3>;

// Closed-interval overlap of the interiors, where a zero-length interval counts as solid (a
// flat mesh's boxes are flat along one axis).
bool overlap1(double a0, double a1, double b0, double b1) {
  if (a0 < b1 && b0 < a1) return true;
  return (a0 == a1 || b0 == b1) && a0 <= b1 && b0 <= a1;
}

bool overlaps(const Aabb& a, const Aabb& b) {
  for (int k = 0; k < 3; ++k)
    if (!overlap1(a.lo[k], a.hi[k], b.lo[k], b.hi[k])) return false;
  return true;
}

// Half the surface area; the ratio of two of these is the chance that a random ray hitting the
// outer box also hits the inner one (and stays meaningful for flat boxes).
double half_area(const Aabb& b) {
  const glm::dvec3 e = b.hi - b.lo;
  return e.x * e.y + e.y * e.z + e.z * e.x;
}

class Builder {
 public:
  Builder(std::span<const glm::vec3> pos, std::span<const Tri> tris, const PartitionParams& p,
          std::size_t cap, Partition& out)
      : pos_(pos), tris_(tris), p_(p), cap_(cap), out_(out) {
    centroid_.resize(tris.size());
    for (std::size_t i = 0; i < tris.size(); ++i) {
      const Tri& t = tris[i];
      // Three times the centroid: only the order matters.
      centroid_[i] = glm::dvec3(pos[t[0]]) + glm::dvec3(pos[t[1]]) + glm::dvec3(pos[t[2]]);
      box_.push_back(tri_box(static_cast<std::uint32_t>(i)));
    }
    while ((1 << levels_) < p.fanout) ++levels_;
  }

  // Builds node `id` over tri_order[b, e) with `depth_left` layers below it.
  void build(std::int32_t id, std::size_t b, std::size_t e, int depth_left) {
    out_.nodes[static_cast<std::size_t>(id)].box = bounds(b, e);
    const std::size_t n = e - b;
    const std::size_t m = (n + cap_ - 1) / cap_;  // leaves needed
    if (m <= 1) {
      if (n > cap_)
        throw std::logic_error("partition: a leaf holds more triangles than a segment takes");
      make_leaf(id, b, e);
      return;
    }
    if (depth_left == 0) throw std::logic_error("partition: out of layers");
    std::size_t limit = 1;  // leaves a child subtree may hold
    for (int i = 1; i < depth_left; ++i) limit *= static_cast<std::size_t>(p_.fanout);
    std::vector<Group> groups;
    bisect(b, e, m, limit, levels_, groups);
    const int layer = out_.nodes[static_cast<std::size_t>(id)].layer + 1;
    for (const Group& g : groups) {
      const auto child = static_cast<std::int32_t>(out_.nodes.size());
      BboxNode c;
      c.layer = layer;
      c.parent = id;
      out_.nodes.push_back(std::move(c));
      out_.nodes[static_cast<std::size_t>(id)].children.push_back(child);
      build(child, g.b, g.e, depth_left - 1);
    }
    add_candidates(id);
  }

 private:
  struct Group {
    std::size_t b, e;
  };

  Aabb bounds(std::size_t b, std::size_t e) const {
    Aabb box{glm::dvec3(INFINITY), glm::dvec3(-INFINITY)};
    for (std::size_t i = b; i < e; ++i)
      for (std::uint32_t v : tris_[out_.tri_order[i]]) {
        box.lo = glm::min(box.lo, glm::dvec3(pos_[v]));
        box.hi = glm::max(box.hi, glm::dvec3(pos_[v]));
      }
    return box;
  }

  // Bisection into groups of at most `limit` leaves, `levels` bisections deep at most (so at
  // most 2^levels = fanout groups). The cut is a position in centroid order along an axis that
  // leaves each half within reach (ceil(n_half / cap) <= limit 2^(levels-1) leaves), chosen by a
  // surface-area heuristic counted in segments, SA(left) ceil(n_l / cap) + SA(right)
  // ceil(n_r / cap): a ray that enters a box pays for the segments under it. Ties go to the
  // lower axis, then the earlier cut.
  void bisect(std::size_t b, std::size_t e, std::size_t m, std::size_t limit, int levels,
              std::vector<Group>& out) {
    // Nodes are built depth first, so b only grows: b / n is the share of the mesh done.
    tlm::checkpoint("partitioning the mesh",
                    static_cast<double>(b) / static_cast<double>(out_.tri_order.size()));
    if (m <= limit) {
      out.push_back({b, e});
      return;
    }
    if (levels <= 0) throw std::logic_error("partition: bisection out of levels");
    const std::size_t n = e - b;
    const std::size_t half = (limit << (levels - 1)) * cap_;  // triangles a half may take
    const std::size_t c_lo = n > half ? n - half : 1, c_hi = std::min(n - 1, half);
    if (c_lo > c_hi) throw std::logic_error("partition: no cut within reach");
    const auto first = out_.tri_order.begin() + static_cast<std::ptrdiff_t>(b);
    const auto last = out_.tri_order.begin() + static_cast<std::ptrdiff_t>(e);
    auto by_axis = [&](int axis) {
      return [this, axis](std::uint32_t x, std::uint32_t y) {
        const double cx = centroid_[x][axis], cy = centroid_[y][axis];
        return cx < cy || (cx == cy && x < y);
      };
    };
    auto segs = [&](std::size_t k) { return static_cast<double>((k + cap_ - 1) / cap_); };
    int best_axis = 0;
    std::size_t best_cut = 0;
    double best_cost = INFINITY;
    std::vector<std::uint32_t> order(first, last), best_order;
    std::vector<Aabb> suffix(n + 1);
    // Sorted as (centroid, id) pairs: the same order as by_axis, without chasing centroid_.
    std::vector<std::pair<double, std::uint32_t>> keyed(n);
    for (int axis = 0; axis < 3; ++axis) {
      for (std::size_t i = 0; i < n; ++i) keyed[i] = {centroid_[order[i]][axis], order[i]};
      std::sort(keyed.begin(), keyed.end());
      for (std::size_t i = 0; i < n; ++i) order[i] = keyed[i].second;
      bool improved = false;
      suffix[n] = Aabb{glm::dvec3(INFINITY), glm::dvec3(-INFINITY)};
      for (std::size_t i = n; i-- > 0;) suffix[i] = merge(suffix[i + 1], box_[order[i]]);
      Aabb prefix{glm::dvec3(INFINITY), glm::dvec3(-INFINITY)};
      for (std::size_t i = 0; i < c_lo; ++i) prefix = merge(prefix, box_[order[i]]);
      for (std::size_t cut = c_lo; cut <= c_hi; ++cut) {
        const double cost = half_area(prefix) * segs(cut) + half_area(suffix[cut]) * segs(n - cut);
        if (cost < best_cost) {
          best_cost = cost;
          best_cut = cut;
          best_axis = axis;
          improved = true;
        }
        prefix = merge(prefix, box_[order[cut]]);
      }
      if (improved) best_order = order;
    }
    if (best_order.empty()) std::sort(first, last, by_axis(best_axis));  // no finite cost
    else std::copy(best_order.begin(), best_order.end(), first);
    const std::size_t mid = b + best_cut;
    bisect(b, mid, (best_cut + cap_ - 1) / cap_, limit, levels - 1, out);
    bisect(mid, e, (n - best_cut + cap_ - 1) / cap_, limit, levels - 1, out);
  }

  static Aabb merge(const Aabb& a, const Aabb& b) {
    return {glm::min(a.lo, b.lo), glm::max(a.hi, b.hi)};
  }

  void make_leaf(std::int32_t id, std::size_t b, std::size_t e) {
    Segment s;
    s.leaf = id;
    s.first = static_cast<std::uint32_t>(b);
    s.count = static_cast<std::uint32_t>(e - b);
    for (std::int32_t n = id; n >= 0; n = out_.nodes[static_cast<std::size_t>(n)].parent)
      s.chain.push_back(n);
    std::reverse(s.chain.begin(), s.chain.end());
    s.bytes = p_.reserved_bytes + static_cast<std::int64_t>(s.chain.size()) * p_.bbox_bytes +
              static_cast<std::int64_t>(s.count) * p_.triangle_bytes;
    out_.nodes[static_cast<std::size_t>(id)].segment =
        static_cast<std::int32_t>(out_.segments.size());
    out_.segments.push_back(std::move(s));
  }

  // EBBOX candidates of parent `id`: for each child box and each of its six faces, the slab
  // from that face out to the parent's face, cut back at every other child box it would enter
  // (so no triangle of the parent enters it), largest first. Whether the rest of the object
  // stays out too is checked by certify() once the tree is complete.
  void add_candidates(std::int32_t id) {
    const Aabb parent = out_.nodes[static_cast<std::size_t>(id)].box;
    const std::vector<std::int32_t> kids = out_.nodes[static_cast<std::size_t>(id)].children;
    const double parent_area = half_area(parent);
    struct Cand {
      Aabb box;
      double area;
      std::size_t order;
    };
    std::vector<Cand> cands;
    for (std::int32_t c : kids) {
      const Aabb cb = out_.nodes[static_cast<std::size_t>(c)].box;
      for (int axis = 0; axis < 3; ++axis) {
        for (int side = 0; side < 2; ++side) {
          Aabb e = cb;
          if (side == 0) {
            e.lo[axis] = parent.lo[axis];
            e.hi[axis] = cb.lo[axis];
          } else {
            e.lo[axis] = cb.hi[axis];
            e.hi[axis] = parent.hi[axis];
          }
          bool changed = true;
          while (changed && e.lo[axis] < e.hi[axis]) {
            changed = false;
            for (std::int32_t d : kids) {
              if (d == c) continue;
              const Aabb& db = out_.nodes[static_cast<std::size_t>(d)].box;
              if (!overlaps(e, db)) continue;
              const glm::dvec3 before_lo = e.lo, before_hi = e.hi;
              if (side == 0)
                e.lo[axis] = std::max(e.lo[axis], db.hi[axis]);
              else
                e.hi[axis] = std::min(e.hi[axis], db.lo[axis]);
              // A flat box on the slab's face overlaps it without being cut away: give up.
              if (e.lo == before_lo && e.hi == before_hi) e.hi[axis] = e.lo[axis];
              changed = true;
              if (!(e.lo[axis] < e.hi[axis])) break;
            }
          }
          if (!(e.lo[axis] < e.hi[axis])) continue;
          const double a = half_area(e);
          if (parent_area > 0 && a >= p_.ebbox_min_area_fraction * parent_area)
            cands.push_back({e, a, cands.size()});
        }
      }
    }
    std::sort(cands.begin(), cands.end(), [](const Cand& x, const Cand& y) {
      return x.area > y.area || (x.area == y.area && x.order < y.order);
    });
    auto& list = candidates_[id];
    for (const Cand& k : cands) {
      const bool dup = std::any_of(list.begin(), list.end(), [&](const Aabb& x) {
        return x.lo == k.box.lo && x.hi == k.box.hi;
      });
      if (!dup) list.push_back(k.box);
    }
  }

 public:
  // Keeps, per parent, the first max_ebbox_per_node candidates that no triangle of the whole
  // object enters (sibling subtrees' boxes overlap, so a parent's empty space need not be the
  // object's), and appends them as EBBOX nodes.
  void certify() {
    for (auto& [id, list] : candidates_) {
      std::vector<Aabb> kept;
      for (const Aabb& e : list) {
        if (static_cast<int>(kept.size()) >= p_.max_ebbox_per_node) break;
        if (!entered(0, e)) kept.push_back(e);
      }
      const int layer = out_.nodes[static_cast<std::size_t>(id)].layer + 1;
      for (const Aabb& b : kept) {
        BboxNode n;
        n.kind = BoxKind::Empty;
        n.layer = layer;
        n.parent = id;
        n.box = b;
        const auto eid = static_cast<std::int32_t>(out_.nodes.size());
        out_.nodes.push_back(std::move(n));
        out_.nodes[static_cast<std::size_t>(id)].empties.push_back(eid);
      }
    }
  }

 private:
  // Does a triangle under TBBOX `node` enter the interior of `e` (by its bounding box)?
  bool entered(std::int32_t node, const Aabb& e) const {
    const BboxNode& n = out_.nodes[static_cast<std::size_t>(node)];
    if (!touches(n.box, e)) return false;
    if (n.leaf()) {
      const Segment& s = out_.segments[static_cast<std::size_t>(n.segment)];
      for (std::uint32_t i = s.first; i < s.first + s.count; ++i)
        if (enters(box_[out_.tri_order[i]], e)) return true;
      return false;
    }
    for (std::int32_t c : n.children)
      if (entered(c, e)) return true;
    return false;
  }

  Aabb tri_box(std::uint32_t t) const {
    Aabb b{glm::dvec3(pos_[tris_[t][0]]), glm::dvec3(pos_[tris_[t][0]])};
    for (std::uint32_t v : tris_[t]) {
      b.lo = glm::min(b.lo, glm::dvec3(pos_[v]));
      b.hi = glm::max(b.hi, glm::dvec3(pos_[v]));
    }
    return b;
  }

  // Closed boxes intersect (touching counts).
  static bool touches(const Aabb& a, const Aabb& b) {
    for (int k = 0; k < 3; ++k)
      if (a.hi[k] < b.lo[k] || b.hi[k] < a.lo[k]) return false;
    return true;
  }
  // Box t enters e's interior: overlap of open intervals, closed where either is flat.
  static bool enters(const Aabb& t, const Aabb& e) {
    for (int k = 0; k < 3; ++k) {
      const bool flat = e.lo[k] == e.hi[k] || t.lo[k] == t.hi[k];
      const bool apart = flat ? (t.hi[k] < e.lo[k] || t.lo[k] > e.hi[k])
                              : (t.hi[k] <= e.lo[k] || t.lo[k] >= e.hi[k]);
      if (apart) return false;
    }
    return true;
  }

  std::map<std::int32_t, std::vector<Aabb>> candidates_;
  std::span<const glm::vec3> pos_;
  std::span<const Tri> tris_;
  const PartitionParams& p_;
  std::size_t cap_;
  Partition& out_;
  std::vector<glm::dvec3> centroid_;
  std::vector<Aabb> box_;  // per triangle
  int levels_ = 0;         // log2(fanout)
};

void check_params(const PartitionParams& p) {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("partition_mesh: " + what);
  };
  if (p.objmem_bytes <= 0) bad(fmt::format("objmem_bytes = {} must be positive", p.objmem_bytes));
  if (p.triangle_bytes <= 0 || p.bbox_bytes <= 0 || p.reserved_bytes < 0)
    bad(fmt::format("record sizes triangle {} / bbox {} must be positive, reserved {} >= 0",
                    p.triangle_bytes, p.bbox_bytes, p.reserved_bytes));
  if (p.fanout < 2 || p.fanout > 64 || (p.fanout & (p.fanout - 1)) != 0)
    bad(fmt::format("fanout = {} must be a power of two in [2, 64]", p.fanout));
  if (!(p.ebbox_min_area_fraction >= 0.0 && p.ebbox_min_area_fraction <= 1.0))
    bad(fmt::format("ebbox_min_area_fraction = {} must be in [0, 1]", p.ebbox_min_area_fraction));
  if (p.max_ebbox_per_node < 0)
    bad(fmt::format("max_ebbox_per_node = {} must be >= 0", p.max_ebbox_per_node));
  if (p.leaf_triangles < 0) bad(fmt::format("leaf_triangles = {} must be >= 0 (0: optimised)", p.leaf_triangles));
  if (!(p.max_bbox_overhead > 0) || !std::isfinite(p.max_bbox_overhead))
    bad(fmt::format("max_bbox_overhead = {} must be > 0", p.max_bbox_overhead));
  if (!(p.bbie_cycles >= 0 && p.tie_cycles >= 0 && p.load_cycles_per_byte >= 0) ||
      !std::isfinite(p.bbie_cycles + p.tie_cycles + p.load_cycles_per_byte))
    bad("the optimiser's cycle weights must be finite and >= 0");
}

// The surface-area estimate of a ray's intersection cost (PartitionStats::expected_cycles).
double expected_cycles(const Partition& part, const PartitionParams& p) {
  const double root = half_area(part.nodes[0].box);
  double e = p.bbie_cycles;  // the root's test
  for (const BboxNode& n : part.nodes) {
    if (n.kind != BoxKind::Target) continue;
    const double pr = root > 0 ? half_area(n.box) / root : 1.0;
    if (n.leaf()) {
      const Segment& s = part.segments[static_cast<std::size_t>(n.segment)];
      e += pr * (static_cast<double>(s.count) * p.tie_cycles +
                 static_cast<double>(s.bytes) * p.load_cycles_per_byte);
    } else {
      e += pr * static_cast<double>(n.children.size() + n.empties.size()) * p.bbie_cycles;
    }
  }
  return e;
}

}  // namespace

const char* to_string(BoxKind k) {
  return k == BoxKind::Target ? "TBBOX" : "EBBOX";
}

PartitionParams PartitionParams::from_objmem(const ObjMemParams& o, int materials) {
  if (materials < 0)
    throw std::invalid_argument(fmt::format("PartitionParams: materials = {} < 0", materials));
  PartitionParams p;
  p.objmem_bytes = o.bytes;
  p.triangle_bytes = o.triangle_bytes();
  p.bbox_bytes = o.bbox_bytes();
  p.reserved_bytes = materials * o.material_bytes();
  return p;
}

namespace {

// The partition with leaves of at most `limit` triangles (0: the OBJMEM's capacity).
Partition build_partition(std::span<const glm::vec3> positions,
                          std::span<const std::array<std::uint32_t, 3>> triangles,
                          const PartitionParams& p, std::size_t limit);

}  // namespace

Partition partition_mesh(std::span<const glm::vec3> positions,
                         std::span<const std::array<std::uint32_t, 3>> triangles,
                         const PartitionParams& p) {
  check_params(p);
  if (triangles.empty()) throw std::invalid_argument("partition_mesh: the mesh has no triangles");
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (!std::isfinite(positions[i].x) || !std::isfinite(positions[i].y) ||
        !std::isfinite(positions[i].z))
      throw std::invalid_argument(fmt::format("partition_mesh: position {} is not finite", i));
  for (std::size_t i = 0; i < triangles.size(); ++i)
    for (std::uint32_t v : triangles[i])
      if (v >= positions.size())
        throw std::invalid_argument(
            fmt::format("partition_mesh: triangle {} uses vertex {}, the mesh has {} positions", i,
                        v, positions.size()));
  if (p.leaf_triangles > 0) return build_partition(positions, triangles, p, static_cast<std::size_t>(p.leaf_triangles));
  // The optimiser: leaf sizes from the capacity down by a quarter each step (smaller leaves
  // cost more BBOX records, so the overhead only grows), while within the overhead bound.
  Partition best = build_partition(positions, triangles, p, 0);
  std::vector<PartitionStats::Candidate> tried{
      {best.stats.leaf_triangles, best.stats.expected_cycles, best.stats.bbox_overhead}};
  for (std::size_t t = best.stats.leaf_triangles * 3 / 4; t >= 1; t = t * 3 / 4) {
    Partition c = build_partition(positions, triangles, p, t);
    tried.push_back({t, c.stats.expected_cycles, c.stats.bbox_overhead});
    if (c.stats.bbox_overhead > p.max_bbox_overhead) break;
    if (c.stats.expected_cycles < best.stats.expected_cycles) best = std::move(c);
    if (t == 1) break;
  }
  best.stats.candidates = std::move(tried);
  return best;
}

namespace {

Partition build_partition(std::span<const glm::vec3> positions,
                          std::span<const std::array<std::uint32_t, 3>> triangles,
                          const PartitionParams& p, std::size_t limit) {

  // Layers: a leaf at layer L-1 carries a chain of L BBOXes, which leaves room for `cap`
  // triangles; L grows until fanout^(L-1) leaves of `cap` hold the mesh.
  const std::size_t n = triangles.size();
  int layers = 1;
  std::size_t cap = 0;
  for (;;) {
    const std::int64_t room = p.objmem_bytes - p.reserved_bytes - layers * p.bbox_bytes;
    if (room < p.triangle_bytes)
      throw std::invalid_argument(fmt::format(
          "partition_mesh: an OBJMEM of {} bytes cannot hold one {}-byte triangle beside {} "
          "bytes of materials and a chain of {} BBOXes x {} bytes ({} triangles need {} layers)",
          p.objmem_bytes, p.triangle_bytes, p.reserved_bytes, layers, p.bbox_bytes, n, layers));
    cap = static_cast<std::size_t>(room / p.triangle_bytes);
    if (limit > 0) cap = std::min(cap, limit);
    const std::size_t leaves = (n + cap - 1) / cap;
    int need = 1;
    for (std::size_t reach = 1; reach < leaves; reach *= static_cast<std::size_t>(p.fanout))
      ++need;
    if (need <= layers) break;
    layers = need;
  }

  Partition out;
  out.tri_order.resize(n);
  for (std::size_t i = 0; i < n; ++i) out.tri_order[i] = static_cast<std::uint32_t>(i);
  out.nodes.emplace_back();
  Builder builder(positions, triangles, p, cap, out);
  builder.build(0, 0, n, layers - 1);
  builder.certify();

  PartitionStats& s = out.stats;
  s.triangles = n;
  s.capacity_triangles = cap;
  s.segments = out.segments.size();
  // Layers count TBBOX layers (an EBBOX sits one layer below its parent, never below a leaf).
  for (const BboxNode& nd : out.nodes) {
    if (nd.kind == BoxKind::Target) {
      ++s.tbboxes;
      if (nd.leaf()) ++s.leaf_tbboxes;
      s.layers = std::max(s.layers, nd.layer + 1);
    } else {
      ++s.ebboxes;
    }
  }
  for (const Segment& g : out.segments) {
    s.max_segment_triangles = std::max<std::size_t>(s.max_segment_triangles, g.count);
    s.max_segment_bytes = std::max(s.max_segment_bytes, g.bytes);
    s.chain_bytes += static_cast<std::int64_t>(g.chain.size()) * p.bbox_bytes;
  }
  s.triangle_bytes = static_cast<std::int64_t>(n) * p.triangle_bytes;
  s.bbox_bytes = static_cast<std::int64_t>(s.tbboxes + s.ebboxes) * p.bbox_bytes;
  s.bbox_overhead = static_cast<double>(s.bbox_bytes) / static_cast<double>(s.triangle_bytes);
  s.load_overhead = static_cast<double>(s.chain_bytes) / static_cast<double>(s.triangle_bytes);
  s.leaf_triangles = cap;
  s.expected_cycles = expected_cycles(out, p);
  return out;
}

}  // namespace

nlohmann::json to_json(const PartitionStats& s) {
  return {{"layers", s.layers},
          {"triangles", s.triangles},
          {"segments", s.segments},
          {"tbboxes", s.tbboxes},
          {"leaf_tbboxes", s.leaf_tbboxes},
          {"ebboxes", s.ebboxes},
          {"capacity_triangles", s.capacity_triangles},
          {"max_segment_triangles", s.max_segment_triangles},
          {"max_segment_bytes", s.max_segment_bytes},
          {"triangle_bytes", s.triangle_bytes},
          {"bbox_bytes", s.bbox_bytes},
          {"bbox_overhead", s.bbox_overhead},
          {"chain_bytes", s.chain_bytes},
          {"load_overhead", s.load_overhead},
          {"leaf_triangles", s.leaf_triangles},
          {"expected_cycles_per_ray", s.expected_cycles},
          {"paper_bbox_overhead", 0.056},
          {"optimiser_candidates", [&] {
             nlohmann::json a = nlohmann::json::array();
             for (const auto& c : s.candidates)
               a.push_back({{"leaf_triangles", c.leaf_triangles}, {"expected_cycles_per_ray", c.expected_cycles},
                            {"bbox_overhead", c.bbox_overhead}});
             return a;
           }()}};
}

}  // namespace rtlm::mpbr
