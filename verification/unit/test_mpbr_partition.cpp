// Unit tests of the Mobile-PBR host-side BBOX partitioner: every triangle in exactly one leaf
// TBBOX and inside every box on its chain, every segment fits (and loads into) the OBJMEM
// model, EBBOXes hold no triangle, layers grow with the mesh, bad input is rejected, the result
// is deterministic; and the BBOX memory overhead measured on the Table II meshes
// (scenes/data/models) against the paper's 5.6 %.
#include "firmware/mpbr/bbox_partition.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <glm/common.hpp>

#include "models/mpbr/objmem.hpp"
#include "scenes/mpbr/mesh.hpp"

namespace {

using rtlm::mpbr::Aabb;
using rtlm::mpbr::BoxKind;
using rtlm::mpbr::ObjMem;
using rtlm::mpbr::ObjMemParams;
using rtlm::mpbr::Partition;
using rtlm::mpbr::PartitionParams;
using Tri = std::array<std::uint32_t, 3>;

struct Mesh {
  std::vector<glm::vec3> pos;
  std::vector<Tri> tri;
};

// A UV sphere of about `n` triangles (two per quad, poles as fans).
Mesh sphere(int rings, int segs) {
  Mesh m;
  for (int r = 0; r <= rings; ++r) {
    const double th = std::numbers::pi * r / rings;
    for (int s = 0; s < segs; ++s) {
      const double ph = 2 * std::numbers::pi * s / segs;
      m.pos.emplace_back(static_cast<float>(std::sin(th) * std::cos(ph)),
                         static_cast<float>(std::sin(th) * std::sin(ph)),
                         static_cast<float>(std::cos(th)));
    }
  }
  auto id = [&](int r, int s) { return static_cast<std::uint32_t>(r * segs + (s % segs)); };
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segs; ++s) {
      m.tri.push_back({id(r, s), id(r + 1, s), id(r + 1, s + 1)});
      m.tri.push_back({id(r, s), id(r + 1, s + 1), id(r, s + 1)});
    }
  return m;
}

// A Table II mesh through the project's OBJ loader.
Mesh read_obj(const std::filesystem::path& path) {
  rtlm::scenes::mpbr::Mesh o = rtlm::scenes::mpbr::load_obj(path);
  return {std::move(o.positions), std::move(o.triangles)};
}

bool inside(const Aabb& b, glm::dvec3 p) {
  for (int k = 0; k < 3; ++k)
    if (p[k] < b.lo[k] || p[k] > b.hi[k]) return false;
  return true;
}

// Strictly inside along every axis on which the box has extent.
bool strictly_inside(const Aabb& b, glm::dvec3 p) {
  for (int k = 0; k < 3; ++k) {
    if (b.lo[k] == b.hi[k]) {
      if (p[k] != b.lo[k]) return false;
    } else if (!(p[k] > b.lo[k] && p[k] < b.hi[k])) {
      return false;
    }
  }
  return true;
}

// A triangle's bounding box enters the box's interior (a conservative "the triangle enters").
bool tri_box_enters(const Aabb& b, const Aabb& t) {
  for (int k = 0; k < 3; ++k) {
    const bool flat = b.lo[k] == b.hi[k] || t.lo[k] == t.hi[k];
    const bool apart = flat ? (t.hi[k] < b.lo[k] || t.lo[k] > b.hi[k])
                            : (t.hi[k] <= b.lo[k] || t.lo[k] >= b.hi[k]);
    if (apart) return false;
  }
  return true;
}

// The properties every partition must have.
void check_partition(const Mesh& m, const PartitionParams& pp, const Partition& p,
                     const ObjMemParams* om) {
  const std::size_t n = m.tri.size();
  ASSERT_EQ(p.tri_order.size(), n);
  std::vector<int> seen(n, 0);
  std::size_t covered = 0;
  for (std::size_t s = 0; s < p.segments.size(); ++s) {
    const auto& g = p.segments[s];
    ASSERT_EQ(g.first, covered) << "segments must tile tri_order";
    covered += g.count;
    ASSERT_GE(g.leaf, 0);
    const auto& leaf = p.nodes[static_cast<std::size_t>(g.leaf)];
    EXPECT_TRUE(leaf.leaf());
    EXPECT_EQ(leaf.segment, static_cast<std::int32_t>(s));
    EXPECT_GT(g.count, 0u);
    EXPECT_LE(g.bytes, pp.objmem_bytes) << "segment " << s << " does not fit OBJMEM";
    EXPECT_EQ(g.bytes, pp.reserved_bytes +
                           static_cast<std::int64_t>(g.chain.size()) * pp.bbox_bytes +
                           static_cast<std::int64_t>(g.count) * pp.triangle_bytes);
    ASSERT_FALSE(g.chain.empty());
    EXPECT_EQ(g.chain.front(), 0);
    EXPECT_EQ(g.chain.back(), g.leaf);
    for (std::uint32_t i = g.first; i < g.first + g.count; ++i) {
      const std::uint32_t t = p.tri_order[i];
      ASSERT_LT(t, n);
      ++seen[t];
      for (std::int32_t c : g.chain)
        for (std::uint32_t v : m.tri[t])
          ASSERT_TRUE(inside(p.nodes[static_cast<std::size_t>(c)].box, glm::dvec3(m.pos[v])))
              << "triangle " << t << " leaves box " << c;
    }
    if (om) {
      // The segment as the OBJMEM model stores it: 1 material, the chain, the triangles.
      rtlm::mpbr::ObjectData od;
      od.materials.resize(static_cast<std::size_t>(pp.reserved_bytes / om->material_bytes()));
      const double q = std::ldexp(1.0, om->coord_bits / 2 - 8);
      auto raw = [&](double x) { return static_cast<std::int64_t>(std::llround(x * q)); };
      for (std::int32_t c : g.chain) {
        rtlm::mpbr::Bbox b;
        for (int k = 0; k < 3; ++k) {
          b.min[static_cast<std::size_t>(k)] = raw(p.nodes[static_cast<std::size_t>(c)].box.lo[k]);
          b.max[static_cast<std::size_t>(k)] = raw(p.nodes[static_cast<std::size_t>(c)].box.hi[k]);
        }
        od.bboxes.push_back(b);
      }
      for (std::uint32_t i = g.first; i < g.first + g.count; ++i) {
        rtlm::mpbr::Triangle tr;
        for (int v = 0; v < 3; ++v)
          for (int k = 0; k < 3; ++k)
            tr.v[static_cast<std::size_t>(v)][static_cast<std::size_t>(k)] =
                raw(m.pos[m.tri[p.tri_order[i]][static_cast<std::size_t>(v)]][k]);
        od.triangles.push_back(tr);
      }
      ObjMem mem(*om);
      ASSERT_NO_THROW(mem.load(od)) << "segment " << s;
      EXPECT_EQ(mem.used_bytes(), g.bytes);
    }
  }
  EXPECT_EQ(covered, n);
  for (std::size_t t = 0; t < n; ++t) ASSERT_EQ(seen[t], 1) << "triangle " << t;

  // Tree shape, EBBOX emptiness.
  std::size_t tb = 0, eb = 0, leaves = 0;
  for (std::size_t i = 0; i < p.nodes.size(); ++i) {
    const auto& nd = p.nodes[i];
    if (nd.kind == BoxKind::Target) {
      ++tb;
      if (nd.leaf()) ++leaves;
      EXPECT_LE(nd.children.size(), static_cast<std::size_t>(pp.fanout));
      EXPECT_LE(nd.empties.size(), static_cast<std::size_t>(pp.max_ebbox_per_node));
      for (std::int32_t c : nd.children) {
        EXPECT_EQ(p.nodes[static_cast<std::size_t>(c)].parent, static_cast<std::int32_t>(i));
        EXPECT_EQ(p.nodes[static_cast<std::size_t>(c)].layer, nd.layer + 1);
      }
      continue;
    }
    ++eb;
    ASSERT_GE(nd.parent, 0);
    const auto& par = p.nodes[static_cast<std::size_t>(nd.parent)];
    EXPECT_TRUE(inside(par.box, nd.box.lo) && inside(par.box, nd.box.hi));
  }
  EXPECT_EQ(tb, p.stats.tbboxes);
  EXPECT_EQ(eb, p.stats.ebboxes);
  EXPECT_EQ(leaves, p.segments.size());
  EXPECT_EQ(p.stats.segments, p.segments.size());
  if (eb) {
    for (std::size_t t = 0; t < n; ++t) {
      Aabb tbox{glm::dvec3(m.pos[m.tri[t][0]]), glm::dvec3(m.pos[m.tri[t][0]])};
      for (std::uint32_t v : m.tri[t]) {
        tbox.lo = glm::min(tbox.lo, glm::dvec3(m.pos[v]));
        tbox.hi = glm::max(tbox.hi, glm::dvec3(m.pos[v]));
      }
      const glm::dvec3 c = (glm::dvec3(m.pos[m.tri[t][0]]) + glm::dvec3(m.pos[m.tri[t][1]]) +
                            glm::dvec3(m.pos[m.tri[t][2]])) /
                           3.0;
      for (const auto& nd : p.nodes) {
        if (nd.kind != BoxKind::Empty) continue;
        ASSERT_FALSE(strictly_inside(nd.box, c)) << "triangle " << t << "'s centroid in an EBBOX";
        ASSERT_FALSE(tri_box_enters(nd.box, tbox)) << "triangle " << t << " enters an EBBOX";
      }
    }
  }
  const double ov =
      static_cast<double>(p.stats.bbox_bytes) / static_cast<double>(p.stats.triangle_bytes);
  EXPECT_DOUBLE_EQ(p.stats.bbox_overhead, ov);
  EXPECT_EQ(p.stats.bbox_bytes, static_cast<std::int64_t>(tb + eb) * pp.bbox_bytes);
}

TEST(MpbrPartition, SmallMeshIsOneLayerOneSegment) {
  const Mesh m = sphere(4, 6);  // 48 triangles: 12 + 48 + 48 x 72 = 3516 <= 4096
  PartitionParams pp = PartitionParams::from_objmem(ObjMemParams{});
  pp.leaf_triangles = 4096;  // leaves filled to the OBJMEM's capacity
  EXPECT_EQ(pp.triangle_bytes, 72);
  EXPECT_EQ(pp.bbox_bytes, 48);
  EXPECT_EQ(pp.reserved_bytes, 12);
  const Partition p = rtlm::mpbr::partition_mesh(m.pos, m.tri, pp);
  EXPECT_EQ(p.stats.layers, 1);
  EXPECT_EQ(p.stats.segments, 1u);
  EXPECT_EQ(p.stats.ebboxes, 0u);
  EXPECT_EQ(p.stats.capacity_triangles, 56u);  // (4096 - 12 - 48) / 72
  const ObjMemParams om;
  check_partition(m, pp, p, &om);
}

TEST(MpbrPartition, PropertiesAndLayersGrowWithMeshSize) {
  const ObjMemParams om;
  PartitionParams pp = PartitionParams::from_objmem(om);
  pp.leaf_triangles = 4096;  // leaves filled to the OBJMEM's capacity
  int prev_layers = 0;
  std::size_t prev_segments = 0;
  std::vector<int> layers;
  for (int res : {3, 12, 40, 120}) {
    const Mesh m = sphere(res, 2 * res);
    const Partition p = rtlm::mpbr::partition_mesh(m.pos, m.tri, pp);
    check_partition(m, pp, p, &om);
    EXPECT_GE(p.stats.layers, prev_layers);
    EXPECT_GT(p.stats.segments, prev_segments);
    // Layers are the fewest that hold the mesh: fanout^(layers-2) leaves would not.
    const double leaves = std::ceil(static_cast<double>(m.tri.size()) /
                                    static_cast<double>(p.stats.capacity_triangles));
    if (p.stats.layers > 1) {
      EXPECT_GT(leaves, std::pow(pp.fanout, p.stats.layers - 2));
    }
    prev_layers = p.stats.layers;
    prev_segments = p.stats.segments;
    layers.push_back(p.stats.layers);
    fmt::print("sphere {:6} triangles: {} layers, {} segments, {} TBBOX, {} EBBOX, "
               "overhead {:.2f} %\n",
               m.tri.size(), p.stats.layers, p.stats.segments, p.stats.tbboxes, p.stats.ebboxes,
               100 * p.stats.bbox_overhead);
  }
  EXPECT_EQ(layers.front(), 1);
  EXPECT_GE(layers.back(), 4);  // 28 800 triangles / 55 per segment = 524 leaves > 8^2
}

TEST(MpbrPartition, NarrowCoordinatesAndFanoutsStillHold) {
  const Mesh m = sphere(30, 60);
  for (int bits : {32, 48}) {
    ObjMemParams om;
    om.coord_bits = bits;
    for (int fanout : {2, 4, 16}) {
      PartitionParams pp = PartitionParams::from_objmem(om);
      pp.fanout = fanout;
      const Partition p = rtlm::mpbr::partition_mesh(m.pos, m.tri, pp);
      SCOPED_TRACE(fmt::format("{} bits, fanout {}", bits, fanout));
      check_partition(m, pp, p, &om);
    }
  }
}

TEST(MpbrPartition, EbboxesMarkEmptySpace) {
  // Two far-apart clusters: the gap between them must become EBBOX space.
  Mesh a = sphere(20, 40), b = sphere(20, 40);
  Mesh m = a;
  const auto off = static_cast<std::uint32_t>(m.pos.size());
  for (auto p : b.pos) m.pos.push_back(p + glm::vec3(10.0f, 0.0f, 0.0f));
  for (auto t : b.tri) m.tri.push_back({t[0] + off, t[1] + off, t[2] + off});
  const PartitionParams pp = PartitionParams::from_objmem(ObjMemParams{});
  const Partition p = rtlm::mpbr::partition_mesh(m.pos, m.tri, pp);
  check_partition(m, pp, p, nullptr);
  ASSERT_GT(p.stats.ebboxes, 0u);
  bool gap = false;
  for (std::int32_t e : p.nodes[0].empties) {
    const Aabb& bx = p.nodes[static_cast<std::size_t>(e)].box;
    gap |= bx.lo.x <= 1.0 + 1e-6 && bx.hi.x >= 9.0 - 1e-6;
  }
  EXPECT_TRUE(gap) << "the root has no EBBOX over the gap x in (1, 9)";
}

TEST(MpbrPartition, DeterministicAndRejectsBadInput) {
  const Mesh m = sphere(25, 50);
  const PartitionParams pp;
  const Partition a = rtlm::mpbr::partition_mesh(m.pos, m.tri, pp);
  const Partition b = rtlm::mpbr::partition_mesh(m.pos, m.tri, pp);
  EXPECT_EQ(a.tri_order, b.tri_order);
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  for (std::size_t i = 0; i < a.nodes.size(); ++i) {
    EXPECT_EQ(a.nodes[i].box.lo, b.nodes[i].box.lo);
    EXPECT_EQ(a.nodes[i].box.hi, b.nodes[i].box.hi);
  }
  EXPECT_EQ(to_json(a.stats), to_json(b.stats));

  EXPECT_THROW(rtlm::mpbr::partition_mesh(m.pos, {}, pp), std::invalid_argument);
  std::vector<Tri> bad = m.tri;
  bad[7][1] = static_cast<std::uint32_t>(m.pos.size());
  try {
    rtlm::mpbr::partition_mesh(m.pos, bad, pp);
    ADD_FAILURE() << "no error for a vertex out of range";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("triangle 7"), std::string::npos) << e.what();
  }
  std::vector<glm::vec3> nanpos = m.pos;
  nanpos[3].y = NAN;
  EXPECT_THROW(rtlm::mpbr::partition_mesh(nanpos, m.tri, pp), std::invalid_argument);
  PartitionParams tiny = pp;
  tiny.objmem_bytes = 200;  // 12 + 48 + 72 fits 1 layer; 2500 triangles need more
  EXPECT_THROW(rtlm::mpbr::partition_mesh(m.pos, m.tri, tiny), std::invalid_argument);
  PartitionParams fan = pp;
  fan.fanout = 6;
  EXPECT_THROW(rtlm::mpbr::partition_mesh(m.pos, m.tri, fan), std::invalid_argument);
}

TEST(MpbrPartition, TableIIMeshOverhead) {
  const std::filesystem::path dir =
      std::filesystem::path(RTLM_SOURCE_DIR) / "scenes" / "data" / "models";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << dir << " is absent";
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".obj") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_FALSE(files.empty());
  const ObjMemParams om;
  const PartitionParams pp = PartitionParams::from_objmem(om);
  double sum = 0, sum_load = 0;
  fmt::print("{:16} {:>7} {:>6} {:>8} {:>6} {:>6} {:>9} {:>9}\n", "mesh", "tris", "layers",
             "segments", "TBBOX", "EBBOX", "overhead", "load ovh");
  for (const auto& f : files) {
    const Mesh m = read_obj(f);
    ASSERT_FALSE(m.tri.empty()) << f;
    const Partition p = rtlm::mpbr::partition_mesh(m.pos, m.tri, pp);
    SCOPED_TRACE(f.filename().string());
    check_partition(m, pp, p, m.tri.size() < 20000 ? &om : nullptr);
    const auto& s = p.stats;
    fmt::print("{:16} {:7} {:6} {:8} {:6} {:6} {:8.2f}% {:8.2f}%\n", f.stem().string(), s.triangles,
               s.layers, s.segments, s.tbboxes, s.ebboxes, 100 * s.bbox_overhead,
               100 * s.load_overhead);
    // Sanity bounds, not the paper's number: BBOX data is a small fraction of the triangles.
    EXPECT_GT(s.bbox_overhead, 0.0);
    EXPECT_LT(s.bbox_overhead, 0.25);
    sum += s.bbox_overhead;
    sum_load += s.load_overhead;
  }
  fmt::print("mean BBOX overhead {:.2f} % (paper: 5.6 %), mean load overhead {:.2f} %\n",
             100 * sum / static_cast<double>(files.size()),
             100 * sum_load / static_cast<double>(files.size()));
}

TEST(MpbrPartition, TheOptimiserPicksTheCheapestLeafSizeWithinTheOverheadBound) {
  const ObjMemParams om;
  const Mesh m = sphere(60, 120);
  const PartitionParams pp = PartitionParams::from_objmem(om);  // leaf_triangles 0: optimised
  const Partition p = rtlm::mpbr::partition_mesh(m.pos, m.tri, pp);
  check_partition(m, pp, p, &om);
  const auto& c = p.stats.candidates;
  ASSERT_GE(c.size(), 3u);
  PartitionParams full_p = pp;
  full_p.leaf_triangles = 4096;
  const std::size_t full = rtlm::mpbr::partition_mesh(m.pos, m.tri, full_p).stats.leaf_triangles;
  EXPECT_EQ(c.front().leaf_triangles, full);  // the first candidate fills the OBJMEM
  for (std::size_t i = 1; i < c.size(); ++i) {
    EXPECT_LT(c[i].leaf_triangles, c[i - 1].leaf_triangles);
    EXPECT_GT(c[i].bbox_overhead, c[i - 1].bbox_overhead);  // smaller leaves, more boxes
  }
  EXPECT_GT(c.back().bbox_overhead, pp.max_bbox_overhead);  // it stops past the bound
  // The choice: within the bound, no candidate within it is cheaper, and smaller than a full leaf.
  EXPECT_LE(p.stats.bbox_overhead, pp.max_bbox_overhead);
  EXPECT_LT(p.stats.leaf_triangles, full);
  for (const auto& k : c)
    if (k.bbox_overhead <= pp.max_bbox_overhead) {
      EXPECT_LE(p.stats.expected_cycles, k.expected_cycles) << k.leaf_triangles;
    }
  // It is the partition that size gives.
  PartitionParams fixed = pp;
  fixed.leaf_triangles = static_cast<int>(p.stats.leaf_triangles);
  const Partition q = rtlm::mpbr::partition_mesh(m.pos, m.tri, fixed);
  EXPECT_EQ(q.stats.segments, p.stats.segments);
  EXPECT_EQ(q.tri_order, p.tri_order);
  EXPECT_DOUBLE_EQ(q.stats.expected_cycles, p.stats.expected_cycles);
  // A bound below what full leaves need keeps full leaves; free triangle tests make full leaves
  // the cheapest; free box tests and loads make the smallest leaves within the bound the cheapest.
  PartitionParams tight = pp;
  tight.max_bbox_overhead = 1e-4;
  EXPECT_EQ(rtlm::mpbr::partition_mesh(m.pos, m.tri, tight).stats.leaf_triangles, full);
  PartitionParams free_tie = pp;
  free_tie.tie_cycles = 0;
  free_tie.load_cycles_per_byte = 0;
  EXPECT_EQ(rtlm::mpbr::partition_mesh(m.pos, m.tri, free_tie).stats.leaf_triangles, full);
  PartitionParams tie_only = pp;
  tie_only.bbie_cycles = 0;
  tie_only.load_cycles_per_byte = 0;
  std::size_t smallest = full;
  for (const auto& k : c)
    if (k.bbox_overhead <= pp.max_bbox_overhead) smallest = k.leaf_triangles;
  EXPECT_EQ(rtlm::mpbr::partition_mesh(m.pos, m.tri, tie_only).stats.leaf_triangles, smallest);
  PartitionParams bad = pp;
  bad.leaf_triangles = -1;
  EXPECT_THROW(rtlm::mpbr::partition_mesh(m.pos, m.tri, bad), std::invalid_argument);
  bad = pp;
  bad.max_bbox_overhead = 0;
  EXPECT_THROW(rtlm::mpbr::partition_mesh(m.pos, m.tri, bad), std::invalid_argument);
}

}  // namespace
