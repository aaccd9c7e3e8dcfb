#pragma once
/// @file path.hpp
/// Joint-space paths (piecewise-linear, a list of waypoints) and their simplification against a validity checker:
///   length(path) = sum_i |q_{i+1} - q_i|;  shortcut and smooth never make a valid path invalid or longer.

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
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
  int vertex_shortcut_attempts = 50;   ///< waypoint pairs i < j tried for a direct join, farthest j first (each once)
  int partial_shortcut_attempts = 100; ///< random points on two segments joined directly (OMPL's shortcutPath)
  /// A partial shortcut is checked only when it would shorten the path by at least this fraction of its length:
  /// late candidates on a nearly straight path gain little and each success costs a full motion check.
  double min_partial_gain = 0.01;
  int partial_patience = 30;           ///< partial shortcutting stops after this many attempts in a row gained nothing
  int smoothing_rounds = 0;            ///< corner-cutting rounds (Chaikin, kept where the cut is valid); see docs/motion.md
  std::size_t max_waypoints = 256;     ///< smoothing stops before exceeding this many waypoints
  /// The budget: no new motion check starts once simplification has checked this many states (0: no limit), or once
  /// time_limit_s has passed. What was done by then is kept (it is valid); a time cut makes the result depend on
  /// the machine, a state budget does not.
  std::uint64_t max_state_checks = 20000;
  double time_limit_s = 0.25;
};

/// Throws InvalidArgument naming the first SimplifySettings field that is out of range.
inline void validate(const SimplifySettings& s) {
  if (s.vertex_shortcut_attempts < 0) detail::fail("SimplifySettings.vertex_shortcut_attempts must be >= 0");
  if (s.partial_shortcut_attempts < 0) detail::fail("SimplifySettings.partial_shortcut_attempts must be >= 0");
  if (!(s.min_partial_gain >= 0.0) || !(s.min_partial_gain < 1.0))
    detail::fail("SimplifySettings.min_partial_gain must be in [0, 1)");
  if (s.partial_patience < 1) detail::fail("SimplifySettings.partial_patience must be >= 1");
  if (s.smoothing_rounds < 0) detail::fail("SimplifySettings.smoothing_rounds must be >= 0");
  if (s.max_waypoints < 2) detail::fail("SimplifySettings.max_waypoints must be >= 2");
  if (!(s.time_limit_s > 0.0)) detail::fail("SimplifySettings.time_limit_s must be positive");
}

/// What a simplification did and why it stopped.
struct SimplifyReport {
  std::uint64_t states = 0;        ///< states checked
  int shortcuts = 0;               ///< vertex and partial shortcuts applied
  int corners_cut = 0;             ///< corners replaced by smoothing
  bool budget_exhausted = false;   ///< max_state_checks or time_limit_s stopped it early
};

namespace detail_path {

/// The simplification's budget, shared by its stages.
class Budget {
 public:
  using Clock = std::chrono::steady_clock;
  Budget(const SimplifySettings& s, SimplifyReport& report)
      : report_(report),
        max_states_(s.max_state_checks),
        // Capped at a year so that a huge limit cannot overflow the clock's integer ticks.
        deadline_(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(std::min(s.time_limit_s, 3.2e7)))) {}
  /// False (and the report says so) once the states or the time are spent: no new check may start.
  bool allows_another_check() {
    if ((max_states_ > 0 && report_.states >= max_states_) || Clock::now() > deadline_) report_.budget_exhausted = true;
    return !report_.budget_exhausted;
  }
  SimplifyReport& report() { return report_; }

 private:
  SimplifyReport& report_;
  std::uint64_t max_states_;
  Clock::time_point deadline_;
};

/// Vertex shortcuts: from each waypoint i in turn, the farthest later waypoint j > i + 1 that it joins directly
/// (each pair tried at most once, so a short path is settled in a few checks, not in many random retries).
template <collision::ValidityChecker C>
void vertex_shortcuts(const C& checker, Path<typename C::Configuration>& path, double resolution,
                      const SimplifySettings& settings, Budget& budget) {
  int attempts = 0;
  for (std::size_t i = 0; i + 2 < path.size(); ++i) {
    for (std::size_t j = path.size() - 1; j >= i + 2; --j) {
      if (attempts++ >= settings.vertex_shortcut_attempts || !budget.allows_another_check()) return;
      if (checked_motion(checker, path[i], path[j], resolution, budget.report().states)) {
        path.erase(path.begin() + static_cast<std::ptrdiff_t>(i + 1), path.begin() + static_cast<std::ptrdiff_t>(j));
        ++budget.report().shortcuts;
        break;
      }
    }
  }
}

/// Partial shortcuts between random points a (on segment i) and b (on segment j > i), OMPL's shortcutPath, checked
/// only when they gain at least min_partial_gain of the length.
template <collision::ValidityChecker C>
void partial_shortcuts(const C& checker, Path<typename C::Configuration>& path, double resolution,
                       const SimplifySettings& settings, Rng& rng, Budget& budget) {
  using Configuration = typename C::Configuration;
  std::vector<double> cumulative;
  int fruitless = 0;
  for (int k = 0; k < settings.partial_shortcut_attempts && path.size() > 2 && fruitless < settings.partial_patience;
       ++k) {
    cumulative.assign(1, 0.0);
    for (std::size_t i = 1; i < path.size(); ++i) cumulative.push_back(cumulative.back() + (path[i] - path[i - 1]).norm());
    const double total = cumulative.back();
    if (!(total > 0.0)) return;
    std::uniform_real_distribution<double> u(0.0, total);
    double s1 = u(rng), s2 = u(rng);
    if (s1 > s2) std::swap(s1, s2);
    ++fruitless;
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
    if ((s2 - s1) - (b - a).norm() < settings.min_partial_gain * total) continue;  // not worth a check
    if (!budget.allows_another_check()) return;
    // path[0..i], a, b, path[j+1..]: the three new segments are checked; motion_valid(x, y) checks y, not x.
    // The shortcut first: it is the one that fails; the pieces lie on valid segments and rarely do.
    auto& states = budget.report().states;
    if (!checked_motion(checker, a, b, resolution, states) || !checked_motion(checker, path[i], a, resolution, states) ||
        !checked_motion(checker, b, path[j + 1], resolution, states))
      continue;
    fruitless = 0;
    ++budget.report().shortcuts;
    Path<Configuration> next(path.begin(), path.begin() + static_cast<std::ptrdiff_t>(i + 1));
    next.push_back(a);
    next.push_back(b);
    next.insert(next.end(), path.begin() + static_cast<std::ptrdiff_t>(j + 1), path.end());
    path = std::move(next);
  }
}

}  // namespace detail_path

/// Shortens a valid path in place: vertex shortcuts, then partial shortcuts between random points on the path.
/// Every segment of the result is one that passed motion_valid itself (a piece of a checked segment is checked
/// again: motion checks sample at fixed steps, so a piece's samples are not the whole's), so the path stays valid;
/// each replacement is shorter by the triangle inequality. Stops early when the settings' budget is spent.
template <collision::ValidityChecker C>
SimplifyReport shortcut_path(const C& checker, Path<typename C::Configuration>& path, double resolution,
                             const SimplifySettings& settings, Rng& rng) {
  validate(settings);
  SimplifyReport report;
  detail_path::Budget budget(settings, report);
  detail_path::vertex_shortcuts(checker, path, resolution, settings, budget);
  detail_path::partial_shortcuts(checker, path, resolution, settings, rng, budget);
  return report;
}

/// Rounds the corners of a valid path in place: each interior waypoint q_i is replaced by the points a quarter of
/// the way along its two segments, when the three segments that replace the corner are valid (Chaikin's corner
/// cutting): from the previous kept point to the first, the cut, and from the second to q_{i+1}.
template <collision::ValidityChecker C>
SimplifyReport smooth_path(const C& checker, Path<typename C::Configuration>& path, double resolution,
                           const SimplifySettings& settings) {
  using Configuration = typename C::Configuration;
  validate(settings);
  SimplifyReport report;
  detail_path::Budget budget(settings, report);
  std::uint64_t& states = report.states;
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
      if (budget.allows_another_check() && checked_motion(checker, a, b, resolution, states) &&
          checked_motion(checker, next.back(), a, resolution, states) &&
          checked_motion(checker, b, path[i + 1], resolution, states)) {
        next.push_back(a);
        next.push_back(b);
        ++report.corners_cut;
        changed = true;
      } else {
        next.push_back(path[i]);
      }
    }
    next.push_back(path.back());
    path = std::move(next);
    if (!changed || report.budget_exhausted) break;
  }
  return report;
}

/// Shortcuts then smoothing under one budget (SimplifySettings), as rrt_connect runs them.
template <collision::ValidityChecker C>
SimplifyReport simplify_path(const C& checker, Path<typename C::Configuration>& path, double resolution,
                             const SimplifySettings& settings, Rng& rng) {
  const auto started = std::chrono::steady_clock::now();
  SimplifyReport report = shortcut_path(checker, path, resolution, settings, rng);
  if (report.budget_exhausted) return report;
  SimplifySettings rest = settings;  // what is left of the budget
  if (rest.max_state_checks > 0) rest.max_state_checks -= std::min(rest.max_state_checks - 1, report.states);
  rest.time_limit_s = std::max(1e-9, settings.time_limit_s -
                                         std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  const SimplifyReport smoothing = smooth_path(checker, path, resolution, rest);
  report.states += smoothing.states;
  report.corners_cut = smoothing.corners_cut;
  report.budget_exhausted = smoothing.budget_exhausted;
  return report;
}

}  // namespace nodtamp::motion
