#pragma once
// Robots used only by the tests: a dynamic-size wrapper shows that the concept also takes Eigen::VectorXd.
#include "nodtamp/robot/planar_arm.hpp"

namespace nodtamp::test_robots {

/// PlanarArm<3> behind a dynamic-size Configuration (Eigen::VectorXd), as a user's runtime-loaded arm would be.
class DynamicPlanarArm {
 public:
  using Configuration = Eigen::VectorXd;
  DynamicPlanarArm() : arm_({0.4, 0.3, 0.2}) {}
  int dof() const { return 3; }
  int num_links() const { return arm_.num_links(); }
  Configuration lower_limits() const { return arm_.lower_limits(); }
  Configuration upper_limits() const { return arm_.upper_limits(); }
  void link_poses(const Configuration& q, std::span<se3::Pose> out) const { arm_.link_poses(fixed(q), out); }
  se3::Pose tool_pose(const Configuration& q) const { return arm_.tool_pose(fixed(q)); }
  Eigen::Matrix<double, 6, Eigen::Dynamic> tool_jacobian(const Configuration& q) const {
    return arm_.tool_jacobian(fixed(q));
  }
  Configuration random_configuration(Rng& rng) const { return arm_.random_configuration(rng); }

 private:
  static robot::PlanarArm<3>::Configuration fixed(const Configuration& q) {
    if (q.size() != 3) detail::fail("DynamicPlanarArm configuration must have 3 joints");
    return q;
  }
  robot::PlanarArm<3> arm_;
};
static_assert(robot::Robot<DynamicPlanarArm>);

}  // namespace nodtamp::test_robots
