// Reference arm quick start: forward kinematics at the ready pose, IK to a pose 10 cm lower, and the result.
#include <cstdio>
#include <cstring>
#include <string>

#include "nodtamp/robot.hpp"

int main(int argc, char** argv) {
  using namespace nodtamp;
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--out") == 0) ++i;  // accepted for scripts/demo; this example writes no files
  const robot::PandaArm arm;
  const auto q_ready = robot::PandaArm::ready();
  const se3::Pose world_T_tool = arm.tool_pose(q_ready);
  std::printf("TCP at the ready pose: (%.4f, %.4f, %.4f) m\n", world_T_tool.translation().x(),
              world_T_tool.translation().y(), world_T_tool.translation().z());
  se3::Pose target = world_T_tool;
  target.translation().z() -= 0.10;
  robot::IkSettings settings;
  settings.seed = 1;
  const auto result = robot::solve_ik(arm, target, settings, q_ready);
  std::printf("IK to 10 cm lower: %s after %d attempts, %d iterations; error %.3g mm, %.3g rad\n",
              robot::to_string(result.status), result.attempts, result.iterations, 1e3 * result.position_error,
              result.rotation_error);
  std::printf("q = [");
  for (int i = 0; i < arm.dof(); ++i) std::printf("%s%.4f", i ? ", " : "", result.q[i]);
  std::printf("]\n");
  return result.solved() ? 0 : 1;
}
