// Uses the installed headers (all of them, through the umbrella): FK and IK of the reference arm. Exits non-zero
// if anything is off.
#include <nodtamp/nodtamp.hpp>  // the umbrella header, as installed

#include <cstdio>

int main() {
  const nodtamp::robot::PandaArm arm;
  const auto target = arm.tool_pose(nodtamp::robot::PandaArm::ready());
  const auto result = nodtamp::robot::solve_ik(arm, target);
  std::printf("consumer: TCP at ready = (%.4f, %.4f, %.4f), IK %s, error %.2e m\n", target.translation().x(),
              target.translation().y(), target.translation().z(), nodtamp::robot::to_string(result.status),
              result.position_error);
  return result.solved() ? 0 : 1;
}
