// The wrist camera's parts on constructed scenes: the pinhole model, the visibility grid, the view ranking (a hidden
// handle is preferred over the side seen already), cloud fusion, and the look stage with an unreachable object.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "nodtamp/perception/cloud_fusion.hpp"
#include "nodtamp/perception/depth_camera.hpp"
#include "nodtamp/perception/view_selection.hpp"
#include "nodtamp/perception/visibility_grid.hpp"
#include "nodtamp/policy/looks.hpp"
#include "nodtamp/robot/planar_arm.hpp"

namespace nodtamp {
namespace {

using perception::DepthCamera;

// A mug-like body: a cylinder wall of radius 4 cm, 10 cm tall, standing on z = 0 at `centre`, and a handle (a
// small ring of points) at bearing `handle_bearing`; the points a camera at bearing `seen_from` would see (the half
// of the wall facing it, and the handle only when it faces that side too).
Eigen::Matrix3Xd half_seen_mug(const Eigen::Vector3d& centre, double seen_from, double handle_bearing) {
  std::vector<Eigen::Vector3d> pts;
  for (int k = 0; k < 72; ++k) {
    const double a = 2 * std::numbers::pi * k / 72;
    if (std::cos(a - seen_from) < 0.0) continue;
    for (int h = 0; h <= 10; ++h) pts.push_back(centre + Eigen::Vector3d(0.04 * std::cos(a), 0.04 * std::sin(a), 0.01 * h));
  }
  if (std::cos(handle_bearing - seen_from) > 0.0)
    for (int k = 0; k < 24; ++k) {
      const double a = 2 * std::numbers::pi * k / 24;
      const Eigen::Vector3d out(std::cos(handle_bearing), std::sin(handle_bearing), 0.0);
      pts.push_back(centre + (0.06 + 0.02 * std::cos(a)) * out + Eigen::Vector3d(0, 0, 0.05 + 0.02 * std::sin(a)));
    }
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = pts[i];
  return m;
}

TEST(DepthCamera, ProjectInvertsPixelDirection) {
  const DepthCamera camera = DepthCamera::look_at({1.0, 0.2, 0.5}, {0.0, 0.0, 0.0});
  for (int v : {0, 37, 119})
    for (int u : {0, 80, 159})
      for (double t : {0.1, 1.0, 2.5}) {
        const auto p = camera.project(camera.world_T_camera.translation() + t * camera.pixel_direction(u, v));
        ASSERT_TRUE(p.has_value());
        EXPECT_NEAR(p->x(), u + 0.5, 1e-9);
        EXPECT_NEAR(p->y(), v + 0.5, 1e-9);
        EXPECT_NEAR(p->z(), t, 1e-12);
      }
  EXPECT_FALSE(camera.project(camera.world_T_camera.translation() - camera.pixel_direction(80, 60)).has_value());
}

TEST(DepthCamera, ValidateNamesTheProblem) {
  DepthCamera c;
  c.min_range = 2.0;
  c.max_range = 1.0;
  EXPECT_THROW(perception::validate(c, "cam"), InvalidArgument);
  c = DepthCamera{};
  c.world_T_camera.translation().x() = std::nan("");
  EXPECT_THROW(perception::validate(c, "cam"), InvalidArgument);
}

struct FrontSeenMug {
  Eigen::Vector3d centre{0.5, 0.0, 0.0};
  DepthCamera front = DepthCamera::look_at({1.3, 0.0, 0.4}, {0.5, 0.0, 0.05});  // at bearing 0 from the mug
  Eigen::Matrix3Xd cloud = half_seen_mug(centre, 0.0, std::numbers::pi);      // the handle at the back: unseen
  std::vector<collision::Box> table{{se3::make_pose(Eigen::Matrix3d::Identity(), {0.5, 0.0, -0.05}), {0.6, 0.6, 0.05}}};
  Eigen::AlignedBox3d region{Eigen::Vector3d(0.2, -0.3, -0.02), Eigen::Vector3d(0.8, 0.3, 0.3)};
  perception::VisibilityGrid grid() const {
    const std::vector<const Eigen::Matrix3Xd*> clouds{&cloud};
    return perception::VisibilityGrid(region, std::vector<DepthCamera>{front}, clouds, table);
  }
};

TEST(VisibilityGrid, ClassifiesSurfaceFreeHiddenAndSolid) {
  const FrontSeenMug scene;
  const auto grid = scene.grid();
  using perception::Visibility;
  EXPECT_EQ(grid.at(Eigen::Vector3d(0.54, 0.0, 0.05)), Visibility::kSurface);  // the seen wall
  EXPECT_EQ(grid.at(Eigen::Vector3d(0.62, 0.0, 0.05)), Visibility::kFree);     // between camera and wall
  EXPECT_EQ(grid.at(Eigen::Vector3d(0.40, 0.0, 0.05)), Visibility::kUnknown);  // behind the mug
  EXPECT_EQ(grid.at(Eigen::Vector3d(0.50, 0.0, -0.01)), Visibility::kSolid);   // inside the table
  EXPECT_EQ(grid.at(Eigen::Vector3d(0.50, 0.25, 0.05)), Visibility::kFree);    // beside it, in view
  // A second camera behind the mug sees the space there.
  const std::vector<const Eigen::Matrix3Xd*> clouds{&scene.cloud};
  const std::vector<DepthCamera> both{scene.front, DepthCamera::look_at({-0.3, 0.0, 0.4}, {0.5, 0.0, 0.05})};
  const perception::VisibilityGrid seen_twice(scene.region, both, clouds, scene.table);
  EXPECT_EQ(seen_twice.at(Eigen::Vector3d(0.40, 0.0, 0.05)), Visibility::kFree);
  const auto mask = scene.grid().neighbourhood(scene.cloud, 0.03);
  EXPECT_GT(grid.unknown_fraction(mask), seen_twice.unknown_fraction(mask) + 0.1);
}

TEST(ViewSelection, PrefersTheViewThatSeesTheHiddenHandle) {
  const FrontSeenMug scene;
  const auto grid = scene.grid();
  const auto mask = grid.neighbourhood(scene.cloud, 0.05);
  DepthCamera wrist;
  wrist.width = 96;
  wrist.height = 60;
  wrist.vertical_fov = 1.0;
  wrist.max_range = 0.7;
  const auto views = perception::rank_views(grid, mask, scene.centre + Eigen::Vector3d(0, 0, 0.05), wrist);
  ASSERT_FALSE(views.empty());
  // The best view looks from behind (the handle's side, bearing pi); the view from the front sees what is known.
  EXPECT_GT(std::cos(views.front().azimuth - std::numbers::pi), 0.5) << "best azimuth " << views.front().azimuth;
  std::size_t front_gain = 0, back_gain = 0;
  for (const auto& v : views) {
    if (std::abs(v.azimuth) < 1e-9 && v.distance == views.front().distance && v.elevation == views.front().elevation)
      front_gain = v.gain;
    if (std::abs(v.azimuth - std::numbers::pi) < 1e-9 && v.distance == views.front().distance &&
        v.elevation == views.front().elevation)
      back_gain = v.gain;
  }
  EXPECT_GT(2 * back_gain, 3 * front_gain);  // the front view still looks over the rim into the unseen inside
}

TEST(CloudFusion, KeepsObservedPointsAndEvensDensity) {
  Rng rng(3);
  Eigen::Matrix3Xd sparse(3, 10), dense(3, 1000);
  for (int i = 0; i < 10; ++i) sparse.col(i) = Eigen::Vector3d(0.02 * i, 0.0, 0.0);
  for (int i = 0; i < 1000; ++i) dense.col(i) = Eigen::Vector3d(0.0002 * i, 0.1, 0.0);  // 0.2 mm apart, 20 cm
  const auto fused = perception::fuse_clouds(sparse, dense, {0.006, 0}, rng);
  // Every sparse point survives (each alone in its voxel); the dense line keeps one point per 6 mm voxel.
  int on_sparse = 0;
  for (Eigen::Index k = 0; k < fused.cols(); ++k) on_sparse += std::abs(fused(1, k)) < 1e-12;
  EXPECT_EQ(on_sparse, 10);
  EXPECT_NEAR(static_cast<double>(fused.cols() - 10), 0.2 / 0.006, 2.0);
  for (Eigen::Index k = 0; k < fused.cols(); ++k) {  // every point is one of the inputs
    const bool from_sparse = std::abs(fused(1, k)) < 1e-12, from_dense = std::abs(fused(1, k) - 0.1) < 1e-12;
    EXPECT_TRUE(from_sparse || from_dense);
  }
  EXPECT_EQ(perception::fuse_clouds(sparse, dense, {0.0, 0}, rng).cols(), 1010);
  EXPECT_EQ(perception::fuse_clouds(sparse, dense, {0.0, 50}, rng).cols(), 50);
  Eigen::Matrix3Xd bad = sparse;
  bad(0, 3) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(perception::fuse_clouds(bad, dense, {}, rng), InvalidArgument);
}

// The look stage on a planar arm whose reach (0.9 m) cannot bring its camera near an object 3 m away: the look is
// skipped, and the log says why each view was.
TEST(Looks, AnUnreachableViewIsSkippedWithAReason) {
  const robot::PlanarArm<3> arm({0.3, 0.3, 0.3});
  policy::Observation observation;
  observation.clouds["far_mug"] = half_seen_mug({3.0, 0.0, 0.0}, 0.0, std::numbers::pi);
  observation.categories["far_mug"] = "mug";
  const DepthCamera fixed = DepthCamera::look_at({3.8, 0.0, 0.4}, {3.0, 0.0, 0.05});
  policy::WristCamera wrist;
  wrist.camera.width = 64;
  wrist.camera.height = 40;
  wrist.camera.max_range = 0.7;
  int observed = 0;
  auto observe = [&](const DepthCamera&, int) {
    ++observed;
    return std::map<std::string, Eigen::Matrix3Xd>{};
  };
  policy::LookSettings settings;
  settings.max_view_attempts = 2;
  settings.rrt.time_limit_s = 0.05;
  const auto result = policy::gather_views(arm, robot::PlanarArm<3>::Configuration::Zero(), observation, {fixed}, {"far_mug"},
                                           wrist, observe, settings);
  EXPECT_TRUE(result.looks.empty());
  EXPECT_EQ(observed, 0);
  EXPECT_TRUE(result.segments.empty());
  std::string log;
  for (const auto& line : result.log) log += line + "\n";
  EXPECT_NE(log.find("look 1: 'far_mug' is not seen well enough"), std::string::npos) << log;
  EXPECT_NE(log.find("skipped view at azimuth"), std::string::npos) << log;
  EXPECT_NE(log.find("no valid configuration reaches the tool pose"), std::string::npos) << log;
  EXPECT_NE(log.find("no look at 'far_mug': none of the 2 best views can be reached"), std::string::npos) << log;
}

TEST(Looks, SettingsAreValidated) {
  policy::LookSettings s;
  s.unknown_fraction_to_look = 1.5;
  EXPECT_THROW(policy::validate(s, "looks"), InvalidArgument);
  s = {};
  s.views.azimuths = 0;
  EXPECT_THROW(policy::validate(s, "looks"), InvalidArgument);
  s = {};
  s.fusion.voxel_size = -1.0;
  EXPECT_THROW(policy::validate(s, "looks"), InvalidArgument);
}

}  // namespace
}  // namespace nodtamp
