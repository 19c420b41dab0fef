#pragma once
// The TRE's intersection search along one vertical cut.
//
// All rays of a cut share the eye and the horizontal direction h; a ray differs only in its
// slope m (rise per map unit of horizontal travel): z(s) = eye.z + m s at horizontal distance s.
// Over the triangulated height field (cell (x, y) split along the diagonal from (x+1, y) to
// (x, y+1), the surface Embree's grid geometry builds), the terrain profile under the ground
// line E + s h is piecewise linear, with a break wherever the line crosses a grid line x = i,
// y = j or a diagonal x + y = k. CutWalker enumerates those pieces ("segments") in order; on
// each, ray minus terrain is linear, so the first sign change is the exact first hit.
//
// Vertical ray coherence: rays taken bottom to top have growing slopes, so a ray's hit is never
// nearer than the previous ray's (it is above the previous ray everywhere beyond the eye);
// each ray resumes the walk at the segment of the last hit. The footprint (which texels a cut
// needs) is computed with the same walker, so the march can only touch fetched texels.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace rtlm::tre {

class CutWalker {
 public:
  CutWalker() = default;
  // The ground line from (ex, ey) along unit (hx, hy) up to horizontal distance `limit`.
  CutWalker(float ex, float ey, float hx, float hy, float limit)
      : ex_(ex), ey_(ey), hx_(hx), hy_(hy), limit_(limit) {
    init(x_, ex, hx);
    init(y_, ey, hy);
    init(d_, ex + ey, hx + hy);
    s0_ = 0.0f;
    settle();
  }

  bool done() const { return s0_ >= limit_; }
  float s0() const { return s0_; }  // segment start
  float s1() const { return s1_; }  // segment end
  int cx() const { return cx_; }
  int cy() const { return cy_; }
  int tri() const { return tri_; }  // 0: below the diagonal (fx + fy < 1), 1: above
  float hx() const { return hx_; }
  float hy() const { return hy_; }
  float ex() const { return ex_; }
  float ey() const { return ey_; }
  float limit() const { return limit_; }

  // To the next segment.
  void next() {
    s0_ = s1_;
    advance(x_, s0_, ex_, hx_);
    advance(y_, s0_, ey_, hy_);
    advance(d_, s0_, ex_ + ey_, hx_ + hy_);
    settle();
  }

 private:
  struct Family {
    float next_s = std::numeric_limits<float>::infinity();
    int line = 0;  // the next line's integer
    int step = 0;  // +1 / -1 / 0 (parallel)
  };
  static void init(Family& f, float origin, float rate) {
    if (rate > 0.0f) {
      f.step = 1;
      f.line = static_cast<int>(std::floor(origin)) + 1;
    } else if (rate < 0.0f) {
      f.step = -1;
      f.line = static_cast<int>(std::ceil(origin)) - 1;
    } else {
      f.step = 0;
      return;
    }
    f.next_s = (static_cast<float>(f.line) - origin) / rate;
  }
  static void advance(Family& f, float s, float origin, float rate) {
    while (f.step != 0 && f.next_s <= s) {
      f.line += f.step;
      f.next_s = (static_cast<float>(f.line) - origin) / rate;
    }
  }
  void settle() {
    s1_ = std::min({x_.next_s, y_.next_s, d_.next_s, limit_});
    const float mid = 0.5f * (s0_ + s1_);
    const float px = ex_ + mid * hx_, py = ey_ + mid * hy_;
    cx_ = static_cast<int>(std::floor(px));
    cy_ = static_cast<int>(std::floor(py));
    tri_ = (px - static_cast<float>(cx_)) + (py - static_cast<float>(cy_)) > 1.0f ? 1 : 0;
  }

  float ex_ = 0, ey_ = 0, hx_ = 1, hy_ = 0, limit_ = 0;
  Family x_, y_, d_;
  float s0_ = 0, s1_ = 0;
  int cx_ = 0, cy_ = 0, tri_ = 0;
};

struct MarchHit {
  bool hit = false;
  float s = 0;  // horizontal distance of the hit
  float z = 0;  // its height (map units)
  int cx = 0, cy = 0, tri = -1;
};

// Marches rays of growing slope along one cut. `fetch(x, y)` returns a texel's height in map
// units (float) and is called only for the corners of cells the walker visits.
template <class Height>
class CutMarcher {
 public:
  CutMarcher(const Height& height, float ex, float ey, float ez, float hx, float hy, float limit)
      : height_(height), w_(ex, ey, hx, hy, limit), ez_(ez) {}

  // The first hit of the ray with slope m at or beyond the last hit. `segments` counts the
  // segments examined (the lockstep iterations of the SPU code). A miss leaves the walker at
  // the end (every later, steeper ray misses too).
  MarchHit march(float m, std::uint64_t& segments) {
    MarchHit r;
    while (!w_.done()) {
      load_cell();
      const float a = std::max(from_, w_.s0());
      const float b = w_.s1();
      const float fa = ez_ + m * a - surface(a);
      const float fb = ez_ + m * b - surface(b);
      ++segments;
      if (fa <= 0.0f || fb <= 0.0f) {
        const float s = fa <= 0.0f ? a : a + (b - a) * (fa / (fa - fb));
        r.hit = true;
        r.s = s;
        r.z = ez_ + m * s;
        r.cx = w_.cx();
        r.cy = w_.cy();
        r.tri = w_.tri();
        from_ = s;
        return r;
      }
      w_.next();
      ++index_;
    }
    from_ = w_.limit();
    return r;
  }
  bool exhausted() const { return w_.done(); }
  // How many segments the walk has passed (the lockstep position).
  std::uint64_t segment_index() const { return index_; }
  const CutWalker& walker() const { return w_; }

 private:
  void load_cell() {
    if (w_.cx() == lcx_ && w_.cy() == lcy_) return;
    lcx_ = w_.cx();
    lcy_ = w_.cy();
    h00_ = height_(lcx_, lcy_);
    h10_ = height_(lcx_ + 1, lcy_);
    h01_ = height_(lcx_, lcy_ + 1);
    h11_ = height_(lcx_ + 1, lcy_ + 1);
  }
  // The plane of the walker's current triangle at horizontal distance s.
  float surface(float s) const {
    const float fx = w_.ex() + s * w_.hx() - static_cast<float>(lcx_);
    const float fy = w_.ey() + s * w_.hy() - static_cast<float>(lcy_);
    if (w_.tri() == 0) return h00_ + fx * (h10_ - h00_) + fy * (h01_ - h00_);
    return h11_ + (1.0f - fx) * (h01_ - h11_) + (1.0f - fy) * (h10_ - h11_);
  }

  const Height& height_;
  CutWalker w_;
  float ez_;
  float from_ = 0.0f;
  std::uint64_t index_ = 0;
  int lcx_ = std::numeric_limits<int>::min(), lcy_ = 0;
  float h00_ = 0, h10_ = 0, h01_ = 0, h11_ = 0;
};

}  // namespace rtlm::tre
