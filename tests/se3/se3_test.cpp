// Property tests for SO(3)/SE(3) over identity, near-identity (1e-8) and random inputs.
#include <gtest/gtest.h>

#include "nodtamp/se3.hpp"

namespace {

using namespace nodtamp;
using se3::Pose;
using se3::Tangent;

std::vector<Tangent> sample_tangents() {
  std::vector<Tangent> out;
  out.push_back(Tangent::Zero());
  Rng rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 20; ++i) {
    Tangent xi;
    for (int k = 0; k < 6; ++k) xi[k] = 1e-8 * n(rng);  // near identity
    out.push_back(xi);
  }
  for (int i = 0; i < 200; ++i) {
    Tangent xi = se3::random_tangent(rng, 1.0, 1.0);
    if (xi.tail<3>().norm() > 3.0) xi.tail<3>() *= 3.0 / xi.tail<3>().norm();  // keep |omega| < pi for log(exp)
    out.push_back(xi);
  }
  // Close to pi, where log has to take the axis from the symmetric part.
  Tangent near_pi = Tangent::Zero();
  near_pi.tail<3>() = Eigen::Vector3d(1, 2, -0.5).normalized() * (std::numbers::pi - 1e-6);
  out.push_back(near_pi);
  return out;
}

TEST(So3, HatVeeRoundTripAndCrossProduct) {
  Rng rng(1);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d w = Eigen::Vector3d::Random(), v = Eigen::Vector3d::Random();
    EXPECT_TRUE(so3::vee(so3::hat(w)).isApprox(w));
    EXPECT_LT((so3::hat(w) * v - w.cross(v)).norm(), 1e-15);
  }
}

TEST(So3, ExpLogRoundTrip) {
  for (const Tangent& xi : sample_tangents()) {
    const Eigen::Vector3d w = xi.tail<3>();
    const Eigen::Matrix3d R = so3::exp(w);
    EXPECT_TRUE(so3::is_rotation(R, 1e-12));
    EXPECT_LT((so3::log(R) - w).norm(), 1e-9 * std::max(1.0, w.norm())) << w.transpose();
    EXPECT_LT((so3::exp(so3::log(R)) - R).norm(), 1e-12);
  }
}

TEST(So3, ExpMatchesEigenAngleAxis) {
  Rng rng(2);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d w = 2.0 * Eigen::Vector3d::Random();
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    EXPECT_LT((so3::exp(w) - expected).norm(), 1e-12);
  }
}

TEST(So3, JacobiansMatchFiniteDifferences) {
  const double h = 1e-6;
  for (const Tangent& xi : sample_tangents()) {
    const Eigen::Vector3d w = xi.tail<3>();
    if (w.norm() > 3.0) continue;  // the Jacobians are singular at 2 pi; the test set stays below
    const Eigen::Matrix3d Jl = so3::left_jacobian(w), Jr = so3::right_jacobian(w);
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d dw = h * Eigen::Vector3d::Unit(k);
      // exp(w + dw) exp(w)^-1 = exp(J_l dw),  exp(w)^-1 exp(w + dw) = exp(J_r dw)
      const Eigen::Vector3d left = so3::log(so3::exp(w + dw) * so3::exp(w).transpose()) / h;
      const Eigen::Vector3d right = so3::log(so3::exp(w).transpose() * so3::exp(w + dw)) / h;
      EXPECT_LT((left - Jl.col(k)).norm(), 1e-5) << w.transpose();
      EXPECT_LT((right - Jr.col(k)).norm(), 1e-5) << w.transpose();
    }
    EXPECT_LT((so3::left_jacobian_inverse(w) * Jl - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  }
}

TEST(So3, RandomRotationsAreRotationsAndUniform) {
  Rng rng(3);
  Eigen::Vector3d mean_z = Eigen::Vector3d::Zero();
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d R = so3::random_rotation(rng);
    ASSERT_TRUE(so3::is_rotation(R, 1e-12));
    mean_z += R.col(2);
  }
  // A uniform rotation sends z to a uniform direction: the mean has norm ~ 1/sqrt(3n).
  EXPECT_LT((mean_z / n).norm(), 0.03);
}

TEST(Se3, ExpLogRoundTrip) {
  for (const Tangent& xi : sample_tangents()) {
    const Pose T = se3::exp(xi);
    EXPECT_TRUE(se3::is_pose(T, 1e-12));
    EXPECT_LT((se3::log(T) - xi).norm(), 1e-8 * std::max(1.0, xi.norm())) << xi.transpose();
    EXPECT_LT((se3::exp(se3::log(T)).matrix() - T.matrix()).norm(), 1e-11);
  }
}

TEST(Se3, ExpMatchesMatrixExponential) {
  // exp(hat(xi)) by its power series; independent of the closed form.
  Rng rng(4);
  for (int i = 0; i < 50; ++i) {
    const Tangent xi = se3::random_tangent(rng, 0.5, 0.5);
    const Eigen::Matrix4d X = se3::hat(xi);
    Eigen::Matrix4d term = Eigen::Matrix4d::Identity(), sum = Eigen::Matrix4d::Identity();
    for (int k = 1; k < 30; ++k) {
      term = term * X / k;
      sum += term;
    }
    EXPECT_LT((se3::exp(xi).matrix() - sum).norm(), 1e-12);
    EXPECT_LT((se3::vee(X) - xi).norm(), 1e-15);
  }
}

TEST(Se3, GroupAxioms) {
  Rng rng(5);
  for (int i = 0; i < 200; ++i) {
    const Pose a = se3::random_pose(rng), b = se3::random_pose(rng), c = se3::random_pose(rng);
    EXPECT_LT((se3::inverse(a * b).matrix() - (se3::inverse(b) * se3::inverse(a)).matrix()).norm(), 1e-12);
    EXPECT_LT((((a * b) * c).matrix() - (a * (b * c)).matrix()).norm(), 1e-12);
    EXPECT_TRUE((se3::inverse(a) * a).matrix().isIdentity(1e-12));
  }
  EXPECT_TRUE(se3::inverse(Pose::Identity()).matrix().isIdentity(0.0));
}

TEST(Se3, AdjointConjugatesExp) {
  Rng rng(6);
  for (int i = 0; i < 100; ++i) {
    const Pose T = se3::random_pose(rng);
    const Tangent xi = se3::random_tangent(rng, 0.3, 0.3);
    const Pose lhs = T * se3::exp(xi) * se3::inverse(T);
    const Pose rhs = se3::exp(se3::adjoint(T) * xi);
    EXPECT_LT((lhs.matrix() - rhs.matrix()).norm(), 1e-11);
  }
}

TEST(Se3, ActionJacobianMatchesFiniteDifferences) {
  Rng rng(8);
  const double h = 1e-6;
  for (int i = 0; i < 100; ++i) {
    const Pose T = se3::random_pose(rng);
    const Eigen::Vector3d p = Eigen::Vector3d::Random();
    const auto J = se3::action_jacobian(T, p);
    for (int k = 0; k < 6; ++k) {
      const Tangent dxi = h * Tangent::Unit(k);
      const Eigen::Vector3d fd = (se3::perturb(T, dxi) * p - se3::perturb(T, -dxi) * p) / (2 * h);
      EXPECT_LT((fd - J.col(k)).norm(), 1e-8);
    }
  }
}

TEST(Se3, InterpolationEndpointsAndGeodesic) {
  Rng rng(9);
  for (int i = 0; i < 100; ++i) {
    const Pose a = se3::random_pose(rng), b = se3::random_pose(rng);
    EXPECT_LT((se3::interpolate(a, b, 0.0).matrix() - a.matrix()).norm(), 1e-12);
    EXPECT_LT((se3::interpolate(a, b, 1.0).matrix() - b.matrix()).norm(), 1e-9);
    // On the geodesic, the rotation angle grows linearly with s.
    const double full = se3::distance(a, b).rotation;
    EXPECT_NEAR(se3::distance(a, se3::interpolate(a, b, 0.25)).rotation, 0.25 * full, 1e-9);
  }
}

TEST(Se3, LineInterpolationMovesTheOriginOnTheSegment) {
  Rng rng(11);
  for (int i = 0; i < 100; ++i) {
    const Pose a = i == 0 ? Pose::Identity() : se3::random_pose(rng);
    const Pose b = i == 0 ? Pose::Identity() : se3::random_pose(rng);
    EXPECT_LT((se3::interpolate_line(a, b, 0.0).matrix() - a.matrix()).norm(), 1e-12);
    EXPECT_LT((se3::interpolate_line(a, b, 1.0).matrix() - b.matrix()).norm(), 1e-9);
    for (double s : {0.25, 0.5, 0.9}) {
      const Pose m = se3::interpolate_line(a, b, s);
      // The origin on the segment, at the fraction s of its length; the rotation on its geodesic.
      EXPECT_LT((m.translation() - (a.translation() + s * (b.translation() - a.translation()))).norm(), 1e-12);
      EXPECT_NEAR(se3::distance(a, m).rotation, s * se3::distance(a, b).rotation, 1e-9);
      EXPECT_NEAR(se3::distance(m, b).rotation, (1.0 - s) * se3::distance(a, b).rotation, 1e-9);
      EXPECT_LT((m.linear().transpose() * m.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    }
  }
}

TEST(Se3, DistanceOfPerturbation) {
  Rng rng(10);
  const Pose T = se3::random_pose(rng);
  Tangent xi = Tangent::Zero();
  xi[3] = 0.3;
  const auto d = se3::distance(T, se3::perturb(T, xi));
  EXPECT_NEAR(d.rotation, 0.3, 1e-12);
  EXPECT_NEAR(d.translation, 0.0, 1e-12);
}

TEST(Se3, BadPosesAreRejectedWithClearErrors) {
  Pose nan_pose = Pose::Identity();
  nan_pose.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(se3::require_pose(nan_pose, "target"), InvalidArgument);
  Pose inf_pose = Pose::Identity();
  inf_pose.linear()(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(se3::require_pose(inf_pose, "target"), InvalidArgument);
  Pose skewed = Pose::Identity();
  skewed.linear()(0, 1) = 0.2;
  try {
    se3::require_pose(skewed, "grasp pose");
    FAIL() << "a non-orthonormal rotation was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("grasp pose"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("not a rigid transform"), std::string::npos);
  }
  Pose reflection = Pose::Identity();
  reflection.linear()(2, 2) = -1.0;
  EXPECT_FALSE(se3::is_pose(reflection));
  EXPECT_NO_THROW(se3::require_pose(Pose::Identity(), "identity"));
}

}  // namespace
