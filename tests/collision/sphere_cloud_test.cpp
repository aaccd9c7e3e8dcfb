// The point-cloud sphere structure against brute force, and its input checks.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "nodtamp/collision/sphere_cloud.hpp"

using nodtamp::collision::SphereCloud;
using nodtamp::collision::SphereCloudSettings;

namespace {

// Points on a few random sphere shells and boxes faces (surface-like, like segmented depth clouds), plus noise.
Eigen::Matrix3Xd surface_cloud(int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix3Xd points(3, n);
  for (int i = 0; i < n; ++i) {
    const int shape = i % 3;
    Eigen::Vector3d p;
    if (shape == 0) {
      p = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized() * 0.1 + Eigen::Vector3d(0.3, 0.1, 0.2);
    } else if (shape == 1) {
      p = Eigen::Vector3d(0.4 * u(rng), 0.3 * u(rng), 0.0);  // a table-top patch
    } else {
      p = Eigen::Vector3d(-0.3 + 0.05 * u(rng), 0.2 * u(rng), 0.15 + 0.15 * u(rng));  // a wall slab
    }
    points.col(i) = p;
  }
  return points;
}

}  // namespace

TEST(SphereCloud, MatchesBruteForceOnRandomQueries) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  long queries = 0, hits = 0, agreements = 0;
  for (int n : {1, 50, 1000, 10000}) {
    for (double r : {0.0025, 0.01, 0.03}) {
      SphereCloudSettings settings;
      settings.cell_size = n >= 1000 ? 0.005 : 0.01;
      const Eigen::Matrix3Xd points = surface_cloud(n, rng);
      const SphereCloud cloud(points, r, settings);
      ASSERT_EQ(cloud.size(), n);
      const int per_case = n >= 10000 ? 12000 : 8000;
      for (int k = 0; k < per_case; ++k) {
        Eigen::Vector3d c;
        if (k % 2 == 0) {
          // Anywhere in and around the cloud, including outside the distance grid.
          for (int a = 0; a < 3; ++a) c[a] = -0.8 + 1.6 * u(rng);
        } else {
          // Near the surface: a cloud point pushed by about the reach, where the grid is undecided.
          const Eigen::Vector3d p = points.col(static_cast<Eigen::Index>(u(rng) * n) % n);
          c = p + Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized() * (0.15 * u(rng));
        }
        // Radii beyond max_query_radius (0.1) too, so the out-of-grid path is exercised.
        const double query_radius = (k % 7 == 0) ? 0.25 * u(rng) : 0.1 * u(rng);
        const bool expected = cloud.collides_brute_force(c, query_radius);
        const bool got = cloud.collides(c, query_radius);
        ++queries;
        hits += expected;
        agreements += (expected == got);
        ASSERT_EQ(got, expected) << "n=" << n << " r=" << r << " c=" << c.transpose() << " R=" << query_radius;
        // surely_free must never claim free when there is contact.
        if (expected) {
          ASSERT_FALSE(cloud.surely_free(c, query_radius));
        }
      }
    }
  }
  EXPECT_GE(queries, 100000);
  EXPECT_EQ(agreements, queries);
  // Both answers occur often enough for the comparison to mean something.
  EXPECT_GT(hits, queries / 10);
  EXPECT_LT(hits, queries * 9 / 10);
}

TEST(SphereCloud, DistanceLowerBoundIsABoundAndTightInTheGrid) {
  // distance_lower_bound(c) <= min_p |p - c| everywhere (the certified motion checks rest on it), within 2 h sqrt(3)
  // of it inside the distance grid, and the box distance outside it; an empty cloud is infinitely far.
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  const Eigen::Matrix3Xd points = surface_cloud(3000, rng);
  const SphereCloud cloud(points, 0.005);
  const double band = 2.0 * std::sqrt(3.0) * cloud.cell_size() + 1e-6;
  int near = 0;
  for (int k = 0; k < 4000; ++k) {
    const Eigen::Vector3d c(u(rng), u(rng), 0.5 * u(rng) + 0.1);
    double exact = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < points.cols(); ++i) exact = std::min(exact, (points.col(i) - c).norm());
    const double bound = cloud.distance_lower_bound(c);
    EXPECT_LE(bound, exact + 1e-12) << k;
    const double box_gap = (cloud.lower_bound() - c).cwiseMax(c - cloud.upper_bound()).cwiseMax(0.0).norm();
    EXPECT_GE(bound, box_gap - 1e-12) << k;
    if (exact < 0.05) {
      EXPECT_GE(bound, exact - band) << k;  // near the points the query is inside the grid (0.1 m margin)
      ++near;
    }
    // Asked only whether it is at least `sufficient` away, it may stop at the box distance.
    EXPECT_LE(cloud.distance_lower_bound(c, 0.01), exact + 1e-12) << k;
  }
  EXPECT_GT(near, 200);
  EXPECT_EQ(SphereCloud().distance_lower_bound(Eigen::Vector3d::Zero()), std::numeric_limits<double>::infinity());
}

TEST(SphereCloud, SmallCellCapStillExact) {
  // A tiny max_cells forces a coarse grid: the band is wide and most queries go to the exact scan.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  SphereCloudSettings settings;
  settings.max_cells = 512;
  const Eigen::Matrix3Xd points = surface_cloud(2000, rng);
  const SphereCloud cloud(points, 0.005, settings);
  EXPECT_GT(cloud.cell_size(), settings.cell_size);
  EXPECT_LE(cloud.num_cells(), 512u);
  for (int k = 0; k < 5000; ++k) {
    const Eigen::Vector3d c(u(rng), u(rng), u(rng));
    ASSERT_EQ(cloud.collides(c, 0.05), cloud.collides_brute_force(c, 0.05));
  }
}

TEST(SphereCloud, ContactIsInclusiveAtTheReach) {
  Eigen::Matrix3Xd points(3, 1);
  points << 0.0, 0.0, 0.0;
  const SphereCloud cloud(points, 0.01);
  EXPECT_TRUE(cloud.collides(Eigen::Vector3d(0.05, 0.0, 0.0), 0.0400001));
  EXPECT_FALSE(cloud.collides(Eigen::Vector3d(0.05, 0.0, 0.0), 0.0399));
  EXPECT_NEAR(cloud.clearance(Eigen::Vector3d(0.05, 0.0, 0.0)), 0.04, 1e-12);
}

TEST(SphereCloud, EmptyCloudIsFreeSpace) {
  const SphereCloud empty;
  EXPECT_TRUE(empty.empty());
  EXPECT_FALSE(empty.collides(Eigen::Vector3d::Zero(), 10.0));
  EXPECT_TRUE(empty.surely_free(Eigen::Vector3d::Zero(), 10.0));
  const SphereCloud also_empty(Eigen::Matrix3Xd(3, 0), 0.01);
  EXPECT_FALSE(also_empty.collides(Eigen::Vector3d::Zero(), 1.0));
}

TEST(SphereCloud, RejectsBadInput) {
  Eigen::Matrix3Xd points = Eigen::Matrix3Xd::Zero(3, 4);
  points(1, 2) = std::numeric_limits<double>::quiet_NaN();
  try {
    SphereCloud cloud(points, 0.01, {}, "mug cloud");
    FAIL() << "NaN point accepted";
  } catch (const nodtamp::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("mug cloud: point 2"), std::string::npos) << e.what();
  }
  points(1, 2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(SphereCloud(points, 0.01), nodtamp::InvalidArgument);
  points(1, 2) = 0.0;
  EXPECT_THROW(SphereCloud(points, 0.0), nodtamp::InvalidArgument);
  EXPECT_THROW(SphereCloud(points, -1.0), nodtamp::InvalidArgument);
  SphereCloudSettings bad;
  bad.cell_size = 0.0;
  EXPECT_THROW(SphereCloud(points, 0.01, bad), nodtamp::InvalidArgument);
}
