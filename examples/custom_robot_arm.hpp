#pragma once
// The example arm of examples/custom_robot.cpp: a user's own 4-DOF arm (base yaw, then shoulder, elbow and wrist
// pitch), written against the Robot and SphereRobot concepts only. In a header of its own so that the conformance
// tests (tests/testing/conformance_test.cpp) run nodtamp::testing's suites on it as a user would on theirs.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdlib>
#include <span>
#include <vector>

#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/se3/se3.hpp"

namespace custom_robot {
using nodtamp::se3::Pose;

/// Links: 0 base, 1 shoulder (top of the column), 2 elbow, 3 wrist, 4 tool. Joint 0 turns about the base z axis,
/// joints 1..3 about the y axis of links 1..3; link i+1 = link i * Rot(joint i) * Trans(offset i).
class FourDofArm {
 public:
  using Configuration = Eigen::Matrix<double, 4, 1>;
  static constexpr int kLinks = 5;

  FourDofArm() {
    auto along = [this](int link, Eigen::Vector3d from, Eigen::Vector3d to, int n, double r) {
      for (int k = 0; k < n; ++k) spheres_.push_back({link, from + (to - from) * (k + 0.5) / n, r});
    };
    along(1, {0, 0, -0.20}, {0, 0, -0.05}, 2, 0.05);   // the column, in the shoulder frame
    along(2, {-0.35, 0, 0}, {0, 0, 0}, 5, 0.04);       // upper arm, ending at the elbow
    along(3, {-0.30, 0, 0}, {0, 0, 0}, 5, 0.035);      // forearm, ending at the wrist
    along(4, {-0.10, 0, 0}, {0, 0, 0}, 2, 0.03);       // the tool
  }
  int dof() const { return 4; }
  int num_links() const { return kLinks; }
  Configuration lower_limits() const { return Configuration(-2.9, -1.6, -2.6, -2.0); }
  Configuration upper_limits() const { return Configuration(2.9, 1.6, 2.6, 2.0); }

  void link_poses(const Configuration& q, std::span<Pose> world_T_links) const {
    static const Eigen::Vector3d offsets[4] = {{0, 0, 0.30}, {0.35, 0, 0}, {0.30, 0, 0}, {0.10, 0, 0}};
    Pose T = Pose::Identity();
    world_T_links[0] = T;
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector3d axis = i == 0 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY();
      T = T * Eigen::AngleAxisd(q[i], axis) * Eigen::Translation3d(offsets[i]);
      world_T_links[i + 1] = T;
    }
  }
  Pose tool_pose(const Configuration& q) const {
    std::array<Pose, kLinks> T;
    link_poses(q, T);
    return T[4];
  }
  /// Column i = [a_i x (p_tool - o_i); a_i], a_i the joint axis in the world, o_i a point on it.
  Eigen::Matrix<double, 6, 4> tool_jacobian(const Configuration& q) const {
    std::array<Pose, kLinks> T;
    link_poses(q, T);
    Eigen::Matrix<double, 6, 4> J;
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector3d a = T[i].linear().col(i == 0 ? 2 : 1), o = T[i].translation();
      J.col(i) << a.cross(T[4].translation() - o), a;
    }
    return J;
  }
  Configuration random_configuration(nodtamp::Rng& rng) const {
    return nodtamp::robot::uniform_in_limits(lower_limits(), upper_limits(), rng);
  }
  std::span<const nodtamp::robot::LinkSphere> collision_spheres() const { return spheres_; }
  bool self_collision_excluded(int a, int b) const { return std::abs(a - b) <= 1; }

 private:
  std::vector<nodtamp::robot::LinkSphere> spheres_;
};

static_assert(nodtamp::robot::Robot<FourDofArm>);
static_assert(nodtamp::robot::SphereRobot<FourDofArm>);
}  // namespace custom_robot
