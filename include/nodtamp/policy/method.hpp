#pragma once
/// @file method.hpp
/// Stage 0 of plan_task: the method, i.e. what a baseline of paper 5.1 changes in the same pipeline.
/// - NDF+: skill reasoning and motion planning, but only the key frame of each skill (the contact pose) is adapted;
///   as in the original NDF pipeline, the motion planner reaches a pose backed off from it (pre-grasp along the
///   tool's approach axis, pre-placement along the demonstration's approach) and a straight line moves in
///   (SkillSimulationSettings::key_frame_approach).
/// - MimicGen+: demonstrated hand poses moved rigidly with the estimated object (or fixture) pose,
///   T_obj_now T_obj_src^-1 T_src[t], no shape adaptation; motion planning between segments.
/// - NSC: a random demonstration per skill slot, NDF adaptation, straight task-space transitions.
/// - Ours(-MP): skill reasoning and adaptation, straight task-space transitions instead of motion planning.
///   A straight transition is followed as an operational-space controller tracks it: resolved-rate steps from the
///   arm's configuration (robot/line_following.hpp), with no collision avoidance.
/// - Ours(-SR): a random demonstration per slot, adaptation, motion planning.
/// - Ours: all of it.

namespace nodtamp::policy {

enum class Method { kNdfPlus, kMimicGenPlus, kNsc, kOursNoMotionPlanning, kOursNoSkillReasoning, kOurs };
inline constexpr Method kAllMethods[] = {Method::kNdfPlus, Method::kMimicGenPlus, Method::kNsc,
                                         Method::kOursNoMotionPlanning, Method::kOursNoSkillReasoning, Method::kOurs};

inline const char* to_string(Method m) {
  switch (m) {
    case Method::kNdfPlus: return "NDF+";
    case Method::kMimicGenPlus: return "MimicGen+";
    case Method::kNsc: return "NSC";
    case Method::kOursNoMotionPlanning: return "Ours(-MP)";
    case Method::kOursNoSkillReasoning: return "Ours(-SR)";
    case Method::kOurs: return "Ours";
  }
  return "?";
}

enum class Adaptation {
  kFeatureTrajectory,  ///< every step by NDF-OPTIMIZE (Algorithm 1)
  kKeyFrame,           ///< only the contact step (NDF+)
  kRigid,              ///< demonstrated poses moved rigidly with the estimated object pose (MimicGen)
};

struct MethodConfig {
  bool skill_reasoning = true;  ///< uniform-cost search over skills; false: a seeded random skill per slot
  bool motion_planning = true;  ///< RRT-Connect between skills; false: straight task-space lines
  Adaptation adaptation = Adaptation::kFeatureTrajectory;
  bool replan_on_failure = true;  ///< try the next-best plan when one fails (beyond the paper)
  /// Grasps must close on observed points (PolicySettings::grasp_closure; beyond the paper): Ours and its ablations.
  bool grasp_closure = true;
};

inline MethodConfig config_of(Method m) {
  switch (m) {
    case Method::kNdfPlus: return {true, true, Adaptation::kKeyFrame, true, false};
    case Method::kMimicGenPlus: return {true, true, Adaptation::kRigid, true, false};
    case Method::kNsc: return {false, false, Adaptation::kFeatureTrajectory, false, false};
    case Method::kOursNoMotionPlanning: return {true, false, Adaptation::kFeatureTrajectory, true, true};
    case Method::kOursNoSkillReasoning: return {false, true, Adaptation::kFeatureTrajectory, false, true};
    case Method::kOurs: return {true, true, Adaptation::kFeatureTrajectory, true, true};
  }
  return {};
}

}  // namespace nodtamp::policy
