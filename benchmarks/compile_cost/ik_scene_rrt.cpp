// A user's file that plans with the reference arm: IK to a pose, a point-cloud scene, RRT-Connect to the IK goal.
// Compiled by benchmarks/compile_cost.sh to measure what the library's headers cost a user (not run).
#include <nodtamp/collision/scene.hpp>
#include <nodtamp/motion/rrt_connect.hpp>
#include <nodtamp/robot/ik.hpp>
#include <nodtamp/robot/panda.hpp>
#ifdef NODTAMP_USE_INSTANTIATIONS
#include <nodtamp/instantiations/panda_motion.hpp>
#endif

#include <cstdio>

int main() {
  using namespace nodtamp;
  const robot::PandaArm arm;
  se3::Pose target = arm.tool_pose(robot::PandaArm::ready());
  target.translation().z() -= 0.2;
  const auto ik = robot::solve_ik(arm, target);
  collision::Scene<robot::PandaArm> scene(arm);
  Eigen::Matrix3Xd wall(3, 100);
  for (int i = 0; i < 100; ++i) wall.col(i) = Eigen::Vector3d(0.6, -0.3 + 0.06 * (i % 10), 0.1 + 0.06 * (i / 10));
  scene.add_cloud("wall", wall, 0.005);
  const auto plan = motion::rrt_connect(arm, scene, robot::PandaArm::ready(), ik.q);
  std::printf("%s %zu\n", motion::to_string(plan.status), plan.path.size());
  return 0;
}
