// The analytic descriptor field: rigid-motion and scale invariance, analytic gradients against finite
// differences, robustness to point density and noise, bad input.
#include <gtest/gtest.h>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/se3/se3.hpp"
#include "test_shapes.hpp"

namespace {

using namespace nodtamp;
using descriptor::AnalyticField;
using descriptor::Features;
using descriptor::Points;

// Queries near the cup: around its surface (cloud points pushed off by up to 2 cm) and in its bounding box.
Points queries_near(const Points& cloud, int count, std::uint64_t seed) {
  Rng rng(seed);
  std::uniform_int_distribution<Eigen::Index> pick(0, cloud.cols() - 1);
  std::normal_distribution<double> n(0.0, 0.01);
  Points q(3, count);
  for (int i = 0; i < count; ++i) q.col(i) = cloud.col(pick(rng)) + Eigen::Vector3d(n(rng), n(rng), n(rng));
  return q;
}

double max_relative_difference(const Features& a, const Features& b) {
  return ((a - b).array().abs() / (1.0 + a.array().abs().max(b.array().abs()))).maxCoeff();
}

TEST(AnalyticField, ShapesAndFiniteEverywhere) {
  const AnalyticField field;
  const Points cloud = test::sample_cup({}, 2000, 1, 0.0005);
  const auto shape = field.encode(cloud);
  EXPECT_EQ(field.feature_dim(), 13);  // 4 levels x (density, signed distance, curvature) + radius
  EXPECT_GT(shape.scale(), 0.02);
  EXPECT_LT(shape.scale(), 0.1);
  Points q = queries_near(cloud, 200, 2);
  q.col(0) = Eigen::Vector3d(10, -10, 5);  // far away: no neighbours at any level
  q.col(1) = shape.center();               // at the centroid: r is softened
  Features f;
  AnalyticField::Workspace ws;
  field.forward(shape, q, f, ws);
  ASSERT_EQ(f.rows(), 13);
  ASSERT_EQ(f.cols(), 200);
  EXPECT_TRUE(f.allFinite());
  EXPECT_TRUE(field.jacobian(ws).allFinite());
  for (int k = 0; k < 12; ++k) EXPECT_EQ(f(k, 0), 0.0) << "feature " << k << " far from the cloud";
  // Near the surface the density is about 1 at the finest level.
  EXPECT_GT(f.row(0).maxCoeff(), 0.5);
}

TEST(AnalyticField, InvariantToRigidMotionOfCloudAndQueries) {
  const AnalyticField field;
  const Points cloud = test::sample_cup({}, 2000, 3, 0.0005);
  const Points q = queries_near(cloud, 300, 4);
  const auto shape = field.encode(cloud);
  Features f0, f1;
  AnalyticField::Workspace ws0, ws1;
  field.forward(shape, q, f0, ws0);
  Rng rng(5);
  Features upstream = Features::Random(f0.rows(), f0.cols());
  Points g0, g1;
  field.backward(shape, ws0, upstream, g0);
  for (int trial = 0; trial < 20; ++trial) {
    const se3::Pose R = se3::random_pose(rng, Eigen::Vector3d::Constant(-2.0), Eigen::Vector3d::Constant(2.0));
    const auto moved = field.encode(test::transform(R, cloud));
    field.forward(moved, test::transform(R, q), f1, ws1);
    EXPECT_LT(max_relative_difference(f0, f1), 1e-9) << "trial " << trial;
    // Gradients are covariant: d f / d (R x) = (d f / d x) R^T.
    field.backward(moved, ws1, upstream, g1);
    EXPECT_LT((R.linear() * g0 - g1).cwiseAbs().maxCoeff() / (1.0 + g0.cwiseAbs().maxCoeff()), 1e-9);
  }
}

TEST(AnalyticField, InvariantToUniformScaling) {
  // Normalised by centroid and RMS radius: f(a x | a P) = f(x | P), so a small and a large copy agree.
  const AnalyticField field;
  const Points cloud = test::sample_cup({}, 1500, 6, 0.0005);
  const Points q = queries_near(cloud, 200, 7);
  Features f0, f1;
  AnalyticField::Workspace ws;
  field.forward(field.encode(cloud), q, f0, ws);
  for (double a : {0.3, 1.7, 4.0}) {
    field.forward(field.encode(a * cloud), a * q, f1, ws);
    EXPECT_LT(max_relative_difference(f0, f1), 1e-9) << "scale " << a;
  }
}

TEST(AnalyticField, GradientsMatchFiniteDifferences) {
  const AnalyticField field;
  const Points cloud = test::sample_cup({}, 2000, 8, 0.0005);
  const auto shape = field.encode(cloud);
  const Points q = queries_near(cloud, 100, 9);
  Features f, fp, fm;
  AnalyticField::Workspace ws, ws_fd;
  field.forward(shape, q, f, ws);
  const Features upstream = Features::Random(f.rows(), f.cols());
  Points grad;
  field.backward(shape, ws, upstream, grad);
  const double h = 1e-7;  // metres; the kernel is C2 so central differences are O(h^2)
  double worst = 0.0;
  for (int a = 0; a < 3; ++a) {
    Points qp = q, qm = q;
    qp.row(a).array() += h;
    qm.row(a).array() -= h;
    field.forward(shape, qp, fp, ws_fd);
    field.forward(shape, qm, fm, ws_fd);
    for (Eigen::Index i = 0; i < q.cols(); ++i) {
      const double fd = upstream.col(i).dot(fp.col(i) - fm.col(i)) / (2 * h);
      worst = std::max(worst, std::abs(fd - grad(a, i)) / (1.0 + std::abs(grad(a, i))));
    }
  }
  EXPECT_LT(worst, 1e-5);
}

TEST(AnalyticField, RobustToPointDensityAndNoise) {
  // The same cup sampled sparsely, densely and with noise: features near the surface stay close compared with
  // how much they vary over the queries.
  const AnalyticField field;
  const test::CupParams cup;
  const Points reference = test::sample_cup(cup, 3000, 10, 0.0);
  const Points q = queries_near(reference, 300, 11);
  Features f_ref, f;
  AnalyticField::Workspace ws;
  field.forward(field.encode(reference), q, f_ref, ws);
  Eigen::VectorXd spread(f_ref.rows());
  for (Eigen::Index k = 0; k < f_ref.rows(); ++k)
    spread(k) = std::sqrt((f_ref.row(k).array() - f_ref.row(k).mean()).square().mean());
  struct Case { int count; double noise; };
  for (const Case c : {Case{1000, 0.0}, Case{5000, 0.0}, Case{2000, 0.001}}) {
    field.forward(field.encode(test::sample_cup(cup, c.count, 12, c.noise)), q, f, ws);
    double mean_ratio = 0.0;
    for (Eigen::Index k = 0; k < f.rows(); ++k) {
      const double ratio = std::sqrt((f.row(k) - f_ref.row(k)).array().square().mean()) / spread(k);
      EXPECT_LT(ratio, 0.8) << "feature " << k << " with " << c.count << " points, noise " << c.noise;
      mean_ratio += ratio / static_cast<double>(f.rows());
    }
    EXPECT_LT(mean_ratio, 0.45) << c.count << " points, noise " << c.noise;
    std::printf("%d points, noise %.4f: mean rms difference / spread = %.3f\n", c.count, c.noise, mean_ratio);
  }
}

TEST(AnalyticField, RejectsBadInput) {
  const AnalyticField field;
  EXPECT_THROW(field.encode(Points(3, 0)), InvalidArgument);
  EXPECT_THROW(field.encode(Points::Zero(3, 1)), InvalidArgument);
  EXPECT_THROW(field.encode(Points::Zero(3, 100)), InvalidArgument);  // all points coincide
  Points cloud = test::sample_cup({}, 500, 13);
  cloud(1, 17) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(field.encode(cloud), InvalidArgument);
  const auto shape = field.encode(test::sample_cup({}, 500, 13));
  Points q = Points::Zero(3, 4);
  q(0, 2) = std::numeric_limits<double>::infinity();
  Features f;
  AnalyticField::Workspace ws;
  EXPECT_THROW(field.forward(shape, q, f, ws), InvalidArgument);
  field.forward(shape, Points::Zero(3, 4), f, ws);
  Points g;
  EXPECT_THROW(field.backward(shape, ws, Features::Zero(3, 4), g), InvalidArgument);  // wrong feature dim
  EXPECT_THROW(field.backward(shape, ws, Features::Zero(13, 5), g), InvalidArgument);  // wrong query count
  EXPECT_THROW(AnalyticField(descriptor::AnalyticFieldSettings{.levels = {}}), InvalidArgument);
  EXPECT_THROW(descriptor::features_at(field, shape, Points(3, 0), se3::Pose::Identity()), InvalidArgument);
  // A shape from a field with other levels.
  const AnalyticField one_level(descriptor::AnalyticFieldSettings{.levels = {{0.5, 256}}});
  EXPECT_THROW(one_level.forward(shape, Points::Zero(3, 4), f, ws), InvalidArgument);
}

}  // namespace
