#pragma once
/// @file se3.hpp
/// SE(3) on Eigen types. Poses are Eigen::Isometry3d, named by their frames: world_T_object maps points from the
/// object frame to the world frame. Tangent vectors are xi = [rho; omega] (translation part first, as in Sophus),
/// and exp/log follow the right-perturbation convention T * exp(xi).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <random>
#include <string>

#include "nodtamp/se3/so3.hpp"

namespace nodtamp::se3 {

using Pose = Eigen::Isometry3d;
using Tangent = Eigen::Matrix<double, 6, 1>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Vector3 = Eigen::Vector3d;
using Matrix3 = Eigen::Matrix3d;

/// A pose from a rotation and a translation: T p = R p + t.
inline Pose make_pose(const Matrix3& R, const Vector3& t) {
  Pose T = Pose::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

/// hat(xi) is the 4x4 twist matrix [hat(omega) rho; 0 0].
inline Eigen::Matrix4d hat(const Tangent& xi) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m.topLeftCorner<3, 3>() = so3::hat(xi.tail<3>());
  m.topRightCorner<3, 1>() = xi.head<3>();
  return m;
}

/// vee(hat(xi)) = xi.
inline Tangent vee(const Eigen::Matrix4d& m) {
  Tangent xi;
  xi.head<3>() = m.topRightCorner<3, 1>();
  xi.tail<3>() = so3::vee(m.topLeftCorner<3, 3>());
  return xi;
}

/// exp(xi) = [exp(omega), J_l(omega) rho; 0 1].
inline Pose exp(const Tangent& xi) {
  const Vector3 omega = xi.tail<3>();
  return make_pose(so3::exp(omega), so3::left_jacobian(omega) * xi.head<3>());
}

/// log(exp(xi)) = xi for |omega| < pi.
inline Tangent log(const Pose& T) {
  Tangent xi;
  const Vector3 omega = so3::log(T.linear());
  xi.tail<3>() = omega;
  xi.head<3>() = so3::left_jacobian_inverse(omega) * T.translation();
  return xi;
}

/// inverse(T) * T = I, with inverse(T) = [R^T, -R^T t].
inline Pose inverse(const Pose& T) {
  Pose out = Pose::Identity();
  out.linear() = T.linear().transpose();
  const Vector3 t = out.linear() * T.translation();
  out.translation() = -t;
  return out;
}

/// Adjoint: T exp(xi) T^-1 = exp(Ad(T) xi), Ad(T) = [R, hat(t) R; 0, R].
inline Matrix6 adjoint(const Pose& T) {
  Matrix6 A = Matrix6::Zero();
  A.topLeftCorner<3, 3>() = T.linear();
  A.bottomRightCorner<3, 3>() = T.linear();
  A.topRightCorner<3, 3>() = so3::hat(T.translation()) * T.linear();
  return A;
}

/// Right perturbation: perturb(T, xi) = T exp(xi) (xi expressed in the frame of T).
inline Pose perturb(const Pose& T, const Tangent& xi) { return T * exp(xi); }

/// d/dxi of (T exp(xi)) p at xi = 0 is [R, -R hat(p)] (a 3x6 matrix).
inline Eigen::Matrix<double, 3, 6> action_jacobian(const Pose& T, const Vector3& p) {
  Eigen::Matrix<double, 3, 6> J;
  J.leftCols<3>() = T.linear();
  J.rightCols<3>() = -T.linear() * so3::hat(p);
  return J;
}

/// Geodesic interpolation: interpolate(a, b, 0) = a, interpolate(a, b, 1) = b, a exp(s log(a^-1 b)) in between.
inline Pose interpolate(const Pose& a, const Pose& b, double s) { return a * exp(s * log(inverse(a) * b)); }

/// The straight task-space line: translation (1 - s) t_a + s t_b, rotation R_a exp(s log(R_a^T R_b)) (the path that
/// separate position and orientation errors drive a tool along); interpolate_line(a, b, 0) = a, (a, b, 1) = b. Unlike
/// interpolate (a screw motion), the tool origin moves on the segment between t_a and t_b.
inline Pose interpolate_line(const Pose& a, const Pose& b, double s) {
  Pose out = Pose::Identity();
  out.linear() = a.linear() * so3::exp(s * so3::log(a.linear().transpose() * b.linear()));
  out.translation() = (1.0 - s) * a.translation() + s * b.translation();
  return out;
}

/// Translation and rotation distance between two poses: |t_a - t_b| (metres) and |log(R_a^T R_b)| (radians).
struct PoseDistance {
  double translation = 0.0;
  double rotation = 0.0;
};
inline PoseDistance distance(const Pose& a, const Pose& b) {
  return {(a.translation() - b.translation()).norm(), so3::angle_between(a.linear(), b.linear())};
}

/// A pose with uniform random rotation and translation uniform in the axis-aligned box [lo, hi].
template <class Rng>
Pose random_pose(Rng& rng, const Vector3& lo = Vector3::Constant(-1.0), const Vector3& hi = Vector3::Constant(1.0)) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Vector3 t;
  for (int i = 0; i < 3; ++i) t[i] = lo[i] + (hi[i] - lo[i]) * u(rng);
  return make_pose(so3::random_rotation(rng), t);
}

/// A random tangent vector with independent N(0, sigma_translation^2) and N(0, sigma_rotation^2) components.
template <class Rng>
Tangent random_tangent(Rng& rng, double sigma_translation, double sigma_rotation) {
  std::normal_distribution<double> n(0.0, 1.0);
  Tangent xi;
  for (int i = 0; i < 3; ++i) xi[i] = sigma_translation * n(rng);
  for (int i = 3; i < 6; ++i) xi[i] = sigma_rotation * n(rng);
  return xi;
}

/// True when every entry of T is finite, the rotation block is orthonormal with det +1 and the last row is [0 0 0 1].
inline bool is_pose(const Pose& T, double tol = 1e-6) {
  if (!T.matrix().allFinite()) return false;
  if ((T.matrix().row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > tol) return false;
  return so3::is_rotation(T.linear(), tol);
}

/// Throws InvalidArgument naming `name` unless T is a finite rigid transform.
inline void require_pose(const Pose& T, const char* name, double tol = 1e-6) {
  if (!T.matrix().allFinite()) detail::fail(std::string(name) + " contains NaN or infinite values");
  if (!is_pose(T, tol)) detail::fail(std::string(name) + " is not a rigid transform (rotation not orthonormal)");
}

}  // namespace nodtamp::se3
