// Forward kinematics against independent values, Jacobians against finite differences, for every arm.
#include <gtest/gtest.h>

#include "nodtamp/robot.hpp"
#include "test_robots.hpp"

namespace {

using namespace nodtamp;
using robot::PandaArm;

TEST(Panda, FlangeAndTcpAtZero) {
  // By hand from the DH table at q = 0: the d offsets 0.333 + 0.316 + 0.384 stack along world z; alpha_4 = +pi/2
  // and alpha_5 = -pi/2 cancel, so a_4 = +0.0825 and a_5 = -0.0825 cancel along x; alpha_6 = alpha_7 = +pi/2
  // turn z down, so a_7 = 0.088 lies along +x and the flange offset 0.107 points down: flange at
  // (0.088, 0, 0.333 + 0.316 + 0.384 - 0.107 = 0.926), axes x = +x, y = -y, z = -z.
  const PandaArm arm;
  const PandaArm::Configuration q = PandaArm::Configuration::Zero();
  const se3::Pose flange = arm.flange_pose(q);
  EXPECT_LT((flange.translation() - Eigen::Vector3d(0.088, 0.0, 0.926)).norm(), 1e-12);
  EXPECT_LT((flange.linear() - Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix()).norm(), 1e-12);
  // The TCP is 0.1034 further along the (downward) hand z axis; the hand's -pi/4 turn about z keeps z.
  const se3::Pose tcp = arm.tool_pose(q);
  EXPECT_LT((tcp.translation() - Eigen::Vector3d(0.088, 0.0, 0.926 - 0.1034)).norm(), 1e-12);
  const double c = std::cos(-std::numbers::pi / 4), s = std::sin(-std::numbers::pi / 4);
  EXPECT_LT((tcp.linear().col(0) - Eigen::Vector3d(c, -s, 0)).norm(), 1e-12);
}

TEST(Panda, TcpAtReadyMatchesPublishedValue) {
  // Franka's ready pose puts the TCP (its default end effector) at about (0.307, 0, 0.487), pointing down.
  const PandaArm arm;
  const se3::Pose tcp = arm.tool_pose(PandaArm::ready());
  EXPECT_NEAR(tcp.translation().x(), 0.307, 1e-3);
  EXPECT_NEAR(tcp.translation().y(), 0.0, 1e-3);
  EXPECT_NEAR(tcp.translation().z(), 0.487, 1e-3);
  EXPECT_NEAR(tcp.linear().col(2).z(), -1.0, 1e-3);
}

TEST(Panda, FkMatchesIndependentDhComposition) {
  // The same DH table composed with Eigen's own primitives: a second code path for every link.
  const double pi = std::numbers::pi;
  const double a[7] = {0, 0, 0, 0.0825, -0.0825, 0, 0.088};
  const double alpha[7] = {0, -pi / 2, pi / 2, pi / 2, -pi / 2, pi / 2, pi / 2};
  const double d[7] = {0.333, 0, 0.316, 0, 0.384, 0, 0};
  const PandaArm arm;
  Rng rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    const PandaArm::Configuration q = arm.random_configuration(rng);
    std::array<se3::Pose, PandaArm::kNumLinks> links;
    arm.link_poses(q, links);
    Eigen::Affine3d T = Eigen::Affine3d::Identity();
    for (int i = 0; i < 7; ++i) {
      T = T * Eigen::AngleAxisd(alpha[i], Eigen::Vector3d::UnitX()) * Eigen::Translation3d(a[i], 0, 0) *
          Eigen::AngleAxisd(q[i], Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(0, 0, d[i]);
      EXPECT_LT((links[i + 1].matrix() - T.matrix()).norm(), 1e-12);
    }
    T = T * Eigen::Translation3d(0, 0, 0.107) * Eigen::AngleAxisd(-pi / 4, Eigen::Vector3d::UnitZ());
    EXPECT_LT((links[PandaArm::kHand].matrix() - T.matrix()).norm(), 1e-12);
    EXPECT_LT((arm.tool_pose(q).matrix() - (T * Eigen::Translation3d(0, 0, 0.1034)).matrix()).norm(), 1e-12);
    // Fingers sit 0.0584 along the hand z axis, each half the opening to either side along hand y.
    const Eigen::Vector3d left = T * Eigen::Vector3d(0, 0.04, 0.0584), right = T * Eigen::Vector3d(0, -0.04, 0.0584);
    EXPECT_LT((links[PandaArm::kLeftFinger].translation() - left).norm(), 1e-12);
    EXPECT_LT((links[PandaArm::kRightFinger].translation() - right).norm(), 1e-12);
  }
}

TEST(Panda, BaseTransformAndFingerOpening) {
  Rng rng(12);
  const se3::Pose world_T_base = se3::random_pose(rng);
  const PandaArm at_origin, placed(world_T_base, 0.02);
  const PandaArm::Configuration q = at_origin.random_configuration(rng);
  EXPECT_LT((placed.tool_pose(q).matrix() - (world_T_base * at_origin.tool_pose(q)).matrix()).norm(), 1e-12);
  std::array<se3::Pose, PandaArm::kNumLinks> links;
  placed.link_poses(q, links);
  EXPECT_NEAR((links[PandaArm::kLeftFinger].translation() - links[PandaArm::kRightFinger].translation()).norm(), 0.02,
              1e-12);
  EXPECT_EQ(at_origin.collision_spheres().size(), 59u);
  EXPECT_THROW(PandaArm(se3::Pose::Identity(), 0.09), InvalidArgument);
  EXPECT_THROW(PandaArm(se3::Pose::Identity(), std::nan("")), InvalidArgument);
  PandaArm arm;
  EXPECT_THROW(arm.set_finger_opening(-0.01), InvalidArgument);
}

// Jacobian check shared by every arm: central differences of position, log of the rotation change.
template <class R>
void check_jacobian(const R& arm, int trials, std::uint64_t seed) {
  Rng rng(seed);
  const double h = 1e-6;
  for (int trial = 0; trial < trials; ++trial) {
    const typename R::Configuration q = arm.random_configuration(rng);
    const Eigen::Matrix<double, 6, Eigen::Dynamic> J = arm.tool_jacobian(q);
    ASSERT_EQ(J.cols(), arm.dof());
    for (int j = 0; j < arm.dof(); ++j) {
      typename R::Configuration qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      const se3::Pose Tp = arm.tool_pose(qp), Tm = arm.tool_pose(qm);
      const Eigen::Vector3d v = (Tp.translation() - Tm.translation()) / (2 * h);
      const Eigen::Vector3d w = so3::log(Tp.linear() * Tm.linear().transpose()) / (2 * h);
      EXPECT_LT((v - J.template block<3, 1>(0, j)).norm(), 1e-6) << "joint " << j;
      EXPECT_LT((w - J.template block<3, 1>(3, j)).norm(), 1e-6) << "joint " << j;
    }
  }
}

TEST(Jacobian, PandaMatchesFiniteDifferences) { check_jacobian(PandaArm(), 100, 13); }
TEST(Jacobian, PandaOnAMovedBaseMatchesFiniteDifferences) {
  Rng rng(14);
  check_jacobian(PandaArm(se3::random_pose(rng)), 20, 15);
}
TEST(Jacobian, PlanarArmMatchesFiniteDifferences) { check_jacobian(robot::PlanarArm<3>({0.5, 0.4, 0.3}), 100, 16); }
TEST(Jacobian, DynamicSizeArmMatchesFiniteDifferences) { check_jacobian(test_robots::DynamicPlanarArm(), 50, 17); }

TEST(PlanarArm, FkByHand) {
  const robot::PlanarArm<3> arm({0.5, 0.4, 0.3});
  robot::PlanarArm<3>::Configuration q(std::numbers::pi / 2, -std::numbers::pi / 2, 0.0);
  // Up 0.5, then right 0.4 + 0.3.
  EXPECT_LT((arm.tool_pose(q).translation() - Eigen::Vector3d(0.7, 0.5, 0.0)).norm(), 1e-12);
  EXPECT_THROW(robot::PlanarArm<2>({0.5, -0.1}), InvalidArgument);
}

TEST(Configuration, RandomSamplesStayWithinLimits) {
  const PandaArm arm;
  Rng rng(18);
  for (int i = 0; i < 1000; ++i) {
    const auto q = arm.random_configuration(rng);
    EXPECT_TRUE((q.array() >= arm.lower_limits().array()).all() && (q.array() <= arm.upper_limits().array()).all());
  }
}

TEST(Configuration, BadConfigurationsGetClearErrors) {
  const PandaArm arm;
  PandaArm::Configuration q = PandaArm::ready();
  EXPECT_NO_THROW(robot::require_configuration(arm, q, "q"));
  q[3] = 0.5;  // joint 4 must stay below -0.0698
  try {
    robot::require_configuration(arm, q, "start configuration");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("start configuration joint 3"), std::string::npos) << e.what();
  }
  q = PandaArm::ready();
  q[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(robot::require_configuration(arm, q, "q"), InvalidArgument);
  const test_robots::DynamicPlanarArm dyn;
  try {
    robot::require_configuration(dyn, Eigen::VectorXd::Zero(5), "goal");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("has 5 joints, the robot has 3"), std::string::npos) << e.what();
  }
}

}  // namespace
