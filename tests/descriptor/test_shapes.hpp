#pragma once
// Test-only procedural shapes: a "cylinder with a handle" (an open cup: outer and inner wall, rim, bottom, a
// half-torus handle on +x), sampled by area with Gaussian noise, in its own object frame (bottom at z = 0,
// axis +z). Used by the descriptor and optimize tests until the reference world's mug family exists.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>

#include "nodtamp/common.hpp"

namespace nodtamp::test {

struct CupParams {
  double radius = 0.04;         // outer radius of the body
  double height = 0.10;
  double wall = 0.005;          // wall and bottom thickness
  double handle_major = 0.025;  // half-torus radius (distance from the wall to the middle of the handle tube)
  double handle_minor = 0.006;  // tube radius
  double handle_center_z = 0.05;

  // The outermost point of the handle: where a side (handle) grasp sits.
  Eigen::Vector3d handle_apex() const { return {radius + handle_major, 0.0, handle_center_z}; }
  // The rim point opposite the handle: where a top (rim) grasp sits.
  Eigen::Vector3d rim_point() const { return {-(radius - 0.5 * wall), 0.0, height}; }
  double rim_radius() const { return radius - 0.5 * wall; }
};

/// A seeded point cloud of the cup, `count` points with N(0, noise^2) noise per coordinate.
inline Eigen::Matrix3Xd sample_cup(const CupParams& c, int count, std::uint64_t seed, double noise = 0.0) {
  Rng rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  const double pi = std::numbers::pi;
  const double ri = c.radius - c.wall;
  const double areas[6] = {
      2 * pi * c.radius * c.height,                    // outer wall
      2 * pi * ri * (c.height - c.wall),               // inner wall
      pi * (c.radius * c.radius - ri * ri),            // rim
      pi * c.radius * c.radius,                        // outer bottom
      pi * ri * ri,                                    // inner bottom
      2 * pi * c.handle_minor * pi * c.handle_major};  // half torus
  double total = 0;
  for (double a : areas) total += a;
  Eigen::Matrix3Xd pts(3, count);
  for (int i = 0; i < count; ++i) {
    double pick = u(rng) * total;
    int part = 0;
    while (part < 5 && pick > areas[part]) pick -= areas[part++];
    const double th = 2 * pi * u(rng);
    Eigen::Vector3d p;
    switch (part) {
      case 0: p = {c.radius * std::cos(th), c.radius * std::sin(th), c.height * u(rng)}; break;
      case 1: p = {ri * std::cos(th), ri * std::sin(th), c.wall + (c.height - c.wall) * u(rng)}; break;
      case 2: {
        const double r = std::sqrt(ri * ri + (c.radius * c.radius - ri * ri) * u(rng));
        p = {r * std::cos(th), r * std::sin(th), c.height};
        break;
      }
      case 3: {
        const double r = c.radius * std::sqrt(u(rng));
        p = {r * std::cos(th), r * std::sin(th), 0.0};
        break;
      }
      case 4: {
        const double r = ri * std::sqrt(u(rng));
        p = {r * std::cos(th), r * std::sin(th), c.wall};
        break;
      }
      default: {
        const double a = -0.5 * pi + pi * u(rng);  // along the handle
        const double v = 2 * pi * u(rng);          // around the tube
        const Eigen::Vector3d radial(std::cos(a), 0.0, std::sin(a));
        const Eigen::Vector3d centre = Eigen::Vector3d(c.radius, 0.0, c.handle_center_z) + c.handle_major * radial;
        p = centre + c.handle_minor * (std::cos(v) * radial + std::sin(v) * Eigen::Vector3d::UnitY());
        break;
      }
    }
    pts.col(i) = p + noise * Eigen::Vector3d(n(rng), n(rng), n(rng));
  }
  return pts;
}

/// world_points = world_T_object * object_points.
inline Eigen::Matrix3Xd transform(const Eigen::Isometry3d& T, const Eigen::Matrix3Xd& p) {
  return (T.linear() * p).colwise() + T.translation();
}

}  // namespace nodtamp::test
