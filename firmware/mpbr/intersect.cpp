#include "firmware/mpbr/intersect.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/geometric.hpp>

namespace rtlm::mpbr {

namespace {

// Issues PCU operations and counts them by cost class.
class Ops {
 public:
  Ops(Pcu& pcu, OpCounts& c) : pcu_(pcu), c_(c) {}
  std::int64_t add(std::int64_t a, std::int64_t b) { return take(pcu_.add(a, b), c_.add); }
  std::int64_t sub(std::int64_t a, std::int64_t b) { return take(pcu_.sub(a, b), c_.sub); }
  std::int64_t mul(std::int64_t a, std::int64_t b) { return take(pcu_.mul(a, b), c_.mul); }
  std::int64_t mac(std::int64_t acc, std::int64_t a, std::int64_t b) {
    return take(pcu_.mac(acc, a, b), c_.mac);
  }
  // The quotient and whether it saturated (or divided by zero).
  std::int64_t div(std::int64_t a, std::int64_t b, bool* saturated) {
    const PcuResult r = pcu_.div(a, b);
    *saturated = (r.flags & (kSaturated | kDivByZero)) != 0;
    return take(r, c_.div);
  }
  int cmp(std::int64_t a, std::int64_t b) {
    return static_cast<int>(take(pcu_.cmp(a, b), c_.cmp));
  }

 private:
  std::int64_t take(const PcuResult& r, std::uint32_t& n) {
    ++n;
    c_.cycles += r.cycles;
    if (r.flags & kSaturated) ++c_.saturated;
    return r.value;
  }
  Pcu& pcu_;
  OpCounts& c_;
};

void check_format(const Pcu& pcu, const CoordFrame& f, const char* who) {
  const FixedFormat& a = pcu.format();
  const FixedFormat& b = f.format;
  if (a.width != b.width || a.frac != b.frac || a.rounding != b.rounding ||
      a.overflow != b.overflow)
    throw std::invalid_argument(fmt::format(
        "{}: the PCU's format (width {}, frac {}, {}, {}) is not the frame's (width {}, frac {}, "
        "{}, {}); build the PCU from intersection_pcu_params()",
        who, a.width, a.frac, to_string(a.rounding), to_string(a.overflow), b.width, b.frac,
        to_string(b.rounding), to_string(b.overflow)));
}

bool finite3(glm::dvec3 v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

int sgn(double x) {
  return (x > 0) - (x < 0);
}

// Sign of the edge function E(F, S) = Fx Sy - Fy Sx at the ray's point moved by (e, e^2),
// given its value at the ray (docs: tie rule). 0 only for a degenerate edge through the ray.
int edge_sign_ref(double e, double fx, double fy, double sx, double sy) {
  if (e != 0) return sgn(e);
  const double gx = fy - sy;
  if (gx != 0) return sgn(gx);
  return sgn(sx - fx);
}

}  // namespace

OpCounts& OpCounts::operator+=(const OpCounts& o) {
  add += o.add;
  sub += o.sub;
  mul += o.mul;
  mac += o.mac;
  div += o.div;
  sqrt += o.sqrt;
  cmp += o.cmp;
  saturated += o.saturated;
  cycles += o.cycles;
  return *this;
}

FixedFormat intersection_format(int width, Rounding r, Overflow o) {
  if (width <= kIntBits || width > 64)
    throw std::invalid_argument(fmt::format(
        "intersection_format: width {} must be in [{}, 64] ({} integer bits are needed)", width,
        kIntBits + 1, kIntBits));
  FixedFormat f;
  f.width = width;
  f.frac = width - kIntBits;
  f.rounding = r;
  f.overflow = o;
  return f;
}

PcuParams intersection_pcu_params(const PcuParams& base) {
  PcuParams p = base;
  p.format = intersection_format(base.format.width, base.format.rounding, base.format.overflow);
  return p;
}

CoordFrame CoordFrame::from_bounds(glm::dvec3 lo, glm::dvec3 hi, const FixedFormat& format) {
  if (!finite3(lo) || !finite3(hi))
    throw std::invalid_argument("CoordFrame: the scene bounds are not finite");
  for (int k = 0; k < 3; ++k)
    if (lo[k] > hi[k])
      throw std::invalid_argument(
          fmt::format("CoordFrame: bounds inverted on axis {} ({} > {})", k, lo[k], hi[k]));
  CoordFrame f;
  f.format = format;
  f.center = 0.5 * (lo + hi);
  const glm::dvec3 half = 0.5 * (hi - lo);
  const double h = std::max({half.x, half.y, half.z});
  if (h > 0) {
    // The largest power of two with h * scale <= 1/2.
    int e = 0;
    std::frexp(0.5 / h, &e);  // 0.5 / h = m 2^e, m in [0.5, 1)
    f.scale = std::ldexp(1.0, e - 1);
    while (h * f.scale > 0.5) f.scale *= 0.5;
  }
  return f;
}

glm::dvec3 CoordFrame::to_frame(glm::dvec3 p) const {
  const glm::dvec3 q = (p - center) * scale;
  constexpr double kLimit = 0.5 + 1.0 / (1 << 20);
  if (!finite3(q) || std::fabs(q.x) > kLimit || std::fabs(q.y) > kLimit || std::fabs(q.z) > kLimit)
    throw std::out_of_range(fmt::format(
        "CoordFrame: point ({}, {}, {}) lies outside the frame's bounds (center ({}, {}, {}), "
        "half-extent {}): the bounds must cover every vertex and ray origin",
        p.x, p.y, p.z, center.x, center.y, center.z, 0.5 / scale));
  return q;
}

std::array<std::int64_t, 3> CoordFrame::quantize(glm::dvec3 p) const {
  const glm::dvec3 q = to_frame(p);
  return {format.from_real(q.x), format.from_real(q.y), format.from_real(q.z)};
}

double CoordFrame::lsb() const {
  return std::ldexp(1.0, -format.frac);
}

FixedTriangle quantize_triangle(const CoordFrame& f, glm::dvec3 v0, glm::dvec3 v1, glm::dvec3 v2) {
  return {{f.quantize(v0), f.quantize(v1), f.quantize(v2)}};
}

FixedBox quantize_box(const CoordFrame& f, glm::dvec3 lo, glm::dvec3 hi, int pad_lsb) {
  const glm::dvec3 a = f.to_frame(lo), b = f.to_frame(hi);
  FixedBox box;
  const long double hi_raw = static_cast<long double>(f.format.max_raw());
  const long double lo_raw = static_cast<long double>(f.format.min_raw());
  for (int k = 0; k < 3; ++k) {
    const long double l = std::floor(std::ldexp(static_cast<long double>(a[k]), f.format.frac)) -
                          pad_lsb;
    const long double h = std::ceil(std::ldexp(static_cast<long double>(b[k]), f.format.frac)) +
                          pad_lsb;
    box.lo[k] = static_cast<std::int64_t>(std::clamp(l, lo_raw, hi_raw));
    box.hi[k] = static_cast<std::int64_t>(std::clamp(h, lo_raw, hi_raw));
  }
  return box;
}

FixedRay prepare_ray(Pcu& pcu, const CoordFrame& f, glm::dvec3 org, glm::dvec3 dir, double tmin,
                     double tmax, std::int64_t near_threshold_lsb) {
  check_format(pcu, f, "prepare_ray");
  if (!finite3(dir) || (dir.x == 0 && dir.y == 0 && dir.z == 0))
    throw std::invalid_argument(fmt::format(
        "prepare_ray: direction ({}, {}, {}) must be finite and non-zero", dir.x, dir.y, dir.z));
  if (std::isnan(tmin) || std::isnan(tmax) || tmin > tmax || tmin < 0)
    throw std::invalid_argument(
        fmt::format("prepare_ray: [tmin, tmax] = [{}, {}] must satisfy 0 <= tmin <= tmax", tmin,
                    tmax));
  if (near_threshold_lsb < 0)
    throw std::invalid_argument(
        fmt::format("prepare_ray: near threshold {} LSB must be >= 0", near_threshold_lsb));
  const FixedFormat& fmtx = f.format;
  FixedRay r;
  const double m = std::max({std::fabs(dir.x), std::fabs(dir.y), std::fabs(dir.z)});
  const glm::dvec3 d = dir / m;
  r.org = f.quantize(org);
  for (int k = 0; k < 3; ++k) r.dir[k] = fmtx.from_real(d[k]);
  const double t_scale = f.scale * m;  // frame t per world t
  r.t_world_per_lsb = f.lsb() / t_scale;

  Ops op(pcu, r.setup);
  const std::int64_t one = std::int64_t{1} << fmtx.frac;
  for (int k = 0; k < 3; ++k) {
    if (r.dir[k] == 0) continue;  // parallel to the slab pair: BBIE tests the origin instead
    bool sat = false;
    r.inv[k] = op.div(one, r.dir[k], &sat);
    r.inv_ok[k] = !sat;
  }
  // Ray space: kz the largest |d| (the first on ties), winding kept for d[kz] < 0.
  int kz = 0;
  for (int k = 1; k < 3; ++k)
    if (std::llabs(r.dir[k]) > std::llabs(r.dir[kz])) kz = k;
  r.kz = kz;
  r.kx = (kz + 1) % 3;
  r.ky = (r.kx + 1) % 3;
  if (r.dir[kz] < 0) std::swap(r.kx, r.ky);
  bool sat = false;
  // Stored negated: the shear is x' = x + sx z (one MAC per coordinate).
  r.sx = op.sub(0, op.div(r.dir[r.kx], r.dir[kz], &sat));
  r.sy = op.sub(0, op.div(r.dir[r.ky], r.dir[kz], &sat));
  r.sz = op.div(one, r.dir[kz], &sat);

  r.t_lo = std::max(fmtx.from_real(static_cast<long double>(tmin) * t_scale), near_threshold_lsb);
  r.t_max = fmtx.from_real(static_cast<long double>(tmax) * t_scale);  // saturates for inf
  return r;
}

BoxHit bbie(Pcu& pcu, const FixedRay& ray, const FixedBox& box) {
  BoxHit h;
  Ops op(pcu, h.ops);
  std::int64_t t_enter = ray.t_lo, t_exit = ray.t_max;
  for (int k = 0; k < 3; ++k) {
    if (ray.dir[k] == 0) {
      // Parallel to this slab pair: inside it for every t, or never.
      if (op.cmp(ray.org[k], box.lo[k]) < 0 || op.cmp(ray.org[k], box.hi[k]) > 0) return h;
      continue;
    }
    const std::int64_t dlo = op.sub(box.lo[k], ray.org[k]);
    const std::int64_t dhi = op.sub(box.hi[k], ray.org[k]);
    std::int64_t t0, t1;
    if (ray.inv_ok[k]) {
      t0 = op.mul(dlo, ray.inv[k]);
      t1 = op.mul(dhi, ray.inv[k]);
    } else {
      bool sat = false;
      t0 = op.div(dlo, ray.dir[k], &sat);
      t1 = op.div(dhi, ray.dir[k], &sat);
    }
    if (ray.dir[k] < 0) std::swap(t0, t1);
    if (op.cmp(t0, t_enter) > 0) t_enter = t0;
    if (op.cmp(t1, t_exit) < 0) t_exit = t1;
  }
  h.t_enter = t_enter;
  h.t_exit = t_exit;
  h.hit = op.cmp(t_enter, op.add(t_exit, kTSlackLsb)) <= 0;
  return h;
}

TriHit tie(Pcu& pcu, const FixedRay& ray, const FixedTriangle& tri) {
  TriHit h;
  Ops op(pcu, h.ops);
  const int kx = ray.kx, ky = ray.ky, kz = ray.kz;
  // Vertices relative to the origin, sheared into ray space.
  std::array<std::int64_t, 3> x{}, y{}, z{};
  for (int i = 0; i < 3; ++i) {
    const auto j = static_cast<std::size_t>(i);
    const auto& v = tri.v[j];
    const auto ux = static_cast<std::size_t>(kx), uy = static_cast<std::size_t>(ky),
               uz = static_cast<std::size_t>(kz);
    const std::int64_t rx = op.sub(v[ux], ray.org[ux]);
    const std::int64_t ry = op.sub(v[uy], ray.org[uy]);
    z[j] = op.sub(v[uz], ray.org[uz]);
    x[j] = op.mac(rx, ray.sx, z[j]);
    y[j] = op.mac(ry, ray.sy, z[j]);
  }
  const std::int64_t ax = x[0], ay = y[0], bx = x[1], by = y[1], cx = x[2], cy = y[2];
  // Edge functions: E(F, S) = Fx Sy - Fy Sx; U = E(C, B), V = E(A, C), W = E(B, A).
  const std::int64_t u = op.sub(op.mul(cx, by), op.mul(cy, bx));
  const std::int64_t v = op.sub(op.mul(ax, cy), op.mul(ay, cx));
  const std::int64_t w = op.sub(op.mul(bx, ay), op.mul(by, ax));
  auto edge_sign = [&](std::int64_t e, std::int64_t fx, std::int64_t fy, std::int64_t sx,
                       std::int64_t sy) {
    const int s = op.cmp(e, 0);
    if (s != 0) return s;
    const int g = op.cmp(op.sub(fy, sy), 0);  // dE/dx at the ray
    if (g != 0) return g;
    return op.cmp(op.sub(sx, fx), 0);  // dE/dy
  };
  const int su = edge_sign(u, cx, cy, bx, by);
  const int sv = edge_sign(v, ax, ay, cx, cy);
  if (su == 0 || sv != su) return h;
  const int sw = edge_sign(w, bx, by, ax, ay);
  if (sw != su) return h;
  std::int64_t det = op.add(op.add(u, v), w);
  if (op.cmp(det, 0) == 0) return h;  // seen edge-on or degenerate
  std::array<std::int64_t, 3> zs{};
  for (int i = 0; i < 3; ++i)
    zs[static_cast<std::size_t>(i)] = op.mul(ray.sz, z[static_cast<std::size_t>(i)]);
  std::int64_t t_num = op.mac(op.mac(op.mul(u, zs[0]), v, zs[1]), w, zs[2]);
  std::int64_t vn = v, wn = w;
  if (su < 0) {
    t_num = op.sub(0, t_num);
    det = op.sub(0, det);
    vn = op.sub(0, v);
    wn = op.sub(0, w);
  }
  if (op.cmp(t_num, 0) <= 0) return h;  // behind the origin (t_lo >= 0)
  bool sat = false;
  const std::int64_t t = op.div(t_num, det, &sat);
  if (sat) return h;  // the true hit lies inside the frame: t this large is numerical
  if (op.cmp(t, ray.t_lo) <= 0 || op.cmp(t, ray.t_max) > 0) return h;
  h.hit = true;
  h.t_raw = t;
  h.u_raw = op.div(vn, det, &sat);
  h.v_raw = op.div(wn, det, &sat);
  h.t = static_cast<double>(t) * ray.t_world_per_lsb;
  const double lsb = std::ldexp(1.0, -pcu.format().frac);
  h.u = static_cast<double>(h.u_raw) * lsb;
  h.v = static_cast<double>(h.v_raw) * lsb;
  return h;
}

RefBoxHit bbie_reference(glm::dvec3 org, glm::dvec3 dir, glm::dvec3 lo, glm::dvec3 hi,
                         double t_lo, double t_max) {
  RefBoxHit h;
  double t_enter = t_lo, t_exit = t_max;
  for (int k = 0; k < 3; ++k) {
    if (dir[k] == 0) {
      if (org[k] < lo[k] || org[k] > hi[k]) return h;
      continue;
    }
    const double inv = 1.0 / dir[k];
    double t0 = (lo[k] - org[k]) * inv, t1 = (hi[k] - org[k]) * inv;
    if (inv < 0) std::swap(t0, t1);
    t_enter = std::max(t_enter, t0);
    t_exit = std::min(t_exit, t1);
  }
  h.t_enter = t_enter;
  h.t_exit = t_exit;
  h.hit = t_enter <= t_exit;
  return h;
}

RefHit tie_reference(glm::dvec3 org, glm::dvec3 dir, glm::dvec3 v0, glm::dvec3 v1, glm::dvec3 v2,
                     double t_lo, double t_max) {
  RefHit h;
  int kz = 0;
  for (int k = 1; k < 3; ++k)
    if (std::fabs(dir[k]) > std::fabs(dir[kz])) kz = k;
  int kx = (kz + 1) % 3, ky = (kx + 1) % 3;
  if (dir[kz] < 0) std::swap(kx, ky);
  const double sx = -dir[kx] / dir[kz], sy = -dir[ky] / dir[kz], sz = 1.0 / dir[kz];
  const glm::dvec3 a = v0 - org, b = v1 - org, c = v2 - org;
  const double ax = a[kx] + sx * a[kz], ay = a[ky] + sy * a[kz];
  const double bx = b[kx] + sx * b[kz], by = b[ky] + sy * b[kz];
  const double cx = c[kx] + sx * c[kz], cy = c[ky] + sy * c[kz];
  const double u = cx * by - cy * bx, v = ax * cy - ay * cx, w = bx * ay - by * ax;
  const int su = edge_sign_ref(u, cx, cy, bx, by);
  if (su == 0 || edge_sign_ref(v, ax, ay, cx, cy) != su || edge_sign_ref(w, bx, by, ax, ay) != su)
    return h;
  const double det = u + v + w;
  if (det == 0) return h;
  const double t_num = u * (sz * a[kz]) + v * (sz * b[kz]) + w * (sz * c[kz]);
  const double t = t_num / det;
  if (!(t > t_lo) || !(t <= t_max)) return h;
  h.hit = true;
  h.t = t;
  h.u = v / det;
  h.v = w / det;
  return h;
}

UnitCosts unit_costs(const PcuParams& base) {
  const PcuParams ip = intersection_pcu_params(base);
  Pcu pcu(ip);
  const CoordFrame f = CoordFrame::from_bounds(glm::dvec3(-1.0), glm::dvec3(1.0), ip.format);
  const FixedRay r = prepare_ray(pcu, f, glm::dvec3(0.1, 0.2, -0.9), glm::normalize(glm::dvec3(0.05, -0.1, 1.0)),
                                 0.0, 10.0, kNearThresholdLsb);
  UnitCosts c;
  c.bbie = bbie(pcu, r, quantize_box(f, glm::dvec3(-0.5), glm::dvec3(0.5))).ops.cycles;
  c.tie = tie(pcu, r, quantize_triangle(f, glm::dvec3(-0.5, -0.5, 0.0), glm::dvec3(0.6, -0.4, 0.0),
                                        glm::dvec3(0.0, 0.6, 0.0)))
              .ops.cycles;
  return c;
}

}  // namespace rtlm::mpbr
