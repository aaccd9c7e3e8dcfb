// Stage 2 of plan_task, the observed scene, on a constructed Observation (a box-shaped object resting on the table
// plane, a bin wall nearby and a shelf far away as fixtures with poses, the table as a known box): which clouds are
// encoded, the input checks, the lazily estimated sensor noise, the resting-base completion, the planning scene
// and the grasp obstacles. No world.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "policy_test_support.hpp"
#include "nodtamp/collision/cloud_noise.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/policy/cloud_completion.hpp"
#include "nodtamp/policy/grasp_closure.hpp"
#include "nodtamp/policy/observed_scene.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/se3/se3.hpp"

namespace {

using namespace nodtamp;
using Field = descriptor::AnalyticField;
using policy::ObservedScene;
using policy::ObservedSceneSettings;

se3::Pose translation(double x, double y, double z) {
  return se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x, y, z));
}

/// The side walls and top of a box of half extents h standing on z = 0 at (x, y), as cameras above it see it: no
/// bottom face, and the wall facing -y seen only from `hidden_below` up.
descriptor::Points seen_box(const Eigen::Vector2d& at, const Eigen::Vector3d& h, double hidden_below, int n,
                            std::uint64_t seed) {
  Rng rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  descriptor::Points p(3, n);
  int k = 0;
  while (k < n) {
    Eigen::Vector3d q(u(rng) * h.x(), u(rng) * h.y(), h.z() * (1.0 + u(rng)));
    const int face = static_cast<int>(5.0 * 0.5 * (u(rng) + 1.0));  // +-x, +-y walls, top
    if (face == 0) q.x() = h.x();
    if (face == 1) q.x() = -h.x();
    if (face == 2) q.y() = h.y();
    if (face >= 3 && face < 4) q.y() = -h.y();
    if (face >= 4) q.z() = 2.0 * h.z();
    if (face == 3 && q.z() < hidden_below) continue;
    p.col(k++) = q + Eigen::Vector3d(at.x(), at.y(), 0.0);
  }
  return p;
}

/// n points on the square [-half, half]^2 of the plane through `origin` with normal `normal_axis`, with Gaussian
/// noise of sigma on every coordinate.
descriptor::Points noisy_plane(const Eigen::Vector3d& origin, int normal_axis, double half, double sigma, int n,
                               std::uint64_t seed) {
  Rng rng(seed);
  std::uniform_real_distribution<double> u(-half, half);
  std::normal_distribution<double> g(0.0, sigma);
  descriptor::Points p(3, n);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d q(u(rng), u(rng), u(rng));
    q[normal_axis] = 0.0;
    p.col(i) = origin + q + Eigen::Vector3d(g(rng), g(rng), g(rng));
  }
  return p;
}

/// mug_a (a box, to move) on the table plane at (0.5, 0); a bin wall 12 cm beside it; a shelf 1.5 m away; a
/// non-goal object that is no fixture beside it; the table top as a box below.
policy::Observation make_observation() {
  policy::Observation o;
  o.clouds["mug_a"] = seen_box({0.5, 0.0}, {0.03, 0.025, 0.045}, 0.006, 3000, 1);
  o.clouds["bin"] = noisy_plane({0.62, 0.0, 0.1}, 0, 0.4, 0.0, 1500, 2);    // a wall normal to x, beside the mug
  o.clouds["shelf"] = noisy_plane({2.0, 0.0, 0.3}, 0, 0.2, 0.0, 800, 3);    // far away
  o.clouds["cup_z"] = seen_box({0.5, 0.15}, {0.02, 0.02, 0.04}, 0.0, 600, 4);  // movable, not in the goal
  o.categories = {{"mug_a", "mug"}, {"cup_z", "cup"}, {"bin", "bin"}, {"shelf", "shelf"}};
  o.fixtures = {{"bin", translation(0.62, 0.0, 0.0)}, {"shelf", translation(2.0, 0.0, 0.0)}};
  o.boxes.push_back({"table", collision::Box{translation(0.5, 0.0, -0.02), Eigen::Vector3d(0.4, 0.6, 0.0195)}});
  return o;
}

using test::invalid_argument_message;

using test::has;

/// Points of `cloud` at the height of its lowest point (to rounding).
int points_at_lowest(const descriptor::Points& cloud) {
  const double z_min = cloud.row(2).minCoeff();
  int n = 0;
  for (Eigen::Index i = 0; i < cloud.cols(); ++i) n += cloud(2, i) <= z_min + 1e-12;
  return n;
}

TEST(ObservedScene, ShapesExistForMovedObjectsOnlyAndObstaclesForEveryCloud) {
  const Field field;
  const policy::Observation observation = make_observation();
  const ObservedScene<Field> scene(observation, {"mug_a"}, field, {}, true, {});
  const auto expected = field.encode(observation.clouds.at("mug_a"));
  EXPECT_LT((scene.shape("mug_a").center() - expected.center()).norm(), 1e-12);
  EXPECT_NEAR(scene.shape("mug_a").scale(), expected.scale(), 1e-12);
  for (const char* other : {"bin", "shelf", "cup_z", "nothing"})
    EXPECT_THROW((void)scene.shape(other), std::out_of_range) << other;
  for (const auto& [name, cloud] : observation.clouds) {
    ASSERT_NE(scene.cloud(name), nullptr) << name;
    EXPECT_DOUBLE_EQ(scene.cloud(name)->radius(), ObservedSceneSettings{}.cloud_radius) << name;
  }
  // Two goal objects: both encoded.
  const ObservedScene<Field> both(observation, {"mug_a", "cup_z"}, field, {}, true, {});
  EXPECT_NO_THROW((void)both.shape("cup_z"));
  EXPECT_THROW((void)both.shape("bin"), std::out_of_range);
}

TEST(ObservedScene, BadObservationsAndSettingsThrowNamingWhatIsWrong) {
  const Field field;
  const policy::Observation good = make_observation();
  auto make = [&](const policy::Observation& o, const std::vector<std::string>& moved, const ObservedSceneSettings& s) {
    const ObservedScene<Field> scene(o, moved, field, s, true, {});
  };
  EXPECT_NO_THROW(make(good, {"mug_a"}, {}));
  std::string m = invalid_argument_message([&] { make(good, {"teapot"}, {}); });
  EXPECT_TRUE(has(m, "'teapot'") && has(m, "no observed cloud")) << m;
  policy::Observation empty = good;
  empty.clouds["mug_a"] = descriptor::Points(3, 0);
  m = invalid_argument_message([&] { make(empty, {"mug_a"}, {}); });
  EXPECT_TRUE(has(m, "'mug_a'") && has(m, "empty")) << m;
  // A fixture's cloud is checked too, moved or not.
  policy::Observation nan = good;
  nan.clouds["bin"](1, 17) = std::numeric_limits<double>::quiet_NaN();
  m = invalid_argument_message([&] { make(nan, {"mug_a"}, {}); });
  EXPECT_TRUE(has(m, "'bin'") && has(m, "NaN")) << m;
  policy::Observation inf = good;
  inf.clouds["mug_a"](2, 0) = std::numeric_limits<double>::infinity();
  m = invalid_argument_message([&] { make(inf, {"mug_a"}, {}); });
  EXPECT_TRUE(has(m, "'mug_a'") && has(m, "infinite")) << m;

  struct Bad {
    const char* field;
    std::function<void(ObservedSceneSettings&)> spoil;
  };
  const Bad bad[] = {
      {"cloud_radius", [](ObservedSceneSettings& s) { s.cloud_radius = 0.0; }},
      {"cloud_radius", [](ObservedSceneSettings& s) { s.cloud_radius = std::numeric_limits<double>::infinity(); }},
      {"noise_samples", [](ObservedSceneSettings& s) { s.noise_samples = 0; }},
      {"grasp_obstacle_margin", [](ObservedSceneSettings& s) { s.grasp_obstacle_margin = -0.01; }},
      {"grasp_obstacle_margin", [](ObservedSceneSettings& s) { s.grasp_obstacle_margin = std::nan(""); }},
      {"band", [](ObservedSceneSettings& s) { s.resting_base.band = -0.01; }},
      {"spacing", [](ObservedSceneSettings& s) { s.resting_base.spacing = 0.0; }},
      {"noise_estimate", [](ObservedSceneSettings& s) { s.noise_estimate.min_neighbours = 2; }},
      {"cloud_smoothing", [](ObservedSceneSettings& s) { s.cloud_smoothing.radius = -1.0; }},
  };
  for (const Bad& b : bad) {
    ObservedSceneSettings s;
    b.spoil(s);
    m = invalid_argument_message([&] { make(good, {"mug_a"}, s); });
    EXPECT_TRUE(has(m, b.field) && has(m, "ObservedSceneSettings")) << b.field << ": " << m;
  }
}

TEST(ObservedScene, NoiseIsNearTheTrueSigmaOfANoisyPlaneAndUnknownForOtherNames) {
  const Field field;
  // The 15 mm neighbourhood cuts the far tail of the noise along the normal: the estimate reads a little low
  // (0.7-1.1 sigma in collision/cloud_noise_test); asserted within 30% over 10 seeds and three sigmas.
  policy::Observation planes = make_observation();
  std::map<std::string, double> sigma_of;
  for (const double sigma : {0.001, 0.002, 0.003}) {
    for (std::uint64_t seed = 0; seed < 10; ++seed) {
      const std::string name = "plane_" + std::to_string(sigma_of.size());
      sigma_of[name] = sigma;
      // Side by side, 0.3 m apart: each plane's neighbourhoods see only its own points.
      planes.clouds[name] = noisy_plane({0.3 * static_cast<double>(sigma_of.size()), -1.0, 0.0}, 2, 0.1, sigma, 4000, 100 + seed);
    }
  }
  const ObservedScene<Field> noisy(planes, {"mug_a"}, field, {}, true, {});
  for (const auto& [name, sigma] : sigma_of) {
    const std::optional<double> estimate = noisy.noise(name);
    ASSERT_TRUE(estimate.has_value()) << name;
    EXPECT_NEAR(*estimate, sigma, 0.3 * sigma) << name << ": sigma " << sigma;
    EXPECT_EQ(noisy.noise(name), estimate) << "estimated once, then cached";
  }
  const policy::Observation o = make_observation();
  const ObservedScene<Field> scene(o, {"mug_a"}, field, {}, true, {});
  EXPECT_FALSE(scene.noise("nothing").has_value());
  EXPECT_FALSE(scene.noise("").has_value());
  EXPECT_FALSE(scene.noise("table").has_value()) << "a known box has no cloud, so no noise";
  // A noise-free plane reads (nearly) 0; the moved object's noise is that of its cloud as observed (not completed).
  ASSERT_TRUE(scene.noise("bin").has_value());
  EXPECT_LT(*scene.noise("bin"), 1e-9);
  const ObservedSceneSettings defaults;
  EXPECT_DOUBLE_EQ(*scene.noise("mug_a"), collision::estimate_cloud_noise(o.clouds.at("mug_a"), defaults.noise_estimate,
                                                                          "mug_a", defaults.noise_samples));
}

TEST(ObservedScene, RestingBaseCompletionAddsPointsBelowUprightObjectsToMoveOnly) {
  const Field field;
  const policy::Observation o = make_observation();
  const descriptor::Points& seen = o.clouds.at("mug_a");
  const double z_min = seen.row(2).minCoeff();
  ASSERT_LT(z_min, 0.002) << "the three fully seen walls reach down to the table";
  // The bottom edge of the wall facing -y, hidden below 6 mm: far from every observed point before the completion
  // (the mean over the edge of the distance to the nearest point).
  auto hidden_edge_gap = [&](const descriptor::Points& cloud) {
    double sum = 0.0;
    for (int k = 0; k <= 10; ++k) {
      const Eigen::Vector3d edge(0.5 - 0.025 + 0.05 * k / 10.0, -0.025, 0.0);
      sum += (cloud.colwise() - edge).colwise().norm().minCoeff();
    }
    return sum / 11.0;
  };
  ASSERT_GT(hidden_edge_gap(seen), 0.005);
  for (const bool upright : {true, false}) {
    for (const double band : {0.0, 0.01}) {
      ObservedSceneSettings s;
      s.resting_base.band = band;
      const ObservedScene<Field> scene(o, {"mug_a"}, field, s, upright, {});
      const descriptor::Points& obstacle = scene.cloud("mug_a")->points();
      const bool completes = upright && band > 0.0;
      if (completes) {
        EXPECT_GT(obstacle.cols(), seen.cols());
        // Every added point lies in the plane of the lowest observed point, under an observed point of the band.
        EXPECT_EQ(obstacle.cols() - seen.cols(), points_at_lowest(obstacle) - points_at_lowest(seen));
        EXPECT_DOUBLE_EQ(obstacle.row(2).minCoeff(), z_min);
        EXPECT_LT(hidden_edge_gap(obstacle), 0.5 * hidden_edge_gap(seen)) << "the hidden bottom edge is covered";
        EXPECT_EQ(obstacle.cols(), policy::complete_resting_base(seen, s.resting_base).cols());
      } else {
        EXPECT_EQ(obstacle.cols(), seen.cols()) << "upright " << upright << " band " << band;
      }
      // Fixtures and objects not to move are never completed.
      EXPECT_EQ(scene.cloud("cup_z")->points().cols(), o.clouds.at("cup_z").cols());
      EXPECT_EQ(scene.cloud("bin")->points().cols(), o.clouds.at("bin").cols());
      // The descriptor field sees the cloud as observed.
      EXPECT_NEAR(scene.shape("mug_a").scale(), field.encode(seen).scale(), 1e-12);
    }
  }
}

TEST(ObservedScene, ThePlanningSceneHoldsEveryCloudAndBox) {
  const Field field;
  const policy::Observation o = make_observation();
  const ObservedScene<Field> observed(o, {"mug_a"}, field, {}, true, {});
  const collision::Scene<robot::PandaArm> scene = observed.planning_scene(robot::PandaArm{});
  for (const auto& [name, cloud] : o.clouds) {
    EXPECT_TRUE(scene.contains(name)) << name;
    EXPECT_EQ(scene.cloud(name), observed.cloud(name).get()) << name << ": the scene shares the observed obstacle";
  }
  for (const auto& [name, box] : o.boxes) EXPECT_TRUE(scene.contains(name)) << name;
  EXPECT_EQ(scene.obstacle_names().size(), o.clouds.size() + o.boxes.size());
  EXPECT_FALSE(scene.contains("nothing"));
  // Each scene is its own: removing an obstacle from one leaves the next one whole.
  collision::Scene<robot::PandaArm> first = observed.planning_scene(robot::PandaArm{});
  ASSERT_TRUE(first.remove("mug_a"));
  EXPECT_TRUE(observed.planning_scene(robot::PandaArm{}).contains("mug_a"));
}

TEST(ObservedScene, GraspObstaclesListNearFixturesOnlyWhenKeptClear) {
  const Field field;
  const policy::Observation o = make_observation();
  policy::GraspClosureSettings off;
  off.keep_obstacles_clear = false;
  const ObservedScene<Field> without(o, {"mug_a"}, field, {}, true, off);
  EXPECT_EQ(without.grasp_obstacles("mug_a"), nullptr);

  ObservedSceneSettings s;
  const ObservedScene<Field> with(o, {"mug_a"}, field, s, true, {});
  EXPECT_EQ(with.grasp_obstacles("bin"), nullptr) << "fixtures are not grasped";
  EXPECT_EQ(with.grasp_obstacles("cup_z"), nullptr) << "not a goal object";
  EXPECT_EQ(with.grasp_obstacles("nothing"), nullptr);
  const policy::GraspObstacles* obstacles = with.grasp_obstacles("mug_a");
  ASSERT_NE(obstacles, nullptr);
  // Exactly the bin's points within the margin of the mug's bounding box: none of the far shelf, none of cup_z
  // (movable: a plan may move it first) and none of the mug itself.
  const descriptor::Points& mug = o.clouds.at("mug_a");
  const Eigen::Vector3d lo = mug.rowwise().minCoeff().array() - s.grasp_obstacle_margin;
  const Eigen::Vector3d hi = mug.rowwise().maxCoeff().array() + s.grasp_obstacle_margin;
  auto inside = [&](const Eigen::Vector3d& p) { return (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all(); };
  int near_bin = 0;
  for (Eigen::Index i = 0; i < o.clouds.at("bin").cols(); ++i) near_bin += inside(o.clouds.at("bin").col(i));
  ASSERT_GT(near_bin, 0);
  ASSERT_LT(near_bin, o.clouds.at("bin").cols()) << "the margin cuts the bin wall";
  EXPECT_EQ(obstacles->points.cols(), near_bin);
  auto distance_to = [](const descriptor::Points& cloud, const Eigen::Vector3d& p) {
    return (cloud.colwise() - p).colwise().norm().minCoeff();
  };
  for (Eigen::Index i = 0; i < obstacles->points.cols(); ++i) {
    const Eigen::Vector3d p = obstacles->points.col(i);
    EXPECT_TRUE(inside(p));
    EXPECT_EQ(distance_to(o.clouds.at("bin"), p), 0.0) << "point " << i << " is not one of the bin's";
  }
  ASSERT_EQ(obstacles->boxes.size(), 1u);
  EXPECT_TRUE(obstacles->boxes[0].world_T_box.isApprox(o.boxes[0].second.world_T_box));
  // A margin of 0 leaves the bin out (12 cm away), the boxes in.
  s.grasp_obstacle_margin = 0.0;
  const ObservedScene<Field> tight(o, {"mug_a"}, field, s, true, {});
  ASSERT_NE(tight.grasp_obstacles("mug_a"), nullptr);
  EXPECT_EQ(tight.grasp_obstacles("mug_a")->points.cols(), 0);
  EXPECT_EQ(tight.grasp_obstacles("mug_a")->boxes.size(), 1u);
  // Two goal objects: each keeps clear of the fixtures, not of the other.
  const ObservedScene<Field> two(o, {"mug_a", "cup_z"}, field, {}, true, {});
  ASSERT_NE(two.grasp_obstacles("cup_z"), nullptr);
  for (Eigen::Index i = 0; i < two.grasp_obstacles("mug_a")->points.cols(); ++i)
    EXPECT_GT(distance_to(o.clouds.at("cup_z"), two.grasp_obstacles("mug_a")->points.col(i)), 0.0);
}

}  // namespace
