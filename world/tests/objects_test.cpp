#include <gtest/gtest.h>

#include "nodtamp/world/camera.hpp"
#include "nodtamp/world/objects.hpp"

using namespace nodtamp::world;

TEST(Mugs, TenDistinctValidMugsSameSeedSameMug) {
  for (int i = 0; i < 10; ++i) {
    const MugParameters a = reference_mug(i);
    EXPECT_NO_THROW(validate(a));
    const MugParameters b = reference_mug(i);
    EXPECT_EQ(a.height, b.height);
    EXPECT_EQ(a.handle_radius, b.handle_radius);
    for (int j = 0; j < i; ++j) {
      const MugParameters c = reference_mug(j);
      const double diff = std::abs(a.height - c.height) + std::abs(a.top_radius - c.top_radius) +
                          std::abs(a.handle_radius - c.handle_radius) + std::abs(a.handle_height - c.handle_height);
      EXPECT_GT(diff, 0.003) << "mugs " << i << " and " << j << " are nearly identical";
    }
    // Realistic for the Panda hand: the wall and the handle tube fit between the fingers (0.08 m).
    EXPECT_LT(a.wall_thickness, 0.0065);
    EXPECT_LT(2 * a.handle_thickness, 0.015);
  }
}

TEST(Mugs, InsideTestKnownPoints) {
  const MugParameters m = reference_mug(0);
  const double zr = 0.5 * m.height;
  EXPECT_TRUE(mug_inside(m, {mug_outer_radius(m, zr) - 0.5 * m.wall_thickness, 0.0, zr}));
  EXPECT_TRUE(mug_inside(m, {0.0, 0.0, 0.5 * m.bottom_thickness}));
  EXPECT_FALSE(mug_inside(m, {0.0, 0.0, zr}));  // cavity
  EXPECT_FALSE(mug_inside(m, {0.0, 0.0, -0.001}));
  EXPECT_FALSE(mug_inside(m, {-mug_outer_radius(m, zr) - 0.001, 0.0, zr}));
  EXPECT_TRUE(mug_inside(m, mug_handle_outer_point(m)));
  EXPECT_FALSE(mug_inside(m, mug_handle_outer_point(m) + Eigen::Vector3d(0, m.handle_thickness + 1e-4, 0)));
  // margin: the wall centre is at depth w/2
  EXPECT_TRUE(mug_inside(m, {mug_outer_radius(m, zr) - 0.5 * m.wall_thickness, 0.0, zr}, 0.4 * m.wall_thickness));
  EXPECT_FALSE(mug_inside(m, {mug_outer_radius(m, zr) - 0.5 * m.wall_thickness, 0.0, zr}, 0.6 * m.wall_thickness));
  EXPECT_THROW(validate(MugParameters{.wall_thickness = 0.0}), nodtamp::InvalidArgument);
}

TEST(Mugs, MeshSurfaceLiesOnTheInsideTestBoundary) {
  for (int i = 0; i < 10; ++i) {
    const MugParameters m = reference_mug(i);
    const TriangleMesh mesh = mug_mesh(m);
    nodtamp::Rng rng(i);
    const auto pts = sample_surface(mesh, 3000, rng);
    int off = 0;
    for (const auto& p : pts) {
      const bool near_solid = mug_inside(m, p, -4e-4);
      const bool deep = mug_inside(m, p, 4e-4);
      // the tube's ends are buried in the wall on purpose: only count points clear of the wall
      const bool in_wall_region = std::hypot(p.x(), p.y()) < mug_outer_radius(m, p.z()) + 1e-3 && p.x() > 0;
      if (!near_solid || (deep && !in_wall_region)) ++off;
    }
    EXPECT_LT(off, 30) << "mug " << i;
  }
}

TEST(Mugs, MonteCarloVolumeMatchesFrustumShell) {
  const MugParameters m = reference_mug(3);
  const double r0 = m.bottom_radius, r1 = m.top_radius, h = m.height;
  auto frustum = [](double a, double b, double H) { return std::numbers::pi * H / 3.0 * (a * a + a * b + b * b); };
  const double rb = mug_outer_radius(m, m.bottom_thickness);
  const double shell = frustum(r0, r1, h) - frustum(rb - m.wall_thickness, r1 - m.wall_thickness, h - m.bottom_thickness);
  nodtamp::Rng rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double R = std::max(r0, r1);
  int in = 0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d p(R * u(rng), R * u(rng), 0.5 * h * (u(rng) + 1.0));
    if (std::hypot(p.x(), p.y()) <= R && mug_inside(m, p) && mug_handle_arc_distance(m, p) > m.handle_thickness) ++in;
  }
  const double vol = 4 * R * R * h * in / n;
  EXPECT_NEAR(vol, shell, 0.04 * shell);
}

TEST(Boxes, BinAndCabinetInteriorsAreFree) {
  const Body bin = make_bin("bin", {}, upright_pose(0.5, 0.2, 0.0, 0.3));
  const Body cab = make_cabinet("cabinet", cabinet_for_mug(reference_mug(0)), upright_pose(0.6, -0.2, 0.0, 0.0));
  EXPECT_FALSE(bin.inside_local(0.5 * (bin.interior.lo + bin.interior.hi)));
  EXPECT_TRUE(bin.inside_local({0.0, 0.0, 0.003}));
  EXPECT_FALSE(cab.inside_local(0.5 * (cab.interior.lo + cab.interior.hi)));
  EXPECT_TRUE(cab.inside_local({0.05, 0.0, 0.02}));  // plinth
  // the opening is the whole -x face of the interior: a point just in front is free
  EXPECT_FALSE(cab.inside_local({-0.001, 0.0, cab.interior.lo.z() + 0.01}));
  // a mug standing on the shelf, centred, fits with the clearance all round
  const MugParameters m = reference_mug(0);
  const CabinetParameters cp = cabinet_for_mug(m);
  EXPECT_NEAR(cp.opening_height - m.height, 0.04, 1e-12);
  EXPECT_NEAR(0.5 * cp.opening_width - std::max(m.top_radius, m.bottom_radius), 0.02, 1e-12);
  EXPECT_NEAR(0.5 * cp.depth - std::max(m.top_radius, m.bottom_radius), 0.03, 1e-12);
}

TEST(RayCaster, AgreesWithBruteForce) {
  World w;
  w.add(make_table());
  w.add(make_mug("mug", reference_mug(1), upright_pose(0.5, 0.0, 0.0, 0.4)));
  w.add(make_bin("bin", {}, upright_pose(0.5, 0.3, 0.0, 0.0)));
  const TriangleBvh bvh = build_scene_bvh(w);
  nodtamp::Rng rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3d o(0.5 + 0.3 * u(rng), 0.15 + 0.3 * u(rng), 0.4);
    const Eigen::Vector3d d(0.2 * u(rng), 0.2 * u(rng), -1.0);
    const RayHit hit = bvh.intersect(o, d);
    double best = std::numeric_limits<double>::infinity();
    for (const auto& b : w.bodies) {
      const TriangleMesh m = b.mesh.transformed(b.world_T_body);
      TriangleBvh single;
      single.add(m, nodtamp::se3::Pose::Identity(), 0);
      single.build();
      best = std::min(best, single.intersect(o, d).t);
    }
    EXPECT_EQ(hit.hit, std::isfinite(best));
    if (hit.hit) {
      EXPECT_NEAR(hit.t, best, 1e-12);
    }
  }
}

TEST(Camera, SegmentedCloudsOnTheSurfaceDeterministicAndOccluded) {
  World w;
  w.add(make_table());
  w.add(make_mug("mug", reference_mug(0), upright_pose(0.55, 0.0, 0.0, 0.0)));
  ObservationSettings s;
  s.noise_sigma = 0.0;
  s.points_per_object = 0;
  s.cameras = {DepthCamera::look_at({1.2, 0.0, 0.3}, {0.55, 0.0, 0.05})};
  const auto clouds = observe(w, s);
  ASSERT_EQ(clouds.size(), 1u);
  EXPECT_EQ(clouds[0].category, Category::kMug);
  ASSERT_GT(clouds[0].world_points.cols(), 100);
  const Body& mug = w.body("mug");
  double max_x = -1;
  for (Eigen::Index k = 0; k < clouds[0].world_points.cols(); ++k) {
    const Eigen::Vector3d p = clouds[0].world_points.col(k);
    EXPECT_TRUE(mug.inside(p, -1e-6 - 3e-4)) << "point off the surface";
    max_x = std::max(max_x, p.x());
  }
  // One view from +x: nothing on the far (-x) outer side of the body is visible.
  double min_x = 1e9;
  for (Eigen::Index k = 0; k < clouds[0].world_points.cols(); ++k) min_x = std::min(min_x, clouds[0].world_points(0, k));
  EXPECT_GT(min_x, 0.55 - mug.mug->top_radius + 0.5 * mug.mug->wall_thickness - 1e-3);
  // Same seed -> same clouds, with noise too; another seed differs.
  s.noise_sigma = 0.002;
  s.points_per_object = 200;
  s.seed = 3;
  const auto a = observe(w, s), b = observe(w, s);
  EXPECT_EQ(a[0].world_points, b[0].world_points);
  EXPECT_EQ(a[0].world_points.cols(), 200);
  s.seed = 4;
  EXPECT_NE(observe(w, s)[0].world_points, a[0].world_points);
  // Full surface covers the far side.
  s.full_surface = true;
  s.noise_sigma = 0.0;
  const auto full = observe(w, s);
  double fmin = 1e9;
  for (Eigen::Index k = 0; k < full[0].world_points.cols(); ++k) fmin = std::min(fmin, full[0].world_points(0, k));
  EXPECT_LT(fmin, 0.55 - mug.mug->bottom_radius + 1e-3);
}
