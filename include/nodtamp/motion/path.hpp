#pragma once
/// @file path.hpp
/// Joint-space paths (piecewise-linear, a list of waypoints) and their simplification against a validity checker:
///   length(path) = sum_i |q_{i+1} - q_i|;  shortcut and smooth never make a valid path invalid or longer.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "nodtamp/collision/validity_checker.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::motion {

template <class Configuration>
using Path = std::vector<Configuration>;

/// sum_i |q_{i+1} - q_i| (joint-space L2, radians for revolute joints).
template <class Configuration>
double path_length(const Path<Configuration>& path) {
  double length = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  return length;
}

/// The same path with extra waypoints so that no segment is longer than max_step.
template <class Configuration>
Path<Configuration> densify(const Path<Configuration>& path, double max_step) {
  if (!(max_step > 0.0)) detail::fail("densify max_step must be positive");
  Path<Configuration> out;
  if (path.empty()) return out;
  out.push_back(path.front());
  for (std::size_t i = 1; i < path.size(); ++i) {
    const double len = (path[i] - path[i - 1]).norm();
    const int n = std::max(1, static_cast<int>(std::ceil(len / max_step)));
    for (int k = 1; k <= n; ++k) out.push_back(path[i - 1] + (static_cast<double>(k) / n) * (path[i] - path[i - 1]));
  }
  return out;
}

/// Motion check that counts the states it looked at, whatever the checker offers.
template <collision::ValidityChecker C>
bool checked_motion(const C& checker, const typename C::Configuration& a, const typename C::Configuration& b,
                    double resolution, std::uint64_t& states) {
  if constexpr (collision::CountingValidityChecker<C>) {
    return checker.motion_valid(a, b, resolution, states);
  } else {
    ++states;
    return checker.motion_valid(a, b, resolution);
  }
}

/// True when every waypoint and every segment (checked at `resolution`) is valid.
template <collision::ValidityChecker C>
bool path_valid(const C& checker, const Path<typename C::Configuration>& path, double resolution) {
  if (path.empty()) return false;
  if (!checker.valid(path.front())) return false;
  for (std::size_t i = 1; i < path.size(); ++i)
    if (!checker.motion_valid(path[i - 1], path[i], resolution)) return false;
  return true;
}

struct SimplifySettings {
  int vertex_shortcut_attempts = 50;   ///< random waypoint pairs i < j joined directly when the motion is valid
  int partial_shortcut_attempts = 100; ///< random points on two segments joined directly (OMPL's shortcutPath)
  int smoothing_rounds = 3;            ///< corner-cutting rounds (Chaikin, kept where the cut is valid)
  std::size_t max_waypoints = 256;     ///< smoothing stops before exceeding this many waypoints
};

/// Shortens a valid path in place: vertex shortcuts, then partial shortcuts between random points on the path.
/// Every segment of the result is one that passed motion_valid itself (a piece of a checked segment is checked
/// again: motion checks sample at fixed steps, so a piece's samples are not the whole's), so the path stays valid;
/// each replacement is shorter by the triangle inequality.
template <collision::ValidityChecker C>
void shortcut_path(const C& checker, Path<typename C::Configuration>& path, double resolution,
                   const SimplifySettings& settings, Rng& rng, std::uint64_t& states) {
  using Configuration = typename C::Configuration;
  for (int k = 0; k < settings.vertex_shortcut_attempts && path.size() > 2; ++k) {
    std::uniform_int_distribution<std::size_t> pick(0, path.size() - 1);
    std::size_t i = pick(rng), j = pick(rng);
    if (i > j) std::swap(i, j);
    if (j < i + 2) continue;
    if (checked_motion(checker, path[i], path[j], resolution, states))
      path.erase(path.begin() + static_cast<std::ptrdiff_t>(i + 1), path.begin() + static_cast<std::ptrdiff_t>(j));
  }
  std::vector<double> cumulative;
  for (int k = 0; k < settings.partial_shortcut_attempts && path.size() > 2; ++k) {
    cumulative.assign(1, 0.0);
    for (std::size_t i = 1; i < path.size(); ++i) cumulative.push_back(cumulative.back() + (path[i] - path[i - 1]).norm());
    const double total = cumulative.back();
    if (!(total > 0.0)) break;
    std::uniform_real_distribution<double> u(0.0, total);
    double s1 = u(rng), s2 = u(rng);
    if (s1 > s2) std::swap(s1, s2);
    auto segment_of = [&](double s) {
      const auto it = std::upper_bound(cumulative.begin(), cumulative.end(), s);
      return std::min<std::size_t>(static_cast<std::size_t>(it - cumulative.begin()) - 1, path.size() - 2);
    };
    const std::size_t i = segment_of(s1), j = segment_of(s2);
    if (i == j) continue;
    auto point_at = [&](double s, std::size_t seg) -> Configuration {
      const double len = cumulative[seg + 1] - cumulative[seg];
      const double t = len > 0.0 ? (s - cumulative[seg]) / len : 0.0;
      return path[seg] + t * (path[seg + 1] - path[seg]);
    };
    const Configuration a = point_at(s1, i), b = point_at(s2, j);
    // path[0..i], a, b, path[j+1..]: the three new segments are checked; motion_valid(x, y) checks y, not x.
    // The shortcut first: it is the one that fails; the pieces lie on valid segments and rarely do.
    if (!checked_motion(checker, a, b, resolution, states) || !checked_motion(checker, path[i], a, resolution, states) ||
        !checked_motion(checker, b, path[j + 1], resolution, states))
      continue;
    Path<Configuration> next(path.begin(), path.begin() + static_cast<std::ptrdiff_t>(i + 1));
    next.push_back(a);
    next.push_back(b);
    next.insert(next.end(), path.begin() + static_cast<std::ptrdiff_t>(j + 1), path.end());
    path = std::move(next);
  }
}

/// Rounds the corners of a valid path in place: each interior waypoint q_i is replaced by the points a quarter of
/// the way along its two segments, when the three segments that replace the corner are valid (Chaikin's corner
/// cutting): from the previous kept point to the first, the cut, and from the second to q_{i+1}.
template <collision::ValidityChecker C>
void smooth_path(const C& checker, Path<typename C::Configuration>& path, double resolution,
                 const SimplifySettings& settings, std::uint64_t& states) {
  using Configuration = typename C::Configuration;
  for (int round = 0; round < settings.smoothing_rounds && path.size() > 2; ++round) {
    if (2 * path.size() > settings.max_waypoints) break;
    Path<Configuration> next;
    next.push_back(path.front());
    bool changed = false;
    for (std::size_t i = 1; i + 1 < path.size(); ++i) {
      const Configuration a = path[i] + 0.25 * (path[i - 1] - path[i]);
      const Configuration b = path[i] + 0.25 * (path[i + 1] - path[i]);
      // next.back() -> a, a -> b, b -> path[i+1]; if the cut is refused, next.back() -> path[i] is either an old
      // segment or was checked as the previous cut's b -> path[i+1].
      if (checked_motion(checker, a, b, resolution, states) && checked_motion(checker, next.back(), a, resolution, states) &&
          checked_motion(checker, b, path[i + 1], resolution, states)) {
        next.push_back(a);
        next.push_back(b);
        changed = true;
      } else {
        next.push_back(path[i]);
      }
    }
    next.push_back(path.back());
    path = std::move(next);
    if (!changed) break;
  }
}

}  // namespace nodtamp::motion
