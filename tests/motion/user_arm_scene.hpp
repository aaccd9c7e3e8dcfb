#pragma once
// The user's-arm world of the URDF planning test and benchmark: data/robots/six_axis_arm.* placed on a pedestal
// at a base pose, a table, a box and a pole given as point clouds (5 mm spacing), and seeded start/goal pairs
// that are valid and whose straight line is not.
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/robot/urdf_arm.hpp"

namespace nodtamp::test {

struct UserArmWorld {
  collision::Scene<robot::UrdfArm> scene;
  Eigen::Matrix3Xd points;  ///< every obstacle point (world frame)
  double point_radius = 0.005;
};

inline robot::UrdfArm placed_user_arm(const std::string& data_dir) {
  const std::string dir = data_dir + "/robots/";
  auto arm = robot::UrdfArm::from_file(dir + "six_axis_arm.urdf", "base", "tool0");
  std::ifstream spheres(dir + "six_axis_arm_spheres.txt");
  arm.load_collision_spheres(spheres, "six_axis_arm_spheres.txt");
  arm.load_srdf(dir + "six_axis_arm.srdf");
  se3::Pose world_T_base = se3::Pose::Identity();
  world_T_base.linear() = Eigen::AngleAxisd(0.5 * M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  world_T_base.translation() = Eigen::Vector3d(0.1, -0.2, 0.85);  // on a pedestal 7 cm above the table
  arm.set_base(world_T_base);
  return arm;
}

inline UserArmWorld user_arm_world(const std::string& data_dir, collision::SceneSettings settings = {}) {
  std::vector<Eigen::Vector3d> pts;
  const double h = 0.005;
  for (double x = -0.3; x <= 1.0; x += 2 * h)  // table top, 1 cm spacing
    for (double y = -0.9; y <= 0.6; y += 2 * h) pts.emplace_back(x, y, 0.70);
  const Eigen::Vector3d box_lo(0.45, -0.25, 0.70), box_hi(0.65, 0.05, 0.95);  // a box on the table
  for (double u = 0; u <= 1.0 + 1e-9; u += h / 0.3)
    for (double v = 0; v <= 1.0 + 1e-9; v += h / 0.3)
      for (int face = 0; face < 6; ++face) {
        Eigen::Vector3d t;
        const int axis = face / 2;
        t[axis] = face % 2;
        t[(axis + 1) % 3] = u;
        t[(axis + 2) % 3] = v;
        pts.push_back(box_lo + t.cwiseProduct(box_hi - box_lo));
      }
  for (double z = 0.70; z <= 1.6; z += h)  // a pole beside the arm
    for (int k = 0; k < 50; ++k)
      pts.emplace_back(0.45 + 0.04 * std::cos(2 * M_PI * k / 50), 0.35 + 0.04 * std::sin(2 * M_PI * k / 50), z);
  Eigen::Matrix3Xd points(3, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) points.col(static_cast<Eigen::Index>(i)) = pts[i];
  UserArmWorld world{collision::Scene<robot::UrdfArm>(placed_user_arm(data_dir), settings), points, 0.005};
  world.scene.add_cloud("obstacles", points, world.point_radius);
  return world;
}

/// A start and a goal, both valid, the straight line between them blocked; the tool above the table.
inline std::pair<Eigen::VectorXd, Eigen::VectorXd> user_arm_problem(const collision::Scene<robot::UrdfArm>& scene,
                                                                    std::uint64_t seed) {
  Rng rng(seed * 7919 + 11);
  auto draw = [&] {
    for (int attempt = 0; attempt < 100000; ++attempt) {
      // Every angle that spans a whole turn taken in [-3 pi / 2, pi / 2): the shoulder's upright range (the arm above
      // the table, about [-3.3, 0.2]) lies in one such turn. Two turns of it are parted by the table: with
      // +-2 pi limits a start and a goal drawn from different turns have no path between them.
      Eigen::VectorXd q = scene.robot().random_configuration(rng);
      const Eigen::VectorXd span = scene.robot().upper_limits() - scene.robot().lower_limits();
      for (Eigen::Index i = 0; i < q.size(); ++i)
        if (span[i] >= 2.0 * M_PI) q[i] = -1.5 * M_PI + std::fmod(q[i] + 3.5 * M_PI, 2.0 * M_PI);
      if (scene.robot().tool_pose(q).translation().z() > 0.75 && scene.valid(q)) return q;
    }
    throw std::runtime_error("user_arm_problem: no valid configuration in 100000 draws");
  };
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const Eigen::VectorXd a = draw(), b = draw();
    if (!scene.motion_valid(a, b, 0.02)) return {a, b};
  }
  throw std::runtime_error("user_arm_problem: every straight line is free");
}

}  // namespace nodtamp::test
