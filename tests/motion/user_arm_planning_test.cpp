// Planning with a user's URDF arm (data/robots/six_axis_arm.*, not the Panda) placed at a base pose, with SRDF
// disabled pairs, among point clouds: over 100 seeds every path of rrt_connect and plan_to_pose keeps the
// scene's clearance less what a 1 cm sphere step can lose, re-checked by brute force at 1 mm sphere steps
// (testing/path_clearance.hpp).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/robot/urdf_arm.hpp"
#include "nodtamp/testing/path_clearance.hpp"
#include "user_arm_scene.hpp"

namespace {

using namespace nodtamp;

TEST(UserArmPlanning, EveryPathKeepsTheClearanceOverAHundredSeeds) {
  const auto world = test::user_arm_world(NODTAMP_SOURCE_DATA_DIR);
  const auto& scene = world.scene;
  const nodtamp::testing::PointGrid grid(world.points, 0.05);
  const double margin = 0.5 * scene.settings().clearance;  // what a 1 cm sphere step keeps of it, with room
  ASSERT_GT(margin, 0.0);
  int solved = 0, solved_to_pose = 0;
  double worst = std::numeric_limits<double>::infinity();
  for (int seed = 0; seed < 100; ++seed) {
    const auto [start, goal] = test::user_arm_problem(scene, static_cast<std::uint64_t>(seed));
    motion::RrtConnectSettings settings;
    settings.seed = static_cast<std::uint64_t>(seed);
    settings.time_limit_s = 0.5;  // solved problems take under 0.1 s
    const auto r = motion::rrt_connect(scene.robot(), scene, start, goal, settings);
    if (r.solved()) {
      ++solved;
      const auto c = nodtamp::testing::path_clearance(scene.robot(), std::span<const Eigen::VectorXd>(r.path), grid, world.point_radius);
      EXPECT_GE(c.clearance, margin) << "rrt_connect seed " << seed;
      worst = std::min(worst, c.clearance);
    }
    const auto p = motion::plan_to_pose(scene.robot(), scene, start, scene.robot().tool_pose(goal), settings);
    if (p.solved()) {
      ++solved_to_pose;
      const auto c = nodtamp::testing::path_clearance(scene.robot(), std::span<const Eigen::VectorXd>(p.path), grid, world.point_radius);
      EXPECT_GE(c.clearance, margin) << "plan_to_pose seed " << seed;
      worst = std::min(worst, c.clearance);
    }
  }
  std::printf("solved: rrt_connect %d/100, plan_to_pose %d/100; lowest clearance %.2f mm (margin %.2f mm)\n", solved,
              solved_to_pose, 1e3 * worst, 1e3 * margin);
  EXPECT_GE(solved, 97);
  EXPECT_GE(solved_to_pose, 95);
  // The obstacles are close enough to matter: some path passes within a centimetre of them.
  EXPECT_LT(worst, 0.01);
}

TEST(UserArmPlanning, TheBruteForceRecheckSeesAPathThroughAnObstacle) {
  const auto world = test::user_arm_world(NODTAMP_SOURCE_DATA_DIR);
  const nodtamp::testing::PointGrid grid(world.points, 0.05);
  // A straight joint-space line between two problems' ends crosses the box in some seed: its clearance is < 0.
  double lowest = std::numeric_limits<double>::infinity();
  for (int seed = 0; seed < 20; ++seed) {
    const auto [start, goal] = test::user_arm_problem(world.scene, static_cast<std::uint64_t>(seed));
    const std::vector<Eigen::VectorXd> line{start, goal};
    lowest = std::min(lowest, nodtamp::testing::path_clearance(world.scene.robot(), std::span<const Eigen::VectorXd>(line), grid,
                                                      world.point_radius).clearance);
  }
  EXPECT_LT(lowest, 0.0);
}

}  // namespace
