// Sensor noise measured from a cloud, and moving-least-squares smoothing: against a brute-force neighbour search,
// on noisy planes and spheres (the estimate reads the noise; the filter shrinks it along the normal and leaves the
// surface where it was), and the input checks.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "nodtamp/collision/cloud_noise.hpp"

using nodtamp::InvalidArgument;
using nodtamp::collision::CloudSmoothingSettings;
using nodtamp::collision::estimate_cloud_noise;
using nodtamp::collision::smooth_cloud;

namespace {

// The same estimator with every pair of points compared: the reference for the bucket grid's neighbour search.
Eigen::Matrix3Xd brute_force_smoothing(const Eigen::Matrix3Xd& points, const CloudSmoothingSettings& s) {
  Eigen::Matrix3Xd out = points;
  const double r2 = s.radius * s.radius;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d p = points.col(i);
    double total = 0.0;
    int count = 0;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (Eigen::Index j = 0; j < points.cols(); ++j) {
      const double d2 = (points.col(j) - p).squaredNorm();
      if (d2 > r2) continue;
      const double w = std::exp(-d2 / (2.0 * 0.25 * r2));
      centroid += w * points.col(j);
      total += w;
      ++count;
    }
    if (count < s.min_neighbours) continue;
    centroid /= total;
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (Eigen::Index j = 0; j < points.cols(); ++j) {
      const double d2 = (points.col(j) - p).squaredNorm();
      if (d2 > r2) continue;
      const Eigen::Vector3d d = points.col(j) - centroid;
      covariance += std::exp(-d2 / (2.0 * 0.25 * r2)) * d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance / total);
    const Eigen::Vector3d n = eigen.eigenvectors().col(0);
    out.col(i) = p - (p - centroid).dot(n) * n;
  }
  return out;
}

// n points on the square [-half, half]^2 of the plane z = 0, with Gaussian noise of sigma on every coordinate.
Eigen::Matrix3Xd noisy_plane(int n, double half, double sigma, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-half, half);
  std::normal_distribution<double> g(0.0, sigma);
  Eigen::Matrix3Xd points(3, n);
  for (int i = 0; i < n; ++i) points.col(i) = Eigen::Vector3d(u(rng) + g(rng), u(rng) + g(rng), g(rng));
  return points;
}

// n points uniformly on the sphere of radius rho about the origin, noise-free.
Eigen::Matrix3Xd sphere_points(Eigen::Index n, double rho, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix3Xd points(3, n);
  for (Eigen::Index i = 0; i < n; ++i) points.col(i) = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized() * rho;
  return points;
}

double rms(const std::vector<double>& values) {
  double sum = 0.0;
  for (const double v : values) sum += v * v;
  return std::sqrt(sum / static_cast<double>(values.size()));
}

}  // namespace

TEST(CloudSmoothing, MatchesBruteForceNeighbourSearch) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  for (int trial = 0; trial < 5; ++trial) {
    // A plane patch, a sphere cap and scattered points: dense and sparse neighbourhoods, bucket borders crossed.
    Eigen::Matrix3Xd points = noisy_plane(300, 0.04, 0.003, rng);
    Eigen::Matrix3Xd scattered(3, 40);
    for (int i = 0; i < 40; ++i) scattered.col(i) = Eigen::Vector3d(u(rng), u(rng), 0.05 + u(rng));
    Eigen::Matrix3Xd all(3, points.cols() + scattered.cols());
    all << points, scattered;
    const CloudSmoothingSettings settings{0.01 + 0.002 * trial, 5 + trial};
    const Eigen::Matrix3Xd fast = smooth_cloud(all, settings);
    const Eigen::Matrix3Xd reference = brute_force_smoothing(all, settings);
    ASSERT_EQ(fast.cols(), reference.cols());
    // The same neighbours in a different order: the sums differ by rounding only.
    EXPECT_LT((fast - reference).cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial;
    EXPECT_GT((fast - all).cwiseAbs().maxCoeff(), 1e-4) << "trial " << trial << ": nothing was smoothed";
  }
}

TEST(CloudSmoothing, NoisyPlaneGetsThinnerAndStaysInPlace) {
  std::mt19937_64 rng(11);
  const double sigma = 0.005;  // the harness's worst noise
  const Eigen::Matrix3Xd points = noisy_plane(4000, 0.1, sigma, rng);
  const Eigen::Matrix3Xd smoothed = smooth_cloud(points, CloudSmoothingSettings{0.015, 8});
  std::vector<double> before, after, along;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (std::abs(points(0, i)) > 0.08 || std::abs(points(1, i)) > 0.08) continue;  // away from the patch's rim
    before.push_back(points(2, i));
    after.push_back(smoothed(2, i));
    along.push_back((smoothed.col(i) - points.col(i)).head<2>().norm());
  }
  ASSERT_GT(before.size(), 2000u);
  EXPECT_NEAR(rms(before), sigma, 0.1 * sigma);
  // About half: the Gaussian weights of 3D distances favour the neighbours on p's side of the plane (0.53 measured).
  EXPECT_LT(rms(after), 0.6 * sigma);
  double mean_after = 0.0;
  for (const double z : after) mean_after += z / static_cast<double>(after.size());
  EXPECT_LT(std::abs(mean_after), 0.2e-3) << "the plane moved";
  EXPECT_LT(rms(along), 1e-3) << "points moved along the surface";
}

TEST(CloudSmoothing, CurvedSurfaceBiasIsBoundedByTheSagitta) {
  // A 4 cm sphere (a mug's size), noise-free: each point moves inwards by less than radius^2 / (2 rho).
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  const double rho = 0.04;
  const Eigen::Matrix3Xd points = sphere_points(3000, rho, rng);
  const CloudSmoothingSettings settings{0.015, 8};
  const Eigen::Matrix3Xd smoothed = smooth_cloud(points, settings);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < points.cols(); ++i) worst = std::max(worst, rho - smoothed.col(i).norm());
  EXPECT_GT(worst, 0.0);
  EXPECT_LT(worst, settings.radius * settings.radius / (2.0 * rho));

  // With 5 mm noise the radial spread shrinks and the mean radius stays within a millimetre.
  Eigen::Matrix3Xd noisy = points;
  for (Eigen::Index i = 0; i < noisy.cols(); ++i) noisy.col(i) += 0.005 * Eigen::Vector3d(g(rng), g(rng), g(rng));
  const Eigen::Matrix3Xd denoised = smooth_cloud(noisy, settings);
  std::vector<double> spread_before, spread_after;
  double mean_after = 0.0;
  for (Eigen::Index i = 0; i < noisy.cols(); ++i) {
    spread_before.push_back(noisy.col(i).norm() - rho);
    spread_after.push_back(denoised.col(i).norm() - rho);
    mean_after += spread_after.back() / static_cast<double>(noisy.cols());
  }
  EXPECT_LT(rms(spread_after), 0.6 * rms(spread_before));
  EXPECT_LT(std::abs(mean_after), 1e-3);
}

TEST(CloudSmoothing, ExactPlaneAndRadiusZeroAreUnchanged) {
  std::mt19937_64 rng(2);
  const Eigen::Matrix3Xd flat = noisy_plane(500, 0.05, 0.0, rng);
  EXPECT_LT((smooth_cloud(flat) - flat).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::Matrix3Xd noisy = noisy_plane(500, 0.05, 0.004, rng);
  const Eigen::Matrix3Xd same = smooth_cloud(noisy, CloudSmoothingSettings{0.0, 8});
  EXPECT_EQ((same - noisy).cwiseAbs().maxCoeff(), 0.0);
}

TEST(CloudSmoothing, PointsWithFewNeighboursAreKept) {
  // Ten points 5 cm apart: none has a neighbour within 15 mm; and a cloud smaller than min_neighbours.
  Eigen::Matrix3Xd sparse(3, 10);
  for (int i = 0; i < 10; ++i) sparse.col(i) = Eigen::Vector3d(0.05 * i, 0.01 * (i % 3), 0.0);
  EXPECT_EQ((smooth_cloud(sparse) - sparse).cwiseAbs().maxCoeff(), 0.0);
  const Eigen::Matrix3Xd one = Eigen::Vector3d(0.1, 0.2, 0.3);
  EXPECT_EQ(smooth_cloud(one), one);
  EXPECT_EQ(smooth_cloud(Eigen::Matrix3Xd(3, 0)).cols(), 0);
}

TEST(CloudSmoothing, IsDeterministic) {
  std::mt19937_64 rng(9);
  const Eigen::Matrix3Xd noisy = noisy_plane(2000, 0.1, 0.005, rng);
  const Eigen::Matrix3Xd a = smooth_cloud(noisy);
  const Eigen::Matrix3Xd b = smooth_cloud(noisy);
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0);
}

TEST(CloudSmoothing, BadInputIsAClearError) {
  Eigen::Matrix3Xd points = Eigen::Matrix3Xd::Zero(3, 20);
  points(1, 7) = std::numeric_limits<double>::quiet_NaN();
  try {
    smooth_cloud(points, {}, "point cloud 'mug'");
    FAIL() << "a NaN point was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("point cloud 'mug': point 7"), std::string::npos) << e.what();
  }
  points(1, 7) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(smooth_cloud(points), InvalidArgument);
  points(1, 7) = 0.0;
  EXPECT_THROW(smooth_cloud(points, CloudSmoothingSettings{-0.01, 8}), InvalidArgument);
  EXPECT_THROW(smooth_cloud(points, CloudSmoothingSettings{std::numeric_limits<double>::quiet_NaN(), 8}), InvalidArgument);
  EXPECT_THROW(smooth_cloud(points, CloudSmoothingSettings{std::numeric_limits<double>::infinity(), 8}), InvalidArgument);
  EXPECT_THROW(smooth_cloud(points, CloudSmoothingSettings{0.01, 2}), InvalidArgument);
  EXPECT_NO_THROW(smooth_cloud(points, CloudSmoothingSettings{0.01, 3}));
}

TEST(CloudSmoothing, FarOutliersDoNotBreakTheNeighbourSearch) {
  // A plane with two points kilometres and 1e300 m away: the plane is smoothed as without them, the outliers kept.
  std::mt19937_64 rng(4);
  const Eigen::Matrix3Xd plane = noisy_plane(400, 0.03, 0.003, rng);
  Eigen::Matrix3Xd with_outliers(3, plane.cols() + 2);
  with_outliers << plane, Eigen::Vector3d(5000.0, -3000.0, 1.0), Eigen::Vector3d(1e300, 0.0, -1e300);
  const Eigen::Matrix3Xd smoothed = smooth_cloud(with_outliers);
  EXPECT_LT((smoothed.leftCols(plane.cols()) - smooth_cloud(plane)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(smoothed.rightCols(2), with_outliers.rightCols(2));
}

TEST(CloudNoise, EstimateReadsTheNoiseOfAPlane) {
  std::mt19937_64 rng(21);
  for (const double sigma : {0.001, 0.002, 0.005}) {
    const Eigen::Matrix3Xd points = noisy_plane(4000, 0.1, sigma, rng);
    const double estimate = estimate_cloud_noise(points);
    // The 15 mm cut-off drops the far tail of the noise along the normal: the estimate reads a little low.
    EXPECT_GT(estimate, 0.7 * sigma) << "sigma " << sigma;
    EXPECT_LT(estimate, 1.1 * sigma) << "sigma " << sigma;
  }
  // A noise-free plane reads 0 (to rounding).
  EXPECT_LT(estimate_cloud_noise(noisy_plane(2000, 0.1, 0.0, rng)), 1e-12);
}

TEST(CloudNoise, EstimateOfACurvedSurfaceIsItsBend) {
  // A noise-free 4 cm sphere: radius^2 / (4 sqrt(3) rho) = 0.81 mm at a 15 mm neighbourhood.
  std::mt19937_64 rng(8);
  const double rho = 0.04;
  const Eigen::Matrix3Xd points = sphere_points(4000, rho, rng);
  const double bend = 0.015 * 0.015 / (4.0 * std::sqrt(3.0) * rho);
  EXPECT_NEAR(estimate_cloud_noise(points), bend, 0.2 * bend);
}

TEST(CloudNoise, EstimateInputChecks) {
  // Too sparse to tell: 0. Bad points and settings: an error naming them.
  Eigen::Matrix3Xd sparse(3, 5);
  for (int i = 0; i < 5; ++i) sparse.col(i) = Eigen::Vector3d(0.1 * i, 0.0, 0.0);
  EXPECT_EQ(estimate_cloud_noise(sparse), 0.0);
  EXPECT_EQ(estimate_cloud_noise(Eigen::Matrix3Xd(3, 0)), 0.0);
  Eigen::Matrix3Xd bad = Eigen::Matrix3Xd::Zero(3, 12);
  bad(2, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(estimate_cloud_noise(bad), InvalidArgument);
  EXPECT_THROW(estimate_cloud_noise(sparse, CloudSmoothingSettings{0.0, 8}), InvalidArgument);
  EXPECT_THROW(estimate_cloud_noise(sparse, CloudSmoothingSettings{0.01, 1}), InvalidArgument);
}
