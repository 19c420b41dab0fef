// firmware/mpbr/rt_kernel.hpp: the PE ray-tracing kernel. docs/mpbr.md ("Ray tracing on the
// array") describes the task structure and the readings chosen where the paper is silent.
#include "firmware/mpbr/rt_kernel.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "tlm/config.hpp"
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include "scenes/mpbr/placement.hpp"

namespace rtlm::mpbr {

namespace sm = rtlm::scenes::mpbr;

const char* to_string(SegmentLoad s) {
  switch (s) {
    case SegmentLoad::Chain: return "chain";
    case SegmentLoad::Free: return "free";
    case SegmentLoad::Resident: return "resident";
  }
  return "?";
}

const char* to_string(Unpartitioned u) {
  switch (u) {
    case Unpartitioned::Flat: return "flat";
    case Unpartitioned::Segments: return "segments";
    case Unpartitioned::Leaves: return "leaves";
  }
  return "?";
}

const char* to_string(TaskKind k) {
  switch (k) {
    case TaskKind::Primary: return "primary";
    case TaskKind::Shadow: return "shadow";
    case TaskKind::Reflection: return "reflection";
    case TaskKind::Refraction: return "refraction";
    case TaskKind::BackgroundShadow: return "background_shadow";
    case TaskKind::Composite: return "composite";
  }
  return "?";
}

const char* to_string(CostItem c) {
  switch (c) {
    case CostItem::RaySetup: return "ray_setup";
    case CostItem::Bbie: return "bbie";
    case CostItem::Traversal: return "traversal";
    case CostItem::Tie: return "tie";
    case CostItem::SegmentLoad: return "segment_load";
    case CostItem::PamemAddress: return "pamem_address";
    case CostItem::Shading: return "shading";
    case CostItem::March: return "march";
  }
  return "?";
}

const char* to_string(Request r) {
  switch (r) {
    case Request::PamemRead: return "pamem_read";
    case Request::SegmentRead: return "segment_read";
    case Request::Write: return "write";
  }
  return "?";
}

std::uint64_t KindLedger::compute_cycles() const {
  std::uint64_t c = 0;
  for (auto v : compute) c += v;
  return c;
}

std::uint64_t KindLedger::request_count() const {
  std::uint64_t n = 0;
  for (auto v : requests) n += v;
  return n;
}

nlohmann::json to_json(const RtFrameStats& s) {
  return {{"tasks",
           {{"primary", s.primary_tasks},
            {"shadow", s.shadow_tasks},
            {"background_shadow", s.background_shadow_tasks},
            {"reflection", s.reflection_tasks},
            {"refraction", s.refraction_tasks},
            {"composite", s.composite_tasks}}},
          {"object_pixels", s.object_pixels},
          {"bbie", s.bbie},
          {"tie", s.tie},
          {"segment_loads", s.segment_loads},
          {"segment_hits", s.segment_hits},
          {"ebbox_skips", s.ebbox_skips},
          {"pamem_reads", s.pamem_reads},
          {"writes", s.writes},
          {"march_steps", s.march_steps},
          {"background_rays", {{"hit", s.bg_hit}, {"left_view", s.bg_left_view}, {"behind", s.bg_behind}}},
          {"shadowed_background_pixels", s.shadowed_background_pixels},
          {"saturated_ops", s.saturated_ops},
          {"stage_cycles", {{"bbox", s.bbox_cycles}, {"triangle", s.triangle_cycles}, {"shade", s.shade_cycles}}},
          {"object_box", {s.screen_x0, s.screen_y0, s.screen_x1, s.screen_y1}},
          {"shadow_region", {s.shadow_x0, s.shadow_y0, s.shadow_x1, s.shadow_y1}}};
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// Byte address spaces of the requests (each maps onto the banks by its 32-bit word): the frame
// buffer at 0 (one word per pixel: primary, background-shadow and composite results), the
// results of secondary and shadow rays after it (one word per task, in issue order: each goes
// to its parent's accumulation), and the object store holding the segments (4 KB each).
constexpr std::uint64_t kRayResultBase = 0x2000'0000u;
constexpr std::uint64_t kObjectStoreBase = 0x8000'0000u;

// Operation mixes charged for the parts of the kernel computed in double on the host (ray
// generation, shading, the march): their cycles come from the PCU's cost table.
struct OpMix {
  std::uint32_t add = 0, mul = 0, mac = 0, div = 0, sqrt = 0, cmp = 0;
  // `p`: the stage's width for the MAC, adder and compares; `unit`: the 64-bit divider and
  // square root (one width: the PE's).
  std::uint64_t cycles(const Pcu& p, const Pcu& unit) const {
    return std::uint64_t{add} * p.add_cost() + std::uint64_t{mul} * p.mul_cost() +
           std::uint64_t{mac} * p.mac_cost() + std::uint64_t{div} * unit.div_cost() +
           std::uint64_t{sqrt} * unit.sqrt_cost() + std::uint64_t{cmp} * p.cmp_cost();
  }
};
constexpr OpMix kRayGen{.add = 2, .mul = 2, .mac = 0, .div = 0, .sqrt = 0, .cmp = 0};
constexpr OpMix kHitSetup{.add = 3, .mul = 0, .mac = 18, .div = 1, .sqrt = 1, .cmp = 1};  // point, normal
constexpr OpMix kLightTerm{.add = 3, .mul = 2, .mac = 15, .div = 2, .sqrt = 1, .cmp = 3};
constexpr OpMix kSecondaryDir{.add = 3, .mul = 3, .mac = 6, .div = 0, .sqrt = 1, .cmp = 1};
constexpr OpMix kMarchSetup{.add = 4, .mul = 4, .mac = 4, .div = 3, .sqrt = 0, .cmp = 4};
constexpr OpMix kMarchStep{.add = 2, .mul = 0, .mac = 2, .div = 1, .sqrt = 0, .cmp = 3};
constexpr OpMix kBgShadowSetup{.add = 1, .mul = 3, .mac = 3, .div = 0, .sqrt = 0, .cmp = 1};
constexpr OpMix kPlaneDepth{.add = 4, .mul = 2, .mac = 6, .div = 1, .sqrt = 0, .cmp = 2};
constexpr OpMix kComposite{.add = 3, .mul = 3, .mac = 0, .div = 3, .sqrt = 0, .cmp = 3};

std::uint64_t pow_muls(float exponent) {
  // Exponentiation by squaring of an integer exponent.
  auto e = static_cast<std::uint64_t>(std::max(1.0f, std::round(exponent)));
  std::uint64_t n = 0;
  while (e > 1) {
    n += (e & 1) ? 2 : 1;
    e >>= 1;
  }
  return n;
}

glm::dvec3 srgb_to_linear(const float* rgb) {
  return {sm::srgb_decode(rgb[0]), sm::srgb_decode(rgb[1]), sm::srgb_decode(rgb[2])};
}

double max3(glm::dvec3 v) {
  return std::max({v.x, v.y, v.z});
}

// The depth of pixel (x, y) on the plane of its cluster (cx, cy): normal n through the cluster's
// centre pixel at the cluster's depth entry dz (RtKernel::Impl::surface_depth).
double plane_depth(const ClusterProgram& prog, const sm::BackgroundMaps& maps, std::uint32_t cx,
                   std::uint32_t cy, double dz, glm::dvec3 n, int x, int y) {
  auto centre = [](const std::vector<std::uint32_t>& o, std::uint32_t i, int size) {
    const double lo = o[i];
    const double hi = i + 1 < o.size() ? o[i + 1] : static_cast<double>(size);
    return 0.5 * (lo + hi) - 0.5;  // the pixel coordinate whose centre is the cluster's centre
  };
  const glm::dvec3 pc = dz * maps.camera.ray(centre(prog.x_offsets, cx, maps.width),
                                             centre(prog.y_offsets, cy, maps.height), maps.width,
                                             maps.height);
  const glm::dvec3 r = maps.camera.ray(x, y, maps.width, maps.height);
  const double den = glm::dot(n, r);
  if (std::fabs(den) < 1e-3 * glm::length(r)) return dz;
  const double d = glm::dot(n, pc) / den;  // r.z = -1: the ray parameter is the depth
  return (d >= 0.5 * dz && d <= 2.0 * dz) ? d : dz;
}

}  // namespace

// ---- the per-frame state and the task code ------------------------------------------------
struct RtKernel::Impl {
  const RtKernel& k;
  bool record;
  RtFrame& f;
  Pcu pcu;  // BBIE, TIE, traversal: the intersection format
  Pcu pcu_setup, pcu_shade, pcu_march;  // cost tables of the other stages (their widths)
  PamemPath path;
  ArrayObjmem& objmem;
  PeObjmem* pe_mem = nullptr;  // the OBJMEM of the PE running the current task

  // A task waiting in GRTS's queue.
  struct Job {
    TaskKind kind = TaskKind::Primary;
    std::int32_t x = 0, y = 0;  // its pixel (primary, background shadow, composite)
    std::int32_t light = 0;     // background shadow: which light
    std::int32_t depth = 0;     // generation after the primary ray
    std::int32_t slot = -1;     // shadow: its gate; reflection/refraction: the node it fills
    std::int64_t parent = -1;   // the task that spawned it
    glm::dvec3 o{0.0}, d{0.0};  // shadow, reflection, refraction: the ray
    double tmax = 0;
  };
  std::deque<Job> ready;
  struct PeRun {
    RayTask task;
    Job job;
    std::int64_t id = -1;
    std::vector<Job> spawned;  // released to the queue with the task
    bool held = false;         // counted in `pending`
  };
  std::deque<PeRun> pes;  // a deque: growing it keeps the tasks handed out in place
  std::uint64_t taken = 0;
  // Taken tasks whose children are not yet released, plus composites due but not spawned.
  std::uint64_t pending = 0;
  std::vector<RtProgram::Ran> ran;

  // The frame's results, combined in the kernel's fixed order at the end (value()).
  struct Term {
    glm::dvec3 c{0.0};
    double w = 0;             // child: its weight
    std::int32_t child = -1;  // a node whose value, times w, is the term
    std::int32_t gate = -1;   // a shadow ray that, when blocked, removes the term
  };
  std::vector<std::vector<Term>> nodes;
  std::vector<std::uint8_t> blocked;     // by shadow gate
  std::vector<std::int32_t> pixel_node;  // by pixel: the primary hit's node (-1: none)
  std::vector<std::uint8_t> object;      // by pixel: the primary ray hit the object
  struct BgPixel {
    std::vector<glm::dvec3> s;  // by light: the lighting the light gives
    std::vector<std::uint8_t> hit;
    std::uint32_t executed = 0, released = 0;
    bool due = false, composited = false;
    glm::dvec3 ratio{1.0};
  };
  std::vector<BgPixel> bgpx;  // the shadow region, row-major

  static PcuParams cost_params(const PcuParams& base, int bits) {
    PcuParams p = intersection_pcu_params(base);
    if (bits > 0) {
      p.format.width = bits;
      p.format.frac = bits / 2;
    }
    return p;
  }

  Impl(const RtKernel& kernel, bool rec, RtFrame& frame, ArrayObjmem& mem)
      : k(kernel),
        record(rec),
        f(frame),
        pcu(intersection_pcu_params(kernel.pcu_)),
        pcu_setup(cost_params(kernel.pcu_, kernel.p_.setup_bits)),
        pcu_shade(cost_params(kernel.pcu_, kernel.p_.shade_bits)),
        pcu_march(cost_params(kernel.pcu_, kernel.p_.march_bits)),
        path(kernel.ppcd_, kernel.scene_.processed.maps.pamem.size()),
        objmem(mem) {
    path.program(k.scene_.processed.maps.program);
    const auto& maps = k.scene_.maps;
    pixel_node.assign(maps.pixels(), -1);
    object.assign(maps.pixels(), 0);
    f.stats.screen_x0 = k.box_x0_;
    f.stats.screen_y0 = k.box_y0_;
    f.stats.screen_x1 = k.box_x1_;
    f.stats.screen_y1 = k.box_y1_;
    f.stats.shadow_x0 = k.shadow_x0_;
    f.stats.shadow_y0 = k.shadow_y0_;
    f.stats.shadow_x1 = k.shadow_x1_;
    f.stats.shadow_y1 = k.shadow_y1_;
    // The queue at the frame's start: a primary task per pixel of the object's box, then the
    // background-shadow tasks of the shadow region's pixels outside the box (those inside it
    // follow their primary ray's miss).
    for (int y = k.box_y0_; y <= k.box_y1_; ++y)
      for (int x = k.box_x0_; x <= k.box_x1_; ++x) ready.push_back(Job{TaskKind::Primary, x, y});
    if (k.shadow_x1_ >= k.shadow_x0_) {
      const auto w = static_cast<std::size_t>(k.shadow_x1_ - k.shadow_x0_ + 1);
      bgpx.resize(w * static_cast<std::size_t>(k.shadow_y1_ - k.shadow_y0_ + 1));
      for (int y = k.shadow_y0_; y <= k.shadow_y1_; ++y)
        for (int x = k.shadow_x0_; x <= k.shadow_x1_; ++x)
          if (!in_box(x, y)) queue_background_shadows(ready, x, y, -1);
    }
  }

  bool in_box(int x, int y) const {
    return x >= k.box_x0_ && x <= k.box_x1_ && y >= k.box_y0_ && y <= k.box_y1_;
  }
  bool in_shadow_region(int x, int y) const {
    return x >= k.shadow_x0_ && x <= k.shadow_x1_ && y >= k.shadow_y0_ && y <= k.shadow_y1_;
  }
  BgPixel& bg_pixel(int x, int y) {
    const auto w = static_cast<std::size_t>(k.shadow_x1_ - k.shadow_x0_ + 1);
    return bgpx[static_cast<std::size_t>(y - k.shadow_y0_) * w + static_cast<std::size_t>(x - k.shadow_x0_)];
  }
  template <class Q>
  void queue_background_shadows(Q& q, int x, int y, std::int64_t parent) {
    for (std::size_t l = 0; l < k.lights_.size(); ++l) {
      Job j{TaskKind::BackgroundShadow, x, y, static_cast<std::int32_t>(l), 1};
      j.parent = parent;
      q.push_back(j);
    }
  }

  // One task being run.
  struct Task {
    Impl& im;
    RayTask& t;
    KindLedger& ledger;
    Task(Impl& i, RayTask& task, TaskKind kind)
        : im(i), t(task), ledger(i.f.stats.ledger[static_cast<std::size_t>(kind)]) {
      t.phases.clear();
      t.account = static_cast<std::uint8_t>(kind);
    }
    // `item` is bookkeeping only (the cycle budget): the phases depend on the stage alone.
    void compute(Stage s, CostItem item, std::uint64_t cycles) {
      if (cycles == 0) return;
      ledger.compute[static_cast<std::size_t>(item)] += cycles;
      if (s == Stage::Bbox) im.f.stats.bbox_cycles += cycles;
      else if (s == Stage::Triangle) im.f.stats.triangle_cycles += cycles;
      else im.f.stats.shade_cycles += cycles;
      while (cycles > 0) {
        const auto c = static_cast<std::uint32_t>(std::min<std::uint64_t>(cycles, 0xFFFF'0000u));
        if (!t.phases.empty() && t.phases.back().kind == TaskPhase::Kind::Compute &&
            t.phases.back().stage == s && t.phases.back().cycles <= 0xFFFF'0000u - c) {
          t.phases.back().cycles += c;
        } else {
          TaskPhase ph;
          ph.kind = TaskPhase::Kind::Compute;
          ph.cycles = c;
          ph.stage = s;
          t.phases.push_back(ph);
        }
        cycles -= c;
      }
    }
    // The operation mix at the width of the stage `item` belongs to.
    void mix(Stage s, CostItem item, const OpMix& m, std::uint64_t times = 1) {
      compute(s, item, m.cycles(im.cost_pcu(item), im.pcu) * times);
    }
    void access(TaskPhase::Kind kind, Request req, std::uint64_t byte_addr) {
      ++ledger.requests[static_cast<std::size_t>(req)];
      const std::uint64_t word = byte_addr / static_cast<std::uint64_t>(im.k.p_.bank_word_bytes);
      TaskPhase ph;
      ph.kind = kind;
      ph.bank = static_cast<std::uint16_t>(word % im.k.p_.banks);
      ph.addr = static_cast<std::uint32_t>(word / im.k.p_.banks);
      t.phases.push_back(ph);
    }
    void finish(std::uint64_t result_addr) {
      access(TaskPhase::Kind::Write, Request::Write, result_addr);
      ++im.f.stats.writes;
    }
  };

  const Pcu& cost_pcu(CostItem item) const {
    switch (item) {
      case CostItem::RaySetup: return pcu_setup;
      case CostItem::Shading: return pcu_shade;
      case CostItem::March: return pcu_march;
      default: return pcu;
    }
  }

  // The spawned tasks of the task being run.
  std::vector<Job>* spawn_to = nullptr;
  std::int64_t current = -1;
  void spawn(Job j) {
    j.parent = current;
    spawn_to->push_back(j);
  }

  // A PAMEM read through PPCD and UAC; `cluster` (optional) gets the PPCD's channel IDs.
  glm::vec3 fetch(Task& t, PaMap m, int x, int y, std::array<std::uint32_t, 2>* cluster = nullptr) {
    const PamemPath::Fetch a =
        path.address(m, static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y));
    if (cluster) *cluster = {a.cx, a.cy};
    t.compute(Stage::Shade, CostItem::PamemAddress, a.cycles);
    t.access(TaskPhase::Kind::Read, Request::PamemRead, a.addr);
    ++f.stats.pamem_reads;
    const auto& pm = k.scene_.processed.maps;
    return sm::decode_entry(m, pm.pamem.data() + a.addr, pm.depth_unit);
  }

  // The depth of pixel (x, y) as the PE reconstructs it from the clustered maps: the point on the
  // cluster's plane (its normal entry, through its centre pixel at its depth entry) seen through
  // the pixel, so a floor or wall cluster gives a smooth surface rather than a step per cluster.
  // Falls back to the depth entry when the plane is seen edge-on or the result leaves
  // [0.5, 2] x the entry. `normal` (optional) gets the unit normal entry. `item`: what the plane
  // arithmetic is part of (the march, or a background-shadow ray's origin).
  double surface_depth(Task& t, CostItem item, int x, int y, glm::dvec3* normal = nullptr) {
    std::array<std::uint32_t, 2> c{};
    const double dz = fetch(t, PaMap::Depth, x, y, &c).x;
    glm::dvec3 n(fetch(t, PaMap::Normal, x, y));
    const double nl = glm::length(n);
    n = nl > 0 ? n / nl : glm::dvec3(0, 0, 1);
    if (normal) *normal = n;
    t.mix(Stage::Shade, item, kPlaneDepth);
    return plane_depth(k.scene_.processed.maps.program, k.scene_.maps, c[0], c[1], dz, n, x, y);
  }

  void charge(Task& t, Stage s, CostItem item, const OpCounts& c) {
    t.compute(s, item, c.cycles);
    f.stats.saturated_ops += c.saturated;
  }

  // Whether segment `seg` is in the running PE's OBJMEM (made the most recently used); if
  // not, it is loaded, the least recently used segments leaving to make room.
  bool resident(std::int32_t seg, std::int64_t bytes) {
    PeObjmem& m = *pe_mem;
    for (std::size_t i = m.resident.size(); i-- > 0;)
      if (m.resident[i].first == seg) {
        std::rotate(m.resident.begin() + static_cast<std::ptrdiff_t>(i),
                    m.resident.begin() + static_cast<std::ptrdiff_t>(i) + 1, m.resident.end());
        return true;
      }
    const std::int64_t cap = k.scene_.partition_params.objmem_bytes;
    std::size_t drop = 0;
    while (drop < m.resident.size() && m.used + bytes > cap) m.used -= m.resident[drop++].second;
    m.resident.erase(m.resident.begin(), m.resident.begin() + static_cast<std::ptrdiff_t>(drop));
    m.resident.emplace_back(seg, bytes);
    m.used += bytes;
    return false;
  }

  struct Hit {
    bool hit = false;
    std::uint32_t prim = 0;
    double t = 0, u = 0, v = 0;
  };

  // Closest (or any) hit against the object; `t` charges it (null: result only).
  Hit traverse_fixed(Task* t, FixedRay& r, bool any_hit) {
    const Partition& part = k.scene_.partition;
    Hit best;
    struct Entry {
      std::int32_t node;
      std::int64_t t_enter, t_exit;
    };
    std::vector<Entry> stack;
    // Without early exits (a closest-hit ray that tests every box along its whole extent), box
    // tests use the ray as it started; the triangle tests keep the closest hit so far.
    const bool early = k.p_.early_exit || any_hit;
    const FixedRay whole = r;
    auto box_test = [&](std::int32_t node) {
      BoxHit bh = bbie(pcu, early ? r : whole, k.boxes_[static_cast<std::size_t>(node)]);
      if (t) {
        charge(*t, Stage::Bbox, CostItem::Bbie, bh.ops);
        ++f.stats.bbie;
      }
      return bh;
    };
    const BoxHit root = box_test(0);
    if (root.hit) stack.push_back({0, root.t_enter, root.t_exit});
    std::vector<Entry> kids;
    while (!stack.empty()) {
      const Entry e = stack.back();
      stack.pop_back();
      if (t) t->compute(Stage::Bbox, CostItem::Traversal, pcu.cmp_cost());
      if (early && e.t_enter > r.t_max) continue;  // a closer hit was found meanwhile
      const BboxNode& n = part.nodes[static_cast<std::size_t>(e.node)];
      if (k.p_.ebbox && !n.empties.empty()) {
        bool skip = false;
        for (std::int32_t em : n.empties) {
          const BoxHit eh = box_test(em);
          if (t) t->compute(Stage::Bbox, CostItem::Traversal, 2 * pcu.cmp_cost());
          if (eh.hit && eh.t_enter <= e.t_enter && eh.t_exit >= std::min(e.t_exit, r.t_max)) {
            skip = true;
            break;
          }
        }
        if (skip) {
          if (t) ++f.stats.ebbox_skips;
          continue;
        }
      }
      if (n.leaf()) {
        const Segment& seg = part.segments[static_cast<std::size_t>(n.segment)];
        const SegmentLoad sl = k.p_.segment_load;
        if (t && sl != SegmentLoad::Free) {
          if (sl == SegmentLoad::Resident && resident(n.segment, seg.bytes)) {
            ++f.stats.segment_hits;
          } else {
            // One request on the object store, then the fill.
            t->access(TaskPhase::Kind::Read, Request::SegmentRead,
                      kObjectStoreBase + static_cast<std::uint64_t>(n.segment) * 4096u);
            t->compute(Stage::Triangle, CostItem::SegmentLoad, static_cast<std::uint64_t>(
                                            (seg.bytes + k.p_.load_bytes_per_cycle - 1) /
                                            k.p_.load_bytes_per_cycle));
            ++f.stats.segment_loads;
          }
        }
        for (std::uint32_t i = seg.first; i < seg.first + seg.count; ++i) {
          const std::uint32_t tri = part.tri_order[i];
          const TriHit th = tie(pcu, r, k.tris_[tri]);
          if (t) {
            charge(*t, Stage::Triangle, CostItem::Tie, th.ops);
            ++f.stats.tie;
          }
          if (th.hit) {
            best = {true, tri, th.t, th.u, th.v};
            r.t_max = th.t_raw;
            if (any_hit) return best;
          }
        }
        continue;
      }
      kids.clear();
      for (std::int32_t c : n.children) {
        const BoxHit ch = box_test(c);
        if (ch.hit) kids.push_back({c, ch.t_enter, ch.t_exit});
      }
      // Farthest pushed first so the nearest is visited first; ties by node id (deterministic).
      std::sort(kids.begin(), kids.end(), [](const Entry& a, const Entry& b) {
        return a.t_enter != b.t_enter ? a.t_enter > b.t_enter : a.node > b.node;
      });
      if (t && kids.size() > 1) {
        std::uint64_t lg = 0;
        while ((std::size_t{1} << lg) < kids.size()) ++lg;
        t->compute(Stage::Bbox, CostItem::Traversal, kids.size() * lg * pcu.cmp_cost());
      }
      stack.insert(stack.end(), kids.begin(), kids.end());
    }
    return best;
  }

  Hit trace(Task& t, glm::dvec3 o, glm::dvec3 d, double tmin, double tmax, bool any_hit,
            RayKind kind) {
    FixedRay r = prepare_ray(pcu, k.frame_, o, d, tmin, tmax, k.p_.near_threshold_lsb);
    charge(t, Stage::Bbox, CostItem::RaySetup, r.setup);
    Hit h;
    if (k.p_.partitioning) {
      h = traverse_fixed(&t, r, any_hit);
    } else {
      // Without partitioning: the object's box, then (if hit) the cost measured at setup for
      // the unpartitioned object (docs/mpbr-rt.md); the answer is the same closest hit.
      const BoxHit rb = bbie(pcu, r, k.boxes_[0]);
      charge(t, Stage::Bbox, CostItem::Bbie, rb.ops);
      ++f.stats.bbie;
      if (rb.hit) {
        t.access(TaskPhase::Kind::Read, Request::SegmentRead, kObjectStoreBase);
        // One phase, as before the split: consecutive compute of one stage merges.
        t.compute(Stage::Triangle, CostItem::Bbie, k.flat_bbie_cycles_);
        t.compute(Stage::Triangle, CostItem::Tie, k.flat_cycles_ - k.flat_bbie_cycles_);
        t.compute(Stage::Triangle, CostItem::SegmentLoad, k.flat_loads_);
        f.stats.tie += k.flat_ties_;
        f.stats.segment_loads += k.flat_load_count_;
        h = traverse_fixed(nullptr, r, any_hit);
      }
    }
    if (record) {
      RayRecord rec;
      rec.org = o;
      rec.dir = d;
      rec.tmin = tmin;
      rec.tmax = tmax;
      rec.hit = h.hit;
      rec.prim = h.prim;
      rec.t = h.t;
      rec.any_hit = any_hit;
      rec.kind = kind;
      f.rays.push_back(rec);
    }
    return h;
  }

  double secondary_tmin() const { return k.p_.secondary_tmin * k.diag_; }

  // Irradiance-derived shading a light adds at p (normal n), without visibility.
  static glm::dvec3 light_term(const sm::Light3D& L, glm::dvec3 p, glm::dvec3 n, glm::dvec3* ldir,
                               double* dist) {
    const glm::dvec3 v = L.position - p;
    *dist = glm::length(v);
    if (*dist <= 0) return glm::dvec3(0.0);
    *ldir = v / *dist;
    const double cos_p = glm::dot(n, *ldir);
    const double cos_l = glm::dot(L.normal, -*ldir);
    if (cos_p <= 0 || cos_l <= 0) return glm::dvec3(0.0);
    return L.intensity * (cos_l * cos_p / (kPi * *dist * *dist));
  }

  glm::dvec3 bg(int x, int y) const {
    return k.bg_linear_[static_cast<std::size_t>(y) * static_cast<std::size_t>(k.scene_.maps.width) +
                        static_cast<std::size_t>(x)];
  }

  // Screen-space march of a ray over the clustered depth map.
  glm::dvec3 march(Task& t, glm::dvec3 o, glm::dvec3 d, RayKind kind) {
    const auto& maps = k.scene_.maps;
    const int W = maps.width, H = maps.height;
    const double fpx = maps.camera.focal_px(H);
    t.mix(Stage::Shade, CostItem::March, kMarchSetup);
    BackgroundRayRecord rec;
    rec.org = o;
    rec.dir = d;
    rec.kind = kind;
    auto project = [&](glm::dvec3 p) {
      return glm::dvec2(p.x / -p.z * fpx + 0.5 * W, -p.y / -p.z * fpx + 0.5 * H);
    };
    // End of the ray in front of the camera: z = -znear when it heads back, else far out.
    constexpr double kNear = 0.05;
    double t_end = 100.0;
    if (d.z > 0) t_end = std::min(t_end, (-kNear - o.z) / d.z);
    glm::dvec3 result = k.environment_;
    if (o.z > -kNear || t_end <= 0) {
      rec.outcome = BackgroundRayRecord::Outcome::LeftView;
      ++f.stats.bg_left_view;
      if (record) f.background_rays.push_back(rec);
      return result;
    }
    const glm::dvec3 p1 = o + t_end * d;
    const glm::dvec2 s0 = project(o), s1 = project(p1);
    const double len = glm::length(s1 - s0);
    int steps = static_cast<int>(std::ceil(len / k.p_.march_stride_px));
    steps = std::clamp(steps, 1, k.p_.march_max_steps);
    const double iz0 = 1.0 / o.z, iz1 = 1.0 / p1.z;
    auto at = [&](double s, glm::dvec3* p, int* px, int* py) {
      const double z = 1.0 / ((1.0 - s) * iz0 + s * iz1);
      const double tt = (z - o.z) / (std::fabs(d.z) > 1e-12 ? d.z : 1e-12);
      *p = std::fabs(d.z) > 1e-12 ? o + tt * d : o + s * t_end * d;
      const glm::dvec2 sp = project(*p);
      *px = static_cast<int>(std::floor(sp.x));
      *py = static_cast<int>(std::floor(sp.y));
      return sp.x >= 0 && sp.y >= 0 && *px < W && *py < H;
    };
    bool behind = false, prev_front = true;  // the origin is in front of the map's surface
    double s_prev = 0;
    for (int i = 1; i <= steps; ++i) {
      double s = static_cast<double>(i) / steps;
      glm::dvec3 p;
      int px = 0, py = 0;
      t.mix(Stage::Shade, CostItem::March, kMarchStep);
      ++f.stats.march_steps;
      bool last = false;
      if (!at(s, &p, &px, &py)) {
        // The step left the view: test the last point inside it too (found by bisection on the
        // projection alone), so a surface at the edge of the view is not stepped over.
        double in = s_prev, out = s;
        for (int b = 0; b < k.p_.march_refine + 3; ++b) {
          const double mid = 0.5 * (in + out);
          glm::dvec3 pm;
          int mx = 0, my = 0;
          t.mix(Stage::Shade, CostItem::March, kMarchStep);
          if (at(mid, &pm, &mx, &my)) in = mid;
          else out = mid;
        }
        if (in <= s_prev || !at(in, &p, &px, &py)) break;
        s = in;
        last = true;
      }
      const double zm = surface_depth(t, CostItem::March, px, py);
      const double zr = -p.z;
      if (zr >= zm) {
        // Behind the surface here. If the previous sample was in front, the ray crossed it in
        // between: bisect to the crossing; it is a hit when the ray there lies within the
        // thickness behind the surface (else it passed behind a foreground object).
        glm::dvec3 ph = p;
        int hx = px, hy = py;
        double gap = zr - zm, zh = zm;
        if (prev_front) {
          double lo = s_prev, hi = s;
          for (int b = 0; b < k.p_.march_refine; ++b) {
            const double mid = 0.5 * (lo + hi);
            glm::dvec3 pm;
            int mx = 0, my = 0;
            t.mix(Stage::Shade, CostItem::March, kMarchStep);
            if (!at(mid, &pm, &mx, &my)) {
              lo = mid;
              continue;
            }
            const double zmm = surface_depth(t, CostItem::March, mx, my);
            if (-pm.z >= zmm) {
              hi = mid;
              ph = pm;
              hx = mx;
              hy = my;
              gap = -pm.z - zmm;
              zh = zmm;
            } else {
              lo = mid;
            }
          }
        }
        if (prev_front && gap <= k.p_.march_thickness * zh) {
          rec.outcome = BackgroundRayRecord::Outcome::Hit;
          rec.point = ph;
          rec.px = hx;
          rec.py = hy;
          ++f.stats.bg_hit;
          if (record) f.background_rays.push_back(rec);
          return bg(hx, hy);
        }
        if (!behind) {
          behind = true;
          rec.point = ph;
          rec.px = hx;
          rec.py = hy;
        }
        prev_front = false;
      } else {
        prev_front = true;
      }
      s_prev = s;
      if (last) break;
    }
    if (behind) {
      rec.outcome = BackgroundRayRecord::Outcome::Behind;
      ++f.stats.bg_behind;
      result = bg(rec.px, rec.py);
    } else {
      rec.outcome = BackgroundRayRecord::Outcome::LeftView;
      ++f.stats.bg_left_view;
    }
    if (record) f.background_rays.push_back(rec);
    return result;
  }

  // Shades an object hit into node `node`: spawns shadow, reflection and refraction tasks.
  void shade(Task& t, std::int32_t node, glm::dvec3 o, glm::dvec3 d, const Hit& h, int depth) {
    const sm::Mesh& mesh = k.scene_.mesh;
    const auto& tri = mesh.triangles[h.prim];
    const glm::dvec3 v0(mesh.positions[tri[0]]), v1(mesh.positions[tri[1]]),
        v2(mesh.positions[tri[2]]);
    const glm::dvec3 p = o + h.t * d;
    glm::dvec3 ng = glm::cross(v1 - v0, v2 - v0);
    const double ngl = glm::length(ng);
    ng = ngl > 0 ? ng / ngl : -d;
    glm::dvec3 n = (1.0 - h.u - h.v) * k.vnormal_[tri[0]] + h.u * k.vnormal_[tri[1]] +
                   h.v * k.vnormal_[tri[2]];
    const double nl = glm::length(n);
    n = nl > 0 ? n / nl : ng;
    // Inside or outside matters only for refraction (it needs the winding); other materials
    // shade whichever side the ray sees, so meshes with mixed winding shade correctly.
    const sm::Material& m = mesh.materials[std::min<std::size_t>(
        mesh.material_of.empty() ? 0 : mesh.material_of[h.prim], mesh.materials.size() - 1)];
    const bool front = m.transmission > 0 ? glm::dot(ng, d) < 0 : true;
    if (glm::dot(ng, d) > 0) {  // face the ray
      ng = -ng;
      n = -n;
    }
    if (glm::dot(n, d) > 0) n = ng;  // interpolation turned it away: use the face's normal
    t.mix(Stage::Shade, CostItem::Shading, kHitSetup);
    const glm::vec4 w = m.albedo();
    const glm::dvec3 diffuse = glm::dvec3(m.diffuse) * static_cast<double>(w.x);
    auto term = [&](glm::dvec3 c, std::int32_t gate) {
      nodes[static_cast<std::size_t>(node)].push_back(Term{c, 0, -1, gate});
    };
    term(diffuse * k.ambient_s_, -1);
    const glm::dvec3 spec(m.specular);
    const bool has_spec = max3(spec) > 0;
    for (const sm::Light3D& L : k.lights_) {
      glm::dvec3 ldir(0.0);
      double dist = 0;
      const glm::dvec3 s = light_term(L, p, n, &ldir, &dist);
      t.mix(Stage::Shade, CostItem::Shading, kLightTerm);
      if (max3(s) <= 0) continue;
      std::int32_t gate = -1;
      if (k.p_.shadows && front) {
        // The light's terms count unless its shadow ray, a child task, is blocked.
        gate = static_cast<std::int32_t>(blocked.size());
        blocked.push_back(0);
        Job j{TaskKind::Shadow, 0, 0, 0, depth + 1, gate};
        j.o = p;
        j.d = ldir;
        j.tmax = dist * (1.0 - 1e-6);
        spawn(j);
      } else if (!front) {
        continue;  // inside the object: no direct light
      }
      term(diffuse * s, gate);
      if (has_spec) {
        const glm::dvec3 r = glm::reflect(-ldir, n);
        const double c = std::max(0.0, glm::dot(r, -d));
        t.compute(Stage::Shade, CostItem::Shading,
                  pow_muls(m.specular_exponent) * pcu_shade.mul_cost() + 3 * pcu_shade.mac_cost());
        term(spec * s * (std::pow(c, static_cast<double>(m.specular_exponent)) *
                         (static_cast<double>(m.specular_exponent) + 2.0) * 0.5),
             gate);
      }
    }
    auto secondary = [&](double weight, glm::dvec3 dir, TaskKind kind) {
      const auto child = static_cast<std::int32_t>(nodes.size());
      nodes.emplace_back();
      nodes[static_cast<std::size_t>(node)].push_back(Term{glm::dvec3(0.0), weight, child, -1});
      Job j{kind, 0, 0, 0, depth + 1, child};
      j.o = p;
      j.d = dir;
      spawn(j);
    };
    if (depth < k.p_.max_depth && w.z > 0) {
      t.mix(Stage::Shade, CostItem::RaySetup, kSecondaryDir);
      secondary(static_cast<double>(w.z), glm::normalize(glm::reflect(d, n)), TaskKind::Reflection);
    }
    if (depth < k.p_.max_depth && w.w > 0) {
      t.mix(Stage::Shade, CostItem::RaySetup, kSecondaryDir);
      const double ior = std::max(1e-3, static_cast<double>(m.refractive_index));
      const double eta = front ? 1.0 / ior : ior;
      glm::dvec3 td = glm::refract(d, n, eta);
      if (glm::dot(td, td) == 0) td = glm::reflect(d, n);  // total internal reflection
      secondary(static_cast<double>(w.w), glm::normalize(td), TaskKind::Refraction);
    }
  }

  std::uint64_t ray_result_addr() const { return kRayResultBase + f.stats.writes * 4u; }
  std::uint64_t pixel_addr(int x, int y) const {
    return static_cast<std::uint64_t>(y * k.scene_.maps.width + x) * 4u;
  }
  std::size_t pixel_index(int x, int y) const {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(k.scene_.maps.width) +
           static_cast<std::size_t>(x);
  }

  // A reflection or refraction ray from a surface point: fills its node.
  void run_secondary(Task& t, const Job& j) {
    const RayKind kind = j.kind == TaskKind::Reflection ? RayKind::Reflection : RayKind::Refraction;
    if (kind == RayKind::Reflection) ++f.stats.reflection_tasks;
    else ++f.stats.refraction_tasks;
    const Hit h = trace(t, j.o, j.d, secondary_tmin(), std::numeric_limits<double>::infinity(), false, kind);
    if (h.hit) shade(t, j.slot, j.o, j.d, h, j.depth);
    else nodes[static_cast<std::size_t>(j.slot)].push_back(Term{march(t, j.o, j.d, kind)});
    t.finish(ray_result_addr());
  }

  // A shadow ray from an object hit toward a light: its gate.
  void run_shadow(Task& t, const Job& j) {
    ++f.stats.shadow_tasks;
    const Hit b = trace(t, j.o, j.d, secondary_tmin(), j.tmax, true, RayKind::Shadow);
    blocked[static_cast<std::size_t>(j.slot)] = b.hit ? 1 : 0;
    t.finish(ray_result_addr());
  }

  // The primary task of pixel (x, y).
  void run_primary(Task& t, const Job& j) {
    const auto& maps = k.scene_.maps;
    ++f.stats.primary_tasks;
    t.mix(Stage::Bbox, CostItem::RaySetup, kRayGen);
    const glm::dvec3 d = maps.camera.ray(j.x, j.y, maps.width, maps.height);  // z = -1: t = depth
    const double depth = fetch(t, PaMap::Depth, j.x, j.y).x;
    const Hit h = trace(t, glm::dvec3(0.0), d, 0.0, depth * (1.0 + k.p_.occlusion_slack), false,
                        RayKind::Primary);
    const std::size_t i = pixel_index(j.x, j.y);
    if (h.hit) {
      ++f.stats.object_pixels;
      object[i] = 1;
      const auto node = static_cast<std::int32_t>(nodes.size());
      nodes.emplace_back();
      pixel_node[i] = node;
      shade(t, node, glm::dvec3(0.0), d, h, 0);
    } else if (in_shadow_region(j.x, j.y)) {
      // A background pixel after all: its background-shadow tasks follow this one.
      queue_background_shadows(*spawn_to, j.x, j.y, current);
    }
    t.finish(pixel_addr(j.x, j.y));
  }

  // One light's shadow task on background pixel (x, y).
  void run_background_shadow(Task& t, const Job& j) {
    const auto& maps = k.scene_.maps;
    const sm::Light3D& L = k.lights_[static_cast<std::size_t>(j.light)];
    ++f.stats.background_shadow_tasks;
    glm::dvec3 n(0.0);
    const double depth = surface_depth(t, CostItem::RaySetup, j.x, j.y, &n);
    t.mix(Stage::Shade, CostItem::RaySetup, kBgShadowSetup);
    const glm::dvec3 p = depth * maps.camera.ray(j.x, j.y, maps.width, maps.height);
    glm::dvec3 ldir(0.0);
    double dist = 0;
    const glm::dvec3 s = light_term(L, p, n, &ldir, &dist);
    t.mix(Stage::Shade, CostItem::Shading, kLightTerm);
    bool hit = false;
    if (max3(s) > 0) hit = trace(t, p, ldir, secondary_tmin(), dist * (1.0 - 1e-6), true, RayKind::Shadow).hit;
    BgPixel& px = bg_pixel(j.x, j.y);
    if (px.s.empty()) {
      px.s.assign(k.lights_.size(), glm::dvec3(0.0));
      px.hit.assign(k.lights_.size(), 0);
    }
    px.s[static_cast<std::size_t>(j.light)] = s;
    px.hit[static_cast<std::size_t>(j.light)] = hit ? 1 : 0;
    if (++px.executed == k.lights_.size() &&
        std::any_of(px.hit.begin(), px.hit.end(), [](std::uint8_t b) { return b != 0; })) {
      px.due = true;  // a composite follows the last of the pixel's tasks to complete
      ++pending;
    }
    t.finish(pixel_addr(j.x, j.y));
  }

  // A shadowed background pixel: the lighting entry says how much light it had; remove what
  // the object blocks.
  void run_composite(Task& t, const Job& j) {
    ++f.stats.composite_tasks;
    const glm::dvec3 S(fetch(t, PaMap::Lighting, j.x, j.y));
    t.mix(Stage::Shade, CostItem::Shading, kComposite);
    t.finish(pixel_addr(j.x, j.y));
    ++f.stats.shadowed_background_pixels;
    BgPixel& px = bg_pixel(j.x, j.y);
    glm::dvec3 b(0.0);
    for (std::size_t l = 0; l < px.s.size(); ++l)
      if (px.hit[l]) b += px.s[l];
    for (int c = 0; c < 3; ++c)
      px.ratio[c] = S[c] > 1e-9 ? std::clamp((S[c] - b[c]) / S[c], 0.0, 1.0) : 1.0;
    px.composited = true;
  }

  // ---- GRTS's queue (RtProgram) ----
  const RayTask* take(std::uint32_t pe, std::uint64_t cycle) {
    if (ready.empty()) return nullptr;
    if (pes.size() <= pe) pes.resize(pe + 1);
    if (objmem.size() <= pe) objmem.resize(pe + 1);
    PeRun& run = pes[pe];
    if (run.held) throw std::logic_error("RtProgram: a PE took a task before releasing its last");
    run.job = ready.front();
    ready.pop_front();
    run.id = static_cast<std::int64_t>(taken++);
    run.spawned.clear();
    pe_mem = &objmem[pe];
    spawn_to = &run.spawned;
    current = run.id;
    Task t(*this, run.task, run.job.kind);
    switch (run.job.kind) {
      case TaskKind::Primary: run_primary(t, run.job); break;
      case TaskKind::Shadow: run_shadow(t, run.job); break;
      case TaskKind::Reflection:
      case TaskKind::Refraction: run_secondary(t, run.job); break;
      case TaskKind::BackgroundShadow: run_background_shadow(t, run.job); break;
      case TaskKind::Composite: run_composite(t, run.job); break;
    }
    run.held = true;
    if (!run.spawned.empty()) ++pending;
    if (record) ran.push_back({static_cast<std::uint64_t>(run.id), run.job.parent, pe, cycle, kNever, run.job.kind});
    return &run.task;
  }

  void release(std::uint32_t pe, std::uint64_t cycle) {
    if (pes.size() <= pe || !pes[pe].held) throw std::logic_error("RtProgram: release without a task");
    PeRun& run = pes[pe];
    run.held = false;
    if (record) ran[static_cast<std::size_t>(run.id)].released = cycle;
    if (!run.spawned.empty()) {
      for (const Job& j : run.spawned) ready.push_back(j);
      run.spawned.clear();
      --pending;
    }
    if (run.job.kind == TaskKind::BackgroundShadow) {
      BgPixel& px = bg_pixel(run.job.x, run.job.y);
      if (++px.released == k.lights_.size() && px.due) {
        Job c{TaskKind::Composite, run.job.x, run.job.y, 0, 2};
        c.parent = run.id;
        ready.push_back(c);
        --pending;
      }
    }
  }

  bool drained() const { return ready.empty() && pending == 0; }

  static constexpr std::uint64_t kNever = ~std::uint64_t{0};

  // A node's value: its terms in the order the kernel made them.
  glm::dvec3 value(std::int32_t node) const {
    glm::dvec3 out(0.0);
    bool first = true;
    for (const Term& tm : nodes[static_cast<std::size_t>(node)]) {
      if (tm.gate >= 0 && blocked[static_cast<std::size_t>(tm.gate)]) continue;
      const glm::dvec3 v = tm.child >= 0 ? tm.w * value(tm.child) : tm.c;
      if (first) out = v;
      else out += v;
      first = false;
    }
    return out;
  }

  // The frame's image from the results.
  void compose() {
    const auto& maps = k.scene_.maps;
    const int W = maps.width, H = maps.height;
    std::vector<glm::dvec3> lin = k.bg_linear_;
    for (std::size_t i = 0; i < lin.size(); ++i)
      if (pixel_node[i] >= 0) lin[i] = value(pixel_node[i]);
    for (int y = k.shadow_y0_; y <= k.shadow_y1_; ++y)
      for (int x = k.shadow_x0_; x <= k.shadow_x1_; ++x) {
        const BgPixel& px = bg_pixel(x, y);
        if (px.composited) lin[pixel_index(x, y)] *= px.ratio;
      }
    // Pixels no task changed keep the camera image's values exactly (no sRGB round trip).
    f.image = k.scene_.camera_image;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const std::size_t i = pixel_index(x, y);
        if (!object[i] && lin[i] == k.bg_linear_[i]) continue;
        const glm::dvec3 c = lin[i];
        f.image.set(x, y, sm::srgb_encode(static_cast<float>(std::clamp(c.x, 0.0, 1.0))),
                    sm::srgb_encode(static_cast<float>(std::clamp(c.y, 0.0, 1.0))),
                    sm::srgb_encode(static_cast<float>(std::clamp(c.z, 0.0, 1.0))));
      }
  }
};

// ---- setup -----------------------------------------------------------------------------------
RtKernel::RtKernel(const RtScene& scene, const RtKernelParams& p, const PcuParams& pcu,
                   const PpcdParams& ppcd)
    : scene_(scene), p_(p), pcu_(pcu), ppcd_(ppcd) {
  auto bad = [](const std::string& m) { throw std::invalid_argument("RtKernel: " + m); };
  if (p.max_depth < 0 || p.max_depth > 16) bad(fmt::format("max_depth {} not in [0, 16]", p.max_depth));
  if (p.max_lights < 0) bad("max_lights must be >= 0");
  for (const auto& [name, bits] : {std::pair{"setup_bits", p.setup_bits}, std::pair{"shade_bits", p.shade_bits},
                                   std::pair{"march_bits", p.march_bits}})
    if (bits != 0 && (bits < 8 || bits > 64)) bad(fmt::format("{} {} not 0 (the PE's width) or in [8, 64]", name, bits));
  if (p.load_bytes_per_cycle < 1) bad("load_bytes_per_cycle must be >= 1");
  if (p.march_stride_px < 1 || p.march_max_steps < 1 || p.march_refine < 0)
    bad("march stride and steps must be >= 1, refine >= 0");
  if (!(p.march_thickness > 0) || !(p.occlusion_slack >= 0) || !(p.shadow_margin >= 0) ||
      !(p.secondary_tmin > 0))
    bad("march thickness and secondary tmin must be > 0, slack and margin >= 0");
  if (p.banks < 1 || p.bank_word_bytes < 1) bad("banks and bank word must be >= 1");
  const sm::Mesh& mesh = scene.mesh;
  if (mesh.triangles.empty()) bad("the mesh has no triangles");
  if (scene.partition.nodes.empty() || scene.partition.tri_order.size() != mesh.triangle_count())
    bad("the partition does not match the mesh");
  const auto& maps = scene.maps;
  if (scene.camera_image.width != maps.width || scene.camera_image.height != maps.height)
    bad("the camera image is not the maps' size");

  // Lights: brightest first (ties by order), at most max_lights.
  lights_ = scene.processed.lighting.lights;
  std::stable_sort(lights_.begin(), lights_.end(), [](const sm::Light3D& a, const sm::Light3D& b) {
    return max3(a.intensity) > max3(b.intensity);
  });
  if (lights_.size() > static_cast<std::size_t>(p.max_lights))
    lights_.resize(static_cast<std::size_t>(p.max_lights));

  // Background radiance (linear), the ambient shading and the environment.
  bg_linear_.resize(maps.pixels());
  glm::dvec3 env(0.0), amb(0.0);
  std::size_t unlit = 0;
  const auto& lit = scene.processed.lighting.lit;
  for (int y = 0; y < maps.height; ++y)
    for (int x = 0; x < maps.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(maps.width) +
                            static_cast<std::size_t>(x);
      bg_linear_[i] = srgb_to_linear(scene.camera_image.pixel(x, y));
      env += bg_linear_[i];
      if (lit.empty() || lit[i] == 0) {
        amb += glm::dvec3(maps.lighting.at(x, y, 0), maps.lighting.at(x, y, 1), maps.lighting.at(x, y, 2));
        ++unlit;
      }
    }
  environment_ = env / static_cast<double>(maps.pixels());
  ambient_s_ = unlit ? p.ambient * amb / static_cast<double>(unlit) : glm::dvec3(0.0);

  // Smooth vertex normals (area-weighted face normals).
  vnormal_.assign(mesh.positions.size(), glm::dvec3(0.0));
  sm::Bounds b = mesh.bounds();
  for (const auto& tri : mesh.triangles) {
    const glm::dvec3 a(mesh.positions[tri[0]]), bb(mesh.positions[tri[1]]), c(mesh.positions[tri[2]]);
    const glm::dvec3 n = glm::cross(bb - a, c - a);
    for (auto v : tri) vnormal_[v] += n;
  }
  diag_ = glm::length(glm::dvec3(b.size()));
  if (!(diag_ > 0)) bad("the mesh is flat in every direction");

  // Object's screen box.
  const int W = maps.width, H = maps.height;
  glm::dvec2 lo(1e30), hi(-1e30);
  for (const auto& tri : mesh.triangles)
    for (auto v : tri) {
      const glm::dvec3 q(mesh.positions[v]);
      if (q.z >= -1e-6) bad("a vertex of the placed object is not in front of the camera");
      const glm::dvec2 s = sm::project(q, maps.camera, W, H);
      lo = glm::min(lo, s);
      hi = glm::max(hi, s);
    }
  box_x0_ = std::clamp(static_cast<int>(std::floor(lo.x)) - 1, 0, W - 1);
  box_y0_ = std::clamp(static_cast<int>(std::floor(lo.y)) - 1, 0, H - 1);
  box_x1_ = std::clamp(static_cast<int>(std::ceil(hi.x)) + 1, 0, W - 1);
  box_y1_ = std::clamp(static_cast<int>(std::ceil(hi.y)) + 1, 0, H - 1);

  // Background shadow region: the object's box projected from each light onto the floor-like
  // surfaces below it (the floor plane of the maps is not known here: the box's bottom face
  // plane is), clipped to the object's box grown by shadow_margin of its size on each side.
  int sx0 = box_x0_, sy0 = box_y0_, sx1 = box_x1_, sy1 = box_y1_;
  if (p.background_shadows && !lights_.empty()) {
    const glm::dvec3 blo(b.lo), bhi(b.hi);
    const int mx = static_cast<int>(p.shadow_margin * (box_x1_ - box_x0_ + 1));
    const int my = static_cast<int>(p.shadow_margin * (box_y1_ - box_y0_ + 1));
    const int cx0 = std::max(0, box_x0_ - mx), cy0 = std::max(0, box_y0_ - my);
    const int cx1 = std::min(W - 1, box_x1_ + mx), cy1 = std::min(H - 1, box_y1_ + my);
    // Project each box corner from each light along the light's ray until it meets the depth
    // map (a coarse march on the exact maps: the host's estimate of where shadows can fall).
    for (const sm::Light3D& L : lights_)
      for (int c = 0; c < 8; ++c) {
        const glm::dvec3 corner((c & 1) ? bhi.x : blo.x, (c & 2) ? bhi.y : blo.y, (c & 4) ? bhi.z : blo.z);
        const glm::dvec3 dir = glm::normalize(corner - L.position);
        for (double tt = 0; tt < 20.0; tt += 0.02) {
          const glm::dvec3 q = corner + tt * dir;
          if (q.z > -0.05) break;
          const glm::dvec2 s = sm::project(q, maps.camera, W, H);
          const int px = static_cast<int>(std::floor(s.x)), py = static_cast<int>(std::floor(s.y));
          if (px < 0 || py < 0 || px >= W || py >= H) break;
          sx0 = std::min(sx0, std::max(px, cx0));
          sy0 = std::min(sy0, std::max(py, cy0));
          sx1 = std::max(sx1, std::min(px, cx1));
          sy1 = std::max(sy1, std::min(py, cy1));
          if (-q.z >= maps.depth_at(px, py)) break;
        }
      }
  }
  if (p.background_shadows && !lights_.empty()) {
    shadow_x0_ = sx0;
    shadow_y0_ = sy0;
    shadow_x1_ = sx1;
    shadow_y1_ = sy1;
  }

  // The fixed-point frame: the object, the camera, and every background point of the shadow
  // region as the PE reads it (clustered depth), padded.
  glm::dvec3 flo = glm::min(glm::dvec3(b.lo), glm::dvec3(0.0));
  glm::dvec3 fhi = glm::max(glm::dvec3(b.hi), glm::dvec3(0.0));
  if (shadow_x1_ >= shadow_x0_) {
    PamemPath path(ppcd_, scene.processed.maps.pamem.size());
    path.program(scene.processed.maps.program);
    const auto& pm = scene.processed.maps;
    for (int y = shadow_y0_; y <= shadow_y1_; ++y)
      for (int x = shadow_x0_; x <= shadow_x1_; ++x) {
        const auto a = path.address(PaMap::Depth, static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y));
        const auto an = path.address(PaMap::Normal, static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y));
        const double dz = sm::decode_entry(PaMap::Depth, pm.pamem.data() + a.addr, pm.depth_unit).x;
        glm::dvec3 n(sm::decode_entry(PaMap::Normal, pm.pamem.data() + an.addr, pm.depth_unit));
        n = glm::length(n) > 0 ? glm::normalize(n) : glm::dvec3(0, 0, 1);
        const double dp = plane_depth(pm.program, maps, a.cx, a.cy, dz, n, x, y);
        const glm::dvec3 q = dp * maps.camera.ray(x, y, W, H);
        flo = glm::min(flo, q);
        fhi = glm::max(fhi, q);
      }
  }
  const glm::dvec3 pad = 1e-3 * (fhi - flo) + glm::dvec3(1e-6);
  const PcuParams ip = intersection_pcu_params(pcu_);
  frame_ = CoordFrame::from_bounds(flo - pad, fhi + pad, ip.format);

  tris_.reserve(mesh.triangle_count());
  for (const auto& tri : mesh.triangles)
    tris_.push_back(quantize_triangle(frame_, glm::dvec3(mesh.positions[tri[0]]),
                                      glm::dvec3(mesh.positions[tri[1]]), glm::dvec3(mesh.positions[tri[2]])));
  boxes_.reserve(scene.partition.nodes.size());
  for (const BboxNode& n : scene.partition.nodes)
    // TBBOXes grow outward (never reject a hit inside), EBBOXes shrink inward (never skip one).
    boxes_.push_back(quantize_box(frame_, n.box.lo, n.box.hi,
                                  n.kind == BoxKind::Target ? kBoxPadLsb : -kBoxPadLsb));

  if (!p.partitioning) measure_unpartitioned(ip);
}

void RtKernel::measure_unpartitioned(const PcuParams& ip) {
  // The object as the OBJMEM forces it without partitioning: chunks of the file order, each
  // one load of [materials][its box][triangles].
  const sm::Mesh& mesh = scene_.mesh;
  const PartitionParams& pp = scene_.partition_params;
  const std::int64_t cap64 = (pp.objmem_bytes - pp.reserved_bytes - pp.bbox_bytes) / pp.triangle_bytes;
  const auto cap = static_cast<std::size_t>(std::max<std::int64_t>(1, cap64));
  const std::size_t n = mesh.triangle_count();
  struct Chunk {
    std::vector<std::uint32_t> tris;
    FixedBox box;
    std::uint64_t load;
  };
  auto load_cycles = [&](std::int64_t bytes) {
    return p_.segment_load != SegmentLoad::Free
               ? static_cast<std::uint64_t>((bytes + p_.load_bytes_per_cycle - 1) / p_.load_bytes_per_cycle)
               : 0;
  };
  std::vector<Chunk> chunks;
  if (p_.unpartitioned == Unpartitioned::Leaves) {
    // The partitioner's leaves (spatial split), each filled to the OBJMEM's capacity, without
    // the layers above them.
    PartitionParams fill = pp;
    fill.leaf_triangles = static_cast<int>(std::min<std::size_t>(cap, 4096));
    const Partition leaves = partition_mesh(mesh.positions, mesh.triangles, fill);
    for (const Segment& sg : leaves.segments) {
      Chunk c;
      c.tris.assign(leaves.tri_order.begin() + sg.first, leaves.tri_order.begin() + sg.first + sg.count);
      const Aabb& lb = leaves.nodes[static_cast<std::size_t>(sg.leaf)].box;
      c.box = quantize_box(frame_, lb.lo, lb.hi, kBoxPadLsb);
      c.load = load_cycles(pp.reserved_bytes + pp.bbox_bytes + static_cast<std::int64_t>(sg.count) * pp.triangle_bytes);
      chunks.push_back(std::move(c));
    }
  } else {
    for (std::size_t i = 0; i < n; i += cap) {
      const std::size_t cnt = std::min(cap, n - i);
      Chunk c;
      glm::dvec3 lo(1e300), hi(-1e300);
      for (std::size_t j = i; j < i + cnt; ++j) {
        c.tris.push_back(static_cast<std::uint32_t>(j));
        for (auto v : mesh.triangles[j]) {
          lo = glm::min(lo, glm::dvec3(mesh.positions[v]));
          hi = glm::max(hi, glm::dvec3(mesh.positions[v]));
        }
      }
      c.box = quantize_box(frame_, lo, hi);
      c.load = load_cycles(pp.reserved_bytes + pp.bbox_bytes + static_cast<std::int64_t>(cnt) * pp.triangle_bytes);
      chunks.push_back(std::move(c));
    }
  }
  Pcu pc(ip);
  const sm::Bounds b = mesh.bounds();
  if (p_.unpartitioned == Unpartitioned::Flat) {
    // One ray toward the object's centre against every triangle, every chunk loaded.
    const glm::dvec3 centre = 0.5 * (glm::dvec3(b.lo) + glm::dvec3(b.hi));
    FixedRay r = prepare_ray(pc, frame_, glm::dvec3(0.0), centre, 0.0,
                             std::numeric_limits<double>::infinity(), p_.near_threshold_lsb);
    for (const FixedTriangle& t : tris_) flat_cycles_ += tie(pc, r, t).ops.cycles;
    for (const Chunk& c : chunks) flat_loads_ += c.load;
    flat_ties_ = n;
    flat_load_count_ = chunks.size();
    return;
  }
  // Segments / leaves: the mean over a grid of camera rays through the object's box that hit the
  // object's box: every chunk's box tested, the chunks hit (nearer than the closest hit so far)
  // loaded and their triangles tested.
  const auto& maps = scene_.maps;
  const int g = std::max(1, p_.unpartitioned_samples);
  std::uint64_t rays = 0, cycles = 0, bbie_cycles = 0, loads = 0, ties = 0, nloads = 0;
  for (int iy = 0; iy < g; ++iy)
    for (int ix = 0; ix < g; ++ix) {
      const double x = box_x0_ + (box_x1_ - box_x0_ + 1) * (ix + 0.5) / g;
      const double y = box_y0_ + (box_y1_ - box_y0_ + 1) * (iy + 0.5) / g;
      FixedRay r = prepare_ray(pc, frame_, glm::dvec3(0.0), maps.camera.ray(x, y, maps.width, maps.height), 0.0,
                               std::numeric_limits<double>::infinity(), p_.near_threshold_lsb);
      if (!bbie(pc, r, boxes_[0]).hit) continue;
      ++rays;
      for (const Chunk& c : chunks) {
        const BoxHit bh = bbie(pc, r, c.box);
        cycles += bh.ops.cycles;
        bbie_cycles += bh.ops.cycles;
        if (!bh.hit) continue;
        loads += c.load;
        ++nloads;
        for (std::uint32_t j : c.tris) {
          const TriHit th = tie(pc, r, tris_[j]);
          cycles += th.ops.cycles;
          ++ties;
          if (th.hit) r.t_max = th.t_raw;
        }
      }
    }
  if (rays == 0) rays = 1;
  flat_cycles_ = cycles / rays;
  flat_bbie_cycles_ = std::min(flat_cycles_, bbie_cycles / rays);
  flat_loads_ = loads / rays;
  flat_ties_ = ties / rays;
  flat_load_count_ = nloads / rays;
}

RtKernel::~RtKernel() = default;

RtScene make_rt_scene(sm::BackgroundMaps maps, scenes::Image camera_image, const sm::Plane& floor,
                      const sm::Mesh& object, const sm::PlacementParams& place,
                      const sm::ProcessingParams& proc, PartitionParams part, sm::Placement* placement) {
  RtScene s;
  s.processed = sm::process_background(maps, proc);
  if (!s.processed.maps.storage.fits)
    throw tlm::ConfigError(fmt::format("the clustered maps need {} bytes, more than the PAMEM's {}",
                                       s.processed.maps.storage.compressed_bytes, proc.pamem_bytes));
  sm::Placement pl = sm::place_object(object, floor, maps.camera, maps.width, maps.height, place);
  s.mesh = std::move(pl.mesh);
  s.partition = partition_mesh(s.mesh.positions, s.mesh.triangles, part);
  s.partition_params = part;
  s.maps = std::move(maps);
  s.camera_image = std::move(camera_image);
  if (placement) {
    pl.mesh = {};
    *placement = std::move(pl);
  }
  return s;
}

RtFrame RtKernel::render(bool record) const {
  ArrayObjmem mem;
  RtProgram prog(*this, mem, record);
  Workload wl;
  wl.name = "rt";
  std::uint64_t c = 0;
  while (const RayTask* t = prog.take(0, c)) {
    wl.tasks.push_back(*t);
    prog.release(0, ++c);
  }
  RtFrame f = prog.finish();
  f.workload = std::move(wl);
  return f;
}

// ---- the program GRTS's queue runs -------------------------------------------------------------
RtProgram::RtProgram(const RtKernel& kernel, ArrayObjmem& objmem, bool record)
    : frame_(std::make_unique<RtFrame>()) {
  im_ = std::make_unique<RtKernel::Impl>(kernel, record, *frame_, objmem);
}

RtProgram::~RtProgram() = default;

const RayTask* RtProgram::take(std::uint32_t pe, std::uint64_t cycle) {
  return im_->take(pe, cycle);
}

void RtProgram::release(std::uint32_t pe, std::uint64_t cycle) {
  im_->release(pe, cycle);
}

bool RtProgram::drained() const {
  return im_->drained();
}

std::uint64_t RtProgram::taken() const {
  return im_->taken;
}

std::size_t RtProgram::ready() const {
  return im_->ready.size();
}

const std::vector<RtProgram::Ran>& RtProgram::ran() const {
  return im_->ran;
}

RtFrame RtProgram::finish() {
  if (!frame_) throw std::logic_error("RtProgram::finish: called twice");
  if (!im_->drained()) throw std::logic_error("RtProgram::finish: tasks are still queued or held");
  // The last tasks of the PEs may be unreleased: drained says none of them spawned anything.
  im_->compose();
  RtFrame f = std::move(*frame_);
  frame_.reset();
  return f;
}

}  // namespace rtlm::mpbr
