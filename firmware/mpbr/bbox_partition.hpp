#pragma once
// The offline (host-side) BBOX partitioner of Mobile-PBR (JSSC 2025, Sec. II-B, Fig. 8): an
// object too large for one PE's 4 KB OBJMEM is split into a hierarchy of target BBOXes
// (TBBOX: hold triangles to intersect and shade) in as many layers as the OBJMEM size needs,
// and empty BBOXes (EBBOX: space the object certainly does not occupy, for light transport and
// shadow only). Each leaf TBBOX is one segment: one OBJMEM load.
//
// Reading of the paper (docs/mpbr-intersection.md):
// - layer 0 is the object's root TBBOX; each inner TBBOX has up to `fanout` child TBBOXes one
//   layer down. A layer is `log2(fanout)` bisections, each cutting the triangles in centroid
//   order along x, y or z where a surface-area heuristic counted in segment loads is lowest,
//   among the cuts that leave both halves within reach of the layers left (ties: lower axis,
//   earlier cut, lower triangle index: deterministic). The layer count is the smallest whose
//   fanout^(layers-1) leaves hold the mesh.
// - a segment's OBJMEM load is [materials][its TBBOX chain, root .. leaf][its triangles] in
//   the ObjMem layout (models/mpbr/objmem.hpp); the chain is what BBIE tests before TIE, and
//   "as the BBOX layer goes deeper, more BBOX coordinates need to be stored on-chip, but fewer
//   triangle primitive coordinates" (Sec. II-B) holds by construction.
// - an EBBOX is a box inside a parent TBBOX that no triangle of the object enters: the slab
//   next to a face of a child TBBOX, grown out to the parent's face and cut back where another
//   child's box begins. A ray whose path through the parent lies in EBBOXes meets no triangle
//   there: light transport continues and a shadow ray is not shadowed by that part, without a
//   segment being loaded. Only EBBOXes that a random ray hitting the parent hits with
//   probability >= ebbox_min_area_fraction (surface-area ratio) are kept, at most
//   max_ebbox_per_node per parent.
// - the "extra memory for BBOX data" (paper: 5.6 %) is every TBBOX and EBBOX record once,
//   against the triangle records; what the segment chains add to the loads is reported too.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "models/mpbr/objmem.hpp"

namespace rtlm::mpbr {

struct PartitionParams {
  std::int64_t objmem_bytes = 4096;  // published: 4 kB OBJMEM per PE (Sec. IV-A)
  std::int64_t triangle_bytes = 72;  // 9 coordinates x 8 B at 64-bit (ObjMemParams default)
  std::int64_t bbox_bytes = 48;      // 6 coordinates x 8 B at 64-bit (ObjMemParams default)
  std::int64_t reserved_bytes = 12;  // one material record (ObjMemParams default, 16-bit fields)
  int fanout = 8;  // child TBBOXes per TBBOX, a power of two in [2, 64] (assumed: an octree-like
                   // layer; the paper gives no fan-out)
  double ebbox_min_area_fraction = 0.1;  // assumed: keep an EBBOX only if it catches >= 10 % of
                                         // the rays that hit its parent
  int max_ebbox_per_node = 4;            // assumed: the largest four per parent TBBOX
  // Leaf size ("different layers of BBOX and corresponding triangle primitives are determined
  // offline with the consideration of on-chip buffer size", Sec. II-B):
  //   0   the optimiser picks it: among leaf sizes from the OBJMEM's capacity down, the one
  //       whose expected intersection cost per ray (below) is lowest while every BBOX record
  //       stays within max_bbox_overhead of the triangle records;
  //   N   leaves of at most N triangles (at most what the OBJMEM holds beside the chain);
  //       a large N fills every leaf to capacity.
  int leaf_triangles = 0;
  double max_bbox_overhead = 0.056;  // published: "only 5.6 % memory overhead" (Sec. II-B)
  // The optimiser's weights, cycles: one BBIE, one TIE, one byte of a segment load. The
  // platform passes the PCU's at the configured width (the defaults are 64-bit).
  double bbie_cycles = 138, tie_cycles = 248, load_cycles_per_byte = 0.125;

  // Record sizes as `objmem` stores them, `materials` material records per load.
  static PartitionParams from_objmem(const ObjMemParams& p, int materials = 1);
};

enum class BoxKind : std::uint8_t { Target, Empty };
const char* to_string(BoxKind k);

struct Aabb {
  glm::dvec3 lo{0.0}, hi{0.0};
};

struct BboxNode {
  BoxKind kind = BoxKind::Target;
  int layer = 0;             // 0 = root
  std::int32_t parent = -1;  // -1 for the root
  Aabb box;                  // tight over the node's triangles (TBBOX) / the empty box (EBBOX)
  std::vector<std::int32_t> children;  // TBBOX: child TBBOXes (empty for a leaf)
  std::vector<std::int32_t> empties;   // TBBOX: its EBBOXes
  std::int32_t segment = -1;           // leaf TBBOX: its segment
  bool leaf() const { return kind == BoxKind::Target && children.empty(); }
};

// One OBJMEM load: the materials, the TBBOX chain from the root to the leaf, the triangles.
struct Segment {
  std::int32_t leaf = -1;
  std::uint32_t first = 0, count = 0;  // range of Partition::tri_order
  std::vector<std::int32_t> chain;     // node ids, root first, leaf last
  std::int64_t bytes = 0;              // reserved + chain x bbox + count x triangle
};

struct PartitionStats {
  int layers = 0;  // BBOX layers (1: the object fits one load)
  std::size_t triangles = 0;
  std::size_t segments = 0;  // OBJMEM loads
  std::size_t tbboxes = 0, leaf_tbboxes = 0, ebboxes = 0;
  std::size_t capacity_triangles = 0;  // triangles a leaf at the deepest layer may hold
  std::size_t max_segment_triangles = 0;
  std::int64_t max_segment_bytes = 0;
  std::int64_t triangle_bytes = 0;  // triangles x triangle_bytes
  std::int64_t bbox_bytes = 0;      // (tbboxes + ebboxes) x bbox_bytes, each record once
  double bbox_overhead = 0;         // bbox_bytes / triangle_bytes (paper: 0.056)
  std::int64_t chain_bytes = 0;     // sum over segments of chain x bbox_bytes
  double load_overhead = 0;         // chain_bytes / triangle_bytes
  std::size_t leaf_triangles = 0;   // the leaf size the partition was built with
  // Expected cycles of BBIE, TIE and segment loads for a ray that hits the root, every box it
  // enters tested (surface-area estimate: a box is entered with probability area / root area).
  double expected_cycles = 0;
  // The optimiser's candidates (leaf_triangles = 0): size, expected cycles, overhead.
  struct Candidate {
    std::size_t leaf_triangles;
    double expected_cycles, bbox_overhead;
  };
  std::vector<Candidate> candidates;
};

struct Partition {
  std::vector<BboxNode> nodes;           // nodes[0] is the root TBBOX
  std::vector<std::uint32_t> tri_order;  // triangle ids grouped by segment
  std::vector<Segment> segments;
  PartitionStats stats;
};

// std::invalid_argument for an empty mesh, a vertex index out of range (naming the triangle),
// a non-finite position, bad parameters, or an OBJMEM too small for one triangle beside the
// chain of BBOXes it needs.
Partition partition_mesh(std::span<const glm::vec3> positions,
                         std::span<const std::array<std::uint32_t, 3>> triangles,
                         const PartitionParams& p);

nlohmann::json to_json(const PartitionStats& s);

}  // namespace rtlm::mpbr
