#pragma once
/// @file link_kinematics.hpp
/// Forward kinematics for collision checking: world_R_link and world_p_link for every link, the same frames as
/// robot.link_poses(q) (tested to 1e-12). The generic version calls link_poses; the bundled Panda has a fast path
/// (about 3x fewer operations: 3x3 frames, the DH twists alpha in {0, +-pi/2} applied as column swaps) because the
/// kinematics is the largest single cost of a configuration check. Specialize LinkKinematics for your robot to
/// get the same benefit.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <span>
#include <vector>

#include "nodtamp/robot/panda.hpp"
#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::collision {

/// One link frame: world_p = R * link_p + t.
struct LinkFrame {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

template <class R>
struct LinkKinematics {
  /// Writes robot.num_links() frames. `scratch` is reused between calls.
  static void compute(const R& robot, const typename R::Configuration& q, std::vector<se3::Pose>& scratch,
                      std::span<LinkFrame> frames) {
    scratch.resize(robot.num_links());
    robot.link_poses(q, scratch);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      frames[i].R = scratch[i].linear();
      frames[i].t = scratch[i].translation();
    }
  }
};

template <>
struct LinkKinematics<robot::PandaArm> {
  static void compute(const robot::PandaArm& robot, const robot::PandaArm::Configuration& q, std::vector<se3::Pose>&,
                      std::span<LinkFrame> frames) {
    // Modified DH per joint: Rot_x(alpha) Trans_x(a) Rot_z(q) Trans_z(d); alpha's (cos, sin) are exact 0 / +-1.
    static constexpr std::array<double, 7> a = {0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088};
    static constexpr std::array<double, 7> d = {0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0};
    static constexpr std::array<int, 7> sa = {0, -1, 1, 1, -1, 1, 1};  // sin(alpha); cos(alpha) = 1 iff sa = 0
    const se3::Pose& base = robot.base();
    Eigen::Matrix3d Rw = base.linear();
    Eigen::Vector3d tw = base.translation();
    frames[0].R = Rw;
    frames[0].t = tw;
    for (int i = 0; i < 7; ++i) {
      // Rot_x(alpha): columns (c0, c1, c2) -> (c0, ca c1 + sa c2, -sa c1 + ca c2).
      Eigen::Vector3d c0 = Rw.col(0), c1, c2;
      if (sa[i] == 0) {
        c1 = Rw.col(1);
        c2 = Rw.col(2);
      } else if (sa[i] == 1) {
        c1 = Rw.col(2);
        c2 = -Rw.col(1);
      } else {
        c1 = -Rw.col(2);
        c2 = Rw.col(1);
      }
      tw += a[i] * c0;
      const double cq = std::cos(q[i]), sq = std::sin(q[i]);
      Rw.col(0) = cq * c0 + sq * c1;
      Rw.col(1) = cq * c1 - sq * c0;
      Rw.col(2) = c2;
      tw += d[i] * c2;
      frames[i + 1].R = Rw;
      frames[i + 1].t = tw;
    }
    // Hand: Trans_z(0.107) Rot_z(-pi/4) from link7.
    tw += robot::PandaArm::kFlangeOffset * Rw.col(2);
    const double c = std::sqrt(0.5), s = -std::sqrt(0.5);
    Eigen::Matrix3d Rh;
    Rh.col(0) = c * Rw.col(0) + s * Rw.col(1);
    Rh.col(1) = c * Rw.col(1) - s * Rw.col(0);
    Rh.col(2) = Rw.col(2);
    frames[robot::PandaArm::kHand].R = Rh;
    frames[robot::PandaArm::kHand].t = tw;
    const Eigen::Vector3d finger_base = tw + robot::PandaArm::kFingerJointOffset * Rh.col(2);
    const Eigen::Vector3d half_gap = (0.5 * robot.finger_opening()) * Rh.col(1);
    frames[robot::PandaArm::kLeftFinger].R = Rh;
    frames[robot::PandaArm::kLeftFinger].t = finger_base + half_gap;
    frames[robot::PandaArm::kRightFinger].R = Rh;
    frames[robot::PandaArm::kRightFinger].t = finger_base - half_gap;
  }
};

}  // namespace nodtamp::collision
