#pragma once
/// @file ik_nlopt.hpp
/// IK by NLopt's SLSQP inside solve_ik's restart loop: f(q) = 1/2 |p - p*|^2 + 1/2 |R - R*|_F^2 with the joint limits
/// as bounds, gradient from the tool Jacobian. Its own header (component nodtamp::nlopt) because only its users need
/// NLopt. Thread safety: reentrant; it only reads the robot.

#include <nlopt.hpp>

#include <vector>

#include "nodtamp/robot/ik.hpp"

namespace nodtamp::robot {
namespace detail_ik {

/// One bounded NLopt SLSQP descent from q; returns iterations (function evaluations) used.
template <Robot R>
int nlopt_descent(const R& robot, const se3::Pose& target, const IkSettings& settings, typename R::Configuration& q) {
  const int n = robot.dof();
  struct Data {
    const R* robot;
    const se3::Pose* target;
    int evaluations = 0;
  } data{&robot, &target, 0};
  nlopt::opt opt(nlopt::LD_SLSQP, static_cast<unsigned>(n));
  const auto lo = robot.lower_limits();
  const auto hi = robot.upper_limits();
  opt.set_lower_bounds(std::vector<double>(lo.data(), lo.data() + n));
  opt.set_upper_bounds(std::vector<double>(hi.data(), hi.data() + n));
  opt.set_maxeval(settings.max_iterations);
  // The cost is quadratic in the errors: stop once it is well below the tolerances squared.
  const double tol = std::min(settings.position_tolerance, settings.rotation_tolerance);
  opt.set_stopval(0.01 * tol * tol);
  opt.set_xtol_abs(1e-12);
  opt.set_min_objective(
      [](unsigned dim, const double* x, double* grad, void* user) -> double {
        auto* d = static_cast<Data*>(user);
        ++d->evaluations;
        typename R::Configuration qq(static_cast<Eigen::Index>(dim));
        for (unsigned i = 0; i < dim; ++i) qq[i] = x[i];
        const se3::Pose T = d->robot->tool_pose(qq);
        const Eigen::Vector3d dp = T.translation() - d->target->translation();
        const Eigen::Matrix3d dR = T.linear() - d->target->linear();
        if (grad) {
          const auto J = d->robot->tool_jacobian(qq);
          for (unsigned j = 0; j < dim; ++j) {
            // d/dq_j of 1/2 |R - R*|_F^2 = <R - R*, hat(w_j) R>_F, with w_j the angular column of J.
            const Eigen::Matrix3d dRj = so3::hat(J.template block<3, 1>(3, j)) * T.linear();
            grad[j] = dp.dot(J.template block<3, 1>(0, j)) + (dR.cwiseProduct(dRj)).sum();
          }
        }
        return 0.5 * dp.squaredNorm() + 0.5 * dR.squaredNorm();
      },
      &data);
  std::vector<double> x(q.data(), q.data() + n);
  double f = 0.0;
  try {
    opt.optimize(x, f);
  } catch (const std::exception&) {
    // NLopt signals roundoff-limited or forced stops by exceptions; x still holds its best point.
  }
  for (int i = 0; i < n; ++i) q[i] = x[static_cast<std::size_t>(i)];
  clamp_to_limits(robot, q);
  return data.evaluations;
}

}  // namespace detail_ik

/// Solves tool_pose(q) = world_T_tool_target within the tolerances by SLSQP (max_iterations bounds the function
/// evaluations per attempt); the same statuses, restarts and errors as solve_ik.
template <Robot R>
IkResult<R> solve_ik_nlopt(const R& robot, const se3::Pose& world_T_tool_target, const IkSettings& settings = {},
                           const std::optional<typename R::Configuration>& initial = std::nullopt,
                           const std::function<bool(const typename R::Configuration&)>& accept = {}) {
  return detail_ik::solve_ik_with(robot, world_T_tool_target, settings, initial, accept,
                                  [&](typename R::Configuration& q) {
                                    return detail_ik::nlopt_descent(robot, world_T_tool_target, settings, q);
                                  });
}

}  // namespace nodtamp::robot
