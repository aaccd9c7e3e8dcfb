#pragma once
/// @file nodtamp_policy.hpp
/// Algorithm 3 (NOD-TAMP-POLICY), computed offline as a whole plan: the task layer gives skeletons, the
/// uniform-cost search gives skill plans in cost order, Algorithm 1 adapts each skill to the observed clouds,
/// IK + RRT-Connect plan the transit and transfer motions between skills with the observed clouds as obstacles
/// (the held object as an attached cloud), and the adapted hand poses are tracked by IK into joint waypoints.
/// Beyond the paper: when IK, tracking or motion planning fails for a plan, the next-best plan is tried, then the
/// next order of the goal's placements.
///
/// The baselines of paper 5.1 are configurations of the same code (MethodConfig):
/// - NDF+: skill reasoning and motion planning, but only the key frame of each skill (the contact pose) is adapted
///   and reached directly by the motion planner (which must ignore the touched object to reach it).
/// - MimicGen+: demonstrated hand poses moved rigidly with the estimated object (or fixture) pose,
///   T_obj_now T_obj_src^-1 T_src[t], no shape adaptation; motion planning between segments.
/// - NSC: a random demonstration per skill slot, NDF adaptation, straight-line (Cartesian) transitions.
/// - Ours(-MP): skill reasoning and adaptation, straight-line transitions instead of motion planning.
/// - Ours(-SR): a random demonstration per slot, adaptation, motion planning.
/// - Ours: all of it.
/// Thread safety: plan_task only reads its inputs; several plans may run in parallel on shared const inputs.

#include <algorithm>
#include <cstdio>
#include <chrono>
#include <map>
#include <memory>
#include <numbers>
#include <span>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "nodtamp/collision/cloud_noise.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"
#include "nodtamp/planning/skill_cost.hpp"
#include "nodtamp/planning/skill_search.hpp"
#include "nodtamp/planning/task.hpp"
#include "nodtamp/policy/adapt.hpp"
#include "nodtamp/policy/cloud_completion.hpp"
#include "nodtamp/policy/grasp_closure.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/skills/skill.hpp"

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
  bool motion_planning = true;  ///< RRT-Connect between skills; false: straight Cartesian interpolation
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

/// What the planner is given: segmented clouds and categories, never meshes or poses of movable objects.
struct Observation {
  std::map<std::string, descriptor::Points> clouds;  ///< per segmented object and fixture, world frame
  planning::Categories categories;                   ///< name -> category ("mug_a" -> "mug")
  std::map<std::string, se3::Pose> fixtures;         ///< poses of the static fixtures (bins, cabinet): known
  std::vector<std::pair<std::string, collision::Box>> boxes;  ///< known primitives, e.g. the table top
};

/// Query point sets of the library's frames: the hand (grasps) and one per placement skill (around where the
/// object came to rest in the fixture frame), plus one per object category for NDF-ESTIMATE of object poses.
struct QuerySets {
  descriptor::Points hand;                           ///< in the tool frame
  std::vector<descriptor::Points> per_skill;         ///< in each skill's frame f
  std::map<std::string, descriptor::Points> object;  ///< per category, in the object frame
};

/// A skill library with its feature trajectories under one field.
template <descriptor::DescriptorField Field>
struct FeatureLibrary {
  std::vector<skills::Skill> skills;
  QuerySets queries;
  std::vector<std::vector<descriptor::Features>> trajectories;  ///< Z per skill
  std::vector<descriptor::Features> object_features;            ///< F(I | P_o) per skill, object queries
};

struct LibrarySettings {
  Eigen::Vector3d hand_box_half_extents{0.012, 0.05, 0.03};  ///< around the fingers, tool frame
  Eigen::Vector3d hand_box_center{0.0, 0.0, -0.015};
  int hand_queries = 160;
  double place_box_half_extent = 0.05;  ///< cube half edge around the resting object's centroid, frame f
  int place_queries = 160;
  double object_ball_radius = 0.06;     ///< for object pose estimates (MimicGen+)
  int object_queries = 128;
  std::uint64_t seed = 7;
};

/// Feature trajectories of every skill under `field` (the library's cost of switching fields).
template <descriptor::DescriptorField Field>
FeatureLibrary<Field> make_feature_library(const Field& field, std::vector<skills::Skill> library,
                                           const LibrarySettings& settings = {}) {
  if (library.empty()) detail::fail("make_feature_library: the skill library is empty");
  FeatureLibrary<Field> out;
  out.queries.hand = descriptor::box_query_points(settings.hand_box_half_extents, settings.hand_queries, settings.seed,
                                                   settings.hand_box_center);
  for (std::size_t k = 0; k < library.size(); ++k) {
    const skills::Skill& s = library[k];
    if (s.size() == 0) detail::fail("make_feature_library: skill '" + s.name + "' has no steps");
    const auto shape = field.encode(s.object_cloud);
    descriptor::Points frame_queries;
    if (s.grasps()) {
      frame_queries = out.queries.hand;
    } else {
      // Around the object's rest position in the fixture frame, at the end of the demonstration.
      const Eigen::Vector3d centroid = s.object_cloud.rowwise().mean();
      const Eigen::Vector3d center = se3::inverse(s.object_T_frame.back()) * centroid;
      frame_queries = descriptor::box_query_points(Eigen::Vector3d::Constant(settings.place_box_half_extent),
                                                    settings.place_queries, settings.seed + 1 + k, center);
    }
    out.queries.per_skill.push_back(frame_queries);
    out.trajectories.push_back(skills::feature_trajectory(field, shape, s, frame_queries));
    if (!out.queries.object.count(s.category)) {
      const Eigen::Vector3d centroid = s.object_cloud.rowwise().mean();
      out.queries.object[s.category] =
          descriptor::ball_query_points(settings.object_ball_radius, settings.object_queries, settings.seed + 999, centroid);
    }
    out.object_features.push_back(
        descriptor::features_at(field, shape, out.queries.object.at(s.category), se3::Pose::Identity()));
  }
  out.skills = std::move(library);
  return out;
}

/// One piece of a plan, executed in order.
template <class Configuration>
struct PlanSegment {
  enum class Kind { kMotion, kInterpolation, kSkill, kCloseGripper, kOpenGripper };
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
  static const char* names[] = {"motion", "interpolation", "skill", "close gripper", "open gripper"};
  return kind >= 0 && kind < 5 ? names[kind] : "?";
}

struct PolicySettings {
  MethodConfig method{};
  AdaptSettings adapt{};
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
  double cloud_radius = 0.005;            ///< each observed point is a sphere of this radius (paper 4.3)
  /// radius > 0: the observed clouds are smoothed (collision::smooth_cloud) before they become the planning scene's
  /// obstacles; the descriptor field and the grasp checks see them as observed. Off by default: it halves the noise
  /// along the surface normal, and at 5 mm noise that changed no Table 1 row measurably (docs/reliability.md).
  collision::CloudSmoothingSettings cloud_smoothing{0.0, 8};
  /// During a skill, the held object may overlap the observed cloud of the skill's target (the cabinet it is
  /// inserted into) by this many standard deviations of the two clouds' combined sensor noise, sqrt(s_held^2 +
  /// s_target^2), each estimated from its cloud (collision::estimate_cloud_noise over noise_estimate): an overlap
  /// the noise explains is not evidence of a contact. Why: at 5 mm noise every MugInsertion plan failed its
  /// insertion check ("held object 'mug' collides with 'cabinet'") while the same plans, executed against the true
  /// meshes, inserted the mug (docs/reliability.md). The hand and fingers may overlap the target's cloud by this
  /// many of its own standard deviations (the robot model has no noise). Contacts with every other object, and of
  /// the rest of the arm, are checked in full. 0 turns it off.
  double noise_overlap_sigmas = 3.0;
  collision::CloudNeighbourhoodSettings noise_estimate{};  ///< the neighbourhoods the noise is estimated over
  /// The noise estimate's median is taken over at most this many points of a cloud (every point's neighbourhood
  /// still uses the whole cloud): a 4-view cabinet cloud has tens of thousands of points.
  int noise_samples = 400;
  /// The planning scene. Held clouds are covered by one sphere per 5 mm voxel (the scene's default is 1 cm): each
  /// cover sphere adds up to half a voxel diagonal to the 5 mm point radius, and a mug passing a cabinet's opening
  /// with 15 mm to spare collided in the model at 1 cm.
  collision::SceneSettings scene = [] {
    collision::SceneSettings s;
    s.attached_voxel_size = 0.005;
    return s;
  }();
  int interpolation_steps = 20;           ///< straight-line transitions (no motion planning)
  /// Check every tracked skill configuration against the observed clouds (the hand may touch the object it is
  /// about to grasp or has just released); a skill that collides fails its plan, and the next plan is tried.
  /// Straight-line transitions (methods without motion planning) are not checked: they have no alternative.
  bool check_skill_collisions = true;
  /// ... except the held object against the fixture it is placed into, at the release step and this many before it:
  /// a placement ends near the support by design, and with sensor noise the two observed clouds (each point a
  /// cloud_radius sphere) overlap there although the objects do not (at 5 mm noise every bin placement failed).
  int release_contact_steps = 3;
  /// m: the gap the fingers open to when letting go of an object (PlanSegment::opening of a release). Less than the
  /// hand's full 8 cm: in the cabinet the fingers open beside the handle, within the opening's width, where a full
  /// opening swept them into the cabinet's side walls or the mug's body. The planning model uses this gap after a
  /// release (robots with set_finger_opening).
  double release_opening = 0.04;
  /// A parallel-jaw hand grasps the same way turned half a turn about its approach axis: when no goal configuration
  /// of a grasp skill's first pose lets IK follow the whole skill, the turned twin is tried (handle grasps far out
  /// on the table ran into the Panda's wrist limits one way and not the other). Methods with motion planning only.
  bool use_hand_symmetry = true;
  /// When no sampled goal configuration of a skill's first pose lets IK follow the skill, up to this many more
  /// rounds of goal sampling (GoalSamplingSettings, other seeds) look for one before planning to one that cannot.
  int untrackable_goal_rounds = 2;
  /// A grasp's goal configuration must also let IK follow the lift after it (to min_partial_lift before a placement,
  /// to lift_height at the end of a pick); methods with motion planning.
  bool goals_follow_lift = true;
  /// Retries of a failed skill plan before the next one, each holding the failed skill's object another way: the
  /// grasp's hand turned the other way (when a later skill failed; motion planning methods), then the grasp anchored
  /// at its contact step's next distinct optimum (AdaptSettings::anchor_optimum). 0 turns retries off.
  int max_grasp_retries = 3;
  /// Grasp skills' contact poses must close on the object's observed points, searched nearby where they do not
  /// (grasp_closure.hpp, AdaptSettings::anchor_check); methods with MethodConfig::grasp_closure.
  GraspClosureSettings grasp_closure{};
  /// The observed clouds of the objects to move, resting upright (AdaptSettings::upright_objects), are completed at
  /// their base for collision checking (complete_resting_base: the bottom edge the cameras do not see). band 0 turns
  /// it off.
  BaseCompletionSettings resting_base{};
  double post_grasp_lift = 0.05;          ///< m: after closing the fingers, lift straight up before planning on
  /// m: after a release, back the hand out along its approach axis (the tool's -z: up out of a bin, out of the
  /// cabinet's opening) before planning on. A demonstration's retreat may be cut off by the trimming to the steps
  /// nearest contact, and the motion planner lets the hand start in contact with what it just released.
  double post_release_retreat = 0.06;
  double lift_height = 0.15;              ///< m: a pick without a target ends by lifting the hand this much
  int lift_steps = 15;
  /// m: a post-grasp lift that IK cannot follow to its end is kept when it got at least this high (the object is
  /// off its support, and the transition to the next skill, which checks the held object, takes it on); lower, the
  /// plan fails. Never for the lift that ends a pick (lift_height): that lift is the goal.
  double min_partial_lift = 0.02;
  int max_plans = 4;                      ///< skill plans tried per placement order
  int max_orders = 2;                     ///< placement orders tried
  /// Skip a skill plan that an earlier failure already rules out (skill-reasoning methods): one that starts with the
  /// skills of a failed plan up to its failed slot, or one that gives an object the skills that failed against the
  /// fixed scene alone (fixtures, the table, IK; not another movable object, whose place the order changes). Off,
  /// every plan the search yields is simulated: slower, with the same outcome on each TableClearHard seed 1000-1049
  /// (commit 2ef8c04, the harness's settings).
  bool skip_known_failures = true;
  int hand_link = 8;                      ///< the link held objects attach to (PandaArm::kHand)
  std::vector<int> finger_links = {9, 10};  ///< links allowed to touch a held object
  std::uint64_t seed = 0;
};

struct PolicyTimings {
  double search_s = 0, adapt_s = 0, motion_s = 0, total_s = 0;
};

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

inline std::vector<se3::Pose> straight_line(const se3::Pose& from, const se3::Pose& to, int steps) {
  std::vector<se3::Pose> out;
  for (int i = 1; i <= steps; ++i) out.push_back(se3::interpolate(from, to, static_cast<double>(i) / steps));
  return out;
}

/// The targets tracked between two consecutive skill targets: `to` itself, or straight sub-steps of at most 1 cm and
/// 0.1 rad when the two are farther apart.
inline std::vector<se3::Pose> tracking_substeps(const se3::Pose& from, const se3::Pose& to) {
  const auto d = se3::distance(from, to);
  const int n = static_cast<int>(std::ceil(std::max(d.translation / 0.01, d.rotation / 0.1)));
  return n > 1 ? straight_line(from, to, n) : std::vector<se3::Pose>{to};
}

}  // namespace detail_policy

/// Plans the whole task. `robot` is the arm at its real base; q_start its configuration now.
template <robot::SphereRobot R, descriptor::DescriptorField Field>
PolicyPlan<typename R::Configuration> plan_task(const R& robot, const typename R::Configuration& q_start,
                                                const Observation& observation, const planning::Goal& goal,
                                                const Field& field, const FeatureLibrary<Field>& library,
                                                const PolicySettings& settings = {}) {
  using Configuration = typename R::Configuration;
  using Segment = PlanSegment<Configuration>;
  using Clock = std::chrono::steady_clock;
  const auto t_begin = Clock::now();
  auto seconds_since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  robot::require_configuration(robot, q_start, "plan_task start configuration");
  for (const auto& [name, cloud] : observation.clouds) {
    if (cloud.cols() < 1) detail::fail("plan_task: the observed cloud of '" + name + "' is empty");
    detail::require_finite(cloud, ("plan_task: observed cloud of '" + name + "'").c_str());
  }
  if (!std::isfinite(settings.noise_overlap_sigmas) || !(settings.noise_overlap_sigmas >= 0.0))
    detail::fail("plan_task: PolicySettings::noise_overlap_sigmas must be >= 0 and finite");
  collision::validate(settings.cloud_smoothing, "plan_task: PolicySettings::cloud_smoothing");
  collision::validate(settings.noise_estimate, "plan_task: PolicySettings::noise_estimate");
  if (settings.noise_overlap_sigmas > 0.0 && !(settings.noise_estimate.radius > 0.0))
    detail::fail("plan_task: PolicySettings::noise_estimate.radius must be > 0 when noise_overlap_sigmas > 0");
  if (settings.noise_samples < 1) detail::fail("plan_task: PolicySettings::noise_samples must be >= 1");
  if (settings.untrackable_goal_rounds < 0) detail::fail("plan_task: PolicySettings::untrackable_goal_rounds must be >= 0");
  validate(settings.resting_base, "plan_task: PolicySettings::resting_base");
  if (settings.adapt.contact_starts.count < 0) detail::fail("plan_task: PolicySettings::adapt.contact_starts.count must be >= 0");
  for (const auto& p : goal.placements) {
    if (!observation.clouds.count(p.object)) detail::fail("plan_task: no observed cloud for goal object '" + p.object + "'");
    if (!p.target.empty() && !observation.fixtures.count(p.target)) detail::fail("plan_task: no known pose for goal target '" + p.target + "'");
  }
  PolicyPlan<Configuration> plan;
  const MethodConfig& method = settings.method;

  // Encode every movable object that a skill acts on, once.
  std::map<std::string, typename Field::Shape> shapes;
  for (const auto& p : goal.placements) shapes.emplace(p.object, field.encode(observation.clouds.at(p.object)));

  Rng random_choice(settings.seed * 31 + 17);
  // Adapted skills depend only on the skill, the object's cloud and (for a held object) the grasp it is held by:
  // plans that share them reuse the adaptation instead of optimizing again.
  std::map<std::string, AdaptedSkill> adapted_cache;
  const std::vector<Eigen::Vector3d> closure_offsets = closure_search_offsets(settings.grasp_closure);
  // What each goal object's grasps must keep their fingers clear of (GraspClosureSettings::keep_obstacles_clear): the
  // fixtures' clouds and the known boxes near it. Not the other movable objects: the plan order may move them first.
  std::map<std::string, GraspObstacles> grasp_obstacles;
  if (settings.grasp_closure.keep_obstacles_clear) {
    std::vector<const descriptor::Points*> fixture_clouds;
    for (const auto& [name, cloud] : observation.clouds)
      if (observation.fixtures.count(name) && !shapes.count(name)) fixture_clouds.push_back(&cloud);
    std::vector<collision::Box> boxes;
    for (const auto& named : observation.boxes) boxes.push_back(named.second);
    // The fingers reach at most the sweep's length (13.4 cm) plus the search grid's extent beyond the object's box.
    for (const auto& [name, shape] : shapes)
      grasp_obstacles.emplace(name, nearby_obstacles(observation.clouds.at(name), fixture_clouds, boxes, 0.25));
  }
  auto pose_key = [](const se3::Pose& T) {
    std::string key;
    for (int i = 0; i < 12; ++i) key += std::to_string(static_cast<long long>(std::llround(T.matrix()(i % 3, i / 3) * 1e6))) + ",";
    return key;
  };
  // The observed clouds' distance grids, built once: every simulated plan starts from a scene holding them.
  std::map<std::string, std::shared_ptr<const collision::SphereCloud>> observed_clouds;
  // Objects resting upright get their unseen base (complete_resting_base): the planner carries it with them.
  for (const auto& [name, cloud] : observation.clouds) {
    std::optional<descriptor::Points> completed;
    if (settings.adapt.upright_objects && settings.resting_base.band > 0.0 && shapes.count(name) > 0)
      completed = complete_resting_base(cloud, settings.resting_base);
    const descriptor::Points& observed = completed ? *completed : cloud;
    observed_clouds.emplace(name, std::make_shared<const collision::SphereCloud>(
                                      collision::smooth_cloud(observed, settings.cloud_smoothing, "point cloud '" + name + "'"),
                                      settings.cloud_radius, settings.scene.cloud, "point cloud '" + name + "'"));
  }
  // The sensor noise of an observed cloud, estimated when a skill first needs it (a skill's held object and target).
  std::map<std::string, double> observed_noise;
  auto noise_of = [&](const std::string& name) -> std::optional<double> {
    if (settings.noise_overlap_sigmas <= 0.0 || name.empty()) return std::nullopt;
    const auto cloud = observation.clouds.find(name);
    if (cloud == observation.clouds.end()) return std::nullopt;
    auto it = observed_noise.find(name);
    if (it == observed_noise.end())
      it = observed_noise
               .emplace(name, collision::estimate_cloud_noise(cloud->second, settings.noise_estimate,
                                                              "point cloud '" + name + "'", settings.noise_samples))
               .first;
    return it->second;
  };
  // One cost object for every order: it encodes each demonstration cloud once.
  planning::SkillTransitionCost<Field> transition(field, library.queries.hand);
  const auto orders = planning::skeleton_orders(goal, std::max(1, settings.max_orders));
  const int max_plans = std::max(1, settings.max_plans);
  // Each placement order's search, made when the order is first tried and resumed where it stopped: an order
  // blocked by an object it moves later is put behind an order that moves that object first (see below).
  struct OrderSearch {
    planning::Skeleton skeleton;
    std::vector<int> sizes;
    std::optional<planning::UniformCostSkillSearch> search;
    // Skill prefixes (slots 0..f) of plans that failed at slot f at most, whatever grasp they retried: a later plan
    // that starts with one fails the same way (simulation is deterministic given its skills) and is skipped.
    std::vector<std::vector<int>> failed_prefixes;
    int attempts = 0;
  };
  std::vector<std::unique_ptr<OrderSearch>> order_searches(orders.size());
  std::vector<std::size_t> order_queue(orders.size());
  for (std::size_t o = 0; o < orders.size(); ++o) order_queue[o] = o;
  // One object's skills (its slots in plan order, up to the slot that failed) that failed against the fixed scene
  // alone (fixtures, the table, IK): a plan in any order that gives that object those skills is skipped.
  struct ObjectNogood {
    std::string object;
    std::vector<int> skills;
  };
  std::vector<ObjectNogood> object_nogoods;
  std::set<std::string> movable_objects;
  for (const auto& p : goal.placements) movable_objects.insert(p.object);
  while (!order_queue.empty()) {
    if (!order_searches[order_queue.front()]) {
      auto created = std::make_unique<OrderSearch>();
      created->skeleton = planning::make_skeleton(orders[order_queue.front()], library.skills, observation.categories);
      for (const auto& slot : created->skeleton) created->sizes.push_back(static_cast<int>(slot.candidates.size()));
      const auto t_search = Clock::now();
      const planning::Skeleton& sk = created->skeleton;
      created->search.emplace(
          created->sizes,
          [&transition, &library, &sk](int slot, int a, int b) {
            const auto& sa = library.skills[static_cast<std::size_t>(sk[static_cast<std::size_t>(slot)].candidates[static_cast<std::size_t>(a)])];
            const auto& sb = library.skills[static_cast<std::size_t>(sk[static_cast<std::size_t>(slot) + 1].candidates[static_cast<std::size_t>(b)])];
            return transition(sa, sb);
          },
          planning::SkillSearchSettings{.max_plans = max_plans});
      plan.timings.search_s += seconds_since(t_search);
      order_searches[order_queue.front()] = std::move(created);
    }
    OrderSearch& current = *order_searches[order_queue.front()];
    if (current.attempts >= max_plans) {
      order_queue.erase(order_queue.begin());
      continue;
    }
    ++current.attempts;
    const planning::Skeleton& skeleton = current.skeleton;
    const std::vector<int>& sizes = current.sizes;
    planning::UniformCostSkillSearch& search = *current.search;
    std::vector<std::vector<int>>& failed_prefixes = current.failed_prefixes;
    {  // the next skill plan of this order
      std::vector<int> choice;
      double cost = 0.0;
      const auto t_next = Clock::now();
      if (method.skill_reasoning) {
        const auto best = search.next();
        plan.timings.search_s += seconds_since(t_next);
        if (!best) {  // this order has no more plans
          current.attempts = max_plans;
          continue;
        }
        choice = best->choice;
        cost = best->cost;
      } else {
        for (int n : sizes) choice.push_back(static_cast<int>(random_choice() % static_cast<std::uint64_t>(n)));
      }
      ++plan.plans_tried;
      std::vector<const skills::Skill*> chosen;
      std::vector<int> chosen_index;
      std::string names;
      for (std::size_t i = 0; i < skeleton.size(); ++i) {
        const int k = skeleton[i].candidates[static_cast<std::size_t>(choice[i])];
        chosen.push_back(&library.skills[static_cast<std::size_t>(k)]);
        chosen_index.push_back(k);
        names += (i ? ", " : "") + chosen.back()->name + "(" + chosen.back()->label + " " + skeleton[i].object +
                 (skeleton[i].grasp ? "" : " -> " + skeleton[i].target) + ")";
      }
      plan.log.push_back("plan " + std::to_string(plan.plans_tried) + ": " + names + ", feature cost " +
                         std::to_string(cost));
      const auto known_failure = std::find_if(failed_prefixes.begin(), failed_prefixes.end(), [&](const auto& prefix) {
        return std::equal(prefix.begin(), prefix.end(), chosen_index.begin());
      });
      if (known_failure != failed_prefixes.end() && settings.skip_known_failures) {
        plan.log.push_back("plan " + std::to_string(plan.plans_tried) + " skipped: its first " +
                           std::to_string(known_failure->size()) + " skills failed in an earlier plan");
        continue;
      }
      const auto known_object_failure = std::find_if(object_nogoods.begin(), object_nogoods.end(), [&](const auto& nogood) {
        std::vector<int> skills_of_object;
        for (std::size_t i = 0; i < skeleton.size(); ++i)
          if (skeleton[i].object == nogood.object) skills_of_object.push_back(chosen_index[i]);
        return skills_of_object.size() >= nogood.skills.size() &&
               std::equal(nogood.skills.begin(), nogood.skills.end(), skills_of_object.begin());
      });
      if (known_object_failure != object_nogoods.end() && settings.skip_known_failures) {
        plan.log.push_back("plan " + std::to_string(plan.plans_tried) + " skipped: its skills for '" +
                           known_object_failure->object + "' failed against the fixed scene in an earlier plan");
        continue;
      }
      std::size_t last_failed_slot = 0;
      // What the failures of this plan (over its grasp retries) ran into, for what to try next.
      std::string plan_blocked_by, plan_blocked_object;  // see blocked_by below
      bool touched_movable = false;  // a failure met another movable object, or its cause is unknown
      std::set<std::string> failing_objects;

      // Retries of this skill plan holding an object another way (beyond the paper): the grasp's hand turned half
      // a turn about its approach axis (a grasp reachable either way may leave the placement reachable only one way),
      // or the grasp anchored at the next distinct optimum of its contact step (where the field ranks a wrong-side
      // grasp first). variants[i] applies to grasp slot i; roll -1 lets IK decide (use_hand_symmetry).
      struct GraspVariant {
        int roll = -1;  // -1: as IK allows; 0: as adapted; 1: turned half a turn
        int optimum = 0;
      };
      std::vector<GraspVariant> variants(skeleton.size());
      std::vector<int> executed_roll(skeleton.size(), 0), grasp_optima(skeleton.size(), 1);
      for (int retry = 0;; ++retry) {
        std::size_t failed_slot = 0;
        // ---- simulate the plan: adapt, plan motions, track; fail fast with a reason.
        collision::Scene<R> scene(robot, settings.scene);
        for (const auto& [name, cloud] : observed_clouds) scene.add_cloud(name, cloud);
        for (const auto& [name, box] : observation.boxes) scene.add_box(name, box);
        detail_policy::Simulation<Configuration> sim{q_start, std::nullopt, "", "", se3::Pose::Identity(), {}};
        std::string failure;
        // The object a failure ran into when a later slot of this plan moves it: another placement order, which moves
        // it first, is the remedy, not another grasp.
        std::string blocked_by;
        auto note_blocker = [&](const collision::Contact& contact, std::size_t slot_index) {
          if (contact.obstacle.empty()) return;
          if (movable_objects.count(contact.obstacle) && contact.obstacle != skeleton[slot_index].object)
            touched_movable = true;
          for (std::size_t j = slot_index + 1; j < skeleton.size(); ++j)
            if (skeleton[j].object == contact.obstacle) blocked_by = contact.obstacle;
        };

        auto track = [&](const std::vector<se3::Pose>& targets, typename Segment::Kind kind, const std::string& skill_name,
                         std::vector<Configuration>& out_path, std::size_t first_step = 0) -> bool {
          Configuration q = sim.q;
          for (std::size_t t = 0; t < targets.size(); ++t) {
            auto ik = settings.tracking_ik;
            ik.seed = settings.seed + t;
            const auto r = robot::solve_ik(robot, targets[t], ik, q);
            if (!r.solved() || (r.q - q).cwiseAbs().maxCoeff() > settings.max_tracking_joint_step) {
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
        };

        // Whether IK can follow `targets` (with the straight sub-steps of step 3) from q: kUntrackable, or trackable
        // and whether the arm clears the scene up to target `checked_steps` (exclusive; the caller allows the
        // contacts the skill makes there).
        enum class Tracking { kUntrackable, kCollides, kClear };
        auto can_track = [&](Configuration q, const std::vector<se3::Pose>& targets, std::size_t checked_steps) {
          bool clear = true;
          for (std::size_t t = 1; t < targets.size(); ++t) {
            const std::vector<se3::Pose> sub = detail_policy::tracking_substeps(targets[t - 1], targets[t]);
            for (std::size_t j = 0; j < sub.size(); ++j) {
              auto ik = settings.tracking_ik;
              ik.seed = settings.seed + j;
              const auto r = robot::solve_ik(robot, sub[j], ik, q);
              if (!r.solved() || (r.q - q).cwiseAbs().maxCoeff() > settings.max_tracking_joint_step)
                return Tracking::kUntrackable;
              q = r.q;
              if (clear && t < checked_steps && scene.first_contact(q)) clear = false;
            }
          }
          return clear ? Tracking::kClear : Tracking::kCollides;
        };

        // A gripper event at the current configuration: the segment so far ends, the fingers move, and the scene
        // graph follows (a grasp attaches the object's cloud to the hand, a release puts it back in the world).
        // object_T_ee_demo: the closing skill's demonstrated grasp (Attachment::object_T_ee_demo).
        auto gripper_event = [&](Segment& seg, bool close, const std::string& skill_name, const std::string& object,
                                 bool mark_release, const se3::Pose& object_T_ee_demo) {
          if (!seg.path.empty()) sim.segments.push_back(seg);
          seg.path.clear();
          seg.hand_targets.clear();
          Segment g;
          g.kind = close ? Segment::Kind::kCloseGripper : Segment::Kind::kOpenGripper;
          if (!close) g.opening = settings.release_opening;
          g.skill = skill_name;
          g.object = object;
          if (close) {
            // The fingers stop on the object: model them there, not where they were open. Left open (8 cm), they
            // reach 3 cm past a handle on either side, and the fingertips of a hand carrying a mug by its handle
            // met the cabinet's cloud in the opening on most insertions that executed cleanly.
            if constexpr (requires { scene.set_finger_opening(0.0); scene.robot().finger_opening(); }) {
              if (const auto c = observation.clouds.find(object); c != observation.clouds.end()) {
                const GraspClosure closure = grasp_closure(c->second, robot.tool_pose(sim.q), settings.grasp_closure);
                if (closure.points > 0) {
                  g.opening = std::min(scene.robot().finger_opening(), 2.0 * (closure.reach + settings.cloud_radius));
                  scene.set_finger_opening(g.opening);
                }
              }
            }
            if (scene.contains(object)) scene.attach_cloud(object, sim.q, settings.hand_link, settings.finger_links);
            sim.held = Attachment{robot.tool_pose(sim.q), std::nullopt};
            sim.held->grasp_roll = sim.grasp_roll;
            sim.held->object_T_ee_demo = object_T_ee_demo;
            if (const auto c = observation.clouds.find(object); c != observation.clouds.end() && c->second.cols() > 0)
              sim.held->observed_bottom_z = lowest_height(c->second);
            sim.held_object = object;
          } else {
            if (scene.holds(object)) scene.detach_to_world(object, sim.q);
            if constexpr (requires { scene.set_finger_opening(0.0); }) scene.set_finger_opening(settings.release_opening);
            sim.held.reset();
            if (mark_release) {
              sim.held_object.clear();
              sim.just_released = object;
            }
          }
          sim.segments.push_back(std::move(g));
        };

        for (std::size_t i = 0; i < chosen.size() && failure.empty(); ++i) {
          failed_slot = i;
          const skills::Skill& skill = *chosen[i];
          const auto& slot = skeleton[i];
          const int k = chosen_index[i];
          // 1. Hand targets for this skill.
          const auto t_adapt = Clock::now();
          std::vector<se3::Pose> targets;
          std::vector<double> gripper;
          const std::optional<se3::Pose> world_T_frame =
              slot.grasp ? std::nullopt : std::optional<se3::Pose>(observation.fixtures.at(slot.target));
          const std::optional<Attachment> attachment = slot.grasp ? std::nullopt : sim.held;
          if (!slot.grasp && !sim.held) {
            failure = "skill " + skill.name + " places '" + slot.object + "' but the hand holds nothing";
            break;
          }
          if (method.adaptation == Adaptation::kRigid) {
            if (slot.grasp) {
              // NDF-ESTIMATE of the object pose, then the demonstrated poses rigidly: T_obj_now T_obj_src^-1 T_src[t].
              auto s = settings.adapt.first_step;
              s.use_local_feature_weights = false;  // a whole-object pose estimate, not a grasp
              s.seed = settings.seed + 101 * i;
              if (settings.adapt.upright_objects)
                s.upright = optimize::UprightConstraint{Eigen::Vector3d::UnitZ(), skill.world_T_object_demo.linear()};
              const auto est = optimize::optimize(field, shapes.at(slot.object), library.queries.object.at(skill.category),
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
            auto adapt_settings = settings.adapt;
            adapt_settings.seed = settings.seed * 131 + static_cast<std::uint64_t>(k);
            adapt_settings.anchor_optimum = slot.grasp ? variants[i].optimum : 0;
            const bool check_closure = slot.grasp && method.grasp_closure && settings.grasp_closure.enabled &&
                                       skill.grasps() && observation.clouds.count(slot.object) > 0;
            const std::string key = std::to_string(k) + "|" + slot.object + "|" + slot.target + "|" +
                                    (attachment ? pose_key(attachment->world_T_ee_grasp) : std::string("free")) + "|" +
                                    std::to_string(adapt_settings.anchor_optimum);
            auto cached = adapted_cache.find(key);
            const bool fresh = cached == adapted_cache.end();
            if (fresh) {
              if (check_closure) {
                const descriptor::Points& object_cloud = observation.clouds.at(slot.object);
                const GraspClosureSettings& closure = settings.grasp_closure;
                const auto obstacles = grasp_obstacles.find(slot.object);
                const GraspObstacles* keep_clear_of = obstacles == grasp_obstacles.end() ? nullptr : &obstacles->second;
                adapt_settings.anchor_check = [&object_cloud, &closure, keep_clear_of](const se3::Pose& world_T_tool) {
                  std::optional<se3::Pose> grasp = centred_grasp(object_cloud, world_T_tool, closure);
                  if (grasp && keep_clear_of && !grasp_obstruction(*keep_clear_of, *grasp, closure).clear()) grasp.reset();
                  return grasp;
                };
                adapt_settings.anchor_search_offsets = closure_offsets;
                if (settings.adapt.upright_objects)
                  adapt_settings.anchor_seed_starts =
                      demonstrated_contact_starts(view, object_cloud, settings.adapt.contact_starts);
              }
              cached = adapted_cache
                           .emplace(key, adapt_skill(field, shapes.at(slot.object), view, z,
                                                     library.queries.per_skill[static_cast<std::size_t>(k)], attachment,
                                                     world_T_frame, adapt_settings))
                           .first;
            }
            const AdaptedSkill& adapted = cached->second;
            if (fresh && slot.grasp && !adapted.world_T_ee.empty()) {
              const se3::Pose& contact = adapted.world_T_ee[std::min(contact_index(view), adapted.world_T_ee.size() - 1)];
              char where[160];
              std::snprintf(where, sizeof where, "at (%.3f, %.3f, %.3f) m approaching along (%.2f, %.2f, %.2f)",
                            contact.translation().x(), contact.translation().y(), contact.translation().z(),
                            contact.linear()(0, 2), contact.linear()(1, 2), contact.linear()(2, 2));
              plan.log.push_back("  " + skill.name + ": grasp of '" + slot.object + "' " + where + ", optimum " +
                                 std::to_string(adapted.anchor_optimum + 1) + " of " + std::to_string(adapted.anchor_optima) +
                                 ", match cost " + std::to_string(adapted.first_cost));
            }
            // Retries go through the optima whose grasp closes (a known miss is futile), or all when none does.
            if (slot.grasp)
              grasp_optima[i] = check_closure && adapted.anchor_passing > 0 ? adapted.anchor_passing : adapted.anchor_optima;
            if (check_closure && fresh && !adapted.anchor_passed)
              plan.log.push_back("  " + skill.name + ": no grasp optimum of '" + slot.object +
                                 "' closes the fingers on its observed points; using optimum " +
                                 std::to_string(adapted.anchor_optimum + 1) + " of " +
                                 std::to_string(adapted.anchor_optima) + " by match cost");
            targets = adapted.world_T_ee;
            gripper = adapted.gripper;
          }
          plan.timings.adapt_s += seconds_since(t_adapt);

          // 2. The transition to the first target.
          const auto t_motion = Clock::now();
          if (method.motion_planning) {
            // NDF+ reaches its key frame directly: the planner must ignore the object it is about to touch.
            const bool keyframe = method.adaptation == Adaptation::kKeyFrame;
            if (keyframe && slot.grasp) scene.remove(slot.object);
            if (keyframe && !slot.grasp) scene.remove(slot.target);
            auto rrt = settings.rrt;
            rrt.seed = settings.seed * 977 + i;
            auto goals = settings.goals;
            goals.seed = settings.seed * 389 + i;
            // Right after a release the fingers still touch the object they let go: the next motion may start in
            // contact with it (hand and finger links only), and the object is an obstacle again once it has left.
            const std::string released = sim.just_released;
            if (!released.empty() && scene.contains(released)) {
              scene.allow_contact(released, settings.hand_link);
              for (int l : settings.finger_links) scene.allow_contact(released, l);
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
              plan.log.push_back("  " + skill.name + ": hand turned half a turn about its approach axis (retry)");
            }
            // A grasp's approach, up to the step the fingers close, must also clear the scene from the goal: of two
            // goal configurations that reach the same first pose, one may sweep the forearm through the table on the
            // way in and the other not (MugInsertion seeds 1004, 1021 and 1048 failed so, with link 5 in the table).
            std::size_t approach_steps = 0;
            if (slot.grasp && settings.check_skill_collisions)
              while (approach_steps < gripper.size() && gripper[approach_steps] >= 0.5) ++approach_steps;
            approach_steps = std::min(approach_steps, targets.size());
            auto allow_grasped = [&](bool allowed) {
              if (approach_steps == 0 || !scene.contains(slot.object) || scene.holds(slot.object)) return;
              scene.allow_contact(slot.object, settings.hand_link, allowed);
              for (int l : settings.finger_links) scene.allow_contact(slot.object, l, allowed);
            };
            struct Goals {
              std::vector<Configuration> clear, trackable, untrackable;
            };
            // A grasp's goal must also let IK follow the lift after it (the straight line up from the skill's last
            // pose) as far as step 4 below needs it: a grasp reached at a joint limit can close and then not lift
            // (MugInsertion seed 1041). A lift that ends a pick must reach lift_height; one before a placement
            // min_partial_lift.
            const bool lifts_after = slot.grasp && method.motion_planning && settings.goals_follow_lift;
            const double lift_by = i + 1 == chosen.size() || skeleton[i + 1].object != slot.object
                                       ? settings.lift_height
                                       : std::min(settings.min_partial_lift, settings.post_grasp_lift);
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
            if (roll < 0 && sorted.clear.empty() && slot.grasp && settings.use_hand_symmetry && scene.valid(sim.q)) {
              std::vector<se3::Pose> turned;
              for (const auto& T : targets) turned.push_back(T * half_turn);
              const auto turned_samples =
                  motion::sample_goal_configurations(scene.robot(), scene, turned.front(), sim.q, goals);
              Goals turned_sorted = sort_goals(turned_samples.goals, turned);
              const bool cannot_follow = sorted.trackable.empty() && !turned_sorted.trackable.empty();
              if (!turned_sorted.clear.empty() || cannot_follow) {
                plan.log.push_back("  " + skill.name + ": hand turned half a turn about its approach axis (" +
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
            for (int round = 1; round <= settings.untrackable_goal_rounds && sorted.clear.empty() &&
                                sorted.trackable.empty() && !samples.goals.empty();
                 ++round) {
              auto more = goals;
              more.seed = goals.seed + 7919ULL * static_cast<std::uint64_t>(round);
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
                plan.log.push_back("  " + skill.name + ": a goal from which IK follows the skill found in sampling round " +
                                   std::to_string(round + 1));
            }
            if (slot.grasp) executed_roll[i] = sim.grasp_roll.isApprox(se3::Pose::Identity()) ? 0 : 1;
            const std::vector<Configuration>& preferred = !sorted.clear.empty()       ? sorted.clear
                                                          : !sorted.trackable.empty() ? sorted.trackable
                                                                                      : sorted.untrackable;
            r = motion::plan_to_sampled_goals(scene.robot(), scene, sim.q, targets.front(), samples,
                                              std::span<const Configuration>(preferred), rrt);
            if (!released.empty() && scene.contains(released)) {
              scene.allow_contact(released, settings.hand_link, false);
              for (int l : settings.finger_links) scene.allow_contact(released, l, false);
              // The planned path must not sweep through the released object after its first few centimetres.
              sim.just_released.clear();
            }
            if (r.status == motion::PlanStatus::kInvalidGoal) {
              // Say what the goal touches: IK without the collision filter, then the scene's first contact.
              auto ik = settings.goals.ik;
              ik.seed = settings.seed + 7;
              const auto any = robot::solve_ik(robot, targets.front(), ik, sim.q);
              if (any.solved())
                if (const auto contact = scene.first_contact(any.q)) {
                  r.message += "; e.g. " + contact->describe();
                  note_blocker(*contact, i);
                }
            }
            if (keyframe && slot.grasp) scene.add_cloud(slot.object, observed_clouds.at(slot.object));
            if (keyframe && !slot.grasp && observation.clouds.count(slot.target))
              scene.add_cloud(slot.target, observed_clouds.at(slot.target));
            if (!r.solved()) {
              // A goal no valid configuration reaches says what it touched (above); a search that gave up does not.
              if (r.status != motion::PlanStatus::kInvalidGoal) touched_movable = true;
              failure = "motion planning to the start of " + skill.name + " failed: " + motion::to_string(r.status) +
                        (r.message.empty() ? "" : " (" + r.message + ")");
            } else {
              Segment seg;
              seg.kind = Segment::Kind::kMotion;
              seg.path.assign(r.path.begin() + 1, r.path.end());
              plan.log.push_back("  motion to " + skill.name + ": " + std::to_string(r.path.size()) + " waypoints, " +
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
            seg.hand_targets = detail_policy::straight_line(robot.tool_pose(sim.q), targets.front(), settings.interpolation_steps);
            seg.skill = skill.name;
            seg.object = slot.object;
            if (track(seg.hand_targets, seg.kind, skill.name, seg.path)) {
              sim.q = seg.path.back();
              sim.segments.push_back(std::move(seg));
            }
          }
          plan.timings.motion_s += seconds_since(t_motion);
          if (!failure.empty()) break;

          // 3. Track the skill, splitting it at gripper events.
          const auto t_track = Clock::now();
          Segment seg;
          seg.kind = Segment::Kind::kSkill;
          seg.skill = skill.name;
          seg.object = slot.object;
          double previous_gripper = gripper.front();
          std::vector<int> hand_links = settings.finger_links;
          hand_links.push_back(settings.hand_link);
          auto allow_hand = [&](const std::string& object, bool allowed) {
            if (!scene.contains(object) || scene.holds(object)) return;  // a held cloud keeps its own allowances
            for (int l : hand_links) scene.allow_contact(object, l, allowed);
          };
          std::vector<std::string> allowed_objects;
          if (slot.grasp) allowed_objects.push_back(slot.object);
          for (const auto& o : allowed_objects) allow_hand(o, true);
          // The step at which a placement lets go (computed once, not per tracked step).
          const std::optional<std::size_t> release_step =
              !slot.grasp && releases_at_contact(skill) ? std::optional<std::size_t>(contact_index(skill)) : std::nullopt;
          // The held object against the skill's target: the overlap the two clouds' noise explains is allowed.
          const std::optional<double> target_noise = noise_of(slot.target);
          const std::optional<double> held_noise =
              sim.held && target_noise ? noise_of(sim.held_object) : std::optional<double>();
          const bool noisy_overlap = held_noise.has_value();
          const std::string overlap_held = noisy_overlap ? sim.held_object : std::string();
          if (noisy_overlap)
            scene.set_held_overlap(overlap_held, slot.target,
                                   settings.noise_overlap_sigmas * std::hypot(*held_noise, *target_noise));
          // ... and the hand and fingers against it: the overlap the target cloud's noise explains.
          if (target_noise)
            for (int l : hand_links) scene.set_link_overlap(slot.target, l, settings.noise_overlap_sigmas * *target_noise);
          for (std::size_t t = 0; t < targets.size() && failure.empty(); ++t) {
            // Consecutive targets farther apart than the tracking step are joined by straight sub-steps.
            const std::vector<se3::Pose> sub =
                t > 0 ? detail_policy::tracking_substeps(targets[t - 1], targets[t]) : std::vector<se3::Pose>{targets[t]};
            std::vector<Configuration> one;
            if (!track(sub, Segment::Kind::kSkill, skill.name, one, t)) break;
            if (settings.check_skill_collisions) {
              const bool near_release = release_step && sim.held && t <= *release_step &&
                                        t + static_cast<std::size_t>(std::max(settings.release_contact_steps, 0)) >=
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
              if (near_release) scene.add_cloud(slot.target, observed_clouds.at(slot.target));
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
          if (failure.empty() && method.adaptation == Adaptation::kKeyFrame)
            gripper_event(seg, slot.grasp, skill.name, slot.object, false, skill.object_T_ee[anchor_index(skill)]);
          if (failure.empty() && !seg.path.empty()) sim.segments.push_back(seg);
          if (failure.empty() && !slot.grasp && !sim.held && settings.post_release_retreat > 0.0) {
            Segment retreat;
            retreat.kind = Segment::Kind::kInterpolation;
            const se3::Pose from = robot.tool_pose(sim.q);
            se3::Pose back = from;
            back.translation() -= settings.post_release_retreat * from.linear().col(2);
            retreat.hand_targets = detail_policy::straight_line(from, back, settings.lift_steps);
            retreat.skill = "retreat";
            retreat.object = slot.object;
            if (track(retreat.hand_targets, retreat.kind, "the retreat", retreat.path)) {
              sim.q = retreat.path.back();
              sim.segments.push_back(std::move(retreat));
            }
          }
          for (const auto& o : allowed_objects) allow_hand(o, false);
          plan.timings.adapt_s += seconds_since(t_track);
          // After a grasp: lift straight up off the support (the object is held now; features relative to the
          // object cannot express a lift), and for a pick without a target, on to the lift height.
          const bool last_of_object = i + 1 == chosen.size() || skeleton[i + 1].object != slot.object;
          if (failure.empty() && slot.grasp && sim.held) {
            Segment lift;
            lift.kind = Segment::Kind::kInterpolation;
            se3::Pose up = robot.tool_pose(sim.q);
            up.translation().z() += last_of_object ? settings.lift_height : settings.post_grasp_lift;
            lift.hand_targets = detail_policy::straight_line(robot.tool_pose(sim.q), up, settings.lift_steps);
            lift.skill = "lift";
            lift.object = slot.object;
            const bool lifted = track(lift.hand_targets, lift.kind, "the lift", lift.path);
            // Where IK cannot follow the straight lift to its end, a lift that got the object
            // min_partial_lift off its support is kept, and the transition to the next skill takes it on from
            // there. Not the lift that ends a pick: that lift is the goal ("lifted"), and a plan must reach it.
            const double height =
                lift.path.empty() ? 0.0 : robot.tool_pose(lift.path.back()).translation().z() - robot.tool_pose(sim.q).translation().z();
            if (!lifted && !last_of_object && height >= settings.min_partial_lift) {
              plan.log.push_back("  the lift after " + skill.name + " stopped " + std::to_string(height) + " m up: " +
                                 failure + "; the transition to the next skill goes on from there");
              failure.clear();
            }
            if (failure.empty()) {
              sim.q = lift.path.back();
              sim.segments.push_back(std::move(lift));
            }
          }
        }

        if (failure.empty()) {
          plan.success = true;
          plan.failure.clear();  // earlier plans' failures are in the log
          plan.segments = std::move(sim.segments);
          plan.skill_cost = cost;
          for (const auto* s : chosen) plan.chosen_skills.push_back(s->name);
          plan.log.push_back("plan " + std::to_string(plan.plans_tried) + " is feasible");
          plan.timings.total_s = seconds_since(t_begin);
          return plan;
        }
        if (plan.failure.empty()) plan.failure = failure;
        plan.log.push_back("plan " + std::to_string(plan.plans_tried) + " failed: " + failure);
        last_failed_slot = std::max(last_failed_slot, failed_slot);
        // The grasp to vary: the last grasp of the failed slot's object up to the failed slot.
        std::optional<std::size_t> varied;
        for (std::size_t j = 0; j <= failed_slot && j < skeleton.size(); ++j)
          if (skeleton[j].grasp && skeleton[j].object == skeleton[failed_slot].object) varied = j;
        failing_objects.insert(skeleton[failed_slot].object);
        if (!blocked_by.empty()) {
          plan.log.push_back("  plan " + std::to_string(plan.plans_tried) + " is blocked by '" + blocked_by +
                             "', which it moves later: no grasp retries");
          plan_blocked_by = blocked_by;
          plan_blocked_object = skeleton[failed_slot].object;
          break;
        }
        if (!varied || !method.replan_on_failure || retry >= settings.max_grasp_retries) break;
        GraspVariant& v = variants[*varied];
        const bool adapts = method.adaptation != Adaptation::kRigid;
        if (failed_slot > *varied && v.roll < 0 && method.motion_planning && settings.use_hand_symmetry) {
          v.roll = 1 - executed_roll[*varied];
        } else if (adapts && v.optimum + 1 < grasp_optima[*varied]) {
          ++v.optimum;
          v.roll = -1;
        } else {
          break;
        }
        ++plan.grasp_retries;
        plan.log.push_back("  retrying plan " + std::to_string(plan.plans_tried) + " with " + skeleton[*varied].object +
                           " held " + (v.roll == 1 ? "with the hand turned" : v.roll == 0 ? "with the hand as adapted" : "as IK allows") +
                           ", grasp optimum " + std::to_string(v.optimum + 1) + " of " + std::to_string(grasp_optima[*varied]));
      }
      if (method.skill_reasoning) {
        failed_prefixes.emplace_back(chosen_index.begin(), chosen_index.begin() + static_cast<std::ptrdiff_t>(last_failed_slot) + 1);
        // A failure of one object's skills that met only the fixed scene does not depend on where the other objects
        // are, so it holds in every order (on TableClearHard seed 1000 the rim grasp that cannot enter the cabinet,
        // tried again after the other mug had moved, failed the same way). Not without motion
        // planning: a straight transition starts wherever the hand was, which the order changes.
        if (method.motion_planning && !touched_movable && plan_blocked_by.empty() && failing_objects.size() == 1) {
          ObjectNogood nogood{*failing_objects.begin(), {}};
          for (std::size_t j = 0; j <= last_failed_slot && j < skeleton.size(); ++j)
            if (skeleton[j].object == nogood.object) nogood.skills.push_back(chosen_index[j]);
          object_nogoods.push_back(std::move(nogood));
        }
      }
      // Blocked by an object this order moves later: the order that moves it first comes next, and this order
      // resumes after it.
      if (!plan_blocked_by.empty() && method.replan_on_failure) {
        auto position_of = [&](std::size_t o, const std::string& object) {
          const auto& order = orders[o];
          return std::find_if(order.begin(), order.end(), [&](const auto& p) { return p.object == object; }) - order.begin();
        };
        const auto remedy = std::find_if(order_queue.begin() + 1, order_queue.end(), [&](std::size_t o) {
          return position_of(o, plan_blocked_by) < position_of(o, plan_blocked_object);
        });
        if (remedy != order_queue.end()) {
          plan.log.push_back("  next: the placement order that moves '" + plan_blocked_by + "' before '" +
                             plan_blocked_object + "'");
          std::rotate(order_queue.begin(), remedy, remedy + 1);
        }
      }
      if (!method.replan_on_failure) break;
    }
    if (!method.replan_on_failure) break;
  }
  plan.timings.total_s = seconds_since(t_begin);
  if (plan.failure.empty()) plan.failure = "no skill plan";
  else if (plan.plans_tried > 1)
    plan.failure += " (the best plan; " + std::to_string(plan.plans_tried) + " plans tried, the log has each)";
  return plan;
}

}  // namespace nodtamp::policy
