// Uses the installed core headers (all of them, through the umbrella): FK and IK of the reference arm, and one
// RRT-Connect plan among a point cloud. Exits non-zero if anything is off.
#include <nodtamp/nodtamp.hpp>  // the umbrella header, as installed

#include <cstdio>

int main() {
  using namespace nodtamp;
  const robot::PandaArm arm;
  const auto target = arm.tool_pose(robot::PandaArm::ready());
  const auto ik = robot::solve_ik(arm, target);
  std::printf("consumer_core: TCP at ready = (%.4f, %.4f, %.4f), IK %s, error %.2e m\n", target.translation().x(),
              target.translation().y(), target.translation().z(), robot::to_string(ik.status), ik.position_error);
  if (!ik.solved()) return 1;
  // A wall of points in front of the arm; plan from ready to a configuration beside it.
  collision::Scene<robot::PandaArm> scene(arm);
  Eigen::Matrix3Xd wall(3, 400);
  for (int i = 0; i < 400; ++i) wall.col(i) = Eigen::Vector3d(0.75, -0.3 + 0.03 * (i % 20), 0.2 + 0.03 * (i / 20));
  scene.add_cloud("wall", wall, 0.005);
  robot::PandaArm::Configuration goal = robot::PandaArm::ready();
  goal[0] += 1.0;
  const auto plan = motion::rrt_connect(arm, scene, robot::PandaArm::ready(), goal);
  std::printf("consumer_core: RRT-Connect %s, %zu waypoints\n", motion::to_string(plan.status), plan.path.size());
  return plan.solved() ? 0 : 1;
}
