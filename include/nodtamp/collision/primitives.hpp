#pragma once
/// @file primitives.hpp
/// Geometric primitives for scenes (tables, walls, spheres) and their sphere tests:
///   sphere-sphere:  |c_a - c_b| <= r_a + r_b;   sphere-box: |c - clamp(c, box)| <= r, in the box frame.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "nodtamp/common.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::collision {

/// A solid sphere.
struct Sphere {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< world_p_center
  double radius = 0.0;                               ///< metres, > 0
};

/// A solid oriented box: the points world_T_box * x with |x_i| <= half_extents_i.
struct Box {
  se3::Pose world_T_box = se3::Pose::Identity();
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();  ///< metres, > 0 each
};

/// Throws InvalidArgument naming `name` unless the sphere is finite with a positive radius.
inline void require_sphere(const Sphere& s, const std::string& name) {
  if (!s.center.allFinite()) detail::fail(name + ": sphere centre contains NaN or infinite values");
  if (!std::isfinite(s.radius) || !(s.radius > 0.0)) detail::fail(name + ": sphere radius must be positive and finite");
}

/// Throws InvalidArgument naming `name` unless the box has a rigid pose and positive finite half extents.
inline void require_box(const Box& b, const std::string& name) {
  se3::require_pose(b.world_T_box, (name + " box pose").c_str());
  if (!b.half_extents.allFinite() || !(b.half_extents.minCoeff() > 0.0))
    detail::fail(name + ": box half extents must be positive and finite");
}

/// A box prepared for sphere queries: the world-to-box rotation and translation stored once.
struct BoxQuery {
  Eigen::Matrix3d box_R_world;
  Eigen::Vector3d world_p_box;
  Eigen::Vector3d half_extents;

  explicit BoxQuery(const Box& b)
      : box_R_world(b.world_T_box.linear().transpose()),
        world_p_box(b.world_T_box.translation()),
        half_extents(b.half_extents) {}

  /// |c - closest point of the box|^2 <= r^2.
  bool intersects_sphere(const Eigen::Vector3d& world_c, double r) const {
    const Eigen::Vector3d box_c = box_R_world * (world_c - world_p_box);
    const Eigen::Vector3d excess = (box_c.cwiseAbs() - half_extents).cwiseMax(0.0);
    return excess.squaredNorm() <= r * r;
  }
};

}  // namespace nodtamp::collision
