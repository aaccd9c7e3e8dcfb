#pragma once
/// @file primitives.hpp
/// Geometric primitives for scenes (tables, walls, spheres) and their sphere tests:
///   sphere-sphere:  |c_a - c_b| <= r_a + r_b;   sphere-box: |c - clamp(c, box)| <= r, in the box frame;
///   box-box: no separating axis among the 15 candidates (3 + 3 face normals, 9 edge cross products).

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
  double circumradius;  ///< |half_extents|: the box lies in the ball of this radius about world_p_box

  explicit BoxQuery(const Box& b)
      : box_R_world(b.world_T_box.linear().transpose()),
        world_p_box(b.world_T_box.translation()),
        half_extents(b.half_extents),
        circumradius(b.half_extents.norm()) {}

  /// |c - closest point of the box|^2 <= r^2.
  bool intersects_sphere(const Eigen::Vector3d& world_c, double r) const {
    // Outside the box's circumscribed ball grown by r: a miss, for a few flops instead of a rotation (most
    // sphere-box pairs a planner tests are far apart).
    const Eigen::Vector3d offset = world_c - world_p_box;
    const double reach = r + circumradius;
    if (offset.squaredNorm() > reach * reach) return false;
    const Eigen::Vector3d box_c = box_R_world * offset;
    const Eigen::Vector3d excess = (box_c.cwiseAbs() - half_extents).cwiseMax(0.0);
    return excess.squaredNorm() <= r * r;
  }

  /// |c - closest point of the box| (0 inside): intersects_sphere(c, r) <=> distance(c) <= r.
  double distance(const Eigen::Vector3d& world_c) const {
    const Eigen::Vector3d box_c = box_R_world * (world_c - world_p_box);
    return (box_c.cwiseAbs() - half_extents).cwiseMax(0.0).norm();
  }
};

/// Whether two solid boxes share a point: for every candidate axis L, |L . (c_b - c_a)| <= r_a(L) + r_b(L), with r the
/// box's half projection onto L (the separating axis theorem; Gottschalk, Lin and Manocha's OBB test). Touching
/// boxes intersect. Near-parallel edges give near-zero cross products, padded by a relative epsilon so that they
/// never separate boxes that overlap.
inline bool boxes_intersect(const Box& a, const Box& b) {
  const Eigen::Matrix3d& Ra = a.world_T_box.linear();
  const Eigen::Matrix3d& Rb = b.world_T_box.linear();
  const Eigen::Matrix3d R = Ra.transpose() * Rb;  // b's axes in a's frame
  const Eigen::Vector3d t = Ra.transpose() * (b.world_T_box.translation() - a.world_T_box.translation());
  const Eigen::Matrix3d absR = R.cwiseAbs().array() + 1e-12;
  const Eigen::Vector3d& ea = a.half_extents;
  const Eigen::Vector3d& eb = b.half_extents;
  for (int i = 0; i < 3; ++i)
    if (std::abs(t[i]) > ea[i] + absR.row(i).dot(eb)) return false;
  for (int j = 0; j < 3; ++j)
    if (std::abs(t.dot(R.col(j))) > absR.col(j).dot(ea) + eb[j]) return false;
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double ra = ea[i1] * absR(i2, j) + ea[i2] * absR(i1, j);
      const double rb = eb[j1] * absR(i, j2) + eb[j2] * absR(i, j1);
      if (std::abs(t[i2] * R(i1, j) - t[i1] * R(i2, j)) > ra + rb) return false;
    }
  }
  return true;
}

}  // namespace nodtamp::collision
