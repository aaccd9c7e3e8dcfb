#pragma once
/// @file motion_planner.hpp
/// Planning to a tool pose, and the facade the policy layer uses.
///
/// sample_goal_configurations: valid q with tool_pose(q) = world_T_tool (within the IK tolerances), by IK with
/// random restarts whose accept predicate is checker.valid, each angle taken at the turn nearest the start
/// (robot::nearest_equivalent, for robots that say which joints are angles). plan_to_pose plans to all of them at once (the goal
/// tree of RRT-Connect has one root per sample), so the planner picks whichever is easiest to reach.

#include <cstdio>
#include <Eigen/Core>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/collision/validity_checker.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::motion {

struct GoalSamplingSettings {
  robot::IkSettings ik{};       ///< per IK call; its seed is replaced by seed + call index
  int num_goals = 4;            ///< stop after this many distinct valid goal configurations
  int max_ik_calls = 12;        ///< IK calls in all (each with its own restarts)
  double min_separation = 0.05; ///< joint-space distance below which two solutions count as one
  std::uint64_t seed = 0;
  bool first_from_start = true; ///< the first IK call starts from the planning start (finds the nearby solution)
  bool nearest_turn = true;     ///< each angle of a goal at the turn nearest the start (robot::nearest_equivalent)
};

template <class Configuration>
struct GoalSamples {
  std::vector<Configuration> goals;  ///< valid, distinct; empty when none was found
  int ik_calls = 0;
  std::string message;               ///< why none was found (the last IK message)
};

/// Valid configurations reaching world_T_tool, for any robot with IK and any checker.
template <robot::Robot R, collision::ValidityChecker C>
  requires std::same_as<typename R::Configuration, typename C::Configuration>
GoalSamples<typename R::Configuration> sample_goal_configurations(const R& robot, const C& checker,
                                                                  const se3::Pose& world_T_tool,
                                                                  const typename R::Configuration& start,
                                                                  const GoalSamplingSettings& settings = {}) {
  using Configuration = typename R::Configuration;
  se3::require_pose(world_T_tool, "goal tool pose");
  if (settings.num_goals < 1 || settings.max_ik_calls < 1) detail::fail("GoalSamplingSettings need num_goals, max_ik_calls >= 1");
  GoalSamples<Configuration> out;
  const std::function<bool(const Configuration&)> accept = [&](const Configuration& q) { return checker.valid(q); };
  for (int call = 0; call < settings.max_ik_calls && static_cast<int>(out.goals.size()) < settings.num_goals; ++call) {
    robot::IkSettings ik = settings.ik;
    ik.seed = derive_seed(settings.seed, seed_streams::kGoalIk, static_cast<std::uint64_t>(call));
    std::optional<Configuration> initial;
    if (call == 0 && settings.first_from_start && detail_rrt::limits_violation(robot, start).empty()) initial = start;
    const auto r = robot::solve_ik(robot, world_T_tool, ik, initial, accept);
    ++out.ik_calls;
    if (!r.solved()) {
      out.message = std::string("IK ") + robot::to_string(r.status) + (r.message.empty() ? "" : ": " + r.message);
      if (r.status == robot::IkStatus::kUnreachable) break;  // more restarts will not reach it either
      continue;
    }
    Configuration goal = r.q;
    if constexpr (robot::RobotWithRevoluteJoints<R>) {
      // The same pose at the turn of each angle nearest the start: IK's restarts land on any turn within the limits.
      if (settings.nearest_turn && start.size() == robot.dof()) {
        const Configuration nearer = robot::nearest_equivalent(robot, r.q, start);
        if (checker.valid(nearer)) goal = nearer;
      }
    }
    bool distinct = true;
    for (const auto& g : out.goals) distinct = distinct && (g - goal).norm() > settings.min_separation;
    if (distinct) out.goals.push_back(goal);
  }
  return out;
}

namespace detail_motion {

/// The kInvalidStart result for a start outside the limits or in collision, nullopt for a valid start; throws for a
/// start of the wrong size.
template <robot::Robot R, collision::ValidityChecker C>
std::optional<PlanResult<typename R::Configuration>> invalid_start(const R& robot, const C& checker,
                                                                   const typename R::Configuration& start) {
  if (start.size() != robot.dof()) detail::fail("plan_to_pose start " + detail_rrt::limits_violation(robot, start));
  PlanResult<typename R::Configuration> r;
  r.status = PlanStatus::kInvalidStart;
  if (auto why = detail_rrt::limits_violation(robot, start); !why.empty()) {
    r.message = "start " + why;
    return r;
  }
  if (!checker.valid(start)) {
    r.message = "start: " + detail_rrt::reason(checker, start);
    return r;
  }
  return std::nullopt;
}

}  // namespace detail_motion

/// plan_to_pose with its goal samples already drawn (sample_goal_configurations for world_T_tool): the same checks
/// and messages without sampling again. RRT-Connect plans to `goals` (e.g. the samples a caller prefers), or to all
/// samples when `goals` is empty. Without samples the status is kInvalidGoal and the message carries IK's reason.
template <robot::Robot R, collision::ValidityChecker C>
  requires std::same_as<typename R::Configuration, typename C::Configuration>
PlanResult<typename R::Configuration> plan_to_sampled_goals(const R& robot, const C& checker,
                                                            const typename R::Configuration& start,
                                                            const se3::Pose& world_T_tool,
                                                            const GoalSamples<typename R::Configuration>& samples,
                                                            std::span<const typename R::Configuration> goals = {},
                                                            const RrtConnectSettings& settings = {}) {
  using Configuration = typename R::Configuration;
  if (auto invalid = detail_motion::invalid_start(robot, checker, start)) return *invalid;
  if (samples.goals.empty()) {
    PlanResult<Configuration> r;
    r.status = PlanStatus::kInvalidGoal;
    const Eigen::Vector3d p = world_T_tool.translation();
    char where[96];
    std::snprintf(where, sizeof where, " at (%.3f, %.3f, %.3f) m", p.x(), p.y(), p.z());
    r.message = "no valid configuration reaches the tool pose" + std::string(where) + " after " +
                std::to_string(samples.ik_calls) + " IK calls (" + samples.message + ")";
    return r;
  }
  return rrt_connect(robot, checker, start,
                     goals.empty() ? std::span<const Configuration>(samples.goals) : goals, settings);
}

/// Plans from start to a tool pose: samples goal configurations, then RRT-Connect to all of them. When no valid
/// goal configuration is found the status is kInvalidGoal and the message carries IK's reason.
template <robot::Robot R, collision::ValidityChecker C>
  requires std::same_as<typename R::Configuration, typename C::Configuration>
PlanResult<typename R::Configuration> plan_to_pose(const R& robot, const C& checker,
                                                   const typename R::Configuration& start,
                                                   const se3::Pose& world_T_tool,
                                                   const RrtConnectSettings& settings = {},
                                                   const GoalSamplingSettings& goal_settings = {}) {
  // An invalid start needs no goals: say so before sampling them.
  if (auto invalid = detail_motion::invalid_start(robot, checker, start)) return *invalid;
  const auto samples = sample_goal_configurations(robot, checker, world_T_tool, start, goal_settings);
  return plan_to_sampled_goals(robot, checker, start, world_T_tool, samples, {}, settings);
}

/// The facade for the policy layer: a scene (owned), planner settings, and the calls it needs.
template <robot::SphereRobot R>
class MotionPlanner {
 public:
  using Configuration = typename R::Configuration;
  using Result = PlanResult<Configuration>;

  explicit MotionPlanner(collision::Scene<R> scene, RrtConnectSettings settings = {},
                         GoalSamplingSettings goal_settings = {})
      : scene_(std::move(scene)), settings_(settings), goal_settings_(goal_settings) {}

  collision::Scene<R>& scene() { return scene_; }
  const collision::Scene<R>& scene() const { return scene_; }
  RrtConnectSettings& settings() { return settings_; }
  GoalSamplingSettings& goal_settings() { return goal_settings_; }

  Result plan(const Configuration& start, const Configuration& goal) const {
    return rrt_connect(scene_.robot(), scene_, start, goal, settings_);
  }
  Result plan(const Configuration& start, std::span<const Configuration> goals) const {
    return rrt_connect(scene_.robot(), scene_, start, goals, settings_);
  }
  Result plan_to_pose(const Configuration& start, const se3::Pose& world_T_tool) const {
    return motion::plan_to_pose(scene_.robot(), scene_, start, world_T_tool, settings_, goal_settings_);
  }
  bool valid(const Configuration& q) const { return scene_.valid(q); }

 private:
  collision::Scene<R> scene_;
  RrtConnectSettings settings_;
  GoalSamplingSettings goal_settings_;
};

}  // namespace nodtamp::motion
