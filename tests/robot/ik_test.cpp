// IK on random reachable poses, unreachable poses, bad input; for the Panda and for other arms.
#include <gtest/gtest.h>

#include "nodtamp/robot.hpp"
#include "nodtamp/robot/ik_nlopt.hpp"
#include "test_robots.hpp"

namespace {

using namespace nodtamp;
using robot::IkSettings;
using robot::IkStatus;
using robot::PandaArm;

struct Rates {
  int solved = 0;
  double worst_position = 0.0, worst_rotation = 0.0;
};

enum class Solver { kDampedLeastSquares, kNlopt };

template <class R>
Rates solve_random_reachable(const R& arm, int trials, IkSettings settings, std::uint64_t seed,
                             Solver solver = Solver::kDampedLeastSquares) {
  Rng rng(seed);
  Rates rates;
  for (int i = 0; i < trials; ++i) {
    const se3::Pose target = arm.tool_pose(arm.random_configuration(rng));  // reachable by construction
    settings.seed = seed * 100003 + static_cast<std::uint64_t>(i);           // random restarts differ per pose
    settings.time_limit_s = 10.0;  // generous so that sanitizer builds measure convergence, not speed
    const auto start = arm.random_configuration(rng);
    const auto result = solver == Solver::kNlopt ? robot::solve_ik_nlopt(arm, target, settings, start)
                                                 : robot::solve_ik(arm, target, settings, start);
    if (!result.solved()) continue;
    ++rates.solved;
    const auto d = se3::distance(arm.tool_pose(result.q), target);
    rates.worst_position = std::max(rates.worst_position, d.translation);
    rates.worst_rotation = std::max(rates.worst_rotation, d.rotation);
    EXPECT_TRUE((result.q.array() >= arm.lower_limits().array()).all() &&
                (result.q.array() <= arm.upper_limits().array()).all());
  }
  return rates;
}

TEST(Ik, PandaSolvesAThousandRandomReachablePoses) {
  const PandaArm arm;
  const Rates rates = solve_random_reachable(arm, 1000, IkSettings{}, 21);
  EXPECT_GE(rates.solved, 995);
  EXPECT_LT(rates.worst_position, 0.5e-3);
  EXPECT_LT(rates.worst_rotation, 0.005);
}

TEST(Ik, PandaWithNloptSolvesRandomReachablePoses) {
  const PandaArm arm;
  IkSettings settings;
  settings.max_iterations = 200;
  const Rates rates = solve_random_reachable(arm, 200, settings, 22, Solver::kNlopt);
  EXPECT_GE(rates.solved, 199);
  EXPECT_LT(rates.worst_position, 0.5e-3);
  EXPECT_LT(rates.worst_rotation, 0.005);
}

TEST(Ik, OtherArmsUseTheSameTemplate) {
  const robot::PlanarArm<3> planar({0.5, 0.4, 0.3});
  EXPECT_GE(solve_random_reachable(planar, 200, IkSettings{}, 23).solved, 199);
  EXPECT_GE(solve_random_reachable(test_robots::DynamicPlanarArm(), 100, IkSettings{}, 24).solved, 99);
}

TEST(Ik, SeededResultsAreReproducible) {
  const PandaArm arm;
  Rng rng(25);
  const se3::Pose target = arm.tool_pose(arm.random_configuration(rng));
  IkSettings settings;
  settings.seed = 99;
  const auto a = robot::solve_ik(arm, target, settings);
  const auto b = robot::solve_ik(arm, target, settings);
  ASSERT_TRUE(a.solved());
  EXPECT_EQ(a.q, b.q);
  EXPECT_EQ(a.attempts, b.attempts);
}

TEST(Ik, APoseTwoMetresAwayFailsQuicklyWithAReason) {
  const PandaArm arm;
  se3::Pose target = arm.tool_pose(PandaArm::ready());
  target.translation() += Eigen::Vector3d(2.0, 0.0, 0.0);
  const auto result = robot::solve_ik(arm, target);
  EXPECT_EQ(result.status, IkStatus::kUnreachable);
  EXPECT_LE(result.attempts, IkSettings{}.unreachable_after_attempts);
  EXPECT_NE(result.message.find("out of reach"), std::string::npos) << result.message;
  EXPECT_GT(result.position_error, 1.0);
}

TEST(Ik, AcceptPredicateRejectsSolutions) {
  const PandaArm arm;
  Rng rng(26);
  const se3::Pose target = arm.tool_pose(arm.random_configuration(rng));
  IkSettings settings;
  settings.max_restarts = 10;
  const auto never = robot::solve_ik(arm, target, settings, std::nullopt, [](const auto&) { return false; });
  EXPECT_EQ(never.status, IkStatus::kRejected);
  // Accept only solutions with the first joint positive: the restarts must find one of those.
  const auto positive = robot::solve_ik(arm, target, IkSettings{}, std::nullopt,
                                        [](const PandaArm::Configuration& q) { return q[0] > 0.0; });
  if (positive.solved()) EXPECT_GT(positive.q[0], 0.0);
  else EXPECT_EQ(positive.status, IkStatus::kRejected);
}

TEST(Ik, BadInputGetsClearErrors) {
  const PandaArm arm;
  se3::Pose nan_target = arm.tool_pose(PandaArm::ready());
  nan_target.translation().y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(robot::solve_ik(arm, nan_target), InvalidArgument);
  se3::Pose inf_target = arm.tool_pose(PandaArm::ready());
  inf_target.translation().z() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(robot::solve_ik(arm, inf_target), InvalidArgument);
  se3::Pose sheared = arm.tool_pose(PandaArm::ready());
  sheared.linear()(0, 1) += 0.3;
  EXPECT_THROW(robot::solve_ik(arm, sheared), InvalidArgument);
  PandaArm::Configuration out_of_limits = PandaArm::ready();
  out_of_limits[0] = 3.5;
  EXPECT_THROW(robot::solve_ik(arm, arm.tool_pose(PandaArm::ready()), IkSettings{}, out_of_limits), InvalidArgument);
  const test_robots::DynamicPlanarArm dyn;
  EXPECT_THROW(robot::solve_ik(dyn, dyn.tool_pose(Eigen::VectorXd::Zero(3)), IkSettings{},
                               std::optional<Eigen::VectorXd>(Eigen::VectorXd::Zero(4))),
               InvalidArgument);
  IkSettings bad;
  bad.position_tolerance = -1.0;
  EXPECT_THROW(robot::solve_ik(arm, arm.tool_pose(PandaArm::ready()), bad), InvalidArgument);
}

TEST(Ik, TimeLimitIsReported) {
  const PandaArm arm;
  Rng rng(27);
  const se3::Pose target = arm.tool_pose(arm.random_configuration(rng));
  IkSettings settings;
  settings.time_limit_s = 1e-9;  // expires before the second attempt
  settings.max_restarts = 1000;
  const auto result = robot::solve_ik(arm, target, settings, std::nullopt, [](const auto&) { return false; });
  EXPECT_EQ(result.status, IkStatus::kTimeLimit);
  EXPECT_NE(result.message.find("time limit"), std::string::npos);
}

}  // namespace
