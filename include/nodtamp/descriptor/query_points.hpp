#pragma once
/// @file query_points.hpp
/// Query-point sets X as NDF builds them (uniform samples in the gripper's bounding box, in the gripper frame;
/// samples around the contact region of a placement frame), placing them by a pose, and the features of a placed
/// set: F(T | P) = (+)_i f(T x_i | P).

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::descriptor {

namespace detail_query {
inline void require_count(int count) {
  if (count < 1) detail::fail("query point count must be >= 1, got " + std::to_string(count));
}
}  // namespace detail_query

/// `count` points uniform in the box center +- half_extents (local frame, e.g. the gripper frame). Seeded.
inline Points box_query_points(const Eigen::Vector3d& half_extents, int count, std::uint64_t seed,
                               const Eigen::Vector3d& center = Eigen::Vector3d::Zero()) {
  detail_query::require_count(count);
  detail::require_finite(half_extents, "half_extents");
  detail::require_finite(center, "center");
  if ((half_extents.array() < 0.0).any()) detail::fail("half_extents must be >= 0");
  Rng rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Points x(3, count);
  for (int i = 0; i < count; ++i)
    for (int a = 0; a < 3; ++a) x(a, i) = center[a] + half_extents[a] * u(rng);
  return x;
}

/// `count` points uniform in the ball |x - center| <= radius (local frame, e.g. around a placement contact). Seeded.
inline Points ball_query_points(double radius, int count, std::uint64_t seed,
                                const Eigen::Vector3d& center = Eigen::Vector3d::Zero()) {
  detail_query::require_count(count);
  if (!(radius > 0.0) || !std::isfinite(radius)) detail::fail("ball radius must be finite and > 0");
  detail::require_finite(center, "center");
  Rng rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Points x(3, count);
  for (int i = 0; i < count; ++i) {
    Eigen::Vector3d v(n(rng), n(rng), n(rng));
    while (v.squaredNorm() < 1e-24) v = Eigen::Vector3d(n(rng), n(rng), n(rng));
    x.col(i) = center + v.normalized() * (radius * std::cbrt(u(rng)));
  }
  return x;
}

/// `count` points N(center, sigma^2 I): denser at the contact, as NDF's placement queries. Seeded.
inline Points gaussian_query_points(double sigma, int count, std::uint64_t seed,
                                    const Eigen::Vector3d& center = Eigen::Vector3d::Zero()) {
  detail_query::require_count(count);
  if (!(sigma > 0.0) || !std::isfinite(sigma)) detail::fail("sigma must be finite and > 0");
  detail::require_finite(center, "center");
  Rng rng(seed);
  std::normal_distribution<double> n(0.0, sigma);
  Points x(3, count);
  for (int i = 0; i < count; ++i)
    for (int a = 0; a < 3; ++a) x(a, i) = center[a] + n(rng);
  return x;
}

/// world_points(:, i) = world_T_local * local_points(:, i).
inline Points place_points(const se3::Pose& world_T_local, const Points& local_points) {
  return (world_T_local.linear() * local_points).colwise() + world_T_local.translation();
}

/// F(T | P): the D x M features of the local query set placed by world_T_local.
template <DescriptorField Field>
Features features_at(const Field& field, const typename Field::Shape& shape, const Points& local_points,
                     const se3::Pose& world_T_local) {
  if (local_points.cols() == 0) detail::fail("query point set is empty");
  se3::require_pose(world_T_local, "world_T_local");
  typename Field::Workspace workspace;
  Features features;
  field.forward(shape, place_points(world_T_local, local_points), features, workspace);
  return features;
}

}  // namespace nodtamp::descriptor
