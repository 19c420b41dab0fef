#pragma once
// The pinhole camera of a TRE frame: pixel <-> ray direction, and where the vertical line
// through the eye vanishes on the screen (the point the vertical cuts radiate from).
//
// Screen coordinates (u, v) in pixels: u to the right, v down, (0, 0) the top-left corner of
// the image, pixel (i, j) covers [i, i+1) x [j, j+1) and its centre is (i + 0.5, j + 0.5).
// World frame: see scenes/camera.hpp (x east, y south, z up, map units).
#include <cmath>
#include <optional>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "scenes/camera.hpp"

namespace rtlm::tre {

class View {
 public:
  View() = default;
  View(const scenes::CameraPose& pose, int width, int height, double fov_y_rad)
      : pose_(pose), width_(width), height_(height) {
    const double cy = std::cos(pose.yaw), sy = std::sin(pose.yaw);
    const double cp = std::cos(pose.pitch), sp = std::sin(pose.pitch);
    fwd_ = {cp * cy, cp * sy, sp};
    const glm::dvec3 r0{-sy, cy, 0.0};         // horizontal right (looking east: south)
    const glm::dvec3 u0 = glm::cross(fwd_, r0);  // camera up before roll
    const double cr = std::cos(pose.roll), sr = std::sin(pose.roll);
    right_ = cr * r0 - sr * u0;
    up_ = sr * r0 + cr * u0;
    tan_half_ = std::tan(fov_y_rad / 2.0);
    half_h_ = height / 2.0;
  }

  const scenes::CameraPose& pose() const { return pose_; }
  const glm::dvec3& eye() const { return pose_.eye; }
  int width() const { return width_; }
  int height() const { return height_; }
  const glm::dvec3& forward() const { return fwd_; }
  const glm::dvec3& right() const { return right_; }
  const glm::dvec3& up() const { return up_; }

  // The (unnormalised) direction of the ray through screen point (u, v).
  glm::dvec3 ray(double u, double v) const {
    const double a = (u - width_ / 2.0) / half_h_ * tan_half_;
    const double b = (half_h_ - v) / half_h_ * tan_half_;
    return fwd_ + a * right_ + b * up_;
  }
  glm::dvec3 pixel_ray(int i, int j) const { return glm::normalize(ray(i + 0.5, j + 0.5)); }

  // Where direction `d` lands on the screen; nullopt when it points behind the eye.
  std::optional<glm::dvec2> project(const glm::dvec3& d) const {
    const double depth = glm::dot(d, fwd_);
    if (depth <= 0.0) return std::nullopt;
    const double a = glm::dot(d, right_) / depth / tan_half_;
    const double b = glm::dot(d, up_) / depth / tan_half_;
    return glm::dvec2{width_ / 2.0 + a * half_h_, half_h_ - b * half_h_};
  }

 private:
  scenes::CameraPose pose_;
  int width_ = 0, height_ = 0;
  glm::dvec3 fwd_{1, 0, 0}, right_{0, 1, 0}, up_{0, 0, 1};
  double tan_half_ = 1.0, half_h_ = 1.0;
};

}  // namespace rtlm::tre
