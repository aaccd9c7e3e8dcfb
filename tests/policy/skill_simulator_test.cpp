// Stage 4 of plan_task, the skill simulator, with the Panda on constructed scenes: a one-slot top grasp hand-made on
// a small box within reach (free scene; a wall of points between the start and the box; a goal inside an object the
// plan moves later, or not; straight transitions without motion planning), a box out of reach, a placement with
// nothing held, the settings checks and a robot without a hand. No world.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "policy_test_support.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/planning/task.hpp"
#include "nodtamp/policy/feature_library.hpp"
#include "nodtamp/policy/grasp_closure.hpp"
#include "nodtamp/policy/method.hpp"
#include "nodtamp/policy/observed_scene.hpp"
#include "nodtamp/policy/skill_simulator.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/robot/planar_arm.hpp"
#include "nodtamp/se3/se3.hpp"
#include "nodtamp/skills/skill.hpp"

namespace {

using namespace nodtamp;
using Field = descriptor::AnalyticField;
using robot::PandaArm;
using Q = PandaArm::Configuration;
using Segment = policy::PlanSegment<Q>;

constexpr double kHalfX = 0.03, kHalfY = 0.02, kHalfZ = 0.04;  // the box: 4 cm across the fingers' closing (y)
constexpr double kGraspDepth = 0.015;                            // the TCP this far below the top face

se3::Pose translation(double x, double y, double z) {
  return se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x, y, z));
}
se3::Pose yawed(double yaw, const Eigen::Vector3d& at) {
  return se3::make_pose(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix(), at);
}

/// n points uniformly on the surface of the box (object frame: bottom face centred at the origin).
descriptor::Points box_cloud(int n, std::uint64_t seed) {
  return test::box_cloud(Eigen::Vector3d(kHalfX, kHalfY, kHalfZ), n, seed);
}

/// The top grasp of the box in its frame: tool z down, tool y (the closing direction) along the box's y.
se3::Pose object_T_grasp() {
  const Eigen::Matrix3d down = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return se3::make_pose(down, Eigen::Vector3d(0.0, 0.0, 2.0 * kHalfZ - kGraspDepth));
}

/// A grasp skill on the box: 5 steps approaching 6 cm along the tool's z (open), then 2 closed at the grasp.
skills::Skill grasp_skill() {
  skills::Skill s;
  s.name = "demo/top_grasp";
  s.label = "grasp";
  s.object = "box";
  s.frame = skills::kEndEffector;
  s.category = "box";
  s.object_cloud = box_cloud(1200, 5);
  s.world_T_object_demo = yawed(0.4, {0.45, -0.1, 0.0});
  for (int t = 0; t < 7; ++t) {
    const double back = t < 5 ? 0.06 * (1.0 - t / 4.0) : 0.0;
    s.object_T_ee.push_back(object_T_grasp() * translation(0, 0, -back));
    s.object_T_frame.push_back(s.object_T_ee.back());
    s.gripper.push_back(t < 5 ? 1.0 : 0.0);
  }
  s.world_T_frame_demo = s.world_T_object_demo * s.object_T_frame.back();
  return s;
}

/// A placement skill of the box into a "bin": lowered 4 cm while held, then let go.
skills::Skill place_skill() {
  skills::Skill s;
  s.name = "demo/place_in_bin";
  s.label = "place";
  s.object = "box";
  s.frame = "bin";
  s.category = "box";
  s.object_cloud = box_cloud(1200, 5);
  for (int t = 0; t < 6; ++t) {
    const double up = t < 4 ? 0.04 * (1.0 - t / 3.0) : 0.0;
    s.object_T_frame.push_back(se3::inverse(translation(0, 0, 0.02 + up)));
    s.object_T_ee.push_back(object_T_grasp());
    s.gripper.push_back(t < 4 ? 0.0 : 1.0);
  }
  return s;
}

/// The simulator refers to its robot: one that outlives every simulator.
const PandaArm& panda() {
  static const PandaArm arm;
  return arm;
}
const Field& field() {
  static const Field f;
  return f;
}
const policy::FeatureLibrary<Field>& library() {
  static const policy::FeatureLibrary<Field> lib = policy::make_feature_library(field(), {grasp_skill(), place_skill()});
  return lib;
}

/// n points on a vertical wall y = y0, x in [x0, x1], z in [0, height], on a grid `step` apart.
descriptor::Points wall(double y0, double x0, double x1, double height, double step) {
  const int nx = static_cast<int>(std::round((x1 - x0) / step)) + 1, nz = static_cast<int>(std::round(height / step)) + 1;
  descriptor::Points p(3, nx * nz);
  for (int i = 0; i < nx; ++i)
    for (int k = 0; k < nz; ++k) p.col(i * nz + k) = Eigen::Vector3d(x0 + i * step, y0, k * step);
  return p;
}

/// The box to grasp at world_T_box, observed (another sample of its surface), with a bin fixture far behind.
policy::Observation observation_of_box(const se3::Pose& world_T_box) {
  policy::Observation o;
  o.clouds["box_a"] = descriptor::place_points(world_T_box, box_cloud(1500, 21));
  o.categories = {{"box_a", "box"}, {"bin_1", "bin"}};
  o.fixtures = {{"bin_1", translation(-0.5, 0.5, 0.0)}};
  return o;
}

/// What one simulation of a skill plan returns, with the log.
struct Simulated {
  policy::SimulationOutcome<Q> outcome;
  std::vector<std::string> log;
};

/// Simulates `skills` on the skeleton of `placements` from q_start.
Simulated simulate(const policy::Observation& o, const std::vector<planning::Placement>& placements, const Q& q_start,
                   const policy::SkillSimulationSettings& settings = {},
                   const policy::MethodConfig& method = policy::config_of(policy::Method::kOurs),
                   std::uint64_t seed = 3) {
  std::vector<std::string> moved;
  std::set<std::string> movable;
  for (const auto& p : placements) {
    moved.push_back(p.object);
    movable.insert(p.object);
  }
  const policy::ObservedScene<Field> observed(o, moved, field(), {}, true, {});
  const planning::Skeleton skeleton = planning::make_skeleton(placements, library().skills, o.categories);
  policy::SkillSimulator<PandaArm, Field> simulator(panda(), q_start, observed, field(), library(), method, {}, {},
                                                    settings, seed, movable);
  std::vector<int> skills;
  for (const auto& slot : skeleton) skills.push_back(slot.candidates.front());
  std::vector<policy::GraspVariant> variants(skeleton.size());
  std::vector<int> executed_roll(skeleton.size(), 0), grasp_optima(skeleton.size(), 1);
  Simulated out;
  policy::PolicyTimings timings;
  out.outcome = simulator.simulate(skeleton, skills, variants, executed_roll, grasp_optima, out.log, timings);
  return out;
}

std::string joined(const std::vector<std::string>& log) {
  std::string s;
  for (const auto& line : log) s += line + "\n";
  return s;
}

using test::invalid_argument_message;

using test::has;

/// Checks the segments of a simulated pick of box_a: motion, skill, close gripper (skill ...), lift; the fingers
/// close on the observed box; the lift raises the hand by lift_height.
void expect_pick(const policy::SimulationOutcome<Q>& outcome, const policy::Observation& o,
                 const policy::SkillSimulationSettings& settings) {
  const auto& segments = outcome.segments;
  ASSERT_GE(segments.size(), 4u);
  EXPECT_EQ(segments.front().kind, Segment::Kind::kMotion);
  EXPECT_EQ(segments[1].kind, Segment::Kind::kSkill);
  EXPECT_EQ(segments[2].kind, Segment::Kind::kCloseGripper);
  EXPECT_EQ(segments.back().kind, Segment::Kind::kInterpolation);
  EXPECT_EQ(segments.back().skill, "lift");
  for (std::size_t i = 3; i + 1 < segments.size(); ++i) EXPECT_EQ(segments[i].kind, Segment::Kind::kSkill) << i;
  for (const auto& s : segments) {
    EXPECT_EQ(s.object, "box_a");
    if (s.kind != Segment::Kind::kCloseGripper) {
      EXPECT_FALSE(s.path.empty());
    }
  }
  const PandaArm arm;
  // The motion ends where the skill starts (the skill's first tracked pose is within a tracking step).
  const se3::Pose motion_end = arm.tool_pose(segments[0].path.back());
  const se3::Pose skill_start = arm.tool_pose(segments[1].path.front());
  EXPECT_LT(se3::distance(motion_end, skill_start).translation, 0.011);
  // The fingers close where the observed box lies between the pads, and the gap they stop at is modelled.
  const Q q_close = segments[1].path.back();
  const policy::GraspClosure closure = policy::grasp_closure(o.clouds.at("box_a"), arm.tool_pose(q_close));
  EXPECT_GE(closure.points, 3);
  // The fingers stop on the box's walls across the closing direction, each point a cloud_radius sphere.
  const double cloud_radius = policy::ObservedSceneSettings{}.cloud_radius;
  EXPECT_GE(segments[2].opening, 2.0 * kHalfY);
  EXPECT_LE(segments[2].opening, 2.0 * (kHalfY + cloud_radius) + 0.004);
  // The lift goes straight up by lift_height from where the fingers closed (the last closed step).
  const Q q_lift_start = segments[segments.size() - 2].path.back();
  const se3::Pose from = arm.tool_pose(q_lift_start), to = arm.tool_pose(segments.back().path.back());
  EXPECT_NEAR(to.translation().z() - from.translation().z(), settings.lift_height, 1e-3);
  EXPECT_LT((to.translation() - from.translation()).head<2>().norm(), 1e-3);
  // Consecutive waypoints of the tracked segments stay within the tracking step.
  for (const auto& s : segments) {
    if (s.kind == Segment::Kind::kMotion || s.kind == Segment::Kind::kCloseGripper) continue;
    for (std::size_t k = 1; k < s.path.size(); ++k)
      EXPECT_LE((s.path[k] - s.path[k - 1]).cwiseAbs().maxCoeff(), settings.max_tracking_joint_step + 1e-12);
  }
}

TEST(SkillSimulator, AGraspOfABoxWithinReachSimulatesAsMotionSkillCloseAndLift) {
  const policy::Observation o = observation_of_box(yawed(0.3, {0.5, 0.05, 0.0}));
  const Simulated r = simulate(o, {{"box_a", ""}}, PandaArm::ready());
  ASSERT_TRUE(r.outcome.succeeded()) << r.outcome.failure << "\n" << joined(r.log);
  EXPECT_TRUE(r.outcome.blocked_by.empty());
  EXPECT_FALSE(r.outcome.touched_movable);
  expect_pick(r.outcome, o, {});
  EXPECT_TRUE(has(joined(r.log), "grasp of 'box_a'")) << joined(r.log);
}

TEST(SkillSimulator, AWallBetweenStartAndBoxIsGoneAround) {
  const se3::Pose world_T_box = yawed(-0.2, {0.5, 0.0, 0.0});
  policy::Observation o = observation_of_box(world_T_box);
  // Start with the hand low on the +y side; the wall stands between it and the box, up to 40 cm.
  const PandaArm arm;
  const Eigen::Matrix3d down = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  robot::IkSettings ik;
  ik.seed = 5;
  const auto start = robot::solve_ik(arm, se3::make_pose(down, Eigen::Vector3d(0.3, 0.42, 0.15)), ik, PandaArm::ready());
  ASSERT_TRUE(start.solved()) << start.message;
  o.clouds["wall"] = wall(0.22, 0.15, 0.8, 0.4, 0.01);
  o.fixtures["wall"] = se3::Pose::Identity();
  // The straight joint-space motion from the start to a configuration at the box's pregrasp crosses the wall.
  {
    const policy::ObservedScene<Field> observed(o, {"box_a"}, field(), {}, true, {});
    const collision::Scene<PandaArm> scene = observed.planning_scene(arm);
    ASSERT_TRUE(scene.valid(start.q));
    const se3::Pose pregrasp = world_T_box * grasp_skill().object_T_ee.front();
    const auto goal = robot::solve_ik(arm, pregrasp, ik, start.q, [&](const Q& q) { return scene.valid(q); });
    ASSERT_TRUE(goal.solved()) << goal.message;
    ASSERT_FALSE(scene.motion_valid(start.q, goal.q, 0.02)) << "the wall is not in the way";
  }
  // The goal lies 22 cm from the wall; RRT-Connect found the way over it in 8 ms of its 0.5 s budget (seed 3), so
  // each of these seeds must succeed (a 60-fold margin for slow machines and sanitizers).
  for (const std::uint64_t seed : {0u, 1u, 2u}) {
    const Simulated r = simulate(o, {{"box_a", ""}}, start.q, {}, policy::config_of(policy::Method::kOurs), seed);
    ASSERT_TRUE(r.outcome.succeeded()) << "seed " << seed << ": " << r.outcome.failure << "\n" << joined(r.log);
    expect_pick(r.outcome, o, {});
    // The planned motion is clear of the wall all the way.
    const policy::ObservedScene<Field> observed(o, {"box_a"}, field(), {}, true, {});
    const collision::Scene<PandaArm> scene = observed.planning_scene(arm);
    const auto& path = r.outcome.segments.front().path;
    EXPECT_TRUE(scene.motion_valid(start.q, path.front(), 0.02));
    for (std::size_t k = 1; k < path.size(); ++k) EXPECT_TRUE(scene.motion_valid(path[k - 1], path[k], 0.02)) << k;
  }
}

TEST(SkillSimulator, AGoalInsideAnotherObjectIsBlockedByItWhenThePlanMovesItLater) {
  // A plate of points (another box-category object) through the box's pregrasp, 12.5 cm up: no configuration
  // reaches the skill's first pose.
  const se3::Pose world_T_box = yawed(0.0, {0.5, 0.0, 0.0});
  policy::Observation o = observation_of_box(world_T_box);
  descriptor::Points plate(3, 21 * 21 * 2);
  for (int i = 0; i < 21; ++i)
    for (int j = 0; j < 21; ++j)
      for (int k = 0; k < 2; ++k)
        plate.col((i * 21 + j) * 2 + k) = Eigen::Vector3d(0.4 + 0.01 * i, -0.1 + 0.01 * j, 0.115 + 0.02 * k);
  o.clouds["box_b"] = plate;
  o.categories["box_b"] = "box";
  // Moved later by the plan: the failure is blocked by box_b (another order moves it first).
  const Simulated later = simulate(o, {{"box_a", ""}, {"box_b", ""}}, PandaArm::ready());
  ASSERT_FALSE(later.outcome.succeeded());
  EXPECT_EQ(later.outcome.failed_slot, 0u);
  EXPECT_TRUE(has(later.outcome.failure, "motion planning to the start of demo/top_grasp failed: invalid goal"))
      << later.outcome.failure;
  EXPECT_TRUE(has(later.outcome.failure, "'box_b'")) << "the failure says what the goal touches: " << later.outcome.failure;
  EXPECT_EQ(later.outcome.blocked_by, "box_b");
  EXPECT_TRUE(later.outcome.touched_movable);
  // Not in the goal: the same failure, blocked by nothing that a plan moves.
  const Simulated fixed = simulate(o, {{"box_a", ""}}, PandaArm::ready());
  ASSERT_FALSE(fixed.outcome.succeeded());
  EXPECT_TRUE(has(fixed.outcome.failure, "'box_b'")) << fixed.outcome.failure;
  EXPECT_TRUE(fixed.outcome.blocked_by.empty());
  EXPECT_FALSE(fixed.outcome.touched_movable);
}

TEST(SkillSimulator, WithoutMotionPlanningTheTransitionIsAStraightInterpolation) {
  const policy::Observation o = observation_of_box(yawed(0.3, {0.5, 0.05, 0.0}));
  const policy::SkillSimulationSettings settings;
  const PandaArm arm;
  // The skill's first pose, from a simulation with motion planning (the adaptation does not depend on the start);
  // the start: the hand 12 cm above it, the arm on the same IK branch, so that the line is a plain vertical one.
  const Simulated planned = simulate(o, {{"box_a", ""}}, PandaArm::ready());
  ASSERT_TRUE(planned.outcome.succeeded()) << planned.outcome.failure;
  const Q q_first = planned.outcome.segments.front().path.back();
  se3::Pose above = arm.tool_pose(q_first);
  above.translation().z() += 0.12;
  const auto start = robot::solve_ik(arm, above, {}, q_first);
  ASSERT_TRUE(start.solved()) << start.message;
  const Simulated r =
      simulate(o, {{"box_a", ""}}, start.q, settings, policy::config_of(policy::Method::kOursNoMotionPlanning));
  ASSERT_TRUE(r.outcome.succeeded()) << r.outcome.failure << "\n" << joined(r.log);
  ASSERT_FALSE(r.outcome.segments.empty());
  const Segment& first = r.outcome.segments.front();
  EXPECT_EQ(first.kind, Segment::Kind::kInterpolation);
  EXPECT_EQ(first.skill, "demo/top_grasp");
  EXPECT_EQ(first.hand_targets.size(), static_cast<std::size_t>(settings.interpolation_steps));
  EXPECT_EQ(first.path.size(), first.hand_targets.size());
  for (const auto& s : r.outcome.segments) EXPECT_NE(s.kind, Segment::Kind::kMotion);
  // The line ends at the skill's first pose (the motion planner's goal above), reached within the line follower's
  // tolerance; the follower moves the joints continuously (resolved-rate steps, robot/line_following.hpp).
  EXPECT_LT(se3::distance(first.hand_targets.back(), arm.tool_pose(q_first)).translation, 1e-3);
  EXPECT_LT(se3::distance(arm.tool_pose(first.path.back()), first.hand_targets.back()).translation,
            settings.line_following.position_tolerance);
  Q previous = start.q;
  for (std::size_t k = 0; k < first.path.size(); ++k) {
    EXPECT_LT((first.path[k] - previous).cwiseAbs().maxCoeff(), settings.line_following.max_joint_step);
    EXPECT_LE(se3::distance(arm.tool_pose(first.path[k]), first.hand_targets[k]).translation,
              settings.line_following.max_deviation);
    previous = first.path[k];
  }
  // Every interpolated hand target lies on the straight segment from the start's hand to that pose
  // (se3::interpolate_line).
  const Eigen::Vector3d a = arm.tool_pose(start.q).translation(), b = first.hand_targets.back().translation();
  for (const auto& T : first.hand_targets) {
    const Eigen::Vector3d p = T.translation();
    const double s = (p - a).dot(b - a) / (b - a).squaredNorm();
    EXPECT_LT((a + s * (b - a) - p).norm(), 1e-9);
    EXPECT_GT(s, 0.0);
    EXPECT_LE(s, 1.0 + 1e-12);
  }
  // After the transition the skill, the close and the lift as with motion planning.
  ASSERT_GE(r.outcome.segments.size(), 4u);
  EXPECT_EQ(r.outcome.segments[1].kind, Segment::Kind::kSkill);
  EXPECT_EQ(r.outcome.segments[2].kind, Segment::Kind::kCloseGripper);
  EXPECT_EQ(r.outcome.segments.back().skill, "lift");
}

// NDF+ (key frames only): as in the original NDF pipeline, the motion planner goes to a pose backed off from each
// key frame and a straight line moves in: the grasp from key_frame_approach back along the tool's approach axis,
// the placement from key_frame_approach along the demonstration's approach (here straight down into the bin).
TEST(SkillSimulator, AKeyFrameMethodMovesInToItsKeyFramesOnStraightLines) {
  policy::Observation o = observation_of_box(yawed(0.3, {0.5, 0.05, 0.0}));
  o.fixtures["bin_1"] = translation(0.45, -0.3, 0.0);
  const policy::SkillSimulationSettings settings;
  const Simulated r = simulate(o, {{"box_a", "bin_1"}}, PandaArm::ready(), settings,
                               policy::config_of(policy::Method::kNdfPlus));
  ASSERT_TRUE(r.outcome.succeeded()) << r.outcome.failure << "\n" << joined(r.log);
  const PandaArm arm;
  const auto& segments = r.outcome.segments;
  int checked = 0;
  for (std::size_t i = 1; i + 1 < segments.size(); ++i) {
    const Segment& seg = segments[i];
    if (seg.kind != Segment::Kind::kSkill) continue;
    ASSERT_EQ(segments[i - 1].kind, Segment::Kind::kMotion) << i;
    const bool grasp = seg.skill == "demo/top_grasp";
    // The segment after the line is the gripper event at the key frame.
    EXPECT_EQ(segments[i + 1].kind, grasp ? Segment::Kind::kCloseGripper : Segment::Kind::kOpenGripper);
    const se3::Pose& pre = seg.hand_targets.front();
    const se3::Pose& key = seg.hand_targets.back();
    const Eigen::Vector3d back = grasp ? Eigen::Vector3d(-key.linear().col(2)) : Eigen::Vector3d::UnitZ();
    EXPECT_LT((pre.translation() - (key.translation() + settings.key_frame_approach * back)).norm(), 1e-9) << seg.skill;
    EXPECT_LT(se3::distance(pre, key).rotation, 1e-6);  // (the angle of a near-identity rotation to ~1e-8)
    // 1 cm steps on the straight line in, tracked; the motion planner's path ends at the backed-off pose.
    EXPECT_EQ(seg.hand_targets.size(), 11u);
    EXPECT_LT(se3::distance(arm.tool_pose(segments[i - 1].path.back()), pre).translation, 1e-3);
    EXPECT_LT(se3::distance(arm.tool_pose(seg.path.back()), key).translation, 1e-3);
    ++checked;
  }
  EXPECT_EQ(checked, 2);
}

TEST(SkillSimulator, ABoxOutOfReachFailsTheMotionToTheSkillNamingItAndIk) {
  const policy::Observation o = observation_of_box(yawed(0.0, {1.6, 0.0, 0.0}));
  const Simulated r = simulate(o, {{"box_a", ""}}, PandaArm::ready());
  ASSERT_FALSE(r.outcome.succeeded());
  EXPECT_EQ(r.outcome.failed_slot, 0u);
  EXPECT_TRUE(has(r.outcome.failure, "demo/top_grasp")) << r.outcome.failure;
  EXPECT_TRUE(has(r.outcome.failure, "IK")) << r.outcome.failure;
  EXPECT_TRUE(has(r.outcome.failure, "motion planning") || has(r.outcome.failure, "tracking")) << r.outcome.failure;
  EXPECT_TRUE(r.outcome.blocked_by.empty()) << "nothing movable is in the way";
  for (const auto& s : r.outcome.segments) EXPECT_NE(s.kind, Segment::Kind::kCloseGripper) << "nothing was grasped";
}

TEST(SkillSimulator, APlacementWithNothingHeldFailsSayingTheHandHoldsNothing) {
  const policy::Observation o = observation_of_box(yawed(0.0, {0.5, 0.0, 0.0}));
  const Field& f = field();
  const policy::ObservedScene<Field> observed(o, {"box_a"}, f, {}, true, {});
  // A skeleton of the placement slot alone (make_skeleton always grasps first).
  planning::Skeleton skeleton = planning::make_skeleton({{"box_a", "bin_1"}}, library().skills, o.categories);
  ASSERT_EQ(skeleton.size(), 2u);
  ASSERT_FALSE(skeleton[1].grasp);
  skeleton.erase(skeleton.begin());
  policy::SkillSimulator<PandaArm, Field> simulator(panda(), PandaArm::ready(), observed, f, library(),
                                                    policy::config_of(policy::Method::kOurs), {}, {}, {}, 0, {"box_a"});
  std::vector<policy::GraspVariant> variants(1);
  std::vector<int> executed_roll(1, 0), grasp_optima(1, 1);
  std::vector<std::string> log;
  policy::PolicyTimings timings;
  const auto outcome =
      simulator.simulate(skeleton, {skeleton[0].candidates.front()}, variants, executed_roll, grasp_optima, log, timings);
  ASSERT_FALSE(outcome.succeeded());
  EXPECT_TRUE(has(outcome.failure, "holds nothing")) << outcome.failure;
  EXPECT_TRUE(has(outcome.failure, "demo/place_in_bin")) << outcome.failure;
  EXPECT_TRUE(has(outcome.failure, "'box_a'")) << outcome.failure;
  EXPECT_EQ(outcome.failed_slot, 0u);
  EXPECT_TRUE(outcome.segments.empty());
}

// Bad input gets a clear error (docs/contributing.md): a placement into a fixture the observation has no pose for.
// plan_task checks its goal first (validate_goal); the simulator, a stage of its own, must say so too.
TEST(SkillSimulator, APlacementIntoAFixtureWithoutAPoseThrowsInvalidArgument) {
  policy::Observation o = observation_of_box(yawed(0.0, {0.5, 0.0, 0.0}));
  const policy::ObservedScene<Field> observed(o, {"box_a"}, field(), {}, true, {});
  o.categories["bin_2"] = "bin";
  planning::Skeleton skeleton = planning::make_skeleton({{"box_a", "bin_2"}}, library().skills, o.categories);
  skeleton.erase(skeleton.begin());
  policy::SkillSimulator<PandaArm, Field> simulator(panda(), PandaArm::ready(), observed, field(), library(),
                                                    policy::config_of(policy::Method::kOurs), {}, {}, {}, 0, {"box_a"});
  std::vector<policy::GraspVariant> variants(1);
  std::vector<int> executed_roll(1, 0), grasp_optima(1, 1);
  std::vector<std::string> log;
  policy::PolicyTimings timings;
  const std::string m = invalid_argument_message([&] {
    simulator.simulate(skeleton, {skeleton[0].candidates.front()}, variants, executed_roll, grasp_optima, log, timings);
  });
  EXPECT_TRUE(has(m, "'bin_2'")) << m;
}

TEST(SkillSimulator, BadSettingsThrowNamingTheField) {
  struct Bad {
    const char* field;
    std::function<void(policy::SkillSimulationSettings&)> spoil;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Bad bad[] = {
      {"max_tracking_joint_step", [](auto& s) { s.max_tracking_joint_step = 0.0; }},
      {"lift_steps", [](auto& s) { s.lift_steps = 0; }},
      {"interpolation_steps", [](auto& s) { s.interpolation_steps = 0; }},
      {"noise_overlap_sigmas", [](auto& s) { s.noise_overlap_sigmas = -1.0; }},
      {"release_opening", [](auto& s) { s.release_opening = -0.01; }},
      {"post_grasp_lift", [nan](auto& s) { s.post_grasp_lift = nan; }},
      {"post_release_retreat", [](auto& s) { s.post_release_retreat = -0.1; }},
      {"lift_height", [](auto& s) { s.lift_height = std::numeric_limits<double>::infinity(); }},
      {"min_partial_lift", [](auto& s) { s.min_partial_lift = -0.02; }},
      {"untrackable_goal_rounds", [](auto& s) { s.untrackable_goal_rounds = -1; }},
  };
  const policy::Observation o = observation_of_box(yawed(0.0, {0.5, 0.0, 0.0}));
  const policy::ObservedScene<Field> observed(o, {"box_a"}, field(), {}, true, {});
  for (const Bad& b : bad) {
    policy::SkillSimulationSettings s;
    b.spoil(s);
    const std::string direct = invalid_argument_message([&] { policy::validate(s, "PolicySettings.simulation"); });
    EXPECT_TRUE(has(direct, std::string("PolicySettings.simulation.") + b.field)) << b.field << ": " << direct;
    const std::string made = invalid_argument_message([&] {
      policy::SkillSimulator<PandaArm, Field> simulator(panda(), PandaArm::ready(), observed, field(), library(),
                                                        policy::config_of(policy::Method::kOurs), {}, {}, s, 0, {});
    });
    EXPECT_TRUE(has(made, std::string("SkillSimulationSettings.") + b.field)) << b.field << ": " << made;
  }
  EXPECT_NO_THROW(policy::validate(policy::SkillSimulationSettings{}, "defaults"));
}

TEST(SkillSimulator, ARobotWithoutAHandNeedsTheHandLinkSet) {
  using Planar = robot::PlanarArm<3>;
  static_assert(robot::SphereRobot<Planar>);
  static_assert(!robot::RobotWithHand<Planar>);
  const Planar arm({0.3, 0.25, 0.2});
  const policy::Observation o = observation_of_box(yawed(0.0, {0.5, 0.0, 0.0}));
  const policy::ObservedScene<Field> observed(o, {"box_a"}, field(), {}, true, {});
  const auto method = policy::config_of(policy::Method::kOurs);
  auto make = [&](const policy::SkillSimulationSettings& s) {
    policy::SkillSimulator<Planar, Field> simulator(arm, Planar::Configuration::Zero(), observed, field(), library(),
                                                    method, {}, {}, s, 0, {});
  };
  std::string m = invalid_argument_message([&] { make({}); });
  EXPECT_TRUE(has(m, "hand_link")) << m;
  policy::SkillSimulationSettings s;
  s.hand_link = 3;  // the tool frame's link
  EXPECT_NO_THROW(make(s));
  s.finger_links = std::vector<int>{2, 3};
  EXPECT_NO_THROW(make(s));
  s.finger_links = std::vector<int>{4};
  m = invalid_argument_message([&] { make(s); });
  EXPECT_TRUE(has(m, "finger_links") && has(m, "link 4")) << m;
  s.finger_links.reset();
  s.hand_link = 4;  // 4 links: 0..3
  m = invalid_argument_message([&] { make(s); });
  EXPECT_TRUE(has(m, "hand_link")) << m;
  // The Panda offers its own hand; a setting out of its links is still refused.
  policy::SkillSimulationSettings past_the_links;
  past_the_links.hand_link = PandaArm{}.num_links();
  m = invalid_argument_message([&] {
    policy::SkillSimulator<PandaArm, Field> simulator(panda(), PandaArm::ready(), observed, field(), library(), method,
                                                      {}, {}, past_the_links, 0, {});
  });
  EXPECT_TRUE(has(m, "hand_link")) << m;
}

}  // namespace
