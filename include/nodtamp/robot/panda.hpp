#pragma once
/// @file panda.hpp
/// The reference arm: Franka Emika Panda kinematics (modified DH), limits, collision spheres and a parallel-jaw
/// hand, from ../shared/reference/panda.md. Links: 0 base (link0), 1..7 link1..link7, 8 hand, 9 left finger,
/// 10 right finger. The tool frame is the TCP between the finger pads, 0.1034 m along the hand z axis.
///
/// Thread safety: const members are safe from several threads; set_finger_opening / set_base are not.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <numbers>
#include <span>
#include <vector>

#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::robot {

class PandaArm {
 public:
  using Configuration = Eigen::Matrix<double, 7, 1>;
  static constexpr int kDof = 7;
  static constexpr int kNumLinks = 11;
  enum LinkIndex : int { kLink0 = 0, kLink7 = 7, kHand = 8, kLeftFinger = 9, kRightFinger = 10 };
  static constexpr double kMaxFingerOpening = 0.08;  ///< each finger travels 0 to 0.04 m
  static constexpr double kFlangeOffset = 0.107;     ///< flange along link7 z
  static constexpr double kTcpOffset = 0.1034;       ///< TCP along hand z
  static constexpr double kFingerJointOffset = 0.0584;  ///< finger joint along hand z
  static constexpr int kNumSpheres = 59;  ///< panda.md's set (FingerSpheres::kPandaMd)
  static constexpr int kNumArmAndHandSpheres = 55;  ///< links 0..8, the same in both finger models

  /// Which spheres stand for the two fingers (the 55 of links 0..8 are panda.md's in both).
  enum class FingerSpheres {
    /// panda.md's 4 (2 per finger, radius 12 mm). They reach 15 mm beyond the outer face of the finger box
    /// below, and they leave its corners on the inner face uncovered.
    kPandaMd,
    /// 10 per finger, radius 9.5 mm, centred on the mid-plane of a finger box 20 x 12 x 54 mm (along hand x, y,
    /// z) whose inner face is at the finger joint and which starts at the joint: every point of the box lies in a
    /// sphere, and the spheres reach 3.5 mm beyond its inner and outer faces (4.5 mm along its width). This is the
    /// finger of the reference world's executor (world/executor.hpp).
    kFingerBox,
  };
  static constexpr int kFingerBoxSpheresPerFinger = 10;
  static constexpr double kFingerBoxSphereRadius = 0.0095;

  /// world_T_base places link0 in the world; finger_opening is the gap between the fingers, in [0, 0.08] m.
  explicit PandaArm(const se3::Pose& world_T_base = se3::Pose::Identity(), double finger_opening = kMaxFingerOpening,
                    FingerSpheres fingers = FingerSpheres::kPandaMd)
      : fingers_(fingers) {
    set_base(world_T_base);
    set_finger_opening(finger_opening);
  }
  FingerSpheres finger_spheres() const { return fingers_; }

  void set_base(const se3::Pose& world_T_base) {
    se3::require_pose(world_T_base, "PandaArm base pose");
    world_T_base_ = world_T_base;
  }
  const se3::Pose& base() const { return world_T_base_; }

  void set_finger_opening(double opening) {
    if (!std::isfinite(opening) || opening < 0.0 || opening > kMaxFingerOpening)
      detail::fail("PandaArm finger opening must lie in [0, 0.08] m");
    finger_opening_ = opening;
  }
  double finger_opening() const { return finger_opening_; }

  int dof() const { return kDof; }
  int num_links() const { return kNumLinks; }

  static Configuration lower_limits() {
    Configuration q;
    q << -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973;
    return q;
  }
  static Configuration upper_limits() {
    Configuration q;
    q << 2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973;
    return q;
  }
  /// The common "ready" configuration [0, -0.785, 0, -2.356, 0, 1.571, 0.785].
  static Configuration ready() {
    Configuration q;
    q << 0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785;
    return q;
  }

  /// world_T_link for the 11 links (base, link1..7, hand, left finger, right finger).
  void link_poses(const Configuration& q, std::span<se3::Pose> world_T_links) const {
    if (world_T_links.size() < static_cast<std::size_t>(kNumLinks)) detail::fail("link_poses needs room for 11 poses");
    Eigen::Matrix4d T = world_T_base_.matrix();
    world_T_links[0].matrix() = T;
    for (int i = 0; i < kDof; ++i) {
      T = T * joint_transform(i, q[i]);
      world_T_links[i + 1].matrix() = T;
    }
    const Eigen::Matrix4d world_T_hand = T * flange_T_hand();
    world_T_links[kHand].matrix() = world_T_hand;
    Eigen::Matrix4d hand_T_finger = Eigen::Matrix4d::Identity();
    hand_T_finger(2, 3) = kFingerJointOffset;
    hand_T_finger(1, 3) = 0.5 * finger_opening_;
    world_T_links[kLeftFinger].matrix() = world_T_hand * hand_T_finger;
    hand_T_finger(1, 3) = -0.5 * finger_opening_;
    world_T_links[kRightFinger].matrix() = world_T_hand * hand_T_finger;
  }

  /// The same frames as link_poses(q) as rotation + translation (RobotWithLinkFrames), about 3x fewer operations:
  /// 3x3 frames, and the DH twists alpha in {0, +-pi/2} applied as column swaps. Collision checking's largest single
  /// cost is this kinematics.
  void link_frames(const Configuration& q, std::span<LinkFrame> frames) const {
    if (frames.size() < static_cast<std::size_t>(kNumLinks)) detail::fail("link_frames needs room for 11 frames");
    Eigen::Matrix3d Rw = world_T_base_.linear();
    Eigen::Vector3d tw = world_T_base_.translation();
    frames[0].R = Rw;
    frames[0].t = tw;
    for (int i = 0; i < kDof; ++i) {
      // Rot_x(alpha): columns (c0, c1, c2) -> (c0, ca c1 + sa c2, -sa c1 + ca c2).
      const auto joint = static_cast<std::size_t>(i);
      Eigen::Vector3d c0 = Rw.col(0), c1, c2;
      if (kDhSinAlpha[joint] == 0) {
        c1 = Rw.col(1);
        c2 = Rw.col(2);
      } else if (kDhSinAlpha[joint] == 1) {
        c1 = Rw.col(2);
        c2 = -Rw.col(1);
      } else {
        c1 = -Rw.col(2);
        c2 = Rw.col(1);
      }
      tw += kDhA[joint] * c0;
      const double cq = std::cos(q[i]), sq = std::sin(q[i]);
      Rw.col(0) = cq * c0 + sq * c1;
      Rw.col(1) = cq * c1 - sq * c0;
      Rw.col(2) = c2;
      tw += kDhD[joint] * c2;
      frames[joint + 1].R = Rw;
      frames[joint + 1].t = tw;
    }
    // Hand: Trans_z(kFlangeOffset) Rot_z(-pi/4) from link7.
    tw += kFlangeOffset * Rw.col(2);
    const double c = std::sqrt(0.5), s = -std::sqrt(0.5);
    Eigen::Matrix3d Rh;
    Rh.col(0) = c * Rw.col(0) + s * Rw.col(1);
    Rh.col(1) = c * Rw.col(1) - s * Rw.col(0);
    Rh.col(2) = Rw.col(2);
    frames[kHand].R = Rh;
    frames[kHand].t = tw;
    const Eigen::Vector3d finger_base = tw + kFingerJointOffset * Rh.col(2);
    const Eigen::Vector3d half_gap = (0.5 * finger_opening_) * Rh.col(1);
    frames[kLeftFinger].R = Rh;
    frames[kLeftFinger].t = finger_base + half_gap;
    frames[kRightFinger].R = Rh;
    frames[kRightFinger].t = finger_base - half_gap;
  }

  /// The link held objects move with, and the links that may touch them (RobotWithHand).
  static constexpr int hand_link() { return kHand; }
  static std::vector<int> finger_links() { return {kLeftFinger, kRightFinger}; }

  /// world_T_flange: link7 moved 0.107 m along its z axis.
  se3::Pose flange_pose(const Configuration& q) const {
    Eigen::Matrix4d T = world_T_base_.matrix();
    for (int i = 0; i < kDof; ++i) T = T * joint_transform(i, q[i]);
    Eigen::Matrix4d link7_T_flange = Eigen::Matrix4d::Identity();
    link7_T_flange(2, 3) = kFlangeOffset;
    se3::Pose out;
    out.matrix() = T * link7_T_flange;
    return out;
  }

  /// world_T_hand = world_T_flange * Rot_z(-pi/4).
  se3::Pose hand_pose(const Configuration& q) const {
    Eigen::Matrix4d T = world_T_base_.matrix();
    for (int i = 0; i < kDof; ++i) T = T * joint_transform(i, q[i]);
    se3::Pose out;
    out.matrix() = T * flange_T_hand();
    return out;
  }

  /// world_T_tool (the TCP): world_T_hand * Trans_z(0.1034).
  se3::Pose tool_pose(const Configuration& q) const {
    se3::Pose out = hand_pose(q);
    out.translation() += kTcpOffset * out.linear().col(2);
    return out;
  }

  /// Pose of the TCP in the hand frame (constant).
  static se3::Pose hand_T_tool() {
    se3::Pose T = se3::Pose::Identity();
    T.translation() = Eigen::Vector3d(0.0, 0.0, kTcpOffset);
    return T;
  }

  /// Geometric Jacobian of the TCP in the world frame, rows [v; omega].
  Eigen::Matrix<double, 6, 7> tool_jacobian(const Configuration& q) const {
    std::array<Eigen::Matrix4d, kDof> frames;
    Eigen::Matrix4d T = world_T_base_.matrix();
    for (int i = 0; i < kDof; ++i) {
      T = T * joint_transform(i, q[i]);
      frames[i] = T;
    }
    const Eigen::Matrix4d world_T_hand = T * flange_T_hand();
    const Eigen::Vector3d p_tool = world_T_hand.block<3, 1>(0, 3) + kTcpOffset * world_T_hand.block<3, 1>(0, 2);
    Eigen::Matrix<double, 6, 7> J;
    for (int i = 0; i < kDof; ++i) {
      const Eigen::Vector3d z = frames[i].block<3, 1>(0, 2);
      const Eigen::Vector3d o = frames[i].block<3, 1>(0, 3);
      J.block<3, 1>(0, i) = z.cross(p_tool - o);
      J.block<3, 1>(3, i) = z;
    }
    return J;
  }

  Configuration random_configuration(Rng& rng) const { return uniform_in_limits(lower_limits(), upper_limits(), rng); }

  /// The collision spheres, each in its link's frame: panda.md's 59, or with FingerSpheres::kFingerBox its 55 of
  /// links 0..8 followed by 2 x 10 finger spheres. Either way sorted by link.
  std::span<const LinkSphere> collision_spheres() const {
    return fingers_ == FingerSpheres::kPandaMd ? spheres() : finger_box_spheres();
  }

  /// Self-collision pairs that are never checked: arm links within two joints of each other along the chain, the
  /// hand and fingers against each other, and link7 against the hand it carries (these touch by construction).
  /// Everything else is checked: link5 and link6 reach the hand and fingers when the wrist folds.
  bool self_collision_excluded(int a, int b) const {
    if (a > b) std::swap(a, b);
    if (a == b) return true;
    if (b <= kLink7) return b - a <= 2;      // neighbouring arm links share a joint housing
    if (a >= kHand) return true;             // hand and fingers
    return a == kLink7 && b == kHand;        // the hand sits on link7's flange
  }

  /// Modified DH parameters (panda.md). alpha is 0 or +-pi/2: its cosines and sines are stored exactly so that no
  /// 6e-17 noise enters.
  static constexpr std::array<double, 7> kDhA = {0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088};
  static constexpr std::array<double, 7> kDhD = {0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0};
  static constexpr std::array<double, 7> kDhCosAlpha = {1, 0, 0, 0, 0, 0, 0};
  static constexpr std::array<double, 7> kDhSinAlpha = {0, -1, 1, 1, -1, 1, 1};

  /// Modified DH: Rot_x(alpha_i) Trans_x(a_i) Rot_z(q_i) Trans_z(d_i).
  static Eigen::Matrix4d joint_transform(int i, double qi) {
    const auto& a = kDhA;
    const auto& d = kDhD;
    const auto& ca = kDhCosAlpha;
    const auto& sa = kDhSinAlpha;
    const double cq = std::cos(qi), sq = std::sin(qi);
    Eigen::Matrix4d T;
    T << cq, -sq, 0.0, a[i],                          //
        sq * ca[i], cq * ca[i], -sa[i], -sa[i] * d[i],  //
        sq * sa[i], cq * sa[i], ca[i], ca[i] * d[i],    //
        0.0, 0.0, 0.0, 1.0;
    return T;
  }

  /// link7_T_hand = Trans_z(0.107) Rot_z(-pi/4).
  static Eigen::Matrix4d flange_T_hand() {
    const double c = std::cos(-std::numbers::pi / 4.0), s = std::sin(-std::numbers::pi / 4.0);
    Eigen::Matrix4d T;
    T << c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, kFlangeOffset, 0, 0, 0, 1;
    return T;
  }

 private:
  static std::span<const LinkSphere> spheres() {
    static const std::array<LinkSphere, kNumSpheres> table = [] {
      struct Row { int link; double x, y, z, r; };
      constexpr Row rows[kNumSpheres] = {
          {0, 0, 0, 0.05, 0.08},
          {1, 0, -0.08, 0, 0.06}, {1, 0, -0.03, 0, 0.06}, {1, 0, 0, -0.12, 0.06}, {1, 0, 0, -0.17, 0.06},
          {2, 0, 0, 0.03, 0.06}, {2, 0, 0, 0.08, 0.06}, {2, 0, -0.12, 0, 0.06}, {2, 0, -0.17, 0, 0.06},
          {3, 0, 0, -0.1, 0.06}, {3, 0, 0, -0.06, 0.05}, {3, 0.08, 0.06, 0, 0.055}, {3, 0.08, 0.02, 0, 0.055},
          {4, -0.08, 0.095, 0, 0.06}, {4, 0, 0, 0.02, 0.055}, {4, 0, 0, 0.06, 0.055}, {4, -0.08, 0.06, 0, 0.055},
          {5, 0, 0.055, 0, 0.06}, {5, 0, 0.075, 0, 0.06}, {5, 0, 0, -0.22, 0.06}, {5, 0, 0.05, -0.18, 0.05},
          {5, 0.01, 0.08, -0.14, 0.025}, {5, 0.01, 0.085, -0.11, 0.025}, {5, 0.01, 0.09, -0.08, 0.025},
          {5, 0.01, 0.095, -0.05, 0.025}, {5, -0.01, 0.08, -0.14, 0.025}, {5, -0.01, 0.085, -0.11, 0.025},
          {5, -0.01, 0.09, -0.08, 0.025}, {5, -0.01, 0.095, -0.05, 0.025},
          {6, 0, 0, 0, 0.05}, {6, 0.08, -0.01, 0, 0.05}, {6, 0.08, 0.035, 0, 0.052},
          {7, 0, 0, 0.07, 0.05}, {7, 0.02, 0.04, 0.08, 0.025}, {7, 0.04, 0.02, 0.08, 0.025},
          {7, 0.04, 0.06, 0.085, 0.02}, {7, 0.06, 0.04, 0.085, 0.02},
          {8, 0, -0.075, 0.01, 0.028}, {8, 0, -0.045, 0.01, 0.028}, {8, 0, -0.015, 0.01, 0.028},
          {8, 0, 0.015, 0.01, 0.028}, {8, 0, 0.045, 0.01, 0.028}, {8, 0, 0.075, 0.01, 0.028},
          {8, 0, -0.075, 0.03, 0.026}, {8, 0, -0.045, 0.03, 0.026}, {8, 0, -0.015, 0.03, 0.026},
          {8, 0, 0.015, 0.03, 0.026}, {8, 0, 0.045, 0.03, 0.026}, {8, 0, 0.075, 0.03, 0.026},
          {8, 0, -0.075, 0.05, 0.024}, {8, 0, -0.045, 0.05, 0.024}, {8, 0, -0.015, 0.05, 0.024},
          {8, 0, 0.015, 0.05, 0.024}, {8, 0, 0.045, 0.05, 0.024}, {8, 0, 0.075, 0.05, 0.024},
          {9, 0, 0.015, 0.022, 0.012}, {9, 0, 0.008, 0.044, 0.012},
          {10, 0, -0.015, 0.022, 0.012}, {10, 0, -0.008, 0.044, 0.012}};
      std::array<LinkSphere, kNumSpheres> out{};
      for (int i = 0; i < kNumSpheres; ++i)
        out[i] = LinkSphere{rows[i].link, Eigen::Vector3d(rows[i].x, rows[i].y, rows[i].z), rows[i].r};
      return out;
    }();
    return table;
  }

  static std::span<const LinkSphere> finger_box_spheres() {
    constexpr int kCount = kNumArmAndHandSpheres + 2 * kFingerBoxSpheresPerFinger;
    static const std::array<LinkSphere, kCount> table = [] {
      std::array<LinkSphere, kCount> out{};
      const auto md = spheres();
      for (int i = 0; i < kNumArmAndHandSpheres; ++i) out[i] = md[i];
      // A 2 x 5 grid over the box's mid-plane (x = +-5 mm, y = 6 mm outwards, z = 5.4 mm + k 10.8 mm): the farthest
      // box point from its nearest centre is sqrt(5^2 + 6^2 + 5.4^2) = 9.495 mm, inside the 9.5 mm radius.
      constexpr double kWidth = 0.020, kThickness = 0.012, kLength = 0.054;
      constexpr int kRows = kFingerBoxSpheresPerFinger / 2;
      int next = kNumArmAndHandSpheres;
      for (const int link : {kLeftFinger, kRightFinger}) {
        const double outwards = link == kLeftFinger ? 1.0 : -1.0;  // the finger frames sit at +-opening/2 along y
        for (int row = 0; row < kRows; ++row)
          for (const double x : {-0.25 * kWidth, 0.25 * kWidth})
            out[next++] = LinkSphere{link,
                                     Eigen::Vector3d(x, outwards * 0.5 * kThickness, (row + 0.5) * kLength / kRows),
                                     kFingerBoxSphereRadius};
      }
      return out;
    }();
    return table;
  }

  se3::Pose world_T_base_ = se3::Pose::Identity();
  double finger_opening_ = kMaxFingerOpening;
  FingerSpheres fingers_ = FingerSpheres::kPandaMd;
};

static_assert(Robot<PandaArm>);
static_assert(SphereRobot<PandaArm>);
static_assert(RobotWithLinkFrames<PandaArm>);
static_assert(RobotWithHand<PandaArm>);

}  // namespace nodtamp::robot
