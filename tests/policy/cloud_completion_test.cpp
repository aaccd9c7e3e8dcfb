// Completion of an upright object's unseen base: complete_resting_base.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "nodtamp/policy/cloud_completion.hpp"
#include "nodtamp/se3/se3.hpp"

namespace {

using namespace nodtamp;

constexpr double kRadius = 0.04;
constexpr double kHeight = 0.08;
constexpr double kHiddenBelow = 0.006;  // on the half y < 0 the cameras see the wall only above this height

/// A cylinder's wall as cameras above it see it: the half y < 0 is seen only from kHiddenBelow up. No base face.
descriptor::Points partly_seen_wall(int n = 4000) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  descriptor::Points p(3, n);
  int k = 0;
  while (k < n) {
    const double a = 2.0 * std::numbers::pi * u(rng);
    const double z = kHeight * u(rng);
    if (std::sin(a) < 0.0 && z < kHiddenBelow) continue;
    p.col(k++) = Eigen::Vector3d(kRadius * std::cos(a), kRadius * std::sin(a), z);
  }
  return p;
}

double distance_to_cloud(const descriptor::Points& cloud, const Eigen::Vector3d& q) {
  return (cloud.colwise() - q).colwise().norm().minCoeff();
}

/// The lowest height of the cloud turned by `tilt` rad about the x axis through the origin.
double lowest_when_tilted(const descriptor::Points& cloud, double tilt) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return (R * cloud).row(2).minCoeff();
}

TEST(RestingBase, TheUnseenBottomEdgeIsCompleted) {
  const descriptor::Points seen = partly_seen_wall();
  const descriptor::Points completed = policy::complete_resting_base(seen);
  // The bottom edge on the hidden side: about kHiddenBelow from the observed points, within a few mm once completed.
  double before = 0.0, after = 0.0;
  for (int k = 0; k < 36; ++k) {
    const double a = -std::numbers::pi * (k + 0.5) / 36.0;  // the hidden half
    const Eigen::Vector3d edge(kRadius * std::cos(a), kRadius * std::sin(a), 0.0);
    before = std::max(before, distance_to_cloud(seen, edge));
    after = std::max(after, distance_to_cloud(completed, edge));
  }
  EXPECT_GT(before, 0.8 * kHiddenBelow);
  EXPECT_LT(after, 0.004);
  // Tilted so that the hidden side hangs lowest, the completed cloud reaches as low as the true edge does.
  const double tilt = 0.3;  // about +x: the y < 0 side goes down
  const double true_lowest = -kRadius * std::sin(0.3);
  EXPECT_GT(lowest_when_tilted(seen, tilt) - true_lowest, 0.004);
  EXPECT_LT(std::abs(lowest_when_tilted(completed, tilt) - true_lowest), 0.0015);
}

TEST(RestingBase, AddsPointsOnlyInTheBasePlaneBeneathTheLowerWall) {
  const descriptor::Points seen = partly_seen_wall(20000);
  policy::BaseCompletionSettings settings;
  settings.band = 0.01;
  settings.spacing = 0.003;
  const descriptor::Points completed = policy::complete_resting_base(seen, settings);
  ASSERT_GT(completed.cols(), seen.cols());
  EXPECT_TRUE(completed.leftCols(seen.cols()).isApprox(seen));  // the observed points come first, unchanged
  const double z_min = seen.row(2).minCoeff();
  for (Eigen::Index i = seen.cols(); i < completed.cols(); ++i) {
    const Eigen::Vector3d p = completed.col(i);
    EXPECT_DOUBLE_EQ(p.z(), z_min);
    // Straight above it there is an observed point of the band.
    bool above = false;
    for (Eigen::Index j = 0; j < seen.cols() && !above; ++j)
      above = seen(2, j) <= z_min + settings.band && (seen.col(j).head<2>() - p.head<2>()).norm() < 1e-12;
    EXPECT_TRUE(above) << "added point " << p.transpose() << " has no band point above it";
  }
  // Thinned: at most one added point per band point, and about one per spacing square along the perimeter.
  const Eigen::Index added = completed.cols() - seen.cols();
  Eigen::Index band = 0;
  for (Eigen::Index j = 0; j < seen.cols(); ++j) band += seen(2, j) <= z_min + settings.band;
  EXPECT_LE(added, band);
  const double perimeter_squares = 2.0 * std::numbers::pi * kRadius / settings.spacing;
  EXPECT_LT(static_cast<double>(added), 3.0 * perimeter_squares);
}

TEST(RestingBase, ZeroBandLeavesTheCloudAlone) {
  const descriptor::Points seen = partly_seen_wall(500);
  policy::BaseCompletionSettings off;
  off.band = 0.0;
  const descriptor::Points same = policy::complete_resting_base(seen, off);
  ASSERT_EQ(same.cols(), seen.cols());
  EXPECT_TRUE(same.isApprox(seen));
}

TEST(RestingBase, BadInputIsRejected) {
  EXPECT_THROW(policy::complete_resting_base(descriptor::Points(3, 0)), InvalidArgument);
  descriptor::Points bad = partly_seen_wall(50);
  bad(2, 7) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(policy::complete_resting_base(bad), InvalidArgument);
  bad(2, 7) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(policy::complete_resting_base(bad), InvalidArgument);
  const descriptor::Points good = partly_seen_wall(50);
  for (const double band : {-0.01, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    policy::BaseCompletionSettings s;
    s.band = band;
    EXPECT_THROW(policy::complete_resting_base(good, s), InvalidArgument) << band;
  }
  for (const double spacing : {0.0, -0.001, std::numeric_limits<double>::quiet_NaN()}) {
    policy::BaseCompletionSettings s;
    s.spacing = spacing;
    EXPECT_THROW(policy::complete_resting_base(good, s), InvalidArgument) << spacing;
  }
}

}  // namespace
