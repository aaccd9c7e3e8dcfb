// Limits are honoured: planners and optimizers on never-valid or degenerate inputs stop and say why. Each case
// checks the status and the message, never the wall clock (timing is measured in benchmarks/limits_bench.cpp).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>

#include "../descriptor/test_shapes.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/panda.hpp"

namespace {

using namespace nodtamp;
using ::testing::HasSubstr;
using motion::PlanStatus;
using robot::IkStatus;
using robot::PandaArm;
using Q = PandaArm::Configuration;

Q side_goal() {
  Q q;
  q << 2.35, 1, 0, -0.8, 0, 2.5, 0.785;
  return q;
}

/// Only two configurations are valid and no motion is: a never-valid scene in which the planner has a valid
/// start and goal and can only run out of time or iterations.
struct OnlyEndpointsValid {
  using Configuration = Q;
  Q a, b;
  bool valid(const Q& q) const { return q == a || q == b; }
  bool motion_valid(const Q&, const Q&, double) const { return false; }
};

// ---- RRT-Connect -----------------------------------------------------------------------------------------------

TEST(Limits, RrtConnectReportsAStartInsideAnObstacle) {
  collision::Scene<PandaArm> scene{PandaArm{}};
  // A box that swallows the whole workspace: every configuration collides.
  scene.add_box("everything", se3::Pose::Identity(), Eigen::Vector3d::Constant(3.0));
  const auto r = motion::rrt_connect(scene.robot(), scene, PandaArm::ready(), side_goal());
  EXPECT_EQ(r.status, PlanStatus::kInvalidStart);
  EXPECT_THAT(r.message, HasSubstr("start"));
  EXPECT_THAT(r.message, HasSubstr("everything"));
  EXPECT_TRUE(r.path.empty());
  EXPECT_EQ(r.stats.iterations, 0);
}

TEST(Limits, RrtConnectReportsWhenEveryGoalCollides) {
  collision::Scene<PandaArm> scene{PandaArm{}};
  // A small sphere at the tool of the side goal only.
  const PandaArm& arm = scene.robot();
  scene.add_sphere("goal_blocker", arm.tool_pose(side_goal()).translation(), 0.05);
  ASSERT_TRUE(scene.valid(PandaArm::ready()));
  const Q goals[2] = {side_goal(), side_goal()};
  const auto r = motion::rrt_connect(arm, scene, PandaArm::ready(), std::span<const Q>(goals, 2));
  EXPECT_EQ(r.status, PlanStatus::kInvalidGoal);
  EXPECT_THAT(r.message, HasSubstr("goal"));
  EXPECT_THAT(r.message, HasSubstr("goal_blocker"));
}

TEST(Limits, RrtConnectStopsAtItsTimeLimitInANeverValidScene) {
  const PandaArm arm;
  const OnlyEndpointsValid checker{PandaArm::ready(), side_goal()};
  motion::RrtConnectSettings settings;
  settings.time_limit_s = 0.05;
  settings.max_iterations = std::numeric_limits<int>::max();
  const auto r = motion::rrt_connect(arm, checker, PandaArm::ready(), side_goal(), settings);
  EXPECT_EQ(r.status, PlanStatus::kTimeLimit);
  EXPECT_THAT(r.message, HasSubstr("time limit of 0.05"));
  EXPECT_TRUE(r.path.empty());
  EXPECT_GT(r.stats.iterations, 0);
  EXPECT_EQ(r.stats.start_tree_nodes, 1u) << "no motion is valid, so the trees cannot grow";
}

TEST(Limits, RrtConnectStopsAfterOneIteration) {
  const PandaArm arm;
  const OnlyEndpointsValid checker{PandaArm::ready(), side_goal()};
  motion::RrtConnectSettings settings;
  settings.max_iterations = 1;
  settings.time_limit_s = 1e6;
  const auto r = motion::rrt_connect(arm, checker, PandaArm::ready(), side_goal(), settings);
  EXPECT_EQ(r.status, PlanStatus::kIterationLimit);
  EXPECT_THAT(r.message, HasSubstr("after 1 iterations"));
  EXPECT_EQ(r.stats.iterations, 1);
}

TEST(Limits, PlanToAnUnreachablePoseReportsTheIkReason) {
  const collision::Scene<PandaArm> scene{PandaArm{}};
  se3::Pose far_away = se3::Pose::Identity();
  far_away.translation() = Eigen::Vector3d(4.0, 0.0, 0.5);
  const auto r = motion::plan_to_pose(scene.robot(), scene, PandaArm::ready(), far_away);
  EXPECT_EQ(r.status, PlanStatus::kInvalidGoal);
  EXPECT_THAT(r.message, HasSubstr("(4.000, 0.000, 0.500)"));
  EXPECT_THAT(r.message, HasSubstr("out of reach"));
}

// ---- IK --------------------------------------------------------------------------------------------------------

TEST(Limits, IkToAnUnreachablePoseSaysSo) {
  const PandaArm arm;
  se3::Pose far_away = se3::Pose::Identity();
  far_away.translation() = Eigen::Vector3d(0.0, 3.0, 0.3);
  robot::IkSettings settings;
  settings.time_limit_s = 1e6;  // the early exit, not the clock, must end it
  const auto r = robot::solve_ik(arm, far_away, settings);
  EXPECT_EQ(r.status, IkStatus::kUnreachable);
  EXPECT_FALSE(r.solved());
  EXPECT_THAT(r.message, HasSubstr("out of reach"));
  EXPECT_EQ(r.attempts, settings.unreachable_after_attempts);
  EXPECT_GT(r.position_error, 2.0);
  EXPECT_TRUE(r.q.allFinite());
  EXPECT_NO_THROW(robot::require_configuration(arm, r.q, "best IK configuration"));
}

TEST(Limits, IkWithOneIterationAndOneAttemptStops) {
  const PandaArm arm;
  Rng rng(3);
  const se3::Pose target = arm.tool_pose(arm.random_configuration(rng));
  robot::IkSettings settings;
  settings.max_restarts = 1;
  settings.max_iterations = 1;
  settings.time_limit_s = 1e6;
  const auto r = robot::solve_ik(arm, target, settings, PandaArm::ready());
  EXPECT_EQ(r.status, IkStatus::kNotConverged);
  EXPECT_THAT(r.message, HasSubstr("in 1 attempts"));
  EXPECT_EQ(r.attempts, 1);
  EXPECT_LE(r.iterations, 1);
}

TEST(Limits, IkStopsAtItsTimeLimitWhenEverySolutionIsRejected) {
  const PandaArm arm;
  const se3::Pose target = arm.tool_pose(PandaArm::ready());
  robot::IkSettings settings;
  settings.max_restarts = std::numeric_limits<int>::max();
  settings.time_limit_s = 0.05;
  const auto reject_all = [](const Q&) { return false; };
  const auto r = robot::solve_ik(arm, target, settings, std::nullopt, reject_all);
  EXPECT_EQ(r.status, IkStatus::kTimeLimit);
  EXPECT_THAT(r.message, HasSubstr("time limit of 0.05"));
  EXPECT_GT(r.attempts, 1);
  // And with a bounded number of attempts, the predicate is named as the reason.
  settings.max_restarts = 3;
  settings.time_limit_s = 1e6;
  const auto r2 = robot::solve_ik(arm, target, settings, PandaArm::ready(), reject_all);
  EXPECT_EQ(r2.status, IkStatus::kRejected);
  EXPECT_THAT(r2.message, HasSubstr("rejected by the accept predicate"));
}

// ---- NDF-OPTIMIZE ----------------------------------------------------------------------------------------------

struct OptimizeProblem {
  descriptor::AnalyticField field;
  descriptor::AnalyticField::Shape shape;
  descriptor::Points X;
  descriptor::Features z;
};

OptimizeProblem cup_problem(int queries) {
  OptimizeProblem p;
  p.shape = p.field.encode(test::sample_cup({}, 1500, 1, 0.0005));
  p.X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), queries, 21);
  p.z = descriptor::features_at(p.field, p.shape, p.X, se3::make_pose(Eigen::Matrix3d::Identity(), test::CupParams{}.rim_point()));
  return p;
}

TEST(Limits, OptimizerWithOneIterationStopsAtTheIterationLimit) {
  const auto p = cup_problem(100);
  optimize::OptimizeSettings settings;
  settings.max_iterations = 1;
  settings.coarse_iterations = 1;
  settings.step_tolerance = 0.0;  // never converged: only the limit can stop it
  settings.cost_tolerance = 0.0;
  settings.time_limit_s = 1e6;
  const auto r = optimize::optimize(p.field, p.shape, p.X, p.z, settings);
  EXPECT_EQ(r.status, optimize::OptimizeStatus::kIterationLimit);
  EXPECT_THAT(r.message, HasSubstr("iteration limit"));
  for (const auto& s : r.starts) EXPECT_LE(s.iterations, 2) << "one coarse plus one fine iteration at most";
  EXPECT_TRUE(std::isfinite(r.cost));
  EXPECT_TRUE(r.world_T_local.matrix().allFinite());
}

TEST(Limits, OptimizerStopsAtItsTimeLimitAndReturnsTheBestPoseSoFar) {
  const auto p = cup_problem(500);
  optimize::OptimizeSettings settings;
  settings.num_starts = 100000;  // far more work than 0.05 s allows
  settings.refine_starts = 100000;
  settings.max_iterations = 1000;
  settings.step_tolerance = 0.0;
  settings.cost_tolerance = 0.0;
  settings.time_limit_s = 0.05;
  const auto r = optimize::optimize(p.field, p.shape, p.X, p.z, settings);
  EXPECT_EQ(r.status, optimize::OptimizeStatus::kTimeLimit);
  EXPECT_THAT(r.message, HasSubstr("time limit"));
  EXPECT_GE(r.best_start, 0);
  EXPECT_TRUE(std::isfinite(r.cost));
  EXPECT_TRUE(r.world_T_local.matrix().allFinite());
}

TEST(Limits, OptimizerOnADegenerateTargetStillEnds) {
  // All-zero target features (no demonstration is like that): the optimizer must still end with a finite pose.
  const auto p = cup_problem(64);
  optimize::OptimizeSettings settings;
  settings.time_limit_s = 1e6;
  const auto r = optimize::optimize(p.field, p.shape, p.X, descriptor::Features::Zero(p.z.rows(), p.z.cols()), settings);
  EXPECT_NE(r.status, optimize::OptimizeStatus::kTimeLimit);
  EXPECT_TRUE(std::isfinite(r.cost));
  EXPECT_TRUE(r.world_T_local.matrix().allFinite());
  EXPECT_FALSE(r.message.empty());
}

}  // namespace
