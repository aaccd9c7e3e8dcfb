// libFuzzer target for the URDF arm loader (robot/urdf_arm.hpp, urdfdom underneath) and its collision-sphere
// file. The input is "<URDF text>\0<spheres text>" (no NUL: URDF only); the chain runs panda_link0 ->
// panda_hand_tcp, as in data/robots/panda.urdf. Any input must load or throw nodtamp::FileError. An accepted arm
// has finite limits and finite forward kinematics and Jacobian at the middle of its limits.
#include <console_bridge/console.h>
#include <nodtamp/robot/urdf_arm.hpp>

#include <sstream>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);  // urdfdom reports every error on stderr
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using nodtamp::fuzz::check;
  const std::string input = nodtamp::fuzz::as_string(data, size);
  const std::size_t split = input.find('\0');
  const std::string urdf = input.substr(0, split);
  try {
    auto arm = nodtamp::robot::UrdfArm::from_string(urdf, "panda_link0", "panda_hand_tcp", nodtamp::se3::Pose::Identity(),
                                                   "fuzz.urdf");
    check(arm.dof() > 0 && arm.lower_limits().allFinite() && arm.upper_limits().allFinite());
    const Eigen::VectorXd mid = 0.5 * (arm.lower_limits() + arm.upper_limits());
    check(arm.tool_pose(mid).matrix().allFinite());
    check(arm.tool_jacobian(mid).allFinite());
    if (split != std::string::npos) {
      std::istringstream spheres(input.substr(split + 1));
      arm.load_collision_spheres(spheres, "fuzz spheres");
      for (const auto& s : arm.collision_spheres()) {
        check(s.link >= 0 && s.link < arm.num_links());
        check(s.center.allFinite() && s.radius > 0.0);
      }
    }
  } catch (const nodtamp::FileError&) {
  }
  return 0;
}
