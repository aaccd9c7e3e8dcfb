#pragma once
/// @file depth_camera.hpp
/// A pinhole depth camera: its pose, image size, vertical field of view and range. Pixel (u, v) looks along
/// world_T_camera.linear() * [(u + 0.5 - cx) / f, (v + 0.5 - cy) / f, 1] with f = height / (2 tan(fov / 2)),
/// (cx, cy) = (width / 2, height / 2); camera frame: z along the optical axis, x right, y down. A point's depth is
/// its camera-frame z; the camera returns depths in [min_range, max_range].
/// project(pixel_direction(u, v) * t + origin) = (u + 0.5, v + 0.5, t) for every t > 0 (the two are inverse).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <optional>
#include <string>

#include "nodtamp/common.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::perception {

struct DepthCamera {
  se3::Pose world_T_camera = se3::Pose::Identity();
  int width = 160;
  int height = 120;
  double vertical_fov = 0.9;  ///< radians
  double min_range = 0.0;     ///< metres (depth); nearer surfaces return nothing
  double max_range = 3.0;     ///< metres (along the ray); farther hits are dropped

  double focal_px() const { return 0.5 * height / std::tan(0.5 * vertical_fov); }

  /// The world-frame direction of pixel (u, v)'s centre ray, scaled so that its camera-frame z is 1.
  Eigen::Vector3d pixel_direction(int u, int v) const {
    const double f = focal_px();
    return world_T_camera.linear() * Eigen::Vector3d((u + 0.5 - 0.5 * width) / f, (v + 0.5 - 0.5 * height) / f, 1.0);
  }

  /// Image coordinates (continuous: pixel (u, v) spans [u, u + 1) x [v, v + 1)) and depth of a world point, or
  /// nullopt when it lies behind the camera or outside the image.
  std::optional<Eigen::Vector3d> project(const Eigen::Vector3d& world_point) const {
    return project_camera_point(world_T_camera.inverse() * world_point);
  }
  /// project() of a point given in the camera frame (callers projecting many points invert the pose once).
  std::optional<Eigen::Vector3d> project_camera_point(const Eigen::Vector3d& p) const {
    if (!(p.z() > 1e-9)) return std::nullopt;
    const double f = focal_px();
    const double x = f * p.x() / p.z() + 0.5 * width, y = f * p.y() / p.z() + 0.5 * height;
    if (!(x >= 0.0 && x < width && y >= 0.0 && y < height)) return std::nullopt;
    return Eigen::Vector3d(x, y, p.z());
  }

  /// A camera at `eye` looking at `target`, image "up" as close to `up` as possible.
  static DepthCamera look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                             const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ(), int width = 160, int height = 120) {
    const Eigen::Vector3d z = (target - eye).normalized();
    Eigen::Vector3d x = z.cross(up);
    if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitX());
    x.normalize();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;
    R << x, y, z;
    DepthCamera c;
    c.world_T_camera = se3::make_pose(R, eye);
    c.width = width;
    c.height = height;
    return c;
  }
};

/// Throws InvalidArgument naming `where` unless the camera is usable.
inline void validate(const DepthCamera& c, const std::string& where) {
  if (c.width <= 0 || c.height <= 0) detail::fail(where + ": width and height must be > 0");
  if (!(c.vertical_fov > 0.0 && c.vertical_fov < 3.0)) detail::fail(where + ": vertical_fov must lie in (0, 3) rad");
  if (!(c.min_range >= 0.0 && c.min_range < c.max_range) || !std::isfinite(c.max_range))
    detail::fail(where + ": the range must satisfy 0 <= min_range < max_range < infinity");
  se3::require_pose(c.world_T_camera, (where + " pose").c_str());
}

}  // namespace nodtamp::perception
