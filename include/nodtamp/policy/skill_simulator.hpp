#pragma once
/// @file skill_simulator.hpp
/// Stage 4 of plan_task: the skill simulator. Given one skill plan (a skill per skeleton slot), it simulates the
/// plan skill by skill against the observed scene, failing fast with a reason:
///   1. hand targets: Algorithm 1 (adapt_skill) adapts the skill to the observed cloud (NDF+: its key frame only,
///      approached on a straight line from a pose backed off from it; MimicGen+: the demonstration moved rigidly
///      with the estimated object pose); grasps must close on the observed points (grasp_closure.hpp);
///   2. the transition to the skill's first pose: goal configurations sampled by IK, sorted by whether IK can follow
///      the skill (and the lift after a grasp) from them, then RRT-Connect (without motion planning: a straight
///      task-space line followed by resolved-rate control, robot/line_following.hpp);
///   3. tracking: the adapted hand poses tracked by IK into joint waypoints, each checked against the observed
///      scene, split at gripper events (a grasp attaches the object's cloud to the hand, a release puts it back);
///   4. after a grasp, the straight lift off the support; after a release, the retreat.
/// It needs no world: the observed scene (observed_scene.hpp) is all it sees.
/// Lifetime and thread safety: a SkillSimulator refers to its inputs (robot, observed scene, field, library) and
/// keeps a cache of adapted skills, so it belongs to one plan_task call on one thread.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"
#include "nodtamp/planning/task.hpp"
#include "nodtamp/policy/adapt.hpp"
#include "nodtamp/policy/feature_library.hpp"
#include "nodtamp/policy/grasp_closure.hpp"
#include "nodtamp/policy/method.hpp"
#include "nodtamp/policy/observed_scene.hpp"
#include "nodtamp/policy/plan.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/line_following.hpp"
#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/skills/skill.hpp"

namespace nodtamp::policy {

/// The simulator's settings: motion planning, tracking and the gripper (validated by validate()).
struct SkillSimulationSettings {
  motion::RrtConnectSettings rrt = [] {
    motion::RrtConnectSettings s;
    s.time_limit_s = 0.5;
    return s;
  }();
  motion::GoalSamplingSettings goals = [] {
    motion::GoalSamplingSettings s;
    s.num_goals = 3;
    s.max_ik_calls = 6;
    s.ik.time_limit_s = 0.02;
    return s;
  }();
  robot::IkSettings tracking_ik = [] {
    robot::IkSettings s;
    s.position_tolerance = 5e-4;
    s.rotation_tolerance = 5e-3;
    s.max_restarts = 1;  // warm-started from the previous waypoint: a restart would jump
    s.max_iterations = 200;
    return s;
  }();
  double max_tracking_joint_step = 0.35;  ///< rad between consecutive waypoints: more is a discontinuity
  int interpolation_steps = 20;           ///< straight-line transitions (no motion planning)
  /// Straight-line transitions (no motion planning) are followed by resolved-rate steps from the current
  /// configuration, as the paper's operational-space controller tracks them (robot/line_following.hpp).
  robot::LineFollowingSettings line_following{};
  /// During a skill, the held object may overlap the observed cloud of the skill's target (the cabinet it is
  /// inserted into) by this many standard deviations of the two clouds' combined sensor noise, sqrt(s_held^2 +
  /// s_target^2), each estimated from its cloud (ObservedScene::noise): an overlap the noise explains is not
  /// evidence of a contact (at 5 mm noise every MugInsertion plan failed its insertion check without it;
  /// docs/reliability.md). The hand and fingers may overlap the target's cloud by this many of its own standard
  /// deviations (the robot model has no noise). Contacts with every other object, and of the rest of the arm, are
  /// checked in full. 0 turns it off.
  double noise_overlap_sigmas = 3.0;
  /// Check every tracked skill configuration against the observed clouds (the hand may touch the object it is
  /// about to grasp or has just released); a skill that collides fails its plan, and the next plan is tried.
  /// Straight-line transitions (methods without motion planning) are not checked: they have no alternative.
  bool check_skill_collisions = true;
  /// ... except the held object against the fixture it is placed into, at the release step and this many before it:
  /// a placement ends near the support by design, and with sensor noise the two observed clouds (each point a
  /// cloud_radius sphere) overlap there although the objects do not.
  int release_contact_steps = 3;
  /// m: the gap the fingers open to when letting go of an object (PlanSegment::opening of a release). Less than a
  /// full opening: in the cabinet the fingers open beside the handle, within the opening's width. The planning
  /// model uses this gap after a release (robots with set_finger_opening).
  double release_opening = 0.04;
  /// A parallel-jaw hand grasps the same way turned half a turn about its approach axis: when no goal configuration
  /// of a grasp skill's first pose lets IK follow the whole skill, the turned twin is tried. Methods with motion
  /// planning only.
  bool use_hand_symmetry = true;
  /// When no sampled goal configuration of a skill's first pose lets IK follow the skill, up to this many more
  /// rounds of goal sampling (GoalSamplingSettings, other seeds) look for one before planning to one that cannot.
  int untrackable_goal_rounds = 2;
  /// A grasp's goal configuration must also let IK follow the lift after it (to min_partial_lift before a placement,
  /// to lift_height at the end of a pick); methods with motion planning.
  bool goals_follow_lift = true;
  double post_grasp_lift = 0.05;  ///< m: after closing the fingers, lift straight up before planning on
  /// m: a key-frame method (NDF+) plans to a pose this far back from its key frame and moves in on a straight line,
  /// as the original NDF pipeline does with its pre-grasp and pre-placement poses: a grasp backs off along the
  /// tool's approach axis (-z), a placement along the demonstration's own approach to its key frame (in the
  /// fixture's frame).
  double key_frame_approach = 0.1;
  /// m: after a release, back the hand out along its approach axis (the tool's -z) before planning on. A
  /// demonstration's retreat may be cut off by the trimming to the steps nearest contact.
  double post_release_retreat = 0.06;
  double lift_height = 0.15;  ///< m: a pick without a target ends by lifting the hand this much
  int lift_steps = 15;
  /// m: a post-grasp lift that IK cannot follow to its end is kept when it got at least this high (the object is
  /// off its support, and the transition to the next skill takes it on); lower, the plan fails. Never for the lift
  /// that ends a pick (lift_height): that lift is the goal.
  double min_partial_lift = 0.02;
  /// The link held objects attach to and the links allowed to touch them. Unset: the robot's own
  /// (robot::RobotWithHand); a robot without them must set both.
  std::optional<int> hand_link;
  std::optional<std::vector<int>> finger_links;
};

/// Throws InvalidArgument naming the field (prefixed by `where`) unless every setting is usable.
inline void validate(const SkillSimulationSettings& s, const std::string& where) {
  auto positive = [&](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) detail::fail(where + "." + name + " must be > 0 and finite");
  };
  auto non_negative = [&](double v, const char* name) {
    if (!(v >= 0.0) || !std::isfinite(v)) detail::fail(where + "." + name + " must be >= 0 and finite");
  };
  non_negative(s.noise_overlap_sigmas, "noise_overlap_sigmas");
  positive(s.max_tracking_joint_step, "max_tracking_joint_step");
  non_negative(s.release_opening, "release_opening");
  non_negative(s.post_grasp_lift, "post_grasp_lift");
  non_negative(s.post_release_retreat, "post_release_retreat");
  positive(s.key_frame_approach, "key_frame_approach");
  non_negative(s.lift_height, "lift_height");
  non_negative(s.min_partial_lift, "min_partial_lift");
  if (s.interpolation_steps < 1) detail::fail(where + ".interpolation_steps must be >= 1");
  robot::validate(s.line_following, where + ".line_following");
  if (s.lift_steps < 1) detail::fail(where + ".lift_steps must be >= 1");
  if (s.untrackable_goal_rounds < 0) detail::fail(where + ".untrackable_goal_rounds must be >= 0");
}

/// How a retry holds a grasp slot's object (plan_task's grasp retries): roll -1 lets IK decide (use_hand_symmetry),
/// 0 keeps the hand as adapted, 1 turns it half a turn about its approach axis; optimum picks the contact step's
/// n-th distinct optimum (AdaptSettings::anchor_optimum).
struct GraspVariant {
  int roll = -1;
  int optimum = 0;
};

/// What one simulation of a skill plan found.
template <class Configuration>
struct SimulationOutcome {
  std::string failure;          ///< empty: every skill was planned (segments hold the plan)
  std::size_t failed_slot = 0;  ///< the slot that failed (or the last slot simulated)
  /// The movable object a failure ran into when a later slot of the plan moves it: another placement order, which
  /// moves it first, is the remedy, not another grasp.
  std::string blocked_by;
  bool touched_movable = false;  ///< a failure met another movable object, or its cause is unknown
  std::vector<PlanSegment<Configuration>> segments;
  bool succeeded() const { return failure.empty(); }
};

namespace detail_policy {

template <class Configuration>
struct Simulation {
  Configuration q;
  std::optional<Attachment> held;  // the hand holds `held_object` since world_T_ee_grasp
  std::string held_object;
  std::string just_released;  // the object let go by the last skill (the hand may start in contact with it)
  se3::Pose grasp_roll = se3::Pose::Identity();  // the half turn of the grasp being executed (Attachment::grasp_roll)
  std::vector<PlanSegment<Configuration>> segments;
};

/// `steps` poses interpolate(from, to, i / steps), i = 1..steps (from exclusive, to inclusive).
template <class Interpolate>
std::vector<se3::Pose> poses_between(const se3::Pose& from, const se3::Pose& to, int steps, Interpolate interpolate) {
  std::vector<se3::Pose> out;
  for (int i = 1; i <= steps; ++i) out.push_back(interpolate(from, to, static_cast<double>(i) / steps));
  return out;
}

/// `steps` poses on the screw motion from `from` to `to` (se3::interpolate).
inline std::vector<se3::Pose> straight_line(const se3::Pose& from, const se3::Pose& to, int steps) {
  return poses_between(from, to, steps, se3::interpolate);
}

/// `steps` poses on the straight task-space line from `from` to `to` (se3::interpolate_line).
inline std::vector<se3::Pose> task_space_line(const se3::Pose& from, const se3::Pose& to, int steps) {
  return poses_between(from, to, steps, se3::interpolate_line);
}

/// The targets tracked between two consecutive skill targets: `to` itself, or straight sub-steps of at most 1 cm and
/// 0.1 rad when the two are farther apart.
inline std::vector<se3::Pose> tracking_substeps(const se3::Pose& from, const se3::Pose& to) {
  const auto d = se3::distance(from, to);
  const int n = static_cast<int>(std::ceil(std::max(d.translation / 0.01, d.rotation / 0.1)));
  return n > 1 ? straight_line(from, to, n) : std::vector<se3::Pose>{to};
}

/// A pose as a string key, rounded to a micrometre (the adapted-skill cache's key for a grasp).
inline std::string pose_key(const se3::Pose& T) {
  std::string key;
  for (int i = 0; i < 12; ++i) key += std::to_string(static_cast<long long>(std::llround(T.matrix()(i % 3, i / 3) * 1e6))) + ",";
  return key;
}

/// The hand link and finger links: the settings' when set, else the robot's (robot::RobotWithHand).
template <robot::Robot R>
std::pair<int, std::vector<int>> hand_links_of(const R& robot, const SkillSimulationSettings& s) {
  int hand = -1;
  std::vector<int> fingers;
  if constexpr (robot::RobotWithHand<R>) {
    hand = robot.hand_link();
    fingers = robot.finger_links();
  }
  if (s.hand_link) hand = *s.hand_link;
  if (s.finger_links) fingers = *s.finger_links;
  if (hand < 0 || hand >= robot.num_links())
    detail::fail("SkillSimulationSettings::hand_link must name one of the robot's links (the robot offers none: "
                 "set it, or give the robot hand_link() and finger_links())");
  for (int l : fingers)
    if (l < 0 || l >= robot.num_links())
      detail::fail("SkillSimulationSettings::finger_links: link " + std::to_string(l) + " is not one of the robot's " +
                   std::to_string(robot.num_links()) + " links");
  return {hand, std::move(fingers)};
}

}  // namespace detail_policy

/// Simulates skill plans against one observed scene (see the file comment).
template <robot::SphereRobot R, descriptor::DescriptorField Field>
class SkillSimulator {
 public:
  using Configuration = typename R::Configuration;
  using Segment = PlanSegment<Configuration>;

  /// movable_objects: the goal's objects (a failure against one of them may depend on the placement order).
  SkillSimulator(const R& robot, const Configuration& q_start, const ObservedScene<Field>& observed,
                 const Field& field, const FeatureLibrary<Field>& library, const MethodConfig& method,
                 const AdaptSettings& adapt, const GraspClosureSettings& closure,
                 const SkillSimulationSettings& settings, std::uint64_t seed, std::set<std::string> movable_objects)
      : robot_(robot), q_start_(q_start), observed_(observed), field_(field), library_(library), method_(method),
        adapt_(adapt), closure_(closure), settings_(settings), seed_(seed),
        movable_objects_(std::move(movable_objects)), closure_offsets_(closure_search_offsets(closure)) {
    validate(settings, "SkillSimulationSettings");
    std::tie(hand_link_, finger_links_) = detail_policy::hand_links_of(robot, settings);
  }

  /// Simulates `skills` (library indices, one per slot of `skeleton`), grasp slot i held as variants[i]. Writes
  /// per slot the roll it executed (0 as adapted, 1 turned) into executed_roll and the number of grasp optima a
  /// retry may go through into grasp_optima; appends decisions to `log` and times to `timings`.
  SimulationOutcome<Configuration> simulate(const planning::Skeleton& skeleton, const std::vector<int>& skills,
                                            const std::vector<GraspVariant>& variants,
                                            std::vector<int>& executed_roll, std::vector<int>& grasp_optima,
                                            std::vector<std::string>& log, PolicyTimings& timings) {
    if (skills.size() != skeleton.size() || variants.size() != skeleton.size() ||
        executed_roll.size() != skeleton.size() || grasp_optima.size() != skeleton.size())
      detail::fail("SkillSimulator::simulate: skills, variants, executed_roll and grasp_optima need one entry per "
                   "skeleton slot (" + std::to_string(skeleton.size()) + ")");
    for (std::size_t i = 0; i < skills.size(); ++i) {
      if (skills[i] < 0 || static_cast<std::size_t>(skills[i]) >= library_.skills.size())
        detail::fail("SkillSimulator::simulate: skill index " + std::to_string(skills[i]) + " of slot " +
                     std::to_string(i) + " is not in the library");
      if (!skeleton[i].grasp && !observed_.observation().fixtures.count(skeleton[i].target))
        detail::fail("SkillSimulator::simulate: placement target '" + skeleton[i].target + "' of slot " +
                     std::to_string(i) + " has no known pose");
    }
    Run run{*this, skeleton, skills, variants, executed_roll, grasp_optima, log, timings,
            observed_.planning_scene(robot_), {q_start_, std::nullopt, "", "", se3::Pose::Identity(), {}}, {}, 0, {},
            false};
    for (std::size_t i = 0; i < skills.size() && run.failure.empty(); ++i) run.simulate_slot(i);
    SimulationOutcome<Configuration> out;
    out.failure = std::move(run.failure);
    out.failed_slot = run.failed_slot;
    out.blocked_by = std::move(run.blocked_by);
    out.touched_movable = run.touched_movable;
    out.segments = std::move(run.sim.segments);
    return out;
  }

 private:
  using Clock = std::chrono::steady_clock;
  enum class Tracking { kUntrackable, kCollides, kClear };

  /// One simulation: the scene as the plan changes it, the simulated robot, and the failure so far.
  struct Run {
    SkillSimulator& self;
    const planning::Skeleton& skeleton;
    const std::vector<int>& chosen_index;
    const std::vector<GraspVariant>& variants;
    std::vector<int>& executed_roll;
    std::vector<int>& grasp_optima;
    std::vector<std::string>& log;
    PolicyTimings& timings;
    collision::Scene<R> scene;
    detail_policy::Simulation<Configuration> sim;
    std::string failure;
    std::size_t failed_slot = 0;
    std::string blocked_by;
    bool touched_movable = false;
    // The simulator's inputs under the names the stages use.
    const R& robot = self.robot_;
    const Field& field = self.field_;
    const FeatureLibrary<Field>& library = self.library_;
    const ObservedScene<Field>& observed = self.observed_;
    const Observation& observation = self.observed_.observation();
    const MethodConfig& method = self.method_;
    const AdaptSettings& adapt_ = self.adapt_;
    const GraspClosureSettings& closure_ = self.closure_;
    const SkillSimulationSettings& s_ = self.settings_;
    const std::uint64_t seed_ = self.seed_;
    const int hand_link_ = self.hand_link_;
    const std::vector<int>& finger_links_ = self.finger_links_;
    const std::set<std::string>& movable_objects = self.movable_objects_;
    std::map<std::string, AdaptedSkill>& adapted_cache = self.adapted_cache_;
    const std::vector<Eigen::Vector3d>& closure_offsets = self.closure_offsets_;

    static double seconds_since(Clock::time_point t) {
      return std::chrono::duration<double>(Clock::now() - t).count();
    }
    const skills::Skill& skill_of(std::size_t i) const {
      return library.skills[static_cast<std::size_t>(chosen_index[i])];
    }
    /// The sensor noise of an observed cloud when the overlap allowance is on (SkillSimulationSettings).
    std::optional<double> noise_of(const std::string& name) const {
      if (s_.noise_overlap_sigmas <= 0.0) return std::nullopt;
      return observed.noise(name);
    }

    void note_blocker(const collision::Contact& contact, std::size_t slot_index) {
      if (contact.obstacle.empty()) return;
      if (movable_objects.count(contact.obstacle) && contact.obstacle != skeleton[slot_index].object)
        touched_movable = true;
      for (std::size_t j = slot_index + 1; j < skeleton.size(); ++j)
        if (skeleton[j].object == contact.obstacle) blocked_by = contact.obstacle;
    }

    bool track(const std::vector<se3::Pose>& targets, typename Segment::Kind kind, const std::string& skill_name,
                     std::vector<Configuration>& out_path, std::size_t first_step = 0) {
      Configuration q = sim.q;
      for (std::size_t t = 0; t < targets.size(); ++t) {
        auto ik = s_.tracking_ik;
        ik.seed = derive_seed(seed_, seed_streams::kTrackingIk, t);
        const auto r = robot::solve_ik(robot, targets[t], ik, q);
        if (!r.solved() || (r.q - q).cwiseAbs().maxCoeff() > s_.max_tracking_joint_step) {
          failure = std::string(kind == Segment::Kind::kSkill ? "tracking" : "interpolation") + " of " + skill_name +
                    " failed at step " + std::to_string(first_step + t) + " (" +
                    (r.solved() ? "joint jump of " + std::to_string((r.q - q).cwiseAbs().maxCoeff()) + " rad"
                                : std::string("IK ") + robot::to_string(r.status)) +
                    ", the hand was " + std::to_string(se3::distance(robot.tool_pose(q), targets[t]).translation) +
                    " m from the target)";
          return false;
        }
        q = r.q;
        out_path.push_back(q);
      }
      return true;
    }

    // Whether IK can follow `targets` (with the straight sub-steps of step 3) from q: kUntrackable, or trackable
    // and whether the arm clears the scene up to target `checked_steps` (exclusive; the caller allows the
    // contacts the skill makes there).
    Tracking can_track(Configuration q, const std::vector<se3::Pose>& targets, std::size_t checked_steps) {
      bool clear = true;
      for (std::size_t t = 1; t < targets.size(); ++t) {
        const std::vector<se3::Pose> sub = detail_policy::tracking_substeps(targets[t - 1], targets[t]);
        for (std::size_t j = 0; j < sub.size(); ++j) {
          auto ik = s_.tracking_ik;
          ik.seed = derive_seed(seed_, seed_streams::kTrackingIk, j);
          const auto r = robot::solve_ik(robot, sub[j], ik, q);
          if (!r.solved() || (r.q - q).cwiseAbs().maxCoeff() > s_.max_tracking_joint_step)
            return Tracking::kUntrackable;
          q = r.q;
          if (clear && t < checked_steps && scene.first_contact(q)) clear = false;
        }
      }
      return clear ? Tracking::kClear : Tracking::kCollides;
    }

    // A gripper event at the current configuration: the segment so far ends, the fingers move, and the scene
    // graph follows (a grasp attaches the object's cloud to the hand, a release puts it back in the world).
    // object_T_ee_demo: the closing skill's demonstrated grasp (Attachment::object_T_ee_demo).
    void gripper_event(Segment& seg, bool close, const std::string& skill_name, const std::string& object,
                             bool mark_release, const se3::Pose& object_T_ee_demo) {
      if (!seg.path.empty()) sim.segments.push_back(seg);
      seg.path.clear();
      seg.hand_targets.clear();
      Segment g;
      g.kind = close ? Segment::Kind::kCloseGripper : Segment::Kind::kOpenGripper;
      if (!close) g.opening = s_.release_opening;
      g.skill = skill_name;
      g.object = object;
      if (close) {
        // The fingers stop on the object: model them there, not where they were open. Left open (8 cm), they
        // reach 3 cm past a handle on either side, and the fingertips of a hand carrying a mug by its handle
        // met the cabinet's cloud in the opening on most insertions that executed cleanly.
        if constexpr (requires { scene.set_finger_opening(0.0); scene.robot().finger_opening(); }) {
          if (const auto c = observation.clouds.find(object); c != observation.clouds.end()) {
            const GraspClosure closure = grasp_closure(c->second, robot.tool_pose(sim.q), closure_);
            if (closure.points > 0) {
              g.opening = std::min(scene.robot().finger_opening(), 2.0 * (closure.reach + observed.settings().cloud_radius));
              scene.set_finger_opening(g.opening);
            }
          }
        }
        if (scene.contains(object)) scene.attach_cloud(object, sim.q, hand_link_, finger_links_);
        sim.held = Attachment{robot.tool_pose(sim.q), std::nullopt};
        sim.held->grasp_roll = sim.grasp_roll;
        sim.held->object_T_ee_demo = object_T_ee_demo;
        if (const auto c = observation.clouds.find(object); c != observation.clouds.end() && c->second.cols() > 0)
          sim.held->observed_bottom_z = lowest_height(c->second);
        sim.held_object = object;
      } else {
        if (scene.holds(object)) scene.detach_to_world(object, sim.q);
        if constexpr (requires { scene.set_finger_opening(0.0); }) scene.set_finger_opening(s_.release_opening);
        sim.held.reset();
        if (mark_release) {
          sim.held_object.clear();
          sim.just_released = object;
        }
      }
      sim.segments.push_back(std::move(g));
    }


    /// Slot i: hand targets, transition, tracking, and the lift or retreat after it; sets `failure` on a failure.
    void simulate_slot(std::size_t i) {
      failed_slot = i;
      std::vector<se3::Pose> targets;
      std::vector<double> gripper;
      hand_targets(i, targets, gripper);
      if (!failure.empty()) return;
      transition(i, targets, gripper);
      if (!failure.empty()) return;
      track_skill(i, targets, gripper);
      lift_after_grasp(i);
    }

    /// 1. Hand targets for skill i: adapted (or moved rigidly) to the observed scene.
    void hand_targets(std::size_t i, std::vector<se3::Pose>& targets, std::vector<double>& gripper) {
      const skills::Skill& skill = skill_of(i);
      const auto& slot = skeleton[i];
      const int k = chosen_index[i];
      const auto t_adapt = Clock::now();
      const std::optional<se3::Pose> world_T_frame =
          slot.grasp ? std::nullopt : std::optional<se3::Pose>(observation.fixtures.at(slot.target));
      const std::optional<Attachment> attachment = slot.grasp ? std::nullopt : sim.held;
      using detail_policy::pose_key;
      if (!slot.grasp && !sim.held) {
        failure = "skill " + skill.name + " places '" + slot.object + "' but the hand holds nothing";
        return;
      }
      if (method.adaptation == Adaptation::kRigid) {
        if (slot.grasp) {
          // NDF-ESTIMATE of the object pose, then the demonstrated poses rigidly: T_obj_now T_obj_src^-1 T_src[t].
          auto s = adapt_.first_step;
          s.use_local_feature_weights = false;  // a whole-object pose estimate, not a grasp
          s.seed = derive_seed(seed_, seed_streams::kRigidPoseEstimate, i);
          if (adapt_.upright_objects)
            s.upright = optimize::UprightConstraint{Eigen::Vector3d::UnitZ(), skill.world_T_object_demo.linear()};
          const auto est = optimize::optimize(field, observed.shape(slot.object), library.queries.object.at(skill.category),
                                              library.object_features[static_cast<std::size_t>(k)], s);
          for (std::size_t t = 0; t < skill.size(); ++t) targets.push_back(est.world_T_local * skill.object_T_ee[t]);
        } else {
          for (std::size_t t = 0; t < skill.size(); ++t)
            targets.push_back(*world_T_frame * se3::inverse(skill.object_T_frame[t]) * skill.object_T_ee[t] *
                              sim.held->grasp_roll);
        }
        gripper = skill.gripper;
      } else {
        skills::Skill view = skill;
        std::vector<descriptor::Features> z = library.trajectories[static_cast<std::size_t>(k)];
        if (method.adaptation == Adaptation::kKeyFrame) {
          // Only the key frame: the contact step, where the gripper command changes (the step before it for a
          // release, see anchor_index), or the last step.
          const std::size_t c = anchor_index(skill);
          view.object_T_frame = {skill.object_T_frame[c]};
          view.object_T_ee = {skill.object_T_ee[c]};
          view.gripper = {skill.gripper[c]};
          z = {z[c]};
        }
        auto adapt_settings = adapt_;
        adapt_settings.seed = derive_seed(seed_, seed_streams::kSkillAdaptation, static_cast<std::uint64_t>(k));
        adapt_settings.anchor_optimum = slot.grasp ? variants[i].optimum : 0;
        const bool check_closure = slot.grasp && method.grasp_closure && closure_.enabled &&
                                   skill.grasps() && observation.clouds.count(slot.object) > 0;
        const std::string key = std::to_string(k) + "|" + slot.object + "|" + slot.target + "|" +
                                (attachment ? pose_key(attachment->world_T_ee_grasp) : std::string("free")) + "|" +
                                std::to_string(adapt_settings.anchor_optimum);
        auto cached = adapted_cache.find(key);
        const bool fresh = cached == adapted_cache.end();
        if (fresh) {
          if (check_closure) {
            const descriptor::Points& object_cloud = observation.clouds.at(slot.object);
            const GraspClosureSettings& closure = closure_;
            const GraspObstacles* keep_clear_of = observed.grasp_obstacles(slot.object);
            std::optional<DemonstratedBearing> bearing;
            if (adapt_.upright_objects && adapt_.anchor_bearing_from_demonstration && object_cloud.cols() >= 8 &&
                view.object_cloud.cols() >= 8)
              bearing.emplace(view, object_cloud);
            adapt_settings.anchor_check = [&object_cloud, &closure, keep_clear_of, bearing](const se3::Pose& world_T_tool) {
              const se3::Pose turned = bearing ? (*bearing)(world_T_tool) : world_T_tool;
              std::optional<se3::Pose> grasp = centred_grasp(object_cloud, turned, closure);
              // Moved across onto the tube: its bearing changed with its origin, and the turned pads' span with it.
              if (grasp && bearing && (grasp->translation() - turned.translation()).norm() > 1e-9)
                grasp = centred_grasp(object_cloud, (*bearing)(*grasp), closure);
              if (grasp && keep_clear_of && !grasp_obstruction(*keep_clear_of, *grasp, closure).clear()) grasp.reset();
              return grasp;
            };
            adapt_settings.anchor_search_offsets = closure_offsets;
            if (adapt_.upright_objects)
              adapt_settings.anchor_seed_starts =
                  demonstrated_contact_starts(view, object_cloud, adapt_.contact_starts);
          }
          cached = adapted_cache
                       .emplace(key, adapt_skill(field, observed.shape(slot.object), view, z,
                                                 library.queries.per_skill[static_cast<std::size_t>(k)], attachment,
                                                 world_T_frame, adapt_settings))
                       .first;
        }
        const AdaptedSkill& adapted = cached->second;
        if (fresh) {
          char cost[200];
          std::snprintf(cost, sizeof cost, "%d optimizations, %lld query evaluations, %.0f ms (cold anchor step %.0f ms)",
                        adapted.optimizations, adapted.query_evaluations, 1e3 * adapted.time_s,
                        1e3 * adapted.anchor_time_s);
          log.push_back("  " + skill.name + " adapted to '" + slot.object + "': " + cost);
        }
        if (fresh && slot.grasp && !adapted.world_T_ee.empty()) {
          const se3::Pose& contact = adapted.world_T_ee[std::min(contact_index(view), adapted.world_T_ee.size() - 1)];
          char where[160];
          std::snprintf(where, sizeof where, "at (%.3f, %.3f, %.3f) m approaching along (%.2f, %.2f, %.2f)",
                        contact.translation().x(), contact.translation().y(), contact.translation().z(),
                        contact.linear()(0, 2), contact.linear()(1, 2), contact.linear()(2, 2));
          log.push_back("  " + skill.name + ": grasp of '" + slot.object + "' " + where + ", optimum " +
                             std::to_string(adapted.anchor_optimum + 1) + " of " + std::to_string(adapted.anchor_optima) +
                             ", match cost " + std::to_string(adapted.first_cost));
        }
        // Retries go through the optima whose grasp closes (a known miss is futile), or all when none does.
        if (slot.grasp)
          grasp_optima[i] = check_closure && adapted.anchor_passing > 0 ? adapted.anchor_passing : adapted.anchor_optima;
        if (check_closure && fresh && !adapted.anchor_passed)
          log.push_back("  " + skill.name + ": no grasp optimum of '" + slot.object +
                             "' closes the fingers on its observed points; using optimum " +
                             std::to_string(adapted.anchor_optimum + 1) + " of " +
                             std::to_string(adapted.anchor_optima) + " by match cost");
        targets = adapted.world_T_ee;
        gripper = adapted.gripper;
        if (method.adaptation == Adaptation::kKeyFrame && !targets.empty()) {
          // [pre-key frame, then 1 cm steps of the straight line in to the key frame]
          const se3::Pose world_T_key = targets.front();
          const se3::Pose pre = pre_key_frame(skill, world_T_key, world_T_frame);
          const int steps = std::max(1, static_cast<int>(std::ceil(s_.key_frame_approach / 0.01)));
          targets = detail_policy::task_space_line(pre, world_T_key, steps);
          targets.insert(targets.begin(), pre);
          gripper.assign(targets.size(), gripper.front());
        }
      }
      timings.adapt_s += seconds_since(t_adapt);
    }

    /// The pose a key-frame method plans to before moving in on its key frame (key_frame_approach): backed off
    /// along the tool's approach axis for a grasp; for a placement along the demonstrated hand's approach, the
    /// direction from its key-frame position to the last demonstrated position key_frame_approach or more before
    /// it, in the fixture's frame (straight up when the demonstration has none).
    se3::Pose pre_key_frame(const skills::Skill& skill, const se3::Pose& world_T_key,
                            const std::optional<se3::Pose>& world_T_frame) const {
      se3::Pose pre = world_T_key;
      const double d = s_.key_frame_approach;
      if (!world_T_frame) {
        pre.translation() -= d * world_T_key.linear().col(2);
        return pre;
      }
      const std::size_t c = anchor_index(skill);
      auto frame_p_ee = [&](std::size_t t) -> Eigen::Vector3d {
        return (se3::inverse(skill.object_T_frame[t]) * skill.object_T_ee[t]).translation();
      };
      Eigen::Vector3d frame_u = Eigen::Vector3d::Zero();
      for (std::size_t t = c; t-- > 0;) {
        frame_u = frame_p_ee(t) - frame_p_ee(c);
        if (frame_u.norm() >= d) break;
      }
      const Eigen::Vector3d world_u = frame_u.norm() > 1e-6 ? Eigen::Vector3d(world_T_frame->linear() * frame_u.normalized())
                                                            : Eigen::Vector3d::UnitZ();
      pre.translation() += d * world_u;
      return pre;
    }

    /// 2. The transition to the first target: motion planning to a goal from which the skill can be tracked, or a
    /// straight line without motion planning.
    void transition(std::size_t i, std::vector<se3::Pose>& targets, const std::vector<double>& gripper) {
      const skills::Skill& skill = skill_of(i);
      const auto& slot = skeleton[i];
      const std::size_t slots = chosen_index.size();

      // 2. The transition to the first target.
      const auto t_motion = Clock::now();
      if (method.motion_planning) {
        auto rrt = s_.rrt;
        rrt.seed = derive_seed(seed_, seed_streams::kTransitionRrt, i);
        auto goals = s_.goals;
        goals.seed = derive_seed(seed_, seed_streams::kTransitionGoals, i);
        // Right after a release the fingers still touch the object they let go: the next motion may start in
        // contact with it (hand and finger links only), and the object is an obstacle again once it has left.
        const std::string released = sim.just_released;
        if (!released.empty() && scene.contains(released)) {
          scene.allow_contact(released, hand_link_);
          for (int l : finger_links_) scene.allow_contact(released, l);
        }
        // Goal configurations from which the whole skill can be tracked come first: an IK solution of the skill's
        // first pose near a joint limit reaches that pose but cannot follow the skill (3 of 10 cabinet insertions
        // failed tracking so). Without a valid goal, plan_to_sampled_goals says why.
        motion::PlanResult<Configuration> r;
        const se3::Pose half_turn = se3::make_pose(
            Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d::Zero());
        if (slot.grasp) sim.grasp_roll = se3::Pose::Identity();
        const int roll = slot.grasp ? variants[i].roll : -1;
        if (roll == 1) {  // a retry with the hand turned (see GraspVariant)
          for (auto& T : targets) T = T * half_turn;
          sim.grasp_roll = half_turn;
          log.push_back("  " + skill.name + ": hand turned half a turn about its approach axis (retry)");
        }
        // A grasp's approach, up to the step the fingers close, must also clear the scene from the goal: of two
        // goal configurations that reach the same first pose, one may sweep the forearm through the table on the
        // way in and the other not (MugInsertion seeds 1004, 1021 and 1048 failed so, with link 5 in the table).
        std::size_t approach_steps = 0;
        if (slot.grasp && s_.check_skill_collisions)
          while (approach_steps < gripper.size() && gripper[approach_steps] >= 0.5) ++approach_steps;
        approach_steps = std::min(approach_steps, targets.size());
        auto allow_grasped = [&](bool allowed) {
          if (approach_steps == 0 || !scene.contains(slot.object) || scene.holds(slot.object)) return;
          scene.allow_contact(slot.object, hand_link_, allowed);
          for (int l : finger_links_) scene.allow_contact(slot.object, l, allowed);
        };
        struct Goals {
          std::vector<Configuration> clear, trackable, untrackable;
        };
        // A grasp's goal must also let IK follow the lift after it (the straight line up from the skill's last
        // pose) as far as step 4 below needs it: a grasp reached at a joint limit can close and then not lift
        // (MugInsertion seed 1041). A lift that ends a pick must reach lift_height; one before a placement
        // min_partial_lift.
        const bool lifts_after = slot.grasp && method.motion_planning && s_.goals_follow_lift;
        const double lift_by = i + 1 == slots || skeleton[i + 1].object != slot.object
                                   ? s_.lift_height
                                   : std::min(s_.min_partial_lift, s_.post_grasp_lift);
        auto sort_goals = [&](const std::vector<Configuration>& sampled, const std::vector<se3::Pose>& skill_targets) {
          std::vector<se3::Pose> followed = skill_targets;
          if (lifts_after && !skill_targets.empty()) {
            se3::Pose up = skill_targets.back();
            up.translation().z() += lift_by;
            const auto line = detail_policy::straight_line(skill_targets.back(), up,
                                                           std::max(1, static_cast<int>(std::ceil(lift_by / 0.005))));
            followed.insert(followed.end(), line.begin(), line.end());
          }
          Goals sorted;
          allow_grasped(true);
          for (const auto& g : sampled) {
            const Tracking tracking = can_track(g, followed, approach_steps);
            (tracking == Tracking::kClear      ? sorted.clear
             : tracking == Tracking::kCollides ? sorted.trackable
                                               : sorted.untrackable)
                .push_back(g);
          }
          allow_grasped(false);
          return sorted;
        };
        auto samples = motion::sample_goal_configurations(scene.robot(), scene, targets.front(), sim.q, goals);
        Goals sorted = sort_goals(samples.goals, targets);
        if (roll < 0 && sorted.clear.empty() && slot.grasp && s_.use_hand_symmetry && scene.valid(sim.q)) {
          std::vector<se3::Pose> turned;
          for (const auto& T : targets) turned.push_back(T * half_turn);
          const auto turned_samples =
              motion::sample_goal_configurations(scene.robot(), scene, turned.front(), sim.q, goals);
          Goals turned_sorted = sort_goals(turned_samples.goals, turned);
          const bool cannot_follow = sorted.trackable.empty() && !turned_sorted.trackable.empty();
          if (!turned_sorted.clear.empty() || cannot_follow) {
            log.push_back("  " + skill.name + ": hand turned half a turn about its approach axis (" +
                               (turned_sorted.clear.empty() ? "IK cannot follow the skill the other way"
                                                            : "its approach clears the scene, the other way's does not") +
                               ")");
            targets = std::move(turned);
            sorted = std::move(turned_sorted);
            samples = turned_samples;
            sim.grasp_roll = half_turn;
          }
        }
        // No sampled goal lets IK follow the skill: sample more before planning to one that cannot (the
        // Panda reaches most skill starts in several ways, and 3 goals can all sit near a joint limit that the
        // skill then runs into).
        for (int round = 1; round <= s_.untrackable_goal_rounds && sorted.clear.empty() &&
                            sorted.trackable.empty() && !samples.goals.empty();
             ++round) {
          auto more = goals;
          more.seed = derive_seed(goals.seed, seed_streams::kMoreGoalRounds, static_cast<std::uint64_t>(round));
          more.first_from_start = false;
          const auto extra = motion::sample_goal_configurations(scene.robot(), scene, targets.front(), sim.q, more);
          const Goals extra_sorted = sort_goals(extra.goals, targets);
          samples.goals.insert(samples.goals.end(), extra.goals.begin(), extra.goals.end());
          samples.ik_calls += extra.ik_calls;
          sorted.clear.insert(sorted.clear.end(), extra_sorted.clear.begin(), extra_sorted.clear.end());
          sorted.trackable.insert(sorted.trackable.end(), extra_sorted.trackable.begin(), extra_sorted.trackable.end());
          sorted.untrackable.insert(sorted.untrackable.end(), extra_sorted.untrackable.begin(),
                                    extra_sorted.untrackable.end());
          if (!sorted.clear.empty() || !sorted.trackable.empty())
            log.push_back("  " + skill.name + ": a goal from which IK follows the skill found in sampling round " +
                               std::to_string(round + 1));
        }
        if (slot.grasp) executed_roll[i] = sim.grasp_roll.isApprox(se3::Pose::Identity()) ? 0 : 1;
        const std::vector<Configuration>& preferred = !sorted.clear.empty()       ? sorted.clear
                                                      : !sorted.trackable.empty() ? sorted.trackable
                                                                                  : sorted.untrackable;
        r = motion::plan_to_sampled_goals(scene.robot(), scene, sim.q, targets.front(), samples,
                                          std::span<const Configuration>(preferred), rrt);
        if (!released.empty() && scene.contains(released)) {
          scene.allow_contact(released, hand_link_, false);
          for (int l : finger_links_) scene.allow_contact(released, l, false);
          // The planned path must not sweep through the released object after its first few centimetres.
          sim.just_released.clear();
        }
        if (r.status == motion::PlanStatus::kInvalidGoal) {
          // Say what the goal touches: IK without the collision filter, then the scene's first contact.
          auto ik = s_.goals.ik;
          ik.seed = derive_seed(seed_, seed_streams::kGoalDiagnosis);
          const auto any = robot::solve_ik(robot, targets.front(), ik, sim.q);
          if (any.solved())
            if (const auto contact = scene.first_contact(any.q)) {
              r.message += "; e.g. " + contact->describe();
              note_blocker(*contact, i);
            }
        }
        if (!r.solved()) {
          // A goal no valid configuration reaches says what it touched (above); a search that gave up does not.
          if (r.status != motion::PlanStatus::kInvalidGoal) touched_movable = true;
          failure = "motion planning to the start of " + skill.name + " failed: " + motion::to_string(r.status) +
                    (r.message.empty() ? "" : " (" + r.message + ")");
        } else {
          Segment seg;
          seg.kind = Segment::Kind::kMotion;
          seg.path.assign(r.path.begin() + 1, r.path.end());
          log.push_back("  motion to " + skill.name + ": " + std::to_string(r.path.size()) + " waypoints, " +
                             std::to_string(1e3 * r.stats.total_time_s) + " ms, start " +
                             std::to_string(se3::distance(robot.tool_pose(r.path.front()), targets.front()).translation) +
                             " m and end " +
                             std::to_string(se3::distance(robot.tool_pose(r.path.back()), targets.front()).translation) +
                             " m from the skill's first pose");
          seg.skill = skill.name;
          seg.object = slot.object;
          sim.q = seg.path.back();
          sim.segments.push_back(std::move(seg));
        }
      } else {
        Segment seg;
        seg.kind = Segment::Kind::kInterpolation;
        seg.hand_targets =
            detail_policy::task_space_line(robot.tool_pose(sim.q), targets.front(), s_.interpolation_steps);
        seg.skill = skill.name;
        seg.object = slot.object;
        const auto line = robot::follow_poses(robot, sim.q, std::span<const se3::Pose>(seg.hand_targets),
                                              s_.line_following);
        if (!line.followed()) {
          failure = "interpolation of " + skill.name + " failed: " + line.message;
        } else {
          seg.path = line.path;
          sim.q = seg.path.back();
          sim.segments.push_back(std::move(seg));
        }
      }
      timings.motion_s += seconds_since(t_motion);
    }

    /// 3. Track the skill, splitting it at gripper events; after a release, the retreat.
    void track_skill(std::size_t i, const std::vector<se3::Pose>& targets, const std::vector<double>& gripper) {
      const skills::Skill& skill = skill_of(i);
      const auto& slot = skeleton[i];
      // 3. Track the skill, splitting it at gripper events.
      const auto t_track = Clock::now();
      Segment seg;
      seg.kind = Segment::Kind::kSkill;
      seg.skill = skill.name;
      seg.object = slot.object;
      double previous_gripper = gripper.front();
      std::vector<int> hand_links = finger_links_;
      hand_links.push_back(hand_link_);
      auto allow_hand = [&](const std::string& object, bool allowed) {
        if (!scene.contains(object) || scene.holds(object)) return;  // a held cloud keeps its own allowances
        for (int l : hand_links) scene.allow_contact(object, l, allowed);
      };
      std::vector<std::string> allowed_objects;
      if (slot.grasp) allowed_objects.push_back(slot.object);
      for (const auto& o : allowed_objects) allow_hand(o, true);
      // The step at which a placement lets go (computed once, not per tracked step).
      // (A key-frame skill, the straight line in to its key frame, lets go at its last target.)
      const bool keyframe = method.adaptation == Adaptation::kKeyFrame;
      const std::optional<std::size_t> release_step =
          !slot.grasp && keyframe && !targets.empty() ? std::optional<std::size_t>(targets.size() - 1)
          : !slot.grasp && releases_at_contact(skill) ? std::optional<std::size_t>(contact_index(skill))
                                                      : std::nullopt;
      // The held object against the skill's target: the overlap the two clouds' noise explains is allowed.
      const std::optional<double> target_noise = noise_of(slot.target);
      const std::optional<double> held_noise =
          sim.held && target_noise ? noise_of(sim.held_object) : std::optional<double>();
      const bool noisy_overlap = held_noise.has_value();
      const std::string overlap_held = noisy_overlap ? sim.held_object : std::string();
      if (noisy_overlap)
        scene.set_held_overlap(overlap_held, slot.target,
                               s_.noise_overlap_sigmas * std::hypot(*held_noise, *target_noise));
      // ... and the hand and fingers against it: the overlap the target cloud's noise explains.
      if (target_noise)
        for (int l : hand_links) scene.set_link_overlap(slot.target, l, s_.noise_overlap_sigmas * *target_noise);
      for (std::size_t t = 0; t < targets.size() && failure.empty(); ++t) {
        // Consecutive targets farther apart than the tracking step are joined by straight sub-steps.
        const std::vector<se3::Pose> sub =
            t > 0 ? detail_policy::tracking_substeps(targets[t - 1], targets[t]) : std::vector<se3::Pose>{targets[t]};
        std::vector<Configuration> one;
        if (!track(sub, Segment::Kind::kSkill, skill.name, one, t)) break;
        if (s_.check_skill_collisions) {
          const bool near_release = release_step && sim.held && t <= *release_step &&
                                    t + static_cast<std::size_t>(std::max(s_.release_contact_steps, 0)) >=
                                        *release_step &&
                                    scene.contains(slot.target) && observation.clouds.count(slot.target) > 0;
          if (near_release) scene.remove(slot.target);
          for (const auto& q : one)
            if (const auto contact = scene.first_contact(q)) {
              failure = "skill " + skill.name + " collides with the observed scene at step " + std::to_string(t) +
                        ": " + contact->describe();
              note_blocker(*contact, i);
              break;
            }
          if (near_release) scene.add_cloud(slot.target, observed.cloud(slot.target));
          if (!failure.empty()) break;
        }
        sim.q = one.back();
        for (const auto& q : one) seg.path.push_back(q);
        seg.hand_targets.push_back(targets[t]);
        // Step t commands "at pose t, gripper g_t": the fingers move once the hand is there.
        if (std::abs(gripper[t] - previous_gripper) > 0.5) {
          gripper_event(seg, gripper[t] < 0.5, skill.name, slot.object, true, skill.object_T_ee[t]);
          previous_gripper = gripper[t];
          if (gripper[t] >= 0.5) {  // released: the fingers leave it from contact
            allow_hand(slot.object, true);
            allowed_objects.push_back(slot.object);
          }
        }
      }
      if (noisy_overlap) scene.set_held_overlap(overlap_held, slot.target, 0.0);
      if (target_noise)
        for (int l : hand_links) scene.set_link_overlap(slot.target, l, 0.0);
      // A key-frame skill ends at its contact pose: the gripper event happens there.
      if (failure.empty() && keyframe)
        gripper_event(seg, slot.grasp, skill.name, slot.object, false, skill.object_T_ee[anchor_index(skill)]);
      if (failure.empty() && !seg.path.empty()) sim.segments.push_back(seg);
      if (failure.empty() && !slot.grasp && !sim.held && s_.post_release_retreat > 0.0) {
        Segment retreat;
        retreat.kind = Segment::Kind::kInterpolation;
        const se3::Pose from = robot.tool_pose(sim.q);
        se3::Pose back = from;
        back.translation() -= s_.post_release_retreat * from.linear().col(2);
        retreat.hand_targets = detail_policy::straight_line(from, back, s_.lift_steps);
        retreat.skill = "retreat";
        retreat.object = slot.object;
        if (track(retreat.hand_targets, retreat.kind, "the retreat", retreat.path)) {
          sim.q = retreat.path.back();
          sim.segments.push_back(std::move(retreat));
        }
      }
      for (const auto& o : allowed_objects) allow_hand(o, false);
      timings.adapt_s += seconds_since(t_track);
    }

    /// 4. After a grasp: lift straight up off the support (the object is held now; features relative to the
    /// object cannot express a lift), and for a pick without a target, on to the lift height.
    void lift_after_grasp(std::size_t i) {
      const skills::Skill& skill = skill_of(i);
      const auto& slot = skeleton[i];
      const std::size_t slots = chosen_index.size();
      const bool last_of_object = i + 1 == slots || skeleton[i + 1].object != slot.object;
      if (failure.empty() && slot.grasp && sim.held) {
        Segment lift;
        lift.kind = Segment::Kind::kInterpolation;
        se3::Pose up = robot.tool_pose(sim.q);
        up.translation().z() += last_of_object ? s_.lift_height : s_.post_grasp_lift;
        lift.hand_targets = detail_policy::straight_line(robot.tool_pose(sim.q), up, s_.lift_steps);
        lift.skill = "lift";
        lift.object = slot.object;
        const bool lifted = track(lift.hand_targets, lift.kind, "the lift", lift.path);
        // Where IK cannot follow the straight lift to its end, a lift that got the object
        // min_partial_lift off its support is kept, and the transition to the next skill takes it on from
        // there. Not the lift that ends a pick: that lift is the goal ("lifted"), and a plan must reach it.
        const double height =
            lift.path.empty() ? 0.0 : robot.tool_pose(lift.path.back()).translation().z() - robot.tool_pose(sim.q).translation().z();
        if (!lifted && !last_of_object && height >= s_.min_partial_lift) {
          log.push_back("  the lift after " + skill.name + " stopped " + std::to_string(height) + " m up: " +
                             failure + "; the transition to the next skill goes on from there");
          failure.clear();
        }
        if (failure.empty()) {
          sim.q = lift.path.back();
          sim.segments.push_back(std::move(lift));
        }
      }
    }
  };

  const R& robot_;
  Configuration q_start_;
  const ObservedScene<Field>& observed_;
  const Field& field_;
  const FeatureLibrary<Field>& library_;
  MethodConfig method_;
  AdaptSettings adapt_;
  GraspClosureSettings closure_;
  SkillSimulationSettings settings_;
  std::uint64_t seed_;
  std::set<std::string> movable_objects_;
  std::vector<Eigen::Vector3d> closure_offsets_;
  int hand_link_ = -1;
  std::vector<int> finger_links_;
  /// Adapted skills depend only on the skill, the object's cloud and (for a held object) the grasp it is held by:
  /// plans that share them reuse the adaptation instead of optimizing again.
  std::map<std::string, AdaptedSkill> adapted_cache_;
};

}  // namespace nodtamp::policy
