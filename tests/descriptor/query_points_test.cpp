// Query-point sets: bounds, seeding, placement, bad input.
#include <gtest/gtest.h>

#include "nodtamp/descriptor/query_points.hpp"

namespace {

using namespace nodtamp;
using descriptor::Points;

TEST(QueryPoints, BoxBallGaussianAreSeededAndInBounds) {
  const Eigen::Vector3d half(0.04, 0.02, 0.06), c(0.1, 0, -0.2);
  const Points box = descriptor::box_query_points(half, 500, 1, c);
  ASSERT_EQ(box.cols(), 500);
  for (int a = 0; a < 3; ++a) EXPECT_LE((box.row(a).array() - c[a]).abs().maxCoeff(), half[a]);
  EXPECT_TRUE(box.isApprox(descriptor::box_query_points(half, 500, 1, c), 0.0));
  EXPECT_FALSE(box.isApprox(descriptor::box_query_points(half, 500, 2, c)));
  EXPECT_GT((box.colwise() - c).cwiseAbs().rowwise().maxCoeff()(2), 0.9 * half.z());  // fills the box
  const Points ball = descriptor::ball_query_points(0.05, 400, 3, c);
  EXPECT_LE((ball.colwise() - c).colwise().norm().maxCoeff(), 0.05 + 1e-15);
  const Points g = descriptor::gaussian_query_points(0.01, 4000, 4, c);
  EXPECT_NEAR((g.colwise() - c).array().square().mean(), 1e-4, 1e-5);
}

TEST(QueryPoints, PlacePoints) {
  Rng rng(5);
  const se3::Pose T = se3::random_pose(rng);
  const Points x = descriptor::box_query_points(Eigen::Vector3d::Ones(), 10, 6);
  const Points w = descriptor::place_points(T, x);
  for (int i = 0; i < 10; ++i) EXPECT_LT((w.col(i) - T * Eigen::Vector3d(x.col(i))).norm(), 1e-15);
}

TEST(QueryPoints, RejectsBadInput) {
  EXPECT_THROW(descriptor::box_query_points(Eigen::Vector3d::Ones(), 0, 1), InvalidArgument);
  EXPECT_THROW(descriptor::box_query_points(-Eigen::Vector3d::Ones(), 5, 1), InvalidArgument);
  EXPECT_THROW(descriptor::ball_query_points(0.0, 5, 1), InvalidArgument);
  EXPECT_THROW(descriptor::gaussian_query_points(std::nan(""), 5, 1), InvalidArgument);
}

}  // namespace
