#pragma once
/// @file validity_checker.hpp
/// What the motion planner asks of a scene: is a configuration valid, is the straight joint-space motion between
/// two configurations valid when checked at a stated resolution.
///
/// valid(q) = q within the joint limits and collision free; motion_valid(a, b, h) = valid(a + s (b - a)) for every
/// s in the discretization {k / n : k = 1..n}, n = ceil(|b - a| / h) (the start a is taken as already checked).

#include <Eigen/Core>
#include <cmath>
#include <concepts>
#include <cstdint>

namespace nodtamp::collision {

template <class C>
concept ValidityChecker = requires(const C& checker, const typename C::Configuration& q, double resolution) {
  // The configuration type of the robot the checker was built for (an Eigen column vector of doubles).
  typename C::Configuration;
  // True when q is inside the joint limits and free of collision (environment, self, attached objects).
  { checker.valid(q) } -> std::convertible_to<bool>;
  // True when every state of the discretized straight motion q -> q at joint-space (L2) step `resolution` is valid.
  { checker.motion_valid(q, q, resolution) } -> std::convertible_to<bool>;
};

/// A checker that also reports how many states a motion check looked at (the planners use it for statistics).
template <class C>
concept CountingValidityChecker =
    ValidityChecker<C> &&
    requires(const C& checker, const typename C::Configuration& q, double resolution, std::uint64_t& states) {
      // As motion_valid, adding the number of states checked to `states`.
      { checker.motion_valid(q, q, resolution, states) } -> std::convertible_to<bool>;
    };

/// Discretized motion check in bisection order, so that a collision in the middle of the motion is found early:
/// checks the end b first, then the grid states k / n coarse to fine. Returns false at the first invalid state.
/// Adds the number of states it checked to `states`.
template <class Configuration, class StateValid>
bool motion_valid_by_bisection(const Configuration& a, const Configuration& b, double resolution,
                               StateValid&& state_valid, std::uint64_t& states) {
  ++states;
  if (!state_valid(b)) return false;
  const double length = (b - a).norm();
  if (!std::isfinite(length) || !(resolution > 0.0)) return false;  // NaN start, or a bad resolution
  const double steps = std::ceil(length / resolution);
  if (!(steps < 1e15)) return false;  // not representable as a state count
  const auto n = static_cast<std::uint64_t>(steps);
  if (n <= 1) return true;
  // Visit k = 1..n-1 coarse to fine: every k is stride * odd for exactly one power-of-two stride, so walking the
  // strides from the largest down visits each state once, halving the unchecked gaps at each level.
  std::uint64_t stride = 1;
  while (stride * 2 < n) stride *= 2;
  Configuration q = a;
  const Configuration delta = b - a;
  for (; stride >= 1; stride /= 2) {
    for (std::uint64_t k = stride; k < n; k += 2 * stride) {
      q = a + (static_cast<double>(k) / static_cast<double>(n)) * delta;
      ++states;
      if (!state_valid(q)) return false;
    }
  }
  return true;
}

/// The minimal model of the concept: a free space with box joint limits (used by tests and as documentation).
template <class Config>
struct JointLimitsChecker {
  using Configuration = Config;
  Configuration lower, upper;
  bool valid(const Configuration& q) const {
    return q.allFinite() && (q.array() >= lower.array()).all() && (q.array() <= upper.array()).all();
  }
  bool motion_valid(const Configuration& a, const Configuration& b, double resolution) const {
    std::uint64_t states = 0;
    return motion_valid(a, b, resolution, states);
  }
  bool motion_valid(const Configuration& a, const Configuration& b, double resolution, std::uint64_t& states) const {
    return motion_valid_by_bisection(a, b, resolution, [&](const Configuration& q) { return valid(q); }, states);
  }
};

static_assert(ValidityChecker<JointLimitsChecker<Eigen::Matrix<double, 3, 1>>>);
static_assert(CountingValidityChecker<JointLimitsChecker<Eigen::Matrix<double, 3, 1>>>);

}  // namespace nodtamp::collision
