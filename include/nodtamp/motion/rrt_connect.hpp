#pragma once
/// @file rrt_connect.hpp
/// RRT-Connect (Kuffner and LaValle 2000) over any robot and any validity checker: two trees, one rooted at the
/// start and one at the goals, grown alternately; each new node of one tree pulls the other toward it until they
/// meet. Returns a path whose every segment passed motion_valid at settings.edge_resolution:
///   solved => path.front() = start, path.back() in goals, checker.motion_valid(path[i], path[i+1], h) for all i.
///
/// Deterministic: the same seed, problem and settings give the same path, unless the time limit cuts the search.

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "nodtamp/collision/validity_checker.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/motion/path.hpp"
#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::motion {

enum class PlanStatus {
  kSolved,          ///< path found (and simplified when asked)
  kInvalidStart,    ///< the start is outside the limits or in collision (message says which)
  kInvalidGoal,     ///< every goal is outside the limits or in collision, or no goal configuration was found
  kTimeLimit,       ///< time_limit_s ran out before the trees met
  kIterationLimit,  ///< max_iterations ran out before the trees met
};

inline const char* to_string(PlanStatus s) {
  switch (s) {
    case PlanStatus::kSolved: return "solved";
    case PlanStatus::kInvalidStart: return "invalid start";
    case PlanStatus::kInvalidGoal: return "invalid goal";
    case PlanStatus::kTimeLimit: return "time limit";
    case PlanStatus::kIterationLimit: return "iteration limit";
  }
  return "unknown";
}

struct RrtConnectSettings {
  double range = 0.0;                  ///< longest tree edge (joint-space L2); 0: default_range(robot)
  double edge_resolution = 1.0 / 32.0; ///< motion checks sample every this much joint-space distance
  int max_iterations = 100000;         ///< tree-growing iterations (one extend + one connect each)
  double time_limit_s = 1.0;           ///< wall clock for the search (simplification has its own budget)
  std::uint64_t seed = 0;              ///< seeds sampling and simplification
  bool simplify = true;                ///< shortcut and smooth the raw path
  SimplifySettings simplification{};   ///< its own budget: simplification.max_state_checks, .time_limit_s
};

struct PlanStats {
  int iterations = 0;
  std::uint64_t state_checks = 0;   ///< states checked by motion checks (all of them, search and simplification)
  std::uint64_t motion_checks = 0;  ///< motion_valid calls (of the search)
  std::uint64_t simplify_state_checks = 0;  ///< the part of state_checks spent by simplification
  bool simplify_budget_exhausted = false;   ///< simplification stopped at its budget (the path is valid, less short)
  std::size_t start_tree_nodes = 0, goal_tree_nodes = 0;
  double search_time_s = 0.0, simplify_time_s = 0.0, total_time_s = 0.0;
  double raw_path_length = 0.0;     ///< joint-space length before simplification
  double path_length = 0.0;         ///< after
};

template <class Configuration>
struct PlanResult {
  PlanStatus status = PlanStatus::kIterationLimit;
  Path<Configuration> path;  ///< start ... goal when solved, empty otherwise
  PlanStats stats;
  std::string message;       ///< why it failed, in words
  bool solved() const { return status == PlanStatus::kSolved; }
};

namespace detail_rrt {

template <class Configuration>
struct Tree {
  std::vector<Configuration> nodes;
  std::vector<int> parent;  ///< -1 for roots

  int add(const Configuration& q, int parent_index) {
    nodes.push_back(q);
    parent.push_back(parent_index);
    return static_cast<int>(nodes.size()) - 1;
  }
  /// argmin_i |nodes_i - q| by a linear scan (trees here stay small: RRT-Connect meets in few nodes).
  int nearest(const Configuration& q) const {
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      const double d = (nodes[i] - q).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(i);
      }
    }
    return best;
  }
  /// Node i, its parent, ..., the root.
  std::vector<Configuration> to_root(int i) const {
    std::vector<Configuration> out;
    for (; i >= 0; i = parent[i]) out.push_back(nodes[i]);
    return out;
  }
};

/// Why q is invalid, in words, when the checker can say (collision::Scene::first_contact).
template <class C, class Configuration>
std::string reason(const C& checker, const Configuration& q) {
  if constexpr (requires { checker.first_contact(q); }) {
    if (auto c = checker.first_contact(q)) return c->describe();
  }
  return "in collision";
}

template <robot::Robot R>
std::string limits_violation(const R& robot, const typename R::Configuration& q) {
  if (q.size() != robot.dof())
    return "has " + std::to_string(q.size()) + " joints, the robot has " + std::to_string(robot.dof());
  if (!q.allFinite()) return "contains NaN or infinite values";
  const auto lo = robot.lower_limits();
  const auto hi = robot.upper_limits();
  for (int i = 0; i < robot.dof(); ++i)
    if (q[i] < lo[i] || q[i] > hi[i])
      return "joint " + std::to_string(i) + " = " + std::to_string(q[i]) + " is outside its limits [" +
             std::to_string(lo[i]) + ", " + std::to_string(hi[i]) + "]";
  return {};
}

}  // namespace detail_rrt

/// The default range: 20% of the diagonal of the joint-limit box (OMPL's choice), each joint's span counted up to
/// 2 pi: a revolute joint with limits +-2 pi reaches no pose that a 2 pi span does not, and counting its 4 pi made
/// the first step of a six-axis arm 6.2 rad.
template <robot::Robot R>
double default_range(const R& robot) {
  const Eigen::VectorXd span = (robot.upper_limits() - robot.lower_limits()).template cast<double>();
  return 0.2 * span.cwiseMin(2.0 * std::numbers::pi).norm();
}

/// Plans from start to any of the goals. Bad settings or wrongly sized configurations throw InvalidArgument; a start
/// or goal outside the limits or in collision is reported in the result.
template <robot::Robot R, collision::ValidityChecker C>
  requires std::same_as<typename R::Configuration, typename C::Configuration>
PlanResult<typename R::Configuration> rrt_connect(const R& robot, const C& checker,
                                                  const typename R::Configuration& start,
                                                  std::span<const typename R::Configuration> goals,
                                                  const RrtConnectSettings& settings = {}) {
  using Configuration = typename R::Configuration;
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  if (!(settings.edge_resolution > 0.0) || !std::isfinite(settings.edge_resolution))
    detail::fail("RrtConnectSettings.edge_resolution must be positive and finite");
  if (!(settings.range >= 0.0) || !std::isfinite(settings.range)) detail::fail("RrtConnectSettings.range must be >= 0");
  if (settings.max_iterations < 1) detail::fail("RrtConnectSettings.max_iterations must be >= 1");
  if (!(settings.time_limit_s > 0.0)) detail::fail("RrtConnectSettings.time_limit_s must be positive");
  if (settings.simplify) validate(settings.simplification);
  if (start.size() != robot.dof()) detail::fail("planner start " + detail_rrt::limits_violation(robot, start));
  if (goals.empty()) detail::fail("planner needs at least one goal configuration");
  for (const auto& g : goals)
    if (g.size() != robot.dof()) detail::fail("planner goal " + detail_rrt::limits_violation(robot, g));

  PlanResult<Configuration> result;
  PlanStats& stats = result.stats;
  auto finish = [&](PlanStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    stats.total_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return result;
  };
  if (auto why = detail_rrt::limits_violation(robot, start); !why.empty())
    return finish(PlanStatus::kInvalidStart, "start " + why);
  if (!checker.valid(start)) return finish(PlanStatus::kInvalidStart, "start: " + detail_rrt::reason(checker, start));

  detail_rrt::Tree<Configuration> start_tree, goal_tree;
  start_tree.add(start, -1);
  std::string goal_problem;
  for (const auto& g : goals) {
    if (auto why = detail_rrt::limits_violation(robot, g); !why.empty()) {
      if (goal_problem.empty()) goal_problem = "goal " + why;
      continue;
    }
    if (!checker.valid(g)) {
      if (goal_problem.empty()) goal_problem = "goal: " + detail_rrt::reason(checker, g);
      continue;
    }
    goal_tree.add(g, -1);
  }
  if (goal_tree.nodes.empty()) return finish(PlanStatus::kInvalidGoal, goal_problem);

  const double range = settings.range > 0.0 ? settings.range : default_range(robot);
  const double h = settings.edge_resolution;
  const auto deadline = t0 + std::chrono::duration<double>(settings.time_limit_s);
  Rng rng(settings.seed);

  auto motion = [&](const Configuration& a, const Configuration& b) {
    ++stats.motion_checks;
    return checked_motion(checker, a, b, h, stats.state_checks);
  };
  // The point at most `range` from `from` toward `to`; sets reached when that is `to` itself.
  auto steer = [&](const Configuration& from, const Configuration& to, bool& reached) -> Configuration {
    const double d = (to - from).norm();
    reached = d <= range;
    return reached ? to : Configuration(from + (range / d) * (to - from));
  };

  Path<Configuration> raw;
  bool solved = false, direct = false;
  detail_rrt::Tree<Configuration>* grow = &start_tree;
  detail_rrt::Tree<Configuration>* other = &goal_tree;
  // A direct connection first: free problems need no tree at all.
  for (std::size_t g = 0; g < goal_tree.nodes.size() && !solved; ++g) {
    if ((goal_tree.nodes[g] - start).norm() <= range && motion(start, goal_tree.nodes[g])) {
      raw = {start, goal_tree.nodes[g]};
      solved = direct = true;
    }
  }
  int iteration = 0;
  for (; !solved && iteration < settings.max_iterations; ++iteration) {
    if ((iteration & 7) == 0 && Clock::now() > deadline) break;
    const Configuration target = robot.random_configuration(rng);
    const int near = grow->nearest(target);
    bool reached = false;
    const Configuration q_new = steer(grow->nodes[near], target, reached);
    if (!motion(grow->nodes[near], q_new)) {
      std::swap(grow, other);
      continue;
    }
    const int added = grow->add(q_new, near);
    // Connect: pull the other tree toward q_new in steps of `range` until it arrives or is blocked.
    int tip = other->nearest(q_new);
    for (;;) {
      bool arrived = false;
      const Configuration q_step = steer(other->nodes[tip], q_new, arrived);
      if (!motion(other->nodes[tip], q_step)) break;
      tip = other->add(q_step, tip);
      if (arrived) {
        solved = true;
        break;
      }
    }
    if (solved) {
      // grow: added ... its root; other: tip (== q_new) ... its root.
      auto from_grow = grow->to_root(added);
      auto from_other = other->to_root(tip);
      std::reverse(from_grow.begin(), from_grow.end());
      raw = std::move(from_grow);
      raw.insert(raw.end(), from_other.begin() + 1, from_other.end());  // skip the duplicate q_new
      if (grow != &start_tree) std::reverse(raw.begin(), raw.end());
      break;
    }
    std::swap(grow, other);
  }
  stats.iterations = iteration + (solved && !direct ? 1 : 0);  // the solving iteration breaks before ++
  stats.start_tree_nodes = start_tree.nodes.size();
  stats.goal_tree_nodes = goal_tree.nodes.size();
  const auto t_search = Clock::now();
  stats.search_time_s = std::chrono::duration<double>(t_search - t0).count();
  if (!solved) {
    if (iteration >= settings.max_iterations)
      return finish(PlanStatus::kIterationLimit,
                    "no path after " + std::to_string(settings.max_iterations) + " iterations");
    return finish(PlanStatus::kTimeLimit, "no path within the time limit of " + std::to_string(settings.time_limit_s) +
                                              " s (" + std::to_string(iteration) + " iterations)");
  }
  stats.raw_path_length = path_length(raw);
  if (settings.simplify && raw.size() > 2) {
    const SimplifyReport report = simplify_path(checker, raw, h, settings.simplification, rng);
    stats.state_checks += report.states;
    stats.simplify_state_checks = report.states;
    stats.simplify_budget_exhausted = report.budget_exhausted;
  }
  stats.path_length = path_length(raw);
  stats.simplify_time_s = std::chrono::duration<double>(Clock::now() - t_search).count();
  result.path = std::move(raw);
  return finish(PlanStatus::kSolved, {});
}

/// One goal.
template <robot::Robot R, collision::ValidityChecker C>
  requires std::same_as<typename R::Configuration, typename C::Configuration>
PlanResult<typename R::Configuration> rrt_connect(const R& robot, const C& checker,
                                                  const typename R::Configuration& start,
                                                  const typename R::Configuration& goal,
                                                  const RrtConnectSettings& settings = {}) {
  const typename R::Configuration goals[1] = {goal};
  return rrt_connect(robot, checker, start, std::span<const typename R::Configuration>(goals, 1), settings);
}

}  // namespace nodtamp::motion
