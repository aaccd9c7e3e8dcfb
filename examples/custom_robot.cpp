// Your own arm in nodtamp: a 4-DOF arm (base yaw, then shoulder, elbow and wrist pitch) written in
// custom_robot_arm.hpp, checked against the SphereRobot concept at compile time (and at run time by the conformance
// suites of nodtamp/testing/, see tests/testing/conformance_test.cpp), then solved with the library's IK and planned
// around with its RRT-Connect in a collision::Scene of spheres and boxes. Nothing in the library knows this type.
//
//   custom_robot [--seed S]
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/robot/ik.hpp"

#include "custom_robot_arm.hpp"

namespace {
using custom_robot::FourDofArm;
using nodtamp::se3::Pose;
}  // namespace

int main(int argc, char** argv) {
  using namespace nodtamp;
  std::uint64_t seed = 0;
  if (argc == 3 && !std::strcmp(argv[1], "--seed")) seed = std::stoull(argv[2]);
  else if (argc != 1) return std::fprintf(stderr, "usage: custom_robot [--seed S]\n"), 2;
  try {
    collision::Scene<FourDofArm> scene{FourDofArm{}};
    scene.add_box("table", se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.4, 0, -0.02)), {0.6, 0.6, 0.02});
    scene.add_sphere("post", Eigen::Vector3d(0.45, 0.0, 0.12), 0.08);  // stands between the two targets
    scene.add_box("crate", se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, -0.5, 0.1)), {0.1, 0.1, 0.1});
    std::printf("Scene: %zu obstacles; arm with %zu collision spheres on %d links\n", scene.obstacle_names().size(),
                scene.robot().collision_spheres().size(), scene.robot().num_links());

    // Two tool poses the arm can reach (forward kinematics of chosen configurations), one on either side of the post.
    const FourDofArm& arm = scene.robot();
    const Pose left = arm.tool_pose(FourDofArm::Configuration(0.6, -0.3, 1.3, 0.57));
    const Pose right = arm.tool_pose(FourDofArm::Configuration(-0.6, -0.3, 1.3, 0.57));
    robot::IkSettings ik;
    ik.seed = seed;
    ik.time_limit_s = 0.5;
    auto collision_free = [&scene](const FourDofArm::Configuration& q) { return scene.valid(q); };
    std::vector<FourDofArm::Configuration> goals;
    for (const Pose* target : {&left, &right}) {
      const auto r = robot::solve_ik(arm, *target, ik, FourDofArm::Configuration::Zero().eval(), collision_free);
      std::printf("IK to tool (%.3f, %.3f, %.3f): %s after %d attempts, position error %.2e m, rotation error %.2e rad,"
                  " q = [%.3f %.3f %.3f %.3f]\n", target->translation().x(), target->translation().y(),
                  target->translation().z(), robot::to_string(r.status), r.attempts, r.position_error, r.rotation_error,
                  r.q[0], r.q[1], r.q[2], r.q[3]);
      if (!r.solved()) return 1;
      goals.push_back(r.q);
    }
    std::printf("Straight joint-space motion between them is %s\n",
                scene.motion_valid(goals[0], goals[1], 0.01) ? "collision-free" : "blocked (it sweeps through the post)");

    motion::RrtConnectSettings rrt;
    rrt.seed = seed;
    const auto plan = motion::rrt_connect(arm, scene, goals[0], goals[1], rrt);
    std::printf("RRT-Connect: %s", motion::to_string(plan.status));
    if (!plan.solved()) return std::printf(" (%s)\n", plan.message.c_str()), 1;
    std::printf(", %zu waypoints, joint-space length %.3f rad (raw %.3f), %llu states checked\n", plan.path.size(),
                plan.stats.path_length, plan.stats.raw_path_length, static_cast<unsigned long long>(plan.stats.state_checks));
    // Re-check the returned path 10x finer than the planner did. The planner keeps the scene's clearance (3 mm) at
    // the states it checks; between them a sphere moves up to 1 cm and can lose a fraction of a millimetre of it, so
    // the finer check asks for half the clearance.
    auto recheck = scene;
    recheck.set_clearance(0.5 * scene.settings().clearance);
    bool dense_ok = true;
    for (std::size_t i = 0; i + 1 < plan.path.size(); ++i) dense_ok = dense_ok && recheck.motion_valid(plan.path[i], plan.path[i + 1], 0.003);
    const std::size_t every = std::max<std::size_t>(1, plan.path.size() / 8);  // a few waypoints, and the goal
    for (std::size_t i = 0;; i = std::min(i + every, plan.path.size() - 1)) {
      const auto& q = plan.path[i];
      const Eigen::Vector3d p = arm.tool_pose(q).translation();
      std::printf("  waypoint %3zu: q = [%6.3f %6.3f %6.3f %6.3f], tool at (%.3f, %.3f, %.3f)\n", i, q[0], q[1], q[2], q[3],
                  p.x(), p.y(), p.z());
      if (i + 1 == plan.path.size()) break;
    }
    std::printf("Dense re-check of the path: %s\n", dense_ok ? "collision-free" : "COLLIDES");
    return dense_ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "custom_robot: %s\n", e.what());
    return 1;
  }
}
