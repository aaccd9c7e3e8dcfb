#pragma once
/// @file so3.hpp
/// SO(3) on Eigen types: hat/vee, exp/log, Jacobians, uniform random rotations.
/// Tangent vectors are rotation vectors omega (axis times angle), in radians.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "nodtamp/common.hpp"

namespace nodtamp::so3 {

using Matrix3 = Eigen::Matrix3d;
using Vector3 = Eigen::Vector3d;

/// hat(w) * v = w x v.
inline Matrix3 hat(const Vector3& w) {
  Matrix3 m;
  m << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return m;
}

/// vee(hat(w)) = w; uses the antisymmetric part, so vee(M) = vee((M - M^T) / 2).
inline Vector3 vee(const Matrix3& m) {
  return 0.5 * Vector3(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1));
}

/// exp(w) = I + sin(t)/t hat(w) + (1 - cos(t))/t^2 hat(w)^2, t = |w| (Rodrigues), with Taylor series near 0.
inline Matrix3 exp(const Vector3& w) {
  const double t2 = w.squaredNorm();
  double a, b;
  if (t2 < 1e-10) {
    a = 1.0 - t2 / 6.0;
    b = 0.5 - t2 / 24.0;
  } else {
    const double t = std::sqrt(t2);
    a = std::sin(t) / t;
    b = (1.0 - std::cos(t)) / t2;
  }
  const Matrix3 W = hat(w);
  return Matrix3::Identity() + a * W + b * W * W;
}

/// log(exp(w)) = w for |w| < pi; the angle of the result lies in [0, pi].
inline Vector3 log(const Matrix3& R) {
  const double cos_t = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  const Vector3 s = vee(R);  // sin(t) * axis
  const double sin_t = s.norm();
  const double t = std::atan2(sin_t, cos_t);
  if (t < 1e-5) return (1.0 + t * t / 6.0) * s;  // t / sin(t) to second order
  if (t < std::numbers::pi - 1e-3) return (t / sin_t) * s;
  // Near pi: the axis comes from the symmetric part, R + I = 2 a a^T (1 - cos t) + ...; pick the largest column.
  const Matrix3 B = 0.5 * (R + R.transpose()) - cos_t * Matrix3::Identity();  // (1 - cos t) a a^T
  Eigen::Index k;
  B.diagonal().maxCoeff(&k);
  Vector3 axis = B.col(k) / std::sqrt(std::max(B(k, k), 1e-300));
  axis.normalize();
  if (axis.dot(s) < 0.0) axis = -axis;  // sign from the antisymmetric part, which is still informative
  return t * axis;
}

/// Left Jacobian: exp(w + dw) ~= exp(J_l(w) dw) exp(w).
inline Matrix3 left_jacobian(const Vector3& w) {
  const double t2 = w.squaredNorm();
  const Matrix3 W = hat(w);
  double b, c;
  if (t2 < 1e-10) {
    b = 0.5 - t2 / 24.0;
    c = 1.0 / 6.0 - t2 / 120.0;
  } else {
    const double t = std::sqrt(t2);
    b = (1.0 - std::cos(t)) / t2;
    c = (t - std::sin(t)) / (t2 * t);
  }
  return Matrix3::Identity() + b * W + c * W * W;
}

/// Right Jacobian: exp(w + dw) ~= exp(w) exp(J_r(w) dw); J_r(w) = J_l(-w).
inline Matrix3 right_jacobian(const Vector3& w) { return left_jacobian(-w); }

/// Inverse of the left Jacobian: J_l(w)^-1.
inline Matrix3 left_jacobian_inverse(const Vector3& w) {
  const double t2 = w.squaredNorm();
  const Matrix3 W = hat(w);
  double c;
  if (t2 < 1e-8) {
    c = 1.0 / 12.0 + t2 / 720.0;
  } else {
    const double t = std::sqrt(t2);
    c = (1.0 / t2) - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
  }
  return Matrix3::Identity() - 0.5 * W + c * W * W;
}

/// Geodesic angle between two rotations: |log(a^T b)|, in [0, pi].
inline double angle_between(const Matrix3& a, const Matrix3& b) {
  const double cos_t = std::clamp(0.5 * ((a.transpose() * b).trace() - 1.0), -1.0, 1.0);
  return std::acos(cos_t);
}

/// A rotation drawn uniformly (Haar measure) on SO(3), via a uniformly random unit quaternion (Shoemake).
template <class Rng>
Matrix3 random_rotation(Rng& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double u1 = u(rng), u2 = u(rng), u3 = u(rng);
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const double two_pi = 2.0 * std::numbers::pi;
  const Eigen::Quaterniond q(a * std::sin(two_pi * u2), a * std::cos(two_pi * u2), b * std::sin(two_pi * u3),
                             b * std::cos(two_pi * u3));
  return q.normalized().toRotationMatrix();
}

/// True when R^T R = I and det R = 1 within tol, and every entry is finite.
inline bool is_rotation(const Matrix3& R, double tol = 1e-6) {
  if (!R.allFinite()) return false;
  return (R.transpose() * R - Matrix3::Identity()).cwiseAbs().maxCoeff() <= tol && std::abs(R.determinant() - 1.0) <= tol;
}

/// Throws InvalidArgument naming `name` unless R is a finite rotation matrix.
inline void require_rotation(const Matrix3& R, const char* name, double tol = 1e-6) {
  if (!R.allFinite()) detail::fail(std::string(name) + " contains NaN or infinite values");
  if (!is_rotation(R, tol)) detail::fail(std::string(name) + " is not a rotation (R^T R != I or det R != 1)");
}

}  // namespace nodtamp::so3
