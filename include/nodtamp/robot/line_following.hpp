#pragma once
/// @file line_following.hpp
/// Resolved-rate tracking of a task-space path: the tool follows poses joined by straight lines (linear in
/// position, geodesic in rotation: se3::interpolate_line), q_{k+1} = q_k + J^+ e_k + (I - J^+ J) dq_posture, from the
/// arm's current configuration.
///
/// This is what an operational-space controller does with a task-space line on the real arm, done at planning
/// time: every configuration is reached from the one before by a small velocity step, so the path stays on the
/// arm's current branch where per-waypoint IK may jump to another (a seeded IK solution 2 cm along the line can lie
/// 0.6 rad away). The null-space posture term pulls the joints toward the middle of their range (or the start),
/// as the posture task of an operational-space controller does. Where the line leaves what the arm can follow from there (a
/// joint at its limit, a singularity) the follower stops and says where and why.
/// Thread safety: follow_poses is reentrant; it only reads the robot.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::robot {

/// Settings of follow_poses (defaults for the Panda at the scale of a tabletop).
struct LineFollowingSettings {
  double max_translation_step = 0.005;  ///< m of tool travel per control step
  double max_rotation_step = 0.03;      ///< rad of tool rotation per control step
  /// lambda of the damped pseudo-inverse J^+ = J^T (J J^T + lambda I)^-1: bounds the step near a singularity.
  double damping = 1e-2;
  /// The posture the null-space term pulls toward: the configuration the line starts from (an operational-space
  /// controller's nominal posture), or the middle of the joint range.
  enum class Posture { kStart, kMidRange };
  Posture posture = Posture::kMidRange;
  /// Null-space step toward the posture per control step, as a fraction of (q_posture - q).
  double posture_gain = 0.1;
  int corrections = 10;                ///< damped-least-squares iterations per control step that close the residual
  /// m: on the way the tool may lag the line by this much (a controller's transient error: with a joint at its
  /// limit the others cannot always hold the line exactly); at the last waypoint it must come within
  /// position_tolerance.
  double max_deviation = 0.02;
  double max_rotation_deviation = 0.1;  ///< rad, the same for the rotation
  double position_tolerance = 1e-3;     ///< m, at the last waypoint
  double rotation_tolerance = 1e-2;     ///< rad, at the last waypoint
  int final_corrections = 100;          ///< damped-least-squares iterations that close the last waypoint's residual
  double max_joint_step = 0.3;          ///< rad in one control step: more means the line passes a singularity
  int max_control_steps = 20000;       ///< in all; the follower stops with kStepLimit beyond it
};

/// Throws InvalidArgument naming the first setting out of range (prefixed by `where`).
inline void validate(const LineFollowingSettings& s, const std::string& where = "LineFollowingSettings") {
  auto positive = [&](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) detail::fail(where + "." + name + " must be > 0 and finite");
  };
  positive(s.max_translation_step, "max_translation_step");
  positive(s.max_rotation_step, "max_rotation_step");
  positive(s.damping, "damping");
  positive(s.max_deviation, "max_deviation");
  positive(s.max_rotation_deviation, "max_rotation_deviation");
  positive(s.position_tolerance, "position_tolerance");
  positive(s.rotation_tolerance, "rotation_tolerance");
  positive(s.max_joint_step, "max_joint_step");
  if (!(s.posture_gain >= 0.0 && s.posture_gain < 1.0))
    detail::fail(where + ".posture_gain must lie in [0, 1)");
  if (s.corrections < 1) detail::fail(where + ".corrections must be >= 1");
  if (s.final_corrections < 1) detail::fail(where + ".final_corrections must be >= 1");
  if (s.max_control_steps < 1) detail::fail(where + ".max_control_steps must be >= 1");
}

enum class LineFollowingStatus {
  kFollowed,      ///< every waypoint reached: within max_deviation of the line on the way, the tolerances at the end
  kJointLimit,    ///< the tool left the line, or one step needed more than max_joint_step, with a joint at its limit
  kSingularity,   ///< the same with no joint at a limit
  kStepLimit,     ///< max_control_steps ran out first
};

inline const char* to_string(LineFollowingStatus s) {
  switch (s) {
    case LineFollowingStatus::kFollowed: return "followed";
    case LineFollowingStatus::kJointLimit: return "joint limit";
    case LineFollowingStatus::kSingularity: return "singularity";
    case LineFollowingStatus::kStepLimit: return "step limit";
  }
  return "unknown";
}

template <Robot R>
struct LineFollowingResult {
  LineFollowingStatus status = LineFollowingStatus::kFollowed;
  std::vector<typename R::Configuration> path;  ///< one configuration per waypoint reached, in order
  typename R::Configuration q;                  ///< where the follower stopped (the last waypoint's when followed)
  std::size_t waypoints_reached = 0;
  int control_steps = 0;
  double max_position_error = 0.0;  ///< m, largest distance of the tool from the line at a control step
  double max_rotation_error = 0.0;  ///< rad
  std::string message;              ///< why it stopped, in words (empty when followed)
  bool followed() const { return status == LineFollowingStatus::kFollowed; }
};

namespace detail_line {

/// One control step towards `target`: a damped-least-squares step with the posture term in J's null space, then
/// corrections without it; joints at a limit whose step points outward are frozen (active set). world_T_tool is
/// tool_pose(q) on entry and on return (forward kinematics once per correction). Returns the pose error left;
/// `at_limit` says whether a frozen joint was needed.
template <Robot R>
Eigen::Matrix<double, 6, 1> control_step(const R& robot, const se3::Pose& target, const LineFollowingSettings& s,
                                         int corrections, const typename R::Configuration& posture_target,
                                         typename R::Configuration& q, se3::Pose& world_T_tool, bool& at_limit) {
  using Configuration = typename R::Configuration;
  const auto lo = robot.lower_limits();
  const auto hi = robot.upper_limits();
  Eigen::Matrix<double, 6, 1> e = detail_ik::pose_error(world_T_tool, target);
  at_limit = false;
  for (int c = 0; c < corrections; ++c) {
    if (c > 0 && e.head<3>().norm() < 0.1 * s.position_tolerance && e.tail<3>().norm() < 0.1 * s.rotation_tolerance)
      break;
    auto J = robot.tool_jacobian(q);
    Configuration posture = c == 0 ? Configuration(s.posture_gain * (posture_target - q)) : Configuration::Zero(q.size());
    for (Eigen::Index j = 0; j < q.size(); ++j) {
      const bool pushes_out = (q[j] <= lo[j] && posture[j] < 0.0) || (q[j] >= hi[j] && posture[j] > 0.0);
      if (pushes_out) posture[j] = 0.0;
    }
    Configuration step;
    for (int pass = 0; pass < 2; ++pass) {
      Eigen::Matrix<double, 6, 6> A = J * J.transpose();
      A.diagonal().array() += s.damping;
      const Eigen::Matrix<double, 6, 1> task = e - J * posture;  // J^+ (e - J dq0) + dq0 = J^+ e + (I - J^+ J) dq0
      step = J.transpose() * A.ldlt().solve(task) + posture;
      bool frozen = false;
      for (Eigen::Index j = 0; j < step.size(); ++j)
        if ((q[j] <= lo[j] && step[j] < 0.0) || (q[j] >= hi[j] && step[j] > 0.0)) {
          J.col(j).setZero();
          posture[j] = 0.0;
          frozen = true;
        }
      if (!frozen) break;
      at_limit = true;
    }
    q = (q + step).cwiseMax(lo).cwiseMin(hi);
    world_T_tool = robot.tool_pose(q);
    e = detail_ik::pose_error(world_T_tool, target);
  }
  return e;
}

}  // namespace detail_line

/// Follows tool_pose(start) -> waypoints[0] -> waypoints[1] -> ... by resolved-rate steps of at most
/// max_translation_step / max_rotation_step; path[k] is the configuration at waypoints[k]. Throws InvalidArgument
/// for an invalid start, a non-rigid or non-finite waypoint, or bad settings; otherwise the status says how far
/// it got and why it stopped.
template <Robot R>
LineFollowingResult<R> follow_poses(const R& robot, const typename R::Configuration& start,
                                    std::span<const se3::Pose> waypoints, const LineFollowingSettings& settings = {}) {
  validate(settings);
  require_configuration(robot, start, "line following start");
  for (const auto& w : waypoints) se3::require_pose(w, "line following waypoint");
  LineFollowingResult<R> out;
  out.q = start;
  typename R::Configuration q = start;
  const typename R::Configuration posture_target =
      settings.posture == LineFollowingSettings::Posture::kStart ? start
                                                                 : typename R::Configuration(0.5 * (robot.lower_limits() + robot.upper_limits()));
  se3::Pose world_T_tool = robot.tool_pose(q);
  se3::Pose from = world_T_tool;
  for (std::size_t k = 0; k < waypoints.size(); ++k) {
    const se3::Pose& to = waypoints[k];
    const auto d = se3::distance(from, to);
    const int n = std::max(1, static_cast<int>(std::ceil(std::max(d.translation / settings.max_translation_step,
                                                                  d.rotation / settings.max_rotation_step))));
    for (int i = 1; i <= n; ++i) {
      if (out.control_steps >= settings.max_control_steps) {
        out.status = LineFollowingStatus::kStepLimit;
        out.message = "max_control_steps (" + std::to_string(settings.max_control_steps) + ") ran out before waypoint " +
                      std::to_string(k);
        out.q = q;
        return out;
      }
      ++out.control_steps;
      const se3::Pose target = se3::interpolate_line(from, to, static_cast<double>(i) / n);
      const typename R::Configuration before = q;
      bool at_limit = false;
      const bool last = k + 1 == waypoints.size() && i == n;
      const Eigen::Matrix<double, 6, 1> e = detail_line::control_step(
          robot, target, settings, last ? settings.final_corrections : settings.corrections, posture_target, q,
          world_T_tool, at_limit);
      const double position_error = e.head<3>().norm();
      const double rotation_error = e.tail<3>().norm();
      out.max_position_error = std::max(out.max_position_error, position_error);
      out.max_rotation_error = std::max(out.max_rotation_error, rotation_error);
      const double joint_step = (q - before).cwiseAbs().maxCoeff();
      const bool off_line = last ? position_error > settings.position_tolerance ||
                                       rotation_error > settings.rotation_tolerance
                                 : position_error > settings.max_deviation ||
                                       rotation_error > settings.max_rotation_deviation;
      if (off_line || (!last && joint_step > settings.max_joint_step)) {
        out.status = at_limit ? LineFollowingStatus::kJointLimit : LineFollowingStatus::kSingularity;
        std::string joints;
        for (Eigen::Index j = 0; j < q.size(); ++j)
          if (q[j] <= robot.lower_limits()[j] || q[j] >= robot.upper_limits()[j])
            joints += (joints.empty() ? "" : ", ") + std::to_string(j + 1);
        out.message = "the tool left the line towards waypoint " + std::to_string(k) + " (" +
                      std::to_string(position_error) + " m, " + std::to_string(rotation_error) + " rad off";
        if (joint_step > settings.max_joint_step)
          out.message += "; a joint step of " + std::to_string(joint_step) + " rad";
        out.message += joints.empty() ? std::string("; no joint at a limit)") : "; joints at a limit: " + joints + ")";
        out.q = before;
        return out;
      }
    }
    out.path.push_back(q);
    out.waypoints_reached = k + 1;
    from = to;
  }
  out.q = q;
  return out;
}

}  // namespace nodtamp::robot
