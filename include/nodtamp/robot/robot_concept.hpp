#pragma once
/// @file robot_concept.hpp
/// What a robot type must provide for nodtamp's IK, motion planner and policy.
///
/// Thread safety: every requirement is a const member function; a robot object that is not modified may be used
/// from several threads at once (the planners do so).

#include <Eigen/Core>
#include <cmath>
#include <concepts>
#include <numbers>
#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp {

namespace robot {

/// A sphere rigidly attached to one link of a robot, in that link's frame.
struct LinkSphere {
  int link = 0;                                      ///< index into link_poses()
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< link_p_center
  double radius = 0.0;                               ///< metres, > 0
};

template <class R>
concept Robot = requires(const R& robot, const typename R::Configuration& q, Rng& rng, std::span<se3::Pose> world_T_links) {
  // Joint configuration: an Eigen column vector of doubles (fixed-size where the dof is fixed, for speed).
  typename R::Configuration;
  requires std::same_as<typename R::Configuration::Scalar, double>;
  requires R::Configuration::ColsAtCompileTime == 1;
  // Number of joints; every Configuration passed in has this size.
  { robot.dof() } -> std::convertible_to<int>;
  // Joint limits, q_min <= q <= q_max elementwise.
  { robot.lower_limits() } -> std::convertible_to<typename R::Configuration>;
  { robot.upper_limits() } -> std::convertible_to<typename R::Configuration>;
  // Number of link frames reported by link_poses (the base first).
  { robot.num_links() } -> std::convertible_to<int>;
  // Forward kinematics of every link: writes world_T_link for each of num_links() links.
  { robot.link_poses(q, world_T_links) } -> std::same_as<void>;
  // Forward kinematics of the tool frame (the frame that skills and IK targets refer to): world_T_tool.
  { robot.tool_pose(q) } -> std::same_as<se3::Pose>;
  // Geometric tool Jacobian in the world frame, rows [linear velocity of the tool origin; angular velocity]:
  // d/dt [p, R] = J(q) dq/dt, with dR/dt = hat(omega) R.
  { robot.tool_jacobian(q) } -> std::convertible_to<Eigen::Matrix<double, 6, Eigen::Dynamic>>;
  // A configuration drawn uniformly within the joint limits.
  { robot.random_configuration(rng) } -> std::convertible_to<typename R::Configuration>;
};

/// A robot whose collision model is a set of spheres on its links (what the point-cloud checker uses).
template <class R>
concept SphereRobot = Robot<R> && requires(const R& robot, int link_a, int link_b) {
  // The collision spheres, each in its link's frame; the span stays valid as long as the robot.
  { robot.collision_spheres() } -> std::convertible_to<std::span<const LinkSphere>>;
  // True when links a and b never need a self-collision check (adjacent links, or links that cannot meet).
  { robot.self_collision_excluded(link_a, link_b) } -> std::convertible_to<bool>;
};

/// One link frame as the collision checker uses it: world_p = R * link_p + t (the rotation and translation of
/// world_T_link).
struct LinkFrame {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

/// Optional fast path for collision checking: a robot that computes its link frames more cheaply than link_poses
/// (collision::LinkKinematics uses it when present). The frames must equal link_poses(q) (nodtamp::testing::check_robot checks it).
template <class R>
concept RobotWithLinkFrames = Robot<R> && requires(const R& robot, const typename R::Configuration& q,
                                                   std::span<LinkFrame> frames) {
  // Writes num_links() frames, the same as link_poses(q) (rotation and translation of each world_T_link).
  { robot.link_frames(q, frames) } -> std::same_as<void>;
};

/// Optional: a robot with a hand that holds objects. The policy attaches a held object's cloud to hand_link() and
/// lets the finger_links() touch it; without these members PolicySettings says which links they are.
template <class R>
concept RobotWithHand = Robot<R> && requires(const R& robot) {
  // The link a held object moves with.
  { robot.hand_link() } -> std::convertible_to<int>;
  // The links that may touch a held object (the fingers).
  { robot.finger_links() } -> std::convertible_to<std::vector<int>>;
};

/// Optional: which degrees of freedom are angles (revolute or continuous joints), where q_i and q_i + 2 pi k give the
/// same pose. Robots whose limits span more than 2 pi (six-axis arms with +-2 pi, continuous joints) provide it so
/// that goals found by IK are taken at the turn nearest the start (nearest_equivalent).
template <class R>
concept RobotWithRevoluteJoints = Robot<R> && requires(const R& robot) {
  // One entry per degree of freedom: true for an angle.
  { robot.revolute_joints() } -> std::convertible_to<std::vector<bool>>;
};

/// The configuration with the same pose as q nearest to `reference`: each angle (RobotWithRevoluteJoints) shifted by
/// the multiple of 2 pi that brings it closest to reference_i while staying within the limits; q itself for other
/// robots. tool_pose(nearest_equivalent(q, ref)) = tool_pose(q), and |result - ref| <= |q - ref|.
template <Robot R>
typename R::Configuration nearest_equivalent(const R& robot, const typename R::Configuration& q,
                                             const typename R::Configuration& reference) {
  if (q.size() != robot.dof() || reference.size() != robot.dof())
    detail::fail("nearest_equivalent: configurations of " + std::to_string(q.size()) + " and " +
                 std::to_string(reference.size()) + " joints, the robot has " + std::to_string(robot.dof()));
  typename R::Configuration out = q;
  if constexpr (RobotWithRevoluteJoints<R>) {
    const std::vector<bool> revolute = robot.revolute_joints();
    const auto lo = robot.lower_limits();
    const auto hi = robot.upper_limits();
    constexpr double kTurn = 2.0 * std::numbers::pi;
    for (int i = 0; i < robot.dof() && i < static_cast<int>(revolute.size()); ++i) {
      if (!revolute[static_cast<std::size_t>(i)] || !std::isfinite(q[i]) || !std::isfinite(reference[i])) continue;
      const double shifted = q[i] + kTurn * std::round((reference[i] - q[i]) / kTurn);
      // The nearest turn may lie outside the limits; then the next one toward q, if that is nearer than q.
      for (const double candidate : {shifted, shifted + kTurn, shifted - kTurn})
        if (candidate >= lo[i] && candidate <= hi[i] && std::abs(candidate - reference[i]) < std::abs(out[i] - reference[i]))
          out[i] = candidate;
    }
  }
  return out;
}

/// Throws InvalidArgument unless q has the robot's size, is finite and lies within its limits (+- tolerance).
template <Robot R>
void require_configuration(const R& robot, const typename R::Configuration& q, const char* name,
                           double tolerance = 1e-9) {
  if (q.size() != robot.dof())
    detail::fail(std::string(name) + " has " + std::to_string(q.size()) + " joints, the robot has " +
                 std::to_string(robot.dof()));
  detail::require_finite(q, name);
  const auto lo = robot.lower_limits();
  const auto hi = robot.upper_limits();
  for (int i = 0; i < robot.dof(); ++i) {
    if (q[i] < lo[i] - tolerance || q[i] > hi[i] + tolerance)
      detail::fail(std::string(name) + " joint " + std::to_string(i) + " = " + std::to_string(q[i]) +
                   " is outside its limits [" + std::to_string(lo[i]) + ", " + std::to_string(hi[i]) + "]");
  }
}

/// Uniform sample within box limits; helper for Robot implementations.
template <class Configuration>
Configuration uniform_in_limits(const Configuration& lo, const Configuration& hi, Rng& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Configuration q = lo;
  for (Eigen::Index i = 0; i < lo.size(); ++i) q[i] = lo[i] + (hi[i] - lo[i]) * u(rng);
  return q;
}

}  // namespace robot
}  // namespace nodtamp
