#pragma once
// The benchmark problems shared by collision_bench, motion_bench and motion_compare (the OMPL side-by-side run):
// the sphere cage of ../shared/reference/panda.md and a tabletop with objects given only as point clouds.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "nodtamp/collision/fcl_checker.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/robot/panda.hpp"

namespace nodtamp::bench {

using robot::PandaArm;
using Q = PandaArm::Configuration;

inline const std::vector<Eigen::Vector3d>& cage_centers() {
  static const std::vector<Eigen::Vector3d> c = {
      {0.55, 0, 0.25},  {0.35, 0.35, 0.25}, {0, 0.55, 0.25},   {-0.55, 0, 0.25},  {-0.35, -0.35, 0.25},
      {0, -0.55, 0.25}, {0.35, -0.35, 0.25}, {0.35, 0.35, 0.8}, {0, 0.55, 0.8},    {-0.35, 0.35, 0.8},
      {-0.55, 0, 0.8},  {-0.35, -0.35, 0.8}, {0, -0.55, 0.8},  {0.35, -0.35, 0.8}};
  return c;
}
inline Q cage_start() { return PandaArm::ready(); }
inline Q cage_goal() {
  Q q;
  q << 2.35, 1, 0, -0.8, 0, 2.5, 0.785;
  return q;
}

/// The scene settings of these problems: exact sphere geometry (no clearance), as FCL and OMPL check it, so that the
/// rows compared against them and the figures measured before the clearance existed stay comparable.
inline collision::SceneSettings exact_geometry() {
  collision::SceneSettings s;
  s.clearance = 0.0;
  return s;
}

inline std::string numbered(const char* prefix, int i) {
  std::string s(prefix);
  s += std::to_string(i);
  return s;
}

inline collision::Scene<PandaArm> cage_scene(collision::SceneSettings settings = exact_geometry()) {
  collision::Scene<PandaArm> scene(PandaArm{}, settings);
  for (std::size_t i = 0; i < cage_centers().size(); ++i)
    scene.add_sphere(numbered("cage", static_cast<int>(i)), cage_centers()[i], 0.2);
  return scene;
}
inline void add_cage(collision::FclChecker<PandaArm>& checker) {
  for (const auto& c : cage_centers()) checker.add_sphere(c, 0.2);
}

// Tabletop: a 0.8 x 1.2 m table top (box) and three upright cylinders (radius 5 cm, 20-24 cm tall) sampled as
// surface point clouds with `total_points` points in all, radius 5 mm each (a coarse segmented depth cloud).
struct Tabletop {
  collision::Box table;
  std::vector<Eigen::Matrix3Xd> clouds;
  double point_radius = 0.005;
};
inline Tabletop tabletop(int total_points) {
  Tabletop t;
  t.table.world_T_box = se3::Pose::Identity();
  t.table.world_T_box.translation() = Eigen::Vector3d(0.5, 0.0, -0.02);
  t.table.half_extents = Eigen::Vector3d(0.4, 0.6, 0.015);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d centers[3] = {{0.5, 0.0, 0.12}, {0.45, 0.42, 0.1}, {0.45, -0.42, 0.1}};
  for (int o = 0; o < 3; ++o) {
    const int n = total_points / 3 + (o < total_points % 3 ? 1 : 0);
    Eigen::Matrix3Xd cloud(3, n);
    for (int i = 0; i < n; ++i) {
      const double a = 2.0 * M_PI * u(rng), z = (o == 0 ? 0.24 : 0.2) * (u(rng) - 0.5);
      cloud.col(i) = centers[o] + Eigen::Vector3d(0.05 * std::cos(a), 0.05 * std::sin(a), z);
    }
    t.clouds.push_back(std::move(cloud));
  }
  return t;
}
inline collision::Scene<PandaArm> tabletop_scene(const Tabletop& t, collision::SceneSettings settings = exact_geometry()) {
  collision::Scene<PandaArm> scene(PandaArm{}, settings);
  scene.add_box("table", t.table);
  for (std::size_t o = 0; o < t.clouds.size(); ++o)
    scene.add_cloud(numbered("object", static_cast<int>(o)), t.clouds[o], t.point_radius);
  return scene;
}
inline void add_tabletop(collision::FclChecker<PandaArm>& checker, const Tabletop& t) {
  checker.add_box(t.table);
  for (const auto& c : t.clouds) checker.add_cloud(c, t.point_radius);
}
inline Q tabletop_start() {
  Q q;
  q << -0.4, 0.5, 0.0, -2.2, 0.0, 2.5, 0.785;
  return q;
}
inline Q tabletop_goal() {
  Q q;
  q << 0.4, 0.5, 0.0, -2.2, 0.0, 2.5, 0.785;
  return q;
}

// Configurations to time checks on: uniformly random ones (most collide, early exit), and valid ones only
// (every check runs to the end: the cost an accepted tree edge pays per state).
template <class Checker>
std::vector<Q> sample_configurations(const Checker& checker, int n, bool valid_only, std::uint64_t seed = 1) {
  Rng rng(seed);
  const PandaArm arm;
  std::vector<Q> out;
  while (static_cast<int>(out.size()) < n) {
    const Q q = arm.random_configuration(rng);
    if (!valid_only || checker.valid(q)) out.push_back(q);
  }
  return out;
}

}  // namespace nodtamp::bench
