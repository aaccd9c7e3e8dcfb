#pragma once
/// @file nodtamp_policy.hpp
/// Algorithm 3 (NOD-TAMP-POLICY), computed offline as a whole plan, as a pipeline of stages, each in its own header
/// with its own settings:
///   0. the method (method.hpp): what a baseline of paper 5.1 changes;
///   1. the feature library (feature_library.hpp): every skill's feature trajectory, made once per field;
///   2. the observed scene (observed_scene.hpp): clouds encoded, completed and turned into obstacles, once per call;
///   3. the plan enumerator (plan_enumerator.hpp): skill plans in cost order over the goal's placement orders, with
///      a memory of what failed;
///   4. the skill simulator (skill_simulator.hpp): adaptation (Algorithm 1), goal sampling, motion planning,
///      tracking and gripper events for one skill plan, failing fast with a reason.
/// plan_task joins them: it simulates the enumerated plans in turn, retries a failed plan holding an object another
/// way (beyond the paper), and returns the first plan that simulates through, or why none did.
/// Thread safety: plan_task only reads its inputs; several plans may run in parallel on shared const inputs.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/planning/task.hpp"
#include "nodtamp/policy/adapt.hpp"
#include "nodtamp/policy/feature_library.hpp"
#include "nodtamp/policy/grasp_closure.hpp"
#include "nodtamp/policy/method.hpp"
#include "nodtamp/policy/observed_scene.hpp"
#include "nodtamp/policy/plan.hpp"
#include "nodtamp/policy/plan_enumerator.hpp"
#include "nodtamp/policy/skill_simulator.hpp"
#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::policy {

/// plan_task's settings, one group per stage (each validated by its own validate()).
struct PolicySettings {
  MethodConfig method{};                 ///< stage 0
  AdaptSettings adapt{};                 ///< Algorithm 1, used by the simulator's first step
  /// Grasp skills' contact poses must close on the object's observed points, searched nearby where they do not
  /// (grasp_closure.hpp, AdaptSettings::anchor_check); methods with MethodConfig::grasp_closure.
  GraspClosureSettings grasp_closure{};
  ObservedSceneSettings observed{};       ///< stage 2
  PlanEnumerationSettings enumeration{};  ///< stage 3 (and the grasp retries)
  SkillSimulationSettings simulation{};   ///< stage 4
  std::uint64_t seed = 0;                 ///< every random draw derives from it (derive_seed)
};

/// Tunes `s` for a learned descriptor field (descriptor::neural::NdfField), as found on mug set 1 and reported on the
/// test mugs (docs/neural.md, "The neural path tuned on its own"):
/// - A grasp candidate that passes the closure check is ranked when its matching cost is within 100x of the best
///   optimum's (AdaptSettings::alternative_max_cost_ratio; 2 for the training-free field). A learned field's
///   handle-grasp optimum can sit 1-5 cm beside the 5 mm handle tube across the closing direction, and the candidates
///   the closure check centres on the tube cost 2-50x more: within 2x, the closure check would drop them.
/// - Candidates take the demonstrated bearing (AdaptSettings::anchor_bearing_from_demonstration): the same field
///   turns its handle grasps 30-40 degrees about the vertical, and the held mug swings into the cabinet.
/// - Passing grasps are moved onto the middle of the pads' span (GraspClosureSettings::centre): a learned field's
///   grasp that closes can still sit up to max_offset (6 mm) off it, and with the visible side's bias that is past
///   what the fingers forgive.
/// - Fewer optimizations (with the training-free field's settings, adaptation took 95% of a 3 s TableClearHard plan):
///   every 3rd warm-started step optimized (AdaptSettings::stride; the steps between follow the demonstration), and LM
///   stopped at 0.1 mm / 0.1 mrad steps instead of 1 um / 1 urad, which most warm steps did not reach within their
///   15 iterations. The cold contact step keeps its 30 random starts: with 8, 12 or 16, two handle grasps of 30
///   TableClearHard trials on mug set 1 built on a wrong optimum.
inline void use_learned_field_settings(PolicySettings& s) {
  s.adapt.alternative_max_cost_ratio = 100.0;
  s.adapt.anchor_bearing_from_demonstration = true;
  s.grasp_closure.centre = true;
  s.adapt.stride = 3;
  s.adapt.first_step.step_tolerance = 1e-4;
  s.adapt.next_steps.step_tolerance = 1e-4;
}

/// Throws InvalidArgument naming the field (prefixed by `where`) unless every group is usable.
inline void validate(const PolicySettings& s, const std::string& where) {
  validate(s.observed, where + ".observed");
  validate(s.enumeration, where + ".enumeration");
  validate(s.simulation, where + ".simulation");
  if (s.adapt.contact_starts.count < 0) detail::fail(where + ".adapt.contact_starts.count must be >= 0");
  // The noise allowance of the simulator needs the observed scene's noise estimate.
  if (s.simulation.noise_overlap_sigmas > 0.0 && !(s.observed.noise_estimate.radius > 0.0))
    detail::fail(where + ".observed.noise_estimate.radius must be > 0 when simulation.noise_overlap_sigmas > 0");
}

namespace detail_policy {

/// "name(label object -> target), ...": a plan's skills for the log.
inline std::string describe_plan(const CandidatePlan& plan, const std::vector<skills::Skill>& library) {
  std::string names;
  const planning::Skeleton& skeleton = *plan.skeleton;
  for (std::size_t i = 0; i < skeleton.size(); ++i) {
    const skills::Skill& skill = library[static_cast<std::size_t>(plan.skills[i])];
    names += (i ? ", " : "") + skill.name + "(" + skill.label + " " + skeleton[i].object +
             (skeleton[i].grasp ? "" : " -> " + skeleton[i].target) + ")";
  }
  return names;
}

/// Throws InvalidArgument unless every goal object has a cloud and every goal target a known pose.
inline void validate_goal(const planning::Goal& goal, const Observation& observation) {
  for (const auto& p : goal.placements) {
    if (!observation.clouds.count(p.object)) detail::fail("plan_task: no observed cloud for goal object '" + p.object + "'");
    if (!p.target.empty() && !observation.fixtures.count(p.target))
      detail::fail("plan_task: no known pose for goal target '" + p.target + "'");
  }
}

}  // namespace detail_policy

/// Plans the whole task. `robot` is the arm at its real base; q_start its configuration now. Throws InvalidArgument
/// for bad input (configuration, clouds, goal, settings); a task it cannot plan is a result with success false and
/// the reason in `failure`.
template <robot::SphereRobot R, descriptor::DescriptorField Field>
PolicyPlan<typename R::Configuration> plan_task(const R& robot, const typename R::Configuration& q_start,
                                                const Observation& observation, const planning::Goal& goal,
                                                const Field& field, const FeatureLibrary<Field>& library,
                                                const PolicySettings& settings = {}) {
  using Configuration = typename R::Configuration;
  using Clock = std::chrono::steady_clock;
  const auto t_begin = Clock::now();
  auto seconds_since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  robot::require_configuration(robot, q_start, "plan_task start configuration");
  validate(observation, "plan_task");
  validate(settings, "PolicySettings");
  detail_policy::validate_goal(goal, observation);
  const MethodConfig& method = settings.method;
  PolicyPlan<Configuration> plan;

  // Stages 2-4, made once per call.
  std::vector<std::string> moved_objects;
  for (const auto& p : goal.placements) moved_objects.push_back(p.object);
  const ObservedScene<Field> observed(observation, moved_objects, field, settings.observed,
                                      settings.adapt.upright_objects, settings.grasp_closure);
  PlanEnumerator<Field> enumerator(goal, library.skills, observation.categories, field, library.queries.hand, method,
                                   settings.enumeration, settings.seed);
  SkillSimulator<R, Field> simulator(robot, q_start, observed, field, library, method, settings.adapt,
                                     settings.grasp_closure, settings.simulation, settings.seed,
                                     enumerator.movable_objects());
  auto finish = [&] {
    plan.timings.search_s = enumerator.search_seconds();
    plan.timings.total_s = seconds_since(t_begin);
  };

  while (const auto candidate = enumerator.next()) {
    plan.plans_tried = candidate->number;
    const std::string number = std::to_string(candidate->number);
    plan.log.push_back("plan " + number + ": " + detail_policy::describe_plan(*candidate, library.skills) +
                       ", feature cost " + std::to_string(candidate->cost));
    if (!candidate->skipped.empty()) {
      plan.log.push_back("plan " + number + " skipped: " + candidate->skipped);
      continue;
    }
    const planning::Skeleton& skeleton = *candidate->skeleton;
    PlanFailure failure;
    // Retries of this skill plan holding an object another way (beyond the paper): the grasp's hand turned half a
    // turn about its approach axis (a grasp reachable either way may leave the placement reachable only one way),
    // or the grasp anchored at the next distinct optimum of its contact step (where the field ranks a wrong-side
    // grasp first). variants[i] applies to grasp slot i.
    std::vector<GraspVariant> variants(skeleton.size());
    std::vector<int> executed_roll(skeleton.size(), 0), grasp_optima(skeleton.size(), 1);
    for (int retry = 0;; ++retry) {
      auto outcome = simulator.simulate(skeleton, candidate->skills, variants, executed_roll, grasp_optima, plan.log,
                                        plan.timings);
      failure.touched_movable = failure.touched_movable || outcome.touched_movable;
      if (outcome.succeeded()) {
        plan.success = true;
        plan.failure.clear();  // earlier plans' failures are in the log
        plan.segments = std::move(outcome.segments);
        plan.skill_cost = candidate->cost;
        for (int k : candidate->skills) plan.chosen_skills.push_back(library.skills[static_cast<std::size_t>(k)].name);
        plan.log.push_back("plan " + number + " is feasible");
        finish();
        return plan;
      }
      if (plan.failure.empty()) plan.failure = outcome.failure;
      plan.log.push_back("plan " + number + " failed: " + outcome.failure);
      const std::size_t failed_slot = outcome.failed_slot;
      failure.last_failed_slot = std::max(failure.last_failed_slot, failed_slot);
      // The grasp to vary: the last grasp of the failed slot's object up to the failed slot.
      std::optional<std::size_t> varied;
      for (std::size_t j = 0; j <= failed_slot && j < skeleton.size(); ++j)
        if (skeleton[j].grasp && skeleton[j].object == skeleton[failed_slot].object) varied = j;
      failure.failing_objects.insert(skeleton[failed_slot].object);
      if (!outcome.blocked_by.empty()) {
        plan.log.push_back("  plan " + number + " is blocked by '" + outcome.blocked_by +
                           "', which it moves later: no grasp retries");
        failure.blocked_by = outcome.blocked_by;
        failure.blocked_object = skeleton[failed_slot].object;
        break;
      }
      if (!varied || !method.replan_on_failure || retry >= settings.enumeration.max_grasp_retries) break;
      GraspVariant& v = variants[*varied];
      const bool adapts = method.adaptation != Adaptation::kRigid;
      if (failed_slot > *varied && v.roll < 0 && method.motion_planning && settings.simulation.use_hand_symmetry) {
        v.roll = 1 - executed_roll[*varied];
      } else if (adapts && v.optimum + 1 < grasp_optima[*varied]) {
        ++v.optimum;
        v.roll = -1;
      } else {
        break;
      }
      ++plan.grasp_retries;
      plan.log.push_back("  retrying plan " + number + " with " + skeleton[*varied].object + " held " +
                         (v.roll == 1 ? "with the hand turned" : v.roll == 0 ? "with the hand as adapted" : "as IK allows") +
                         ", grasp optimum " + std::to_string(v.optimum + 1) + " of " + std::to_string(grasp_optima[*varied]));
    }
    if (const std::string reorder = enumerator.record_failure(*candidate, failure); !reorder.empty())
      plan.log.push_back(reorder);
    if (!method.replan_on_failure) break;
  }
  finish();
  if (plan.failure.empty()) plan.failure = "no skill plan";
  else if (plan.plans_tried > 1)
    plan.failure += " (the best plan; " + std::to_string(plan.plans_tried) + " plans tried, the log has each)";
  return plan;
}

}  // namespace nodtamp::policy
