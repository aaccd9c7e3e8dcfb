// Your own arm from URDF: data/robots/six_axis_arm.urdf (a six-axis arm in the usual industrial layout, its chain
// starting at the `base` frame fixed beside `base_link`), its collision spheres and its SRDF disabled pairs, placed
// at a base pose on a pedestal, planning among point clouds with a 3 mm clearance: RRT-Connect to a configuration
// and plan_to_pose to a tool pose, each path re-checked by brute force at 1 mm sphere steps.
//
//   urdf_arm [--seed S] [--data DIR]     (DIR: the folder holding robots/, e.g. ${nodtamp_DATA_DIR} when installed)
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/robot/urdf_arm.hpp"
#include "nodtamp/testing/path_clearance.hpp"

namespace {

using namespace nodtamp;

/// A table top and a box on it as 1 cm point grids (what a depth camera would give, without the noise).
Eigen::Matrix3Xd table_and_box() {
  std::vector<Eigen::Vector3d> pts;
  for (double x = -0.3; x <= 1.0; x += 0.01)
    for (double y = -0.9; y <= 0.6; y += 0.01) pts.emplace_back(x, y, 0.70);
  for (double u = 0.0; u <= 0.2; u += 0.01)
    for (double v = 0.0; v <= 0.25; v += 0.01) {
      pts.emplace_back(0.45 + u, -0.25, 0.70 + v);  // the box's four sides and its top
      pts.emplace_back(0.45 + u, 0.05, 0.70 + v);
      pts.emplace_back(0.45, -0.25 + 1.2 * u, 0.70 + v);
      pts.emplace_back(0.65, -0.25 + 1.2 * u, 0.70 + v);
      pts.emplace_back(0.45 + u, -0.25 + 1.2 * v, 0.95);
    }
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) out.col(static_cast<Eigen::Index>(i)) = pts[i];
  return out;
}

template <class Result>
void report(const char* what, const Result& r, const robot::UrdfArm& arm, const testing::PointGrid& grid) {
  if (!r.solved()) {
    std::printf("%-13s %s: %s\n", what, motion::to_string(r.status), r.message.c_str());
    return;
  }
  const auto c = testing::path_clearance(arm, std::span<const Eigen::VectorXd>(r.path), grid, 0.005, 0.001, 0.1);
  std::printf("%-13s solved in %.1f ms (search %.1f, simplify %.1f): %zu waypoints, %.2f rad (raw %.2f), "
              "clearance %.2f mm over %zu states at 1 mm steps\n",
              what, 1e3 * r.stats.total_time_s, 1e3 * r.stats.search_time_s, 1e3 * r.stats.simplify_time_s,
              r.path.size(), r.stats.path_length, r.stats.raw_path_length, 1e3 * c.clearance, c.samples);
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t seed = 0;
  std::string data = NODTAMP_SOURCE_DATA_DIR;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = std::stoull(argv[++i]);
    else if (!std::strcmp(argv[i], "--data") && i + 1 < argc) data = argv[++i];
    else return std::fprintf(stderr, "usage: urdf_arm [--seed S] [--data DIR]\n"), 2;
  }
  try {
    const std::string dir = data + "/robots/";
    robot::UrdfArm arm = robot::UrdfArm::from_file(dir + "six_axis_arm.urdf", "base", "tool0");
    std::ifstream spheres(dir + "six_axis_arm_spheres.txt");
    arm.load_collision_spheres(spheres, dir + "six_axis_arm_spheres.txt");
    const int disabled = arm.load_srdf(dir + "six_axis_arm.srdf");
    se3::Pose world_T_base = se3::Pose::Identity();
    world_T_base.linear() = Eigen::AngleAxisd(0.5 * M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    world_T_base.translation() = Eigen::Vector3d(0.1, -0.2, 0.85);  // on a pedestal 15 cm above the table
    arm.set_base(world_T_base);
    std::printf("Arm: %d joints, %d links from '%s' to '%s', %zu spheres, %d SRDF pairs disabled\n", arm.dof(),
                arm.num_links(), arm.link_names().front().c_str(), arm.link_names().back().c_str(),
                arm.collision_spheres().size(), disabled);

    collision::Scene<robot::UrdfArm> scene{arm};  // SceneSettings{}.clearance: 3 mm
    const Eigen::Matrix3Xd points = table_and_box();
    scene.add_cloud("table_and_box", points, 0.005);
    std::printf("Scene: %lld points, clearance %.1f mm, %zu self-collision pairs checked\n",
                static_cast<long long>(points.cols()), 1e3 * scene.settings().clearance, scene.self_collision_pairs().size());

    // A start and a goal above the table whose straight line the box blocks (drawn from the seed). Angles that span a
    // whole turn are drawn from [-3 pi/2, pi/2): with +-2 pi limits the shoulder's upright range occurs twice, and
    // the table parts the two (no path joins a start in one to a goal in the other).
    Rng rng(seed);
    const Eigen::VectorXd span = arm.upper_limits() - arm.lower_limits();
    auto draw = [&] {
      for (int attempt = 0; attempt < 100000; ++attempt) {
        Eigen::VectorXd q = arm.random_configuration(rng);
        for (Eigen::Index i = 0; i < q.size(); ++i)
          if (span[i] >= 2.0 * M_PI) q[i] = -1.5 * M_PI + std::fmod(q[i] + 3.5 * M_PI, 2.0 * M_PI);
        if (arm.tool_pose(q).translation().z() > 0.8 && scene.valid(q)) return q;
      }
      throw std::runtime_error("no valid configuration above the table");
    };
    Eigen::VectorXd start = draw(), goal = robot::nearest_equivalent(arm, draw(), start);
    for (int attempt = 0; attempt < 1000 && scene.motion_valid(start, goal, 0.02); ++attempt)
      goal = robot::nearest_equivalent(arm, draw(), start);
    const se3::Pose goal_pose = arm.tool_pose(goal);
    const Eigen::Vector3d a = arm.tool_pose(start).translation(), b = goal_pose.translation();
    std::printf("Tool from (%.2f, %.2f, %.2f) to (%.2f, %.2f, %.2f) m; the straight joint line is %s\n", a.x(), a.y(),
                a.z(), b.x(), b.y(), b.z(), scene.motion_valid(start, goal, 0.02) ? "free" : "blocked");
    const testing::PointGrid grid(points, 0.05);
    motion::RrtConnectSettings settings;
    settings.seed = seed;
    report("rrt_connect", motion::rrt_connect(scene.robot(), scene, start, goal, settings), arm, grid);
    report("plan_to_pose", motion::plan_to_pose(scene.robot(), scene, start, goal_pose, settings), arm, grid);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "urdf_arm: %s\n", e.what());
    return 1;
  }
}
