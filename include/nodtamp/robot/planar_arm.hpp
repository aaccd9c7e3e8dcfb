#pragma once
/// @file planar_arm.hpp
/// A minimal model of the Robot and SphereRobot concepts: an N-link planar revolute arm in the world xy plane.
/// It exists to show what a user's robot must provide and to keep every template honest (nothing is Panda-only).

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <vector>

#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::robot {

template <int N>
class PlanarArm {
 public:
  using Configuration = Eigen::Matrix<double, N, 1>;

  /// link_lengths in metres (> 0); joint limits +-limit; spheres_per_link spheres of radius sphere_radius on each link.
  explicit PlanarArm(const std::array<double, N>& link_lengths, double limit = 2.9, int spheres_per_link = 3,
                     double sphere_radius = 0.03)
      : lengths_(link_lengths), limit_(limit) {
    for (double l : lengths_)
      if (!(l > 0.0) || !std::isfinite(l)) detail::fail("PlanarArm link lengths must be positive and finite");
    for (int link = 1; link <= N; ++link)
      for (int s = 0; s < spheres_per_link; ++s) {
        const double x = -lengths_[link - 1] * (s + 0.5) / spheres_per_link;  // along the link, ending at its frame
        spheres_.push_back(LinkSphere{link, Eigen::Vector3d(x, 0.0, 0.0), sphere_radius});
      }
  }

  int dof() const { return N; }
  int num_links() const { return N + 1; }  // base, then the frame at the end of each link
  Configuration lower_limits() const { return Configuration::Constant(-limit_); }
  Configuration upper_limits() const { return Configuration::Constant(limit_); }

  void link_poses(const Configuration& q, std::span<se3::Pose> world_T_links) const {
    se3::Pose T = se3::Pose::Identity();
    world_T_links[0] = T;
    double angle = 0.0;
    for (int i = 0; i < N; ++i) {
      angle += q[i];
      T.translation() += lengths_[i] * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0.0);
      T.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      world_T_links[i + 1] = T;
    }
  }

  se3::Pose tool_pose(const Configuration& q) const {
    std::array<se3::Pose, N + 1> frames;
    link_poses(q, frames);
    return frames[N];
  }

  /// Joint i turns about world z through the end of link i-1: J_i = [z x (p_tool - o_i); z].
  Eigen::Matrix<double, 6, N> tool_jacobian(const Configuration& q) const {
    std::array<se3::Pose, N + 1> frames;
    link_poses(q, frames);
    Eigen::Matrix<double, 6, N> J = Eigen::Matrix<double, 6, N>::Zero();
    const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
    for (int i = 0; i < N; ++i) {
      J.template block<3, 1>(0, i) = z.cross(frames[N].translation() - frames[i].translation());
      J.template block<3, 1>(3, i) = z;
    }
    return J;
  }

  Configuration random_configuration(Rng& rng) const { return uniform_in_limits(lower_limits(), upper_limits(), rng); }

  std::span<const LinkSphere> collision_spheres() const { return spheres_; }
  bool self_collision_excluded(int a, int b) const { return std::abs(a - b) <= 1; }

 private:
  std::array<double, N> lengths_;
  double limit_;
  std::vector<LinkSphere> spheres_;
};

static_assert(Robot<PlanarArm<3>>);
static_assert(SphereRobot<PlanarArm<3>>);

}  // namespace nodtamp::robot
