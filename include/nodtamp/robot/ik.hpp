#pragma once
/// @file ik.hpp
/// Inverse kinematics generic over the Robot concept: find q within the joint limits with
/// tool_pose(q) = world_T_tool_target, to stated position and rotation tolerances.
///
/// One seeded random-restart loop around a local solver bounded by the joint limits. solve_ik's local solver is
/// damped least squares (Levenberg-Marquardt on the 6-vector error [p* - p; log(R* R^T)] with
/// dq = J^T (J J^T + lambda I)^-1 e, the result clamped to the limits; 5-20 steps). robot/ik_nlopt.hpp adds
/// solve_ik_nlopt, the same loop around NLopt's SLSQP (its own header: only its users need NLopt).
/// Thread safety: solve_ik is reentrant; it only reads the robot.

#include <Eigen/Dense>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>

#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::robot {

enum class IkStatus {
  kSolved,        ///< within both tolerances (and accepted)
  kNotConverged,  ///< every restart ended outside the tolerances
  kUnreachable,   ///< the best position error stayed large over several restarts: the pose looks out of reach
  kTimeLimit,     ///< time_limit_s ran out first
  kRejected,      ///< solutions were found but `accept` rejected every one
};

inline const char* to_string(IkStatus s) {
  switch (s) {
    case IkStatus::kSolved: return "solved";
    case IkStatus::kNotConverged: return "not converged";
    case IkStatus::kUnreachable: return "unreachable";
    case IkStatus::kTimeLimit: return "time limit";
    case IkStatus::kRejected: return "all solutions rejected";
  }
  return "unknown";
}

struct IkSettings {
  double position_tolerance = 1e-4;  ///< metres
  double rotation_tolerance = 1e-3;  ///< radians
  int max_restarts = 50;             ///< attempts in all, the first from `initial` when given
  int max_iterations = 100;          ///< local-solver iterations per attempt
  double time_limit_s = 0.05;        ///< wall-clock budget for the whole call
  std::uint64_t seed = 0;            ///< seeds the random restarts
  /// Early exit as unreachable: after this many attempts, if no attempt came closer than unreachable_distance.
  int unreachable_after_attempts = 8;
  double unreachable_distance = 0.25;  ///< metres
};

template <Robot R>
struct IkResult {
  IkStatus status = IkStatus::kNotConverged;
  typename R::Configuration q;   ///< the solution, or the best configuration found
  double position_error = 0.0;   ///< |p(q) - p*| in metres
  double rotation_error = 0.0;   ///< |log(R(q)^T R*)| in radians
  int attempts = 0;
  int iterations = 0;            ///< local-solver iterations summed over attempts
  std::string message;           ///< why it failed, in words
  bool solved() const { return status == IkStatus::kSolved; }
};

namespace detail_ik {

/// e = [p* - p; log(R* R^T)]: the world-frame twist that would move the tool onto the target.
inline Eigen::Matrix<double, 6, 1> pose_error(const se3::Pose& world_T_tool, const se3::Pose& target) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = target.translation() - world_T_tool.translation();
  e.tail<3>() = so3::log(target.linear() * world_T_tool.linear().transpose());
  return e;
}

template <Robot R>
void clamp_to_limits(const R& robot, typename R::Configuration& q) {
  q = q.cwiseMax(robot.lower_limits()).cwiseMin(robot.upper_limits());
}

/// One bounded Levenberg-Marquardt descent from q; returns iterations used; q holds the best point reached.
template <Robot R>
int damped_least_squares(const R& robot, const se3::Pose& target, const IkSettings& settings,
                         typename R::Configuration& q) {
  using Configuration = typename R::Configuration;
  double lambda = 1e-3;
  Eigen::Matrix<double, 6, 1> e = pose_error(robot.tool_pose(q), target);
  double cost = e.squaredNorm();
  int it = 0;
  for (; it < settings.max_iterations; ++it) {
    if (e.head<3>().norm() < settings.position_tolerance && e.tail<3>().norm() < settings.rotation_tolerance) break;
    auto J = robot.tool_jacobian(q);
    Eigen::Matrix<double, 6, 6> A = J * J.transpose();
    A.diagonal().array() += lambda;
    Configuration step = J.transpose() * A.ldlt().solve(e);
    // Active set: a joint held at a limit whose step points outward is frozen, and the step recomputed
    // without it, so that clamping does not stall the descent.
    bool frozen = false;
    const auto lo = robot.lower_limits();
    const auto hi = robot.upper_limits();
    for (Eigen::Index j = 0; j < step.size(); ++j) {
      if ((q[j] <= lo[j] && step[j] < 0.0) || (q[j] >= hi[j] && step[j] > 0.0)) {
        J.col(j).setZero();
        frozen = true;
      }
    }
    if (frozen) {
      A = J * J.transpose();
      A.diagonal().array() += lambda;
      step = J.transpose() * A.ldlt().solve(e);
    }
    const double max_step = step.cwiseAbs().maxCoeff();
    if (max_step > 0.5) step *= 0.5 / max_step;  // stay in the region where the linearization holds
    Configuration candidate = q + step;
    clamp_to_limits(robot, candidate);
    const Eigen::Matrix<double, 6, 1> e_new = pose_error(robot.tool_pose(candidate), target);
    const double cost_new = e_new.squaredNorm();
    if (cost_new < cost) {
      q = candidate;
      e = e_new;
      cost = cost_new;
      lambda = std::max(lambda * 0.3, 1e-9);
    } else {
      lambda *= 10.0;
      if (lambda > 1e6) break;  // stuck in a local minimum (often at a joint limit): restart instead
    }
  }
  return it;
}


/// The restart loop of solve_ik around `descend(q)`, a local solver that moves q towards the target within the
/// limits and returns the iterations it used.
template <Robot R, class LocalDescent>
IkResult<R> solve_ik_with(const R& robot, const se3::Pose& world_T_tool_target, const IkSettings& settings,
                          const std::optional<typename R::Configuration>& initial,
                          const std::function<bool(const typename R::Configuration&)>& accept, LocalDescent&& descend) {
  using Clock = std::chrono::steady_clock;
  se3::require_pose(world_T_tool_target, "IK target pose");
  if (!(settings.position_tolerance > 0.0) || !(settings.rotation_tolerance > 0.0))
    detail::fail("IK tolerances must be positive");
  if (settings.max_restarts < 1 || settings.max_iterations < 1) detail::fail("IK needs max_restarts, max_iterations >= 1");
  if (!(settings.time_limit_s > 0.0)) detail::fail("IK time_limit_s must be positive");
  if (initial) require_configuration(robot, *initial, "IK initial configuration");

  const auto start_time = Clock::now();
  const auto deadline = start_time + std::chrono::duration<double>(settings.time_limit_s);
  Rng rng(settings.seed);
  IkResult<R> result;
  result.q = initial ? *initial : robot.random_configuration(rng);
  double best_score = std::numeric_limits<double>::infinity();
  double closest_position = std::numeric_limits<double>::infinity();
  bool any_rejected = false;

  for (int attempt = 0; attempt < settings.max_restarts; ++attempt) {
    if (attempt > 0 && Clock::now() > deadline) {
      result.status = IkStatus::kTimeLimit;
      result.message = "time limit of " + std::to_string(settings.time_limit_s) + " s reached after " +
                       std::to_string(attempt) + " attempts";
      return result;
    }
    typename R::Configuration q = (attempt == 0 && initial) ? *initial : robot.random_configuration(rng);
    result.iterations += descend(q);
    ++result.attempts;
    const auto d = se3::distance(robot.tool_pose(q), world_T_tool_target);
    closest_position = std::min(closest_position, d.translation);
    const bool converged = d.translation <= settings.position_tolerance && d.rotation <= settings.rotation_tolerance;
    if (converged) {
      if (!accept || accept(q)) {
        result.status = IkStatus::kSolved;
        result.q = q;
        result.position_error = d.translation;
        result.rotation_error = d.rotation;
        result.message.clear();
        return result;
      }
      any_rejected = true;
    }
    const double score = d.translation + 0.1 * d.rotation;
    if (score < best_score) {
      best_score = score;
      result.q = q;
      result.position_error = d.translation;
      result.rotation_error = d.rotation;
    }
    if (!any_rejected && result.attempts >= settings.unreachable_after_attempts &&
        closest_position > settings.unreachable_distance) {
      result.status = IkStatus::kUnreachable;
      result.message = "no attempt came closer than " + std::to_string(closest_position) +
                       " m to the target position in " + std::to_string(result.attempts) +
                       " attempts: the pose looks out of reach";
      return result;
    }
  }
  result.status = any_rejected ? IkStatus::kRejected : IkStatus::kNotConverged;
  result.message = any_rejected ? "every converged solution was rejected by the accept predicate"
                                : "no attempt converged in " + std::to_string(result.attempts) +
                                      " attempts; best position error " + std::to_string(result.position_error) +
                                      " m, rotation error " + std::to_string(result.rotation_error) + " rad";
  return result;
}

}  // namespace detail_ik

/// Solves tool_pose(q) = world_T_tool_target within the tolerances by damped least squares; see IkStatus for why it
/// may fail. Throws InvalidArgument for a non-finite or non-rigid target, bad settings, or an invalid initial
/// configuration.
template <Robot R>
IkResult<R> solve_ik(const R& robot, const se3::Pose& world_T_tool_target, const IkSettings& settings = {},
                     const std::optional<typename R::Configuration>& initial = std::nullopt,
                     const std::function<bool(const typename R::Configuration&)>& accept = {}) {
  return detail_ik::solve_ik_with(robot, world_T_tool_target, settings, initial, accept,
                                  [&](typename R::Configuration& q) {
                                    return detail_ik::damped_least_squares(robot, world_T_tool_target, settings, q);
                                  });
}

}  // namespace nodtamp::robot
