// Box-box intersection (the separating axis test) against FCL's box-box collision on random pairs, and its
// invariances: symmetry, rigid motions of both boxes, a box and itself. Sphere-box queries against FCL's
// sphere-box distance, at radii just inside and outside it.
#include <gtest/gtest.h>

#include <fcl/fcl.h>

#include <random>

#include "nodtamp/collision/primitives.hpp"
#include "nodtamp/se3/so3.hpp"

namespace {

using namespace nodtamp;

collision::Box random_box(Rng& rng, double spread) {
  std::uniform_real_distribution<double> u(-spread, spread), e(0.005, 0.1);
  collision::Box b;
  b.world_T_box = se3::make_pose(so3::random_rotation(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
  b.half_extents = Eigen::Vector3d(e(rng), e(rng), e(rng));
  return b;
}

bool fcl_intersect(const collision::Box& a, const collision::Box& b) {
  const fcl::CollisionObjectd oa(std::make_shared<fcl::Boxd>(2.0 * a.half_extents), a.world_T_box.linear(),
                                 a.world_T_box.translation());
  const fcl::CollisionObjectd ob(std::make_shared<fcl::Boxd>(2.0 * b.half_extents), b.world_T_box.linear(),
                                 b.world_T_box.translation());
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  return fcl::collide(&oa, &ob, request, result) > 0;
}

collision::Box scaled(collision::Box b, double s) {
  b.half_extents *= s;
  return b;
}

TEST(BoxesIntersect, AgreesWithFclOnRandomPairs) {
  Rng rng(11);
  int agree = 0, hits = 0, compared = 0;
  for (int i = 0; i < 4000; ++i) {
    const collision::Box a = random_box(rng, 0.12), b = random_box(rng, 0.12);
    // Pairs within 0.1% of touching are left out: there the answer depends on each library's rounding.
    if (collision::boxes_intersect(scaled(a, 0.999), scaled(b, 0.999)) != collision::boxes_intersect(scaled(a, 1.001), scaled(b, 1.001)))
      continue;
    const bool ours = collision::boxes_intersect(a, b);
    ++compared;
    agree += ours == fcl_intersect(a, b);
    hits += ours;
  }
  EXPECT_GT(compared, 3900);
  EXPECT_EQ(agree, compared);
  EXPECT_GT(hits, compared / 5);  // both outcomes are well represented
  EXPECT_LT(hits, compared * 4 / 5);
}

TEST(BoxesIntersect, SymmetricAndInvariantUnderRigidMotions) {
  Rng rng(12);
  for (int i = 0; i < 500; ++i) {
    collision::Box a = random_box(rng, 0.1), b = random_box(rng, 0.1);
    const bool ab = collision::boxes_intersect(a, b);
    EXPECT_EQ(ab, collision::boxes_intersect(b, a));
    const se3::Pose g = se3::make_pose(so3::random_rotation(rng), Eigen::Vector3d(0.3, -1.0, 2.0));
    a.world_T_box = g * a.world_T_box;
    b.world_T_box = g * b.world_T_box;
    EXPECT_EQ(ab, collision::boxes_intersect(a, b));
    EXPECT_TRUE(collision::boxes_intersect(a, a));
  }
  // Axis-aligned neighbours: a gap of 1 mm separates, an overlap of 1 mm does not; parallel edges are no trouble.
  collision::Box a, b;
  a.half_extents = b.half_extents = Eigen::Vector3d::Constant(0.05);
  b.world_T_box.translation() = Eigen::Vector3d(0.101, 0.0, 0.0);
  EXPECT_FALSE(collision::boxes_intersect(a, b));
  b.world_T_box.translation() = Eigen::Vector3d(0.099, 0.0, 0.0);
  EXPECT_TRUE(collision::boxes_intersect(a, b));
  // Separated only along an edge-edge axis: two boxes turned 45 degrees about different axes, corner to corner.
  a.world_T_box.linear() = Eigen::AngleAxisd(std::numbers::pi / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  b.world_T_box.linear() = Eigen::AngleAxisd(std::numbers::pi / 4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  b.world_T_box.translation() = Eigen::Vector3d(0.0, 0.0, 0.0);
  EXPECT_TRUE(collision::boxes_intersect(a, b));
}

TEST(BoxQuery, SphereQueriesAgreeWithFclDistanceOnBothSidesOfIt) {
  // Centres near and far, radii 1e-6 m either side of FCL's distance: inside must hit, outside must miss; touching
  // spheres (distance 0) hit at any radius. A third query at half the distance must miss too: far from the box it
  // is the one the circumscribed-ball shortcut decides (counted, so that the shortcut is known to have run).
  Rng rng(17);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  int decided_by_the_ball = 0;
  for (int k = 0; k < 3000; ++k) {
    const collision::Box box = random_box(rng, 0.1);
    const collision::BoxQuery query(box);
    const Eigen::Vector3d c(u(rng), u(rng), u(rng));
    const fcl::CollisionObjectd ob(std::make_shared<fcl::Boxd>(2.0 * box.half_extents), box.world_T_box.linear(),
                                   box.world_T_box.translation());
    const fcl::CollisionObjectd os(std::make_shared<fcl::Sphered>(1e-9), Eigen::Matrix3d::Identity(), c);
    fcl::DistanceRequestd request;
    request.enable_nearest_points = false;
    fcl::DistanceResultd result;
    const double distance = std::max(fcl::distance(&ob, &os, request, result) + 1e-9, 0.0);
    EXPECT_TRUE(query.intersects_sphere(c, distance + 1e-6)) << k << " distance " << distance;
    if (distance > 2e-6) {
      EXPECT_FALSE(query.intersects_sphere(c, distance - 1e-6)) << k << " distance " << distance;
      EXPECT_FALSE(query.intersects_sphere(c, 0.5 * distance)) << k << " distance " << distance;
      decided_by_the_ball += (c - box.world_T_box.translation()).norm() > 0.5 * distance + box.half_extents.norm();
    }
  }
  EXPECT_GT(decided_by_the_ball, 500);
}

TEST(BoxQuery, DistanceIsFclsDistanceAndDecidesTheSphereQuery) {
  // distance(c) = |c - closest point of the box| (0 inside), so intersects_sphere(c, r) <=> distance(c) <= r.
  Rng rng(23);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  int inside = 0;
  for (int k = 0; k < 2000; ++k) {
    const collision::Box box = random_box(rng, 0.1);
    const collision::BoxQuery query(box);
    // Odd k: anywhere; even k: in the box's own frame within 1.2 half extents (inside, or just outside a face).
    const Eigen::Vector3d c =
        k % 2 ? Eigen::Vector3d(u(rng), u(rng), u(rng))
              : Eigen::Vector3d(box.world_T_box * (3.0 * Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(box.half_extents)));
    const fcl::CollisionObjectd ob(std::make_shared<fcl::Boxd>(2.0 * box.half_extents), box.world_T_box.linear(),
                                   box.world_T_box.translation());
    const fcl::CollisionObjectd os(std::make_shared<fcl::Sphered>(1e-9), Eigen::Matrix3d::Identity(), c);
    fcl::DistanceRequestd request;
    fcl::DistanceResultd result;
    const double fcl_distance = std::max(fcl::distance(&ob, &os, request, result) + 1e-9, 0.0);
    const double d = query.distance(c);
    if (fcl_distance > 1e-6) {
      EXPECT_NEAR(d, fcl_distance, 1e-6) << k;
      EXPECT_TRUE(query.intersects_sphere(c, d + 1e-9)) << k;
      EXPECT_FALSE(query.intersects_sphere(c, d - 1e-9)) << k;
    } else {
      EXPECT_EQ(d, 0.0) << k;
      ++inside;
    }
  }
  EXPECT_GT(inside, 300);
}

}  // namespace
