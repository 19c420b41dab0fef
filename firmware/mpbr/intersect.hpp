#pragma once
// The PE's intersection engines (Mobile-PBR JSSC 2025, Sec. IV-B, Fig. 14): the BBOX
// intersection evaluator (BBIE, a slab test) and the triangle mesh intersection evaluator
// (TIE), in the PE's fixed-point width through the PCU model (models/mpbr/pcu.hpp), so a 32-,
// 48- or 64-bit datapath gets exactly that datapath's rounding and saturation; plus the same
// algorithms in double precision as a reference.
//
// Coordinates (docs/mpbr-intersection.md): the host maps the scene into a frame
//   x' = (x - center) * scale,  scale a power of two with |x'| <= 1/2 over the scene bounds
// (which must cover every ray origin, camera included), and directions to d' = d / max|d_i|,
// so |d'_i| <= 1 with one component exactly +-1. Frame t' = t * scale * max|d_i|. The binary
// point leaves kIntBits integer bits (sign included): every intermediate of the TIE below stays
// under 2^(kIntBits - 1) = 64 in magnitude for such inputs, so nothing saturates.
//
// TIE: the watertight formulation (Woop, Benthin, Wald, "Watertight ray/triangle
// intersection", JCGT 2013): shear the triangle into ray space (kz = the largest direction
// component), 2-D edge functions U, V, W at the ray, a hit when they share a sign, det =
// U + V + W, T = U Az + V Bz + W Cz, t = T / det compared with the near-threshold (the paper's
// "t_near against a threshold value"). The edge functions of an edge shared by two triangles
// are exact negations of each other (E(F, S) = rnd(Fx Sy) - rnd(Fy Sx): the neighbour
// subtracts the same two rounded products the other way round, under any rounding mode, and
// the sheared vertices are computed identically), so no ray passes between two triangles. Tie rule for an edge function that is exactly 0 (the ray through an edge or a
// vertex): its sign is taken from the edge function at the ray's point moved by (e, e^2),
// e -> 0+ (rasterisation's top-left rule): sign(dE/dx), or sign(dE/dy) when that is 0. Both
// triangles of an edge see opposite signs, so a ray through a shared edge hits exactly one of
// them when they lie on opposite sides of it in ray space, and a ray through a vertex exactly
// one triangle of a fan around it. det == 0 (a triangle seen edge-on, or degenerate) is a miss.
//
// BBIE: per axis t0 = (lo - o) / d, t1 = (hi - o) / d with 1/d computed once per ray; the box is
// hit when max(t_enter) <= min(t_exit) (+ kTSlackLsb, and against the ray's [t_lo, t_max]). An
// axis with d == 0 (a ray parallel to a slab) tests lo <= o <= hi. An axis whose 1/d does not fit
// the format (|d'| < 2^-(kIntBits-1)) divides (lo - o) / d per slab instead (the divide
// saturates toward the right infinity). Boxes are quantised outward and padded by kBoxPadLsb
// so the fixed-point BBIE never rejects a box a triangle's hit lies in.
#include <array>
#include <cstdint>
#include <optional>

#include <glm/vec3.hpp>

#include "models/mpbr/pcu.hpp"

namespace rtlm::mpbr {

inline constexpr int kIntBits = 7;     // integer bits incl. sign: |values| < 64 (derivation above)
inline constexpr int kBoxPadLsb = 2;   // outward padding of quantised BBOXes
inline constexpr int kTSlackLsb = 4;   // slack of the BBIE interval compare
inline constexpr int kNearThresholdLsb = 16;  // default near-threshold (frame t LSBs; assumed)

// Operations one BBIE/TIE call issued, by PCU cost class, and the PCU cycles they cost.
struct OpCounts {
  std::uint32_t add = 0, sub = 0, mul = 0, mac = 0, div = 0, sqrt = 0, cmp = 0;
  std::uint32_t saturated = 0;  // results that saturated or wrapped (kSaturated)
  std::uint64_t cycles = 0;
  std::uint32_t ops() const { return add + sub + mul + mac + div + sqrt + cmp; }
  OpCounts& operator+=(const OpCounts& o);
};

// The PCU format for intersection at `width` bits: frac = width - kIntBits.
FixedFormat intersection_format(int width, Rounding r = Rounding::NearestEven,
                                Overflow o = Overflow::Saturate);
// `base` with its format replaced by intersection_format(base width, rounding, overflow).
PcuParams intersection_pcu_params(const PcuParams& base);

// The scene frame and fixed-point format (see above).
struct CoordFrame {
  glm::dvec3 center{0.0};
  double scale = 1.0;  // a power of two
  FixedFormat format = intersection_format(64);

  // std::invalid_argument for non-finite or inverted bounds.
  static CoordFrame from_bounds(glm::dvec3 lo, glm::dvec3 hi, const FixedFormat& format);
  // Frame coordinates of a world point; std::out_of_range when outside the frame's bounds
  // (|x'| > 1/2 + 2^-20: the bounds did not cover it).
  glm::dvec3 to_frame(glm::dvec3 p) const;
  std::array<std::int64_t, 3> quantize(glm::dvec3 p) const;
  double lsb() const;  // one LSB in frame units
};

struct FixedTriangle {
  std::array<std::array<std::int64_t, 3>, 3> v{};
};
struct FixedBox {
  std::array<std::int64_t, 3> lo{}, hi{};
};
FixedTriangle quantize_triangle(const CoordFrame& f, glm::dvec3 v0, glm::dvec3 v1, glm::dvec3 v2);
// Floor of lo and ceiling of hi, each padded by pad_lsb.
FixedBox quantize_box(const CoordFrame& f, glm::dvec3 lo, glm::dvec3 hi,
                      int pad_lsb = kBoxPadLsb);

// A ray set up for BBIE/TIE: computed once per ray (ray generation / light transport).
struct FixedRay {
  std::array<std::int64_t, 3> org{}, dir{};  // frame
  std::array<std::int64_t, 3> inv{};         // 1 / dir (meaningful where inv_ok)
  std::array<bool, 3> inv_ok{};
  int kx = 0, ky = 1, kz = 2;                // ray-space axes (winding kept)
  std::int64_t sx = 0, sy = 0, sz = 0;       // shear: dx/dz, dy/dz, 1/dz
  std::int64_t t_lo = 0;                     // max(tmin, near-threshold), frame t
  std::int64_t t_max = 0;                    // frame t (saturated: unbounded)
  double t_world_per_lsb = 0;                // world t of one frame-t LSB
  OpCounts setup;                            // the setup's operations
};

// std::invalid_argument for a non-finite or zero direction, NaN or inverted [tmin, tmax], a
// negative threshold; std::out_of_range for an origin outside the frame; std::invalid_argument
// when the PCU's format is not the frame's.
FixedRay prepare_ray(Pcu& pcu, const CoordFrame& f, glm::dvec3 org, glm::dvec3 dir, double tmin,
                     double tmax, std::int64_t near_threshold_lsb = kNearThresholdLsb);

struct BoxHit {
  bool hit = false;
  std::int64_t t_enter = 0, t_exit = 0;  // frame t, clipped to the ray's interval
  OpCounts ops;
};
BoxHit bbie(Pcu& pcu, const FixedRay& ray, const FixedBox& box);

struct TriHit {
  bool hit = false;
  std::int64_t t_raw = 0, u_raw = 0, v_raw = 0;  // frame t; barycentrics of v1 and v2
  double t = 0, u = 0, v = 0;                    // world t
  OpCounts ops;
};
// Accepts t_lo < t <= ray.t_max. A closest-hit loop lowers ray.t_max to each hit's t_raw.
TriHit tie(Pcu& pcu, const FixedRay& ray, const FixedTriangle& tri);

// ---- double-precision reference (same algorithms, same tie rule, world coordinates) ----
// Cycles of one BBIE and one TIE that hit (their full operation sequence) in `pcu`'s width:
// the partition optimiser's weights (bbox_partition.hpp).
struct UnitCosts {
  std::uint64_t bbie = 0, tie = 0;
};
UnitCosts unit_costs(const PcuParams& pcu);

struct RefBoxHit {
  bool hit = false;
  double t_enter = 0, t_exit = 0;
};
RefBoxHit bbie_reference(glm::dvec3 org, glm::dvec3 dir, glm::dvec3 lo, glm::dvec3 hi,
                         double t_lo, double t_max);
struct RefHit {
  bool hit = false;
  double t = 0, u = 0, v = 0;
};
// Accepts t_lo < t <= t_max.
RefHit tie_reference(glm::dvec3 org, glm::dvec3 dir, glm::dvec3 v0, glm::dvec3 v1, glm::dvec3 v2,
                     double t_lo, double t_max);

}  // namespace rtlm::mpbr
