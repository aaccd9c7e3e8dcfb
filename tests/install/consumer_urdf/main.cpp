// Loads the installed six-axis arm with its spheres and SRDF pairs, places it, and checks a configuration.
#include <nodtamp/collision/scene.hpp>
#include <nodtamp/robot/urdf_arm.hpp>

#include <cstdio>
#include <fstream>

int main() {
  using namespace nodtamp;
  const std::string dir = std::string(NODTAMP_DATA_DIR) + "/robots/";
  robot::UrdfArm arm = robot::UrdfArm::from_file(dir + "six_axis_arm.urdf", "base", "tool0");
  std::ifstream spheres(dir + "six_axis_arm_spheres.txt");
  arm.load_collision_spheres(spheres);
  const int pairs = arm.load_srdf(dir + "six_axis_arm.srdf");
  arm.set_base(se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, 0.0, 0.8)));
  const collision::Scene<robot::UrdfArm> scene{arm};
  Eigen::VectorXd q(6);
  q << 0.0, -1.57, 1.0, -1.0, -1.57, 0.0;
  const bool valid = scene.valid(q);
  std::printf("consumer_urdf: %d joints, %d SRDF pairs, tool at z = %.3f m, configuration %s\n", arm.dof(), pairs,
              arm.tool_pose(q).translation().z(), valid ? "valid" : scene.first_contact(q)->describe().c_str());
  return arm.dof() == 6 && pairs == 4 ? 0 : 1;
}
