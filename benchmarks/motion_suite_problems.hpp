#pragma once
// A seeded problem set for the motion planner, in the style of MotionBenchMaker's tabletop and bookshelf families:
// a Panda in front of a table with boxes on it, or in front of a shelf with boxes on its boards; start and goal are
// hand poses among the objects (found by IK), each with clearance from everything, and the straight joint-space line
// between them collides. Every obstacle is a box; a problem's scene holds them either as surface point clouds
// (the perception case: 5 mm points on a 7.5 mm grid over the faces that can be seen) or as exact boxes.
//
// generate_problems(family, count, seed) is deterministic: the same arguments give the same problems on every
// machine (std::mt19937_64 and uniform_real_distribution's libstdc++ algorithm).
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/panda.hpp"

namespace nodtamp::bench {

enum class Family { kTabletop, kShelf };
inline const char* to_string(Family f) { return f == Family::kTabletop ? "tabletop" : "shelf"; }

/// A box obstacle and the faces of it a depth camera in front of the robot could see (bit per face: +x, -x, +y,
/// -y, +z, -z), which are the ones sampled into its surface cloud.
struct SuiteBox {
  collision::Box box;
  unsigned faces = 0x3f;
};

struct SuiteProblem {
  std::string name;
  Family family = Family::kTabletop;
  std::vector<SuiteBox> boxes;
  robot::PandaArm::Configuration start, goal;
};

inline constexpr double kSuitePointSpacing = 0.0075;  ///< surface grid (m)
inline constexpr double kSuitePointRadius = 0.005;    ///< each point is a sphere of this radius (m)
inline constexpr double kSuiteEndClearance = 0.015;   ///< starts and goals keep this from every obstacle (m)

/// The faces of `b` sampled on a square grid of `spacing` (world frame).
inline Eigen::Matrix3Xd surface_points(const SuiteBox& b, double spacing) {
  std::vector<Eigen::Vector3d> points;
  const Eigen::Vector3d& h = b.box.half_extents;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      if (!((b.faces >> (2 * axis + side)) & 1u)) continue;
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      const int nu = std::max(1, static_cast<int>(std::ceil(2.0 * h[u] / spacing)));
      const int nv = std::max(1, static_cast<int>(std::ceil(2.0 * h[v] / spacing)));
      for (int i = 0; i <= nu; ++i)
        for (int j = 0; j <= nv; ++j) {
          Eigen::Vector3d p;
          p[axis] = side == 0 ? h[axis] : -h[axis];
          p[u] = -h[u] + 2.0 * h[u] * i / nu;
          p[v] = -h[v] + 2.0 * h[v] * j / nv;
          points.push_back(b.box.world_T_box * p);
        }
    }
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(points.size()));
  for (std::size_t i = 0; i < points.size(); ++i) out.col(static_cast<Eigen::Index>(i)) = points[i];
  return out;
}

inline std::size_t point_count(const SuiteProblem& p) {
  std::size_t n = 0;
  for (const auto& b : p.boxes) n += static_cast<std::size_t>(surface_points(b, kSuitePointSpacing).cols());
  return n;
}

/// The problem's obstacles in a scene: surface clouds (as_clouds) or exact boxes.
inline collision::Scene<robot::PandaArm> suite_scene(const SuiteProblem& p, bool as_clouds,
                                                     collision::SceneSettings settings = {}) {
  collision::Scene<robot::PandaArm> scene(robot::PandaArm{}, settings);
  for (std::size_t i = 0; i < p.boxes.size(); ++i) {
    const std::string name = "box" + std::to_string(i);
    if (as_clouds) scene.add_cloud(name, surface_points(p.boxes[i], kSuitePointSpacing), kSuitePointRadius);
    else scene.add_box(name, p.boxes[i].box);
  }
  return scene;
}

/// Puts a held object between the fingers, as a transit after a grasp has it: a closed cylinder of points (3 cm
/// radius, 8 cm tall, kSuitePointSpacing apart) at the tool frame, the fingers allowed to touch it, and the allowance
/// entries a grasp leaves in a scene (held-object contact with the support it was lifted from, here absent).
inline void hold_object(collision::Scene<robot::PandaArm>& scene) {
  std::vector<Eigen::Vector3d> points;
  const double radius = 0.03, height = 0.08;
  const int around = static_cast<int>(std::ceil(2.0 * M_PI * radius / kSuitePointSpacing));
  const int up = static_cast<int>(std::ceil(height / kSuitePointSpacing));
  for (int k = 0; k <= up; ++k)
    for (int a = 0; a < around; ++a) {
      const double t = 2.0 * M_PI * a / around;
      points.emplace_back(radius * std::cos(t), radius * std::sin(t), height * k / up - 0.5 * height);
    }
  for (double z : {-0.5 * height, 0.5 * height})
    for (double x = -radius; x <= radius; x += kSuitePointSpacing)
      for (double y = -radius; y <= radius; y += kSuitePointSpacing)
        if (x * x + y * y < radius * radius) points.emplace_back(x, y, z);
  Eigen::Matrix3Xd object(3, static_cast<Eigen::Index>(points.size()));
  for (std::size_t i = 0; i < points.size(); ++i) object.col(static_cast<Eigen::Index>(i)) = points[i];
  // The cylinder's axis along the tool's approach axis, from 2 cm behind the tool point (between the fingertips,
  // which may touch it) to 6 cm beyond it.
  se3::Pose hand_T_object = robot::PandaArm::hand_T_tool();
  hand_T_object.translation() += hand_T_object.linear() * Eigen::Vector3d(0.0, 0.0, 0.5 * height - 0.02);
  scene.attach("held", object, kSuitePointRadius, robot::PandaArm::kHand, hand_T_object, robot::PandaArm::finger_links());
  scene.allow_contact("held", robot::PandaArm::kLeftFinger);
  scene.allow_contact("held", robot::PandaArm::kRightFinger);
  scene.allow_held_contact("held", "support");
}

namespace detail_suite {

inline collision::Box make_box(const Eigen::Vector3d& center, const Eigen::Vector3d& half, double yaw = 0.0) {
  collision::Box b;
  b.world_T_box = se3::Pose::Identity();
  b.world_T_box.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  b.world_T_box.translation() = center;
  b.half_extents = half;
  return b;
}
constexpr unsigned kPlusX = 1, kMinusX = 2, kPlusY = 4, kMinusY = 8, kPlusZ = 16, kMinusZ = 32;

/// A collision-free IK solution for a hand at `position` with its approach axis along `approach`, turned by `roll`
/// about it, keeping kSuiteEndClearance from every obstacle; nothing when none is found.
inline std::optional<robot::PandaArm::Configuration> hand_at(const collision::Scene<robot::PandaArm>& padded,
                                                             const Eigen::Vector3d& position,
                                                             const Eigen::Vector3d& approach, double roll,
                                                             std::uint64_t seed) {
  const Eigen::Vector3d z = approach.normalized();
  const Eigen::Vector3d helper = std::abs(z.z()) > 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d x0 = helper.cross(z).normalized();
  const Eigen::Vector3d x = Eigen::AngleAxisd(roll, z) * x0;
  se3::Pose target = se3::Pose::Identity();
  target.linear().col(0) = x;
  target.linear().col(1) = z.cross(x);
  target.linear().col(2) = z;
  target.translation() = position;
  robot::IkSettings ik;
  ik.seed = seed;
  ik.time_limit_s = 1.0;  // generation only: a slow machine must not change the problem set
  ik.max_restarts = 40;
  const auto result = robot::solve_ik(padded.robot(), target, ik, std::nullopt,
                                      [&](const robot::PandaArm::Configuration& q) { return padded.valid(q); });
  if (!result.solved()) return std::nullopt;
  return result.q;
}

inline std::vector<SuiteBox> tabletop_boxes(std::mt19937_64& rng, double& table_top) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<SuiteBox> boxes;
  table_top = 0.05 + 0.2 * u(rng);
  const double table_x = 0.6 + 0.1 * u(rng);
  boxes.push_back({make_box({table_x, 0.0, table_top - 0.02}, {0.3, 0.6, 0.02}),
                   kPlusZ | kMinusX | kPlusX | kPlusY | kMinusY});
  const int objects = 4 + static_cast<int>(u(rng) * 4.0);
  for (int k = 0; k < objects; ++k) {
    const Eigen::Vector3d half(0.02 + 0.04 * u(rng), 0.02 + 0.04 * u(rng), 0.04 + 0.08 * u(rng));
    const Eigen::Vector3d center(table_x - 0.2 + 0.4 * u(rng), -0.5 + 1.0 * u(rng), table_top + half.z());
    boxes.push_back({make_box(center, half, M_PI * u(rng)), kPlusZ | kMinusX | kPlusX | kPlusY | kMinusY});
  }
  return boxes;
}

inline std::vector<SuiteBox> shelf_boxes(std::mt19937_64& rng, std::vector<double>& boards, double& front_x) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<SuiteBox> boxes;
  front_x = 0.55 + 0.15 * u(rng);
  const double depth = 0.3, half_width = 0.35, yaw_offset = -0.1 + 0.2 * u(rng);
  const double bottom = 0.1 + 0.15 * u(rng), height = 0.3 + 0.05 * u(rng);
  const double cx = front_x + 0.5 * depth;
  boards.clear();
  for (int b = 0; b < 3; ++b) boards.push_back(bottom + b * height);
  const double top = boards.back();
  const Eigen::Vector3d centre(cx, yaw_offset, 0.5 * (bottom + top));
  boxes.push_back({make_box({front_x + depth, yaw_offset, centre.z()}, {0.01, half_width, 0.5 * (top - bottom) + 0.01}), kMinusX});
  for (int side = -1; side <= 1; side += 2)
    boxes.push_back({make_box({cx, yaw_offset + side * half_width, centre.z()}, {0.5 * depth, 0.01, 0.5 * (top - bottom) + 0.01}),
                     kMinusX | (side > 0 ? kMinusY : kPlusY)});
  for (double z : boards) boxes.push_back({make_box({cx, yaw_offset, z}, {0.5 * depth, half_width, 0.01}), kMinusX | kPlusZ | kMinusZ});
  for (int level = 0; level + 1 < 3; ++level) {
    const int objects = 1 + static_cast<int>(u(rng) * 2.0);
    for (int k = 0; k < objects; ++k) {
      const Eigen::Vector3d half(0.03 + 0.03 * u(rng), 0.03 + 0.03 * u(rng), 0.04 + 0.06 * u(rng));
      const Eigen::Vector3d c(front_x + 0.12 + 0.1 * u(rng), yaw_offset - 0.25 + 0.5 * u(rng), boards[level] + 0.01 + half.z());
      boxes.push_back({make_box(c, half, M_PI * u(rng)), kPlusZ | kMinusX | kPlusY | kMinusY});
    }
  }
  return boxes;
}

}  // namespace detail_suite

/// `count` problems of one family from `seed`: each with a start and a goal found by IK (hand poses among the
/// objects, kSuiteEndClearance from every obstacle) whose straight joint-space line collides.
inline std::vector<SuiteProblem> generate_problems(Family family, int count, std::uint64_t seed) {
  std::vector<SuiteProblem> problems;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int attempt = 0; static_cast<int>(problems.size()) < count && attempt < 50 * count; ++attempt) {
    SuiteProblem p;
    p.family = family;
    double table_top = 0.0, front_x = 0.0;
    std::vector<double> boards;
    p.boxes = family == Family::kTabletop ? detail_suite::tabletop_boxes(rng, table_top)
                                          : detail_suite::shelf_boxes(rng, boards, front_x);
    collision::SceneSettings padded_settings;
    padded_settings.clearance = kSuiteEndClearance;
    const auto padded = suite_scene(p, false, padded_settings);
    // Hand poses: above the table pointing down, or inside a shelf compartment pointing into it.
    auto end_pose = [&](int which, std::uint64_t ik_seed) -> std::optional<robot::PandaArm::Configuration> {
      for (int tries = 0; tries < 20; ++tries) {
        Eigen::Vector3d position, approach;
        if (family == Family::kTabletop) {
          const double side = which == 0 ? -1.0 : 1.0;
          position = {0.4 + 0.3 * u(rng), side * (0.1 + 0.35 * u(rng)), table_top + 0.2 + 0.15 * u(rng)};
          approach = -Eigen::Vector3d::UnitZ();
        } else {
          const int level = which == 0 ? 0 : 1;
          position = {front_x + 0.02 + 0.06 * u(rng), -0.2 + 0.4 * u(rng), boards[level] + 0.13 + 0.05 * u(rng)};
          approach = Eigen::Vector3d::UnitX();
        }
        if (auto q = detail_suite::hand_at(padded, position, approach, -M_PI_2 + M_PI * u(rng), ik_seed + tries))
          return q;
      }
      return std::nullopt;
    };
    const auto start = end_pose(0, seed * 1000 + 2 * static_cast<std::uint64_t>(attempt));
    if (!start) continue;
    const auto goal = end_pose(1, seed * 1000 + 2 * static_cast<std::uint64_t>(attempt) + 1);
    if (!goal) continue;
    const auto exact = suite_scene(p, false);
    if (exact.motion_valid(*start, *goal, 1.0 / 32.0)) continue;  // a straight line is no planning problem
    p.start = *start;
    p.goal = *goal;
    p.name = std::string(to_string(family)) + "_" + std::to_string(problems.size());
    problems.push_back(std::move(p));
  }
  return problems;
}

}  // namespace nodtamp::bench
