#pragma once
/// @file plan.hpp
/// What plan_task returns: a plan as segments to execute in order, and a result that says what happened.

#include <string>
#include <vector>

#include "nodtamp/se3/se3.hpp"

namespace nodtamp::policy {

/// One piece of a plan, executed in order.
template <class Configuration>
struct PlanSegment {
  /// kLook: the wrist camera observes at path.front() (the arm does not move; `object` names what it looks at).
  enum class Kind { kMotion, kInterpolation, kSkill, kCloseGripper, kOpenGripper, kLook };
  Kind kind = Kind::kMotion;
  std::vector<Configuration> path;     ///< joint waypoints (motion, interpolation, skill)
  std::vector<se3::Pose> hand_targets; ///< the tracked hand poses (skill, interpolation)
  std::string skill, object;           ///< what it belongs to
  /// m. kOpenGripper: the finger gap a release opens to (0: fully). kCloseGripper: the gap the planner expects the
  /// fingers to stop at on the object's observed points, and models them at until the release (0: not known, the
  /// fingers stay modelled open).
  double opening = 0.0;
};

inline const char* segment_kind_name(int kind) {
  static const char* names[] = {"motion", "interpolation", "skill", "close gripper", "open gripper", "look"};
  return kind >= 0 && kind < 6 ? names[kind] : "?";
}

struct PolicyTimings {
  double search_s = 0, adapt_s = 0, motion_s = 0, total_s = 0;
};

/// The result of plan_task.
template <class Configuration>
struct PolicyPlan {
  bool success = false;
  /// Why no plan was found: the first failure of the best plan by skill cost (the later plans are the fallbacks,
  /// and the last one's failure was often a futile one's), with how many plans were tried. The log has them all.
  std::string failure;
  std::vector<PlanSegment<Configuration>> segments;
  std::vector<std::string> chosen_skills;  ///< per skeleton slot
  double skill_cost = 0.0;                 ///< the search cost of the chosen plan
  int plans_tried = 0;
  int grasp_retries = 0;                   ///< re-simulations of a plan with another grasp (see max_grasp_retries)
  PolicyTimings timings;
  std::vector<std::string> log;  ///< one line per decision, for people
};

}  // namespace nodtamp::policy
