// RRT-Connect in the manner of OMPL's planner tests: seeded success rates on a few problems, dense re-checks of
// every returned path, limits, invalid inputs, determinism, planning to a pose.
#include <gtest/gtest.h>

#include <random>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/robot/planar_arm.hpp"

using namespace nodtamp;
using collision::Scene;
using motion::PlanStatus;
using robot::PandaArm;
using Q = PandaArm::Configuration;

namespace {

constexpr double kDenseResolution = 0.005;  // 6x finer than the planner's edge resolution

const double kCage[14][3] = {{0.55, 0, 0.25},    {0.35, 0.35, 0.25},  {0, 0.55, 0.25},   {-0.55, 0, 0.25},
                             {-0.35, -0.35, 0.25}, {0, -0.55, 0.25},  {0.35, -0.35, 0.25}, {0.35, 0.35, 0.8},
                             {0, 0.55, 0.8},     {-0.35, 0.35, 0.8},  {-0.55, 0, 0.8},   {-0.35, -0.35, 0.8},
                             {0, -0.55, 0.8},    {0.35, -0.35, 0.8}};

Scene<PandaArm> sphere_cage() {
  Scene<PandaArm> scene{PandaArm{}};
  for (int i = 0; i < 14; ++i) {
    std::string name = "cage";
    name += std::to_string(i);
    scene.add_sphere(name, Eigen::Vector3d(kCage[i][0], kCage[i][1], kCage[i][2]), 0.2);
  }
  return scene;
}
Q cage_goal() {
  Q q;
  q << 2.35, 1, 0, -0.8, 0, 2.5, 0.785;
  return q;
}

// A table (box) with three objects given only as point clouds, and goals on either side of them.
Scene<PandaArm> tabletop(int points_per_object = 1500) {
  Scene<PandaArm> scene{PandaArm{}};
  se3::Pose table = se3::Pose::Identity();
  table.translation() = Eigen::Vector3d(0.5, 0.0, -0.02);
  scene.add_box("table", table, Eigen::Vector3d(0.4, 0.6, 0.015));
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d centers[3] = {{0.5, 0.0, 0.12}, {0.45, 0.42, 0.1}, {0.45, -0.42, 0.1}};
  for (int o = 0; o < 3; ++o) {
    Eigen::Matrix3Xd cloud(3, points_per_object);
    for (int i = 0; i < points_per_object; ++i) {  // the surface of an upright cylinder, radius 5 cm
      const double a = 2.0 * M_PI * u(rng), z = (o == 0 ? 0.24 : 0.2) * (u(rng) - 0.5);
      cloud.col(i) = centers[o] + Eigen::Vector3d(0.05 * std::cos(a), 0.05 * std::sin(a), z);
    }
    std::string name = "object";
    name += std::to_string(o);
    scene.add_cloud(name, cloud, 0.005);
  }
  return scene;
}
Q tabletop_start() {
  Q q;
  q << -0.4, 0.5, 0.0, -2.2, 0.0, 2.5, 0.785;  // tool low, between the middle and the right object
  return q;
}
Q tabletop_goal() {
  Q q;
  q << 0.4, 0.5, 0.0, -2.2, 0.0, 2.5, 0.785;  // the mirror image, left of the middle object
  return q;
}

/// The dense re-check of a scene's path: between two checked states a sphere moves up to max_sphere_step, so the
/// path keeps the clearance less what a chord of that length loses (well under half of it): re-checked with half.
template <class Checker, class Configuration>
void expect_valid_path(const Checker& checker, const motion::Path<Configuration>& path, const Configuration& start,
                       const Configuration& goal, double dense_resolution = kDenseResolution) {
  ASSERT_GE(path.size(), 2u);
  EXPECT_LT((path.front() - start).norm(), 1e-12);
  EXPECT_LT((path.back() - goal).norm(), 1e-12);
  if constexpr (requires(Checker& c) { c.set_clearance(0.0); }) {
    Checker recheck = checker;
    recheck.set_clearance(0.5 * checker.settings().clearance);
    EXPECT_TRUE(motion::path_valid(recheck, path, dense_resolution)) << "path fails the dense re-check";
  } else {
    EXPECT_TRUE(motion::path_valid(checker, path, dense_resolution)) << "path fails the dense re-check";
  }
}

}  // namespace

TEST(RrtConnect, SphereCageSuccessRate) {
  const auto scene = sphere_cage();
  int solved = 0;
  const int trials = 20;
  for (int seed = 0; seed < trials; ++seed) {
    motion::RrtConnectSettings settings;
    settings.seed = seed;
    settings.time_limit_s = 5.0;
    const auto r = motion::rrt_connect(scene.robot(), scene, PandaArm::ready(), cage_goal(), settings);
    if (!r.solved()) continue;
    ++solved;
    expect_valid_path(scene, r.path, PandaArm::ready(), cage_goal());
    EXPECT_LE(r.stats.path_length, r.stats.raw_path_length + 1e-9);
    EXPECT_GT(r.stats.state_checks, 0u);
  }
  EXPECT_GE(solved, 19) << "success rate " << solved << "/" << trials;
}

TEST(RrtConnect, TabletopPointCloudSuccessRate) {
  const auto scene = tabletop();
  ASSERT_TRUE(scene.valid(tabletop_start())) << scene.first_contact(tabletop_start())->describe();
  ASSERT_TRUE(scene.valid(tabletop_goal())) << scene.first_contact(tabletop_goal())->describe();
  // The straight line passes through the middle object: the planner must go around or over it.
  ASSERT_FALSE(scene.motion_valid(tabletop_start(), tabletop_goal(), 0.03));
  int solved = 0;
  for (int seed = 0; seed < 10; ++seed) {
    motion::RrtConnectSettings settings;
    settings.seed = 100 + seed;
    settings.time_limit_s = 5.0;
    const auto r = motion::rrt_connect(scene.robot(), scene, tabletop_start(), tabletop_goal(), settings);
    if (!r.solved()) continue;
    ++solved;
    expect_valid_path(scene, r.path, tabletop_start(), tabletop_goal());
  }
  EXPECT_GE(solved, 9);
}

TEST(RrtConnect, SimplificationKeepsToItsStateBudget) {
  const auto scene = tabletop();
  int exhausted = 0;
  for (int seed = 0; seed < 10; ++seed) {
    motion::RrtConnectSettings settings;
    settings.seed = 200 + seed;
    settings.time_limit_s = 5.0;
    settings.simplification.max_state_checks = 50;  // far below what shortcutting this detour costs
    const auto r = motion::rrt_connect(scene.robot(), scene, tabletop_start(), tabletop_goal(), settings);
    ASSERT_TRUE(r.solved()) << r.message;
    expect_valid_path(scene, r.path, tabletop_start(), tabletop_goal());
    EXPECT_LE(r.stats.path_length, r.stats.raw_path_length + 1e-9);
    EXPECT_LE(r.stats.simplify_state_checks, r.stats.state_checks);
    // The budget is checked before each shortcut's checks start: one shortcut's three checks may finish past it.
    EXPECT_LT(r.stats.simplify_state_checks, 50u + 3u * 2000u);
    exhausted += r.stats.simplify_budget_exhausted;
  }
  EXPECT_GE(exhausted, 8);
}

TEST(RrtConnect, PlanarArmAroundAPost) {
  using Arm = robot::PlanarArm<3>;
  collision::SceneSettings scene_settings;
  scene_settings.max_sphere_step = 0.002;  // spheres move at most 2 mm between checked states
  Scene<Arm> scene{Arm({0.3, 0.3, 0.3}), scene_settings};
  scene.add_sphere("post", Eigen::Vector3d(0.5, 0.5, 0.0), 0.1);
  scene.add_sphere("post2", Eigen::Vector3d(0.5, -0.5, 0.0), 0.1);
  scene.add_sphere("post3", Eigen::Vector3d(0.7, 0.0, 0.0), 0.1);  // the arm must fold to swing past it
  const Arm::Configuration start(2.0, -0.3, -0.3), goal(-2.0, 0.3, 0.3);
  ASSERT_TRUE(scene.valid(start));
  ASSERT_TRUE(scene.valid(goal));
  ASSERT_FALSE(scene.motion_valid(start, goal, 0.01));
  int solved = 0;
  for (int seed = 0; seed < 20; ++seed) {
    motion::RrtConnectSettings settings;
    settings.seed = seed;

    const auto r = motion::rrt_connect(scene.robot(), scene, start, goal, settings);
    if (!r.solved()) continue;
    ++solved;
    expect_valid_path(scene, r.path, start, goal, 0.001);
  }
  EXPECT_EQ(solved, 20);
}

// Only the start and the goal are valid: no path exists, and the planner must stop on its clock.
struct OnlyEndpointsValid {
  using Configuration = Q;
  Q a, b;
  bool valid(const Q& q) const { return (q - a).norm() < 1e-12 || (q - b).norm() < 1e-12; }
  bool motion_valid(const Q&, const Q& to, double) const { return false && valid(to); }
};

TEST(RrtConnect, NeverValidSceneStopsAtTheTimeLimit) {
  const PandaArm arm;
  const OnlyEndpointsValid checker{PandaArm::ready(), cage_goal()};
  motion::RrtConnectSettings settings;
  settings.time_limit_s = 0.05;
  settings.max_iterations = 1 << 30;
  const auto r = motion::rrt_connect(arm, checker, PandaArm::ready(), cage_goal(), settings);
  EXPECT_EQ(r.status, PlanStatus::kTimeLimit) << r.message;
  EXPECT_TRUE(r.path.empty());
  EXPECT_GT(r.stats.iterations, 0);
  settings.time_limit_s = 1e3;
  settings.max_iterations = 500;
  const auto r2 = motion::rrt_connect(arm, checker, PandaArm::ready(), cage_goal(), settings);
  EXPECT_EQ(r2.status, PlanStatus::kIterationLimit) << r2.message;
  EXPECT_EQ(r2.stats.iterations, 500);
}

TEST(RrtConnect, InvalidStartAndGoalAreReported) {
  auto scene = sphere_cage();
  Q in_collision;
  in_collision << 0.0, 0.6, 0.0, -1.2, 0.0, 1.8, 0.785;  // reaching into the sphere at (0.55, 0, 0.25)
  ASSERT_FALSE(scene.valid(in_collision));
  auto r = motion::rrt_connect(scene.robot(), scene, in_collision, cage_goal());
  EXPECT_EQ(r.status, PlanStatus::kInvalidStart);
  EXPECT_NE(r.message.find("collides with 'cage"), std::string::npos) << r.message;
  r = motion::rrt_connect(scene.robot(), scene, PandaArm::ready(), in_collision);
  EXPECT_EQ(r.status, PlanStatus::kInvalidGoal);
  EXPECT_NE(r.message.find("cage"), std::string::npos) << r.message;
  Q out_of_limits = PandaArm::ready();
  out_of_limits[0] = 3.5;
  r = motion::rrt_connect(scene.robot(), scene, out_of_limits, cage_goal());
  EXPECT_EQ(r.status, PlanStatus::kInvalidStart);
  EXPECT_NE(r.message.find("outside its limits"), std::string::npos) << r.message;
  r = motion::rrt_connect(scene.robot(), scene, PandaArm::ready(), out_of_limits);
  EXPECT_EQ(r.status, PlanStatus::kInvalidGoal);
  Q nan_start = PandaArm::ready();
  nan_start[2] = std::nan("");
  r = motion::rrt_connect(scene.robot(), scene, nan_start, cage_goal());
  EXPECT_EQ(r.status, PlanStatus::kInvalidStart);
  motion::RrtConnectSettings bad;
  bad.edge_resolution = 0.0;
  EXPECT_THROW(motion::rrt_connect(scene.robot(), scene, PandaArm::ready(), cage_goal(), bad), InvalidArgument);
}

TEST(RrtConnect, DeterministicGivenASeed) {
  const auto scene = sphere_cage();
  motion::RrtConnectSettings settings;
  settings.seed = 42;
  settings.time_limit_s = 10.0;
  const auto a = motion::rrt_connect(scene.robot(), scene, PandaArm::ready(), cage_goal(), settings);
  const auto b = motion::rrt_connect(scene.robot(), scene, PandaArm::ready(), cage_goal(), settings);
  ASSERT_TRUE(a.solved());
  ASSERT_EQ(a.path.size(), b.path.size());
  for (std::size_t i = 0; i < a.path.size(); ++i) EXPECT_EQ(a.path[i], b.path[i]);
  EXPECT_EQ(a.stats.state_checks, b.stats.state_checks);
  settings.seed = 43;
  const auto c = motion::rrt_connect(scene.robot(), scene, PandaArm::ready(), cage_goal(), settings);
  ASSERT_TRUE(c.solved());
  EXPECT_NE(a.stats.state_checks, c.stats.state_checks);
}

TEST(RrtConnect, FreeSpaceIsADirectConnection) {
  const Scene<PandaArm> scene{PandaArm{}};
  Q goal = PandaArm::ready();
  goal[0] += 0.5;
  const auto r = motion::rrt_connect(scene.robot(), scene, PandaArm::ready(), goal);
  ASSERT_TRUE(r.solved());
  EXPECT_EQ(r.path.size(), 2u);
  EXPECT_EQ(r.stats.iterations, 0);
}

TEST(MotionPlanner, PlanToPoseReachesThePose) {
  motion::MotionPlanner<PandaArm> planner(tabletop());
  // A pose above the right-hand object, reached by some valid configuration.
  Q reference = tabletop_goal();
  reference[1] = 0.3;  // tool about 10 cm higher than at the goal
  ASSERT_TRUE(planner.valid(reference)) << planner.scene().first_contact(reference)->describe();
  const se3::Pose target = planner.scene().robot().tool_pose(reference);
  const auto r = planner.plan_to_pose(tabletop_start(), target);
  ASSERT_TRUE(r.solved()) << r.message;
  const auto d = se3::distance(planner.scene().robot().tool_pose(r.path.back()), target);
  EXPECT_LT(d.translation, 1e-3);
  EXPECT_LT(d.rotation, 1e-2);
  EXPECT_TRUE(motion::path_valid(planner.scene(), r.path, kDenseResolution));
  // A pose inside the middle object: every IK solution collides (or none exists).
  se3::Pose inside = target;
  inside.translation() = Eigen::Vector3d(0.5, 0.0, 0.12);
  const auto bad = planner.plan_to_pose(tabletop_start(), inside);
  EXPECT_EQ(bad.status, PlanStatus::kInvalidGoal) << bad.message;
  // Far out of reach.
  inside.translation() = Eigen::Vector3d(3.0, 0.0, 0.5);
  EXPECT_EQ(planner.plan_to_pose(tabletop_start(), inside).status, PlanStatus::kInvalidGoal);
}

TEST(MotionPlanner, PlanToSampledGoalsMatchesPlanToPoseWithoutSamplingAgain) {
  motion::MotionPlanner<PandaArm> planner(tabletop());
  Q reference = tabletop_goal();
  reference[1] = 0.3;
  const se3::Pose target = planner.scene().robot().tool_pose(reference);
  // IK bounded by its attempt count, not its clock: the two calls compared below must make the same attempts (under
  // a sanitizer the 0.05 s default stopped one after 37 attempts and the other after 39).
  motion::GoalSamplingSettings goal_settings;
  goal_settings.ik.time_limit_s = 30.0;
  const auto samples =
      motion::sample_goal_configurations(planner.scene().robot(), planner.scene(), target, tabletop_start(), goal_settings);
  ASSERT_FALSE(samples.goals.empty()) << samples.message;
  const auto a = motion::plan_to_pose(planner.scene().robot(), planner.scene(), tabletop_start(), target, {}, goal_settings);
  const auto b = motion::plan_to_sampled_goals(planner.scene().robot(), planner.scene(), tabletop_start(), target, samples);
  ASSERT_TRUE(a.solved()) << a.message;
  ASSERT_TRUE(b.solved()) << b.message;
  EXPECT_EQ(a.path, b.path);  // the same goals and seed: the same path
  // Only the first sample as the goal: the path ends there.
  const auto c = motion::plan_to_sampled_goals(planner.scene().robot(), planner.scene(), tabletop_start(), target, samples,
                                               std::span<const Q>(samples.goals.data(), 1));
  ASSERT_TRUE(c.solved()) << c.message;
  EXPECT_TRUE(c.path.back().isApprox(samples.goals.front(), 1e-12));
  // No samples: the same invalid-goal report as plan_to_pose, which names the pose and IK's reason.
  se3::Pose inside = target;
  inside.translation() = Eigen::Vector3d(0.5, 0.0, 0.12);
  const auto none =
      motion::sample_goal_configurations(planner.scene().robot(), planner.scene(), inside, tabletop_start(), goal_settings);
  ASSERT_TRUE(none.goals.empty());
  const auto d = motion::plan_to_sampled_goals(planner.scene().robot(), planner.scene(), tabletop_start(), inside, none);
  const auto e = motion::plan_to_pose(planner.scene().robot(), planner.scene(), tabletop_start(), inside, {}, goal_settings);
  EXPECT_EQ(d.status, PlanStatus::kInvalidGoal);
  EXPECT_EQ(d.message, e.message);
  EXPECT_NE(d.message.find("(0.500, 0.000, 0.120)"), std::string::npos) << d.message;
}

TEST(MotionPlanner, GraspAttachPlanRelease) {
  motion::MotionPlanner<PandaArm> planner(tabletop());
  auto& scene = planner.scene();
  const Q start = tabletop_start(), goal = tabletop_goal();
  // A small held cylinder (radius 2.5 cm, 6 cm tall) between the fingers, given in the hand frame at the TCP.
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Matrix3Xd held(3, 400);
  for (int i = 0; i < 400; ++i) {
    const double a = 2.0 * M_PI * u(rng);
    held.col(i) = Eigen::Vector3d(0.025 * std::cos(a), 0.025 * std::sin(a), 0.06 * (u(rng) - 0.5));
  }
  const std::vector<int> hand = {PandaArm::kHand, PandaArm::kLeftFinger, PandaArm::kRightFinger};
  scene.set_finger_opening(0.05);
  scene.set_clearance(0.0);  // the cup starts 2 mm above the table it was lifted from: exact geometry here
  scene.attach("cup", held, 0.004, PandaArm::kHand, PandaArm::hand_T_tool(), hand);
  ASSERT_TRUE(scene.holds("cup"));
  ASSERT_TRUE(scene.valid(start)) << scene.first_contact(start)->describe();
  ASSERT_TRUE(scene.valid(goal)) << scene.first_contact(goal)->describe();
  motion::RrtConnectSettings& settings = planner.settings();
  settings.time_limit_s = 5.0;
  const auto r = planner.plan(start, goal);
  ASSERT_TRUE(r.solved()) << r.message;
  EXPECT_TRUE(motion::path_valid(scene, r.path, kDenseResolution));
  scene.detach_to_world("cup", goal);
  EXPECT_TRUE(scene.contains("cup"));
  EXPECT_FALSE(scene.holds("cup"));
  // Released at the goal, the cup now sits between the open fingers: fingers may touch it, the hand may not.
  for (int link : hand) scene.allow_contact("cup", link);
  EXPECT_TRUE(scene.valid(goal));
}
