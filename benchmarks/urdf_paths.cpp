// Path length and clearance of RRT-Connect and plan_to_pose for a user's URDF arm (data/robots/six_axis_arm.*, placed
// on a pedestal among a table, a box and a pole as 5 mm point clouds: tests/motion/user_arm_scene.hpp), over the
// same seeded problems under two settings side by side in one run:
//   before: no clearance, the range of the full joint-limit diagonal, IK goals at whatever turn IK found;
//   after:  the defaults (3 mm clearance, spans counted up to 2 pi, goals at the turn nearest the start).
// Clearance is measured by testing::path_clearance (brute force at 1 mm sphere steps; exact below 50 mm).
//
//   urdf_paths [--problems N]     (default 100)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/testing/path_clearance.hpp"
#include "user_arm_scene.hpp"

namespace {

using namespace nodtamp;

struct Column {
  int solved = 0, tried = 0, under_1mm = 0;
  std::vector<double> lengths, clearances, times_ms;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void print(const char* name, const Column& c) {
  const double lowest = c.clearances.empty() ? 0.0 : *std::min_element(c.clearances.begin(), c.clearances.end());
  std::printf("| %-22s | %3d/%3d | %6.2f | %7.2f | %7.2f | %3d | %7.1f |\n", name, c.solved, c.tried, median(c.lengths),
              1e3 * median(c.clearances), 1e3 * lowest, c.under_1mm, median(c.times_ms));
}

}  // namespace

int main(int argc, char** argv) {
  int problems = 100;
  if (argc == 3 && !std::strcmp(argv[1], "--problems")) problems = std::stoi(argv[2]);
  else if (argc != 1) return std::fprintf(stderr, "usage: urdf_paths [--problems N]\n"), 2;
  collision::SceneSettings exact;
  exact.clearance = 0.0;
  const auto before = test::user_arm_world(NODTAMP_SOURCE_DATA_DIR, exact);
  const auto after = test::user_arm_world(NODTAMP_SOURCE_DATA_DIR);
  const testing::PointGrid grid(after.points, 0.05);
  constexpr double kReach = 0.05;  // clearances exact below 5 cm
  const auto& robot = after.scene.robot();
  const double old_range = 0.2 * (robot.upper_limits() - robot.lower_limits()).norm();
  Column rrt[2], pose[2];
  for (int seed = 0; seed < problems; ++seed) {
    // The problems of the test (valid for both scenes: drawn with the clearance).
    const auto [start, goal] = test::user_arm_problem(after.scene, static_cast<std::uint64_t>(seed));
    for (int k = 0; k < 2; ++k) {
      const auto& scene = k == 0 ? before.scene : after.scene;
      motion::RrtConnectSettings settings;
      settings.seed = static_cast<std::uint64_t>(seed);
      settings.time_limit_s = 0.5;
      if (k == 0) settings.range = old_range;
      motion::GoalSamplingSettings goals;
      goals.nearest_turn = k == 1;
      const auto record = [&](Column& c, const auto& r) {
        ++c.tried;
        if (!r.solved()) return;
        ++c.solved;
        c.lengths.push_back(r.stats.path_length);
        c.times_ms.push_back(1e3 * r.stats.total_time_s);
        const double clearance =
            testing::path_clearance(robot, std::span<const Eigen::VectorXd>(r.path), grid, after.point_radius, 0.001, kReach).clearance;
        c.clearances.push_back(clearance);
        c.under_1mm += clearance < 0.001;
      };
      record(rrt[k], motion::rrt_connect(robot, scene, start, goal, settings));
      record(pose[k], motion::plan_to_pose(robot, scene, start, robot.tool_pose(goal), settings, goals));
    }
  }
  std::printf("six_axis_arm, %d problems, %lld obstacle points; lengths in rad, clearances in mm, times in ms\n", problems,
              static_cast<long long>(after.points.cols()));
  std::printf("| planner, settings      | solved  | median length | median clearance | lowest clearance | paths < 1 mm | median time |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  print("rrt_connect, before", rrt[0]);
  print("rrt_connect, after", rrt[1]);
  print("plan_to_pose, before", pose[0]);
  print("plan_to_pose, after", pose[1]);
  return 0;
}
