// Resolved-rate line following: reachable lines are followed without joint jumps, lines the arm cannot follow stop
// with a reason, limits are honoured, bad input is refused; for the Panda and for a planar arm.
#include <gtest/gtest.h>

#include <numbers>

#include "nodtamp/robot.hpp"
#include "test_robots.hpp"

namespace {

using namespace nodtamp;
using robot::LineFollowingSettings;
using robot::LineFollowingStatus;
using robot::PandaArm;

std::vector<se3::Pose> line(const se3::Pose& from, const se3::Pose& to, int steps) {
  std::vector<se3::Pose> out;
  for (int i = 1; i <= steps; ++i) out.push_back(se3::interpolate_line(from, to, static_cast<double>(i) / steps));
  return out;
}

// Random short lines from random configurations away from the limits: most are followed, every followed path stays
// near the line, ends on the last pose, moves the joints by small steps and stays within the limits.
TEST(LineFollowing, FollowsReachableLinesWithoutJumps) {
  const PandaArm arm;
  Rng rng(31);
  const LineFollowingSettings settings;
  int followed = 0;
  const int trials = 60;
  for (int i = 0; i < trials; ++i) {
    PandaArm::Configuration q = arm.random_configuration(rng);
    q = 0.5 * (q + 0.5 * (arm.lower_limits() + arm.upper_limits()));  // away from the limits
    const se3::Pose from = arm.tool_pose(q);
    se3::Tangent xi = se3::Tangent::Random();
    xi.head<3>() *= 0.08;  // up to ~14 cm and ~0.9 rad
    xi.tail<3>() *= 0.5;
    const se3::Pose to = se3::make_pose(from.linear() * so3::exp(xi.tail<3>()), from.translation() + xi.head<3>());
    const auto waypoints = line(from, to, 20);
    const auto r = robot::follow_poses(arm, q, std::span<const se3::Pose>(waypoints), settings);
    if (!r.followed()) {
      EXPECT_FALSE(r.message.empty());
      EXPECT_LT(r.waypoints_reached, waypoints.size());
      continue;
    }
    ++followed;
    ASSERT_EQ(r.path.size(), waypoints.size());
    EXPECT_LE(r.max_position_error, settings.max_deviation);
    const auto end = se3::distance(arm.tool_pose(r.path.back()), to);
    EXPECT_LE(end.translation, settings.position_tolerance);
    EXPECT_LE(end.rotation, settings.rotation_tolerance);
    PandaArm::Configuration previous = q;
    for (std::size_t k = 0; k < r.path.size(); ++k) {
      EXPECT_TRUE((r.path[k].array() >= arm.lower_limits().array()).all());
      EXPECT_TRUE((r.path[k].array() <= arm.upper_limits().array()).all());
      EXPECT_LT((r.path[k] - previous).cwiseAbs().maxCoeff(), 0.3) << "waypoint " << k;
      EXPECT_LE(se3::distance(arm.tool_pose(r.path[k]), waypoints[k]).translation, settings.max_deviation);
      previous = r.path[k];
    }
  }
  EXPECT_GE(followed, trials * 8 / 10);
}

// Where per-waypoint IK may jump between branches, the follower moves continuously: every waypoint's configuration
// is close to the one before (the Panda's ready pose, a 30 cm line down and a quarter turn of the hand).
TEST(LineFollowing, ContinuousWhereTheLineIsLong) {
  const PandaArm arm;
  const auto q = PandaArm::ready();
  const se3::Pose from = arm.tool_pose(q);
  se3::Pose to = from;
  to.translation() += Eigen::Vector3d(0.1, 0.15, -0.25);
  to.linear() = from.linear() * Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const auto waypoints = line(from, to, 30);
  const auto r = robot::follow_poses(arm, q, std::span<const se3::Pose>(waypoints));
  ASSERT_TRUE(r.followed()) << r.message;
  double largest = (r.path.front() - q).cwiseAbs().maxCoeff();
  for (std::size_t k = 1; k < r.path.size(); ++k)
    largest = std::max(largest, (r.path[k] - r.path[k - 1]).cwiseAbs().maxCoeff());
  EXPECT_LT(largest, 0.15);
  EXPECT_GT(r.control_steps, static_cast<int>(waypoints.size()));  // sub-steps of at most 5 mm / 0.03 rad
}

// A line out of reach stops with a reason and within its step budget.
TEST(LineFollowing, StopsWhereTheArmCannotFollow) {
  const PandaArm arm;
  const auto q = PandaArm::ready();
  const se3::Pose from = arm.tool_pose(q);
  se3::Pose far = from;
  far.translation() += Eigen::Vector3d(1.5, 0.0, 0.0);  // beyond the Panda's ~0.85 m reach
  const auto waypoints = line(from, far, 30);
  const auto r = robot::follow_poses(arm, q, std::span<const se3::Pose>(waypoints));
  EXPECT_FALSE(r.followed());
  EXPECT_TRUE(r.status == LineFollowingStatus::kJointLimit || r.status == LineFollowingStatus::kSingularity)
      << robot::to_string(r.status);
  EXPECT_NE(r.message.find("left the line"), std::string::npos) << r.message;
  EXPECT_LT(r.waypoints_reached, waypoints.size());
  EXPECT_EQ(r.path.size(), r.waypoints_reached);
  // The stop is where the follower was last on the line, within the limits.
  EXPECT_TRUE((r.q.array() >= arm.lower_limits().array()).all() && (r.q.array() <= arm.upper_limits().array()).all());

  // Down towards the base, the elbow folds to joint 4's limit (-3.07 rad): the follower names the joint.
  se3::Pose folded = from;
  folded.translation() += Eigen::Vector3d(-0.25, 0.0, -0.35);
  const auto fold = line(from, folded, 30);
  const auto f = robot::follow_poses(arm, q, std::span<const se3::Pose>(fold));
  EXPECT_EQ(f.status, LineFollowingStatus::kJointLimit) << f.message;
  const auto listed = f.message.find("joints at a limit: ");
  ASSERT_NE(listed, std::string::npos) << f.message;
  EXPECT_NE(f.message.find('4', listed), std::string::npos) << f.message;
  EXPECT_NEAR(f.q[3], arm.lower_limits()[3], 0.05);
}

TEST(LineFollowing, HonoursTheStepLimit) {
  const PandaArm arm;
  const auto q = PandaArm::ready();
  const se3::Pose from = arm.tool_pose(q);
  se3::Pose to = from;
  to.translation().z() -= 0.2;
  LineFollowingSettings settings;
  settings.max_control_steps = 5;  // a 20 cm line needs 40 steps of 5 mm
  const auto waypoints = line(from, to, 4);
  const auto r = robot::follow_poses(arm, q, std::span<const se3::Pose>(waypoints), settings);
  EXPECT_EQ(r.status, LineFollowingStatus::kStepLimit);
  EXPECT_EQ(r.control_steps, 5);
  EXPECT_NE(r.message.find("max_control_steps"), std::string::npos);
}

TEST(LineFollowing, EmptyPathIsFollowedTrivially) {
  const PandaArm arm;
  const auto r = robot::follow_poses(arm, PandaArm::ready(), std::span<const se3::Pose>());
  EXPECT_TRUE(r.followed());
  EXPECT_TRUE(r.path.empty());
  EXPECT_EQ(r.q, PandaArm::ready());
}

TEST(LineFollowing, RefusesBadInput) {
  const PandaArm arm;
  const auto q = PandaArm::ready();
  std::vector<se3::Pose> waypoints{arm.tool_pose(q)};
  waypoints[0].translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(robot::follow_poses(arm, q, std::span<const se3::Pose>(waypoints)), InvalidArgument);
  waypoints[0] = arm.tool_pose(q);
  PandaArm::Configuration outside = q;
  outside[3] = 1.0;  // joint 4 is limited to [-3.07, -0.07]
  EXPECT_THROW(robot::follow_poses(arm, outside, std::span<const se3::Pose>(waypoints)), InvalidArgument);
  LineFollowingSettings bad;
  bad.max_translation_step = 0.0;
  EXPECT_THROW(robot::follow_poses(arm, q, std::span<const se3::Pose>(waypoints), bad), InvalidArgument);
  bad = {};
  bad.posture_gain = 1.5;
  EXPECT_THROW(robot::validate(bad), InvalidArgument);
  bad = {};
  bad.max_deviation = std::numeric_limits<double>::infinity();
  EXPECT_THROW(robot::validate(bad), InvalidArgument);
}

// Generic over the Robot concept: a planar arm with a dynamic-size configuration follows a short line in its plane.
TEST(LineFollowing, PlanarArmFollowsALineInItsPlane) {
  const test_robots::DynamicPlanarArm arm;
  const Eigen::VectorXd q = Eigen::Vector3d(0.3, 0.8, -0.6);
  const se3::Pose from = arm.tool_pose(q);
  se3::Pose to = from;
  to.translation().x() += 0.05;
  const auto waypoints = line(from, to, 5);
  LineFollowingSettings settings;
  const auto r = robot::follow_poses(arm, q, std::span<const se3::Pose>(waypoints), settings);
  ASSERT_TRUE(r.followed()) << r.message;
  EXPECT_LE(se3::distance(arm.tool_pose(r.path.back()), to).translation, settings.position_tolerance);
}

}  // namespace
