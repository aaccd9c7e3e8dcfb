// The wrist camera in the reference world: its pose follows the hand, fused clouds lie on the true surface within
// the noise, a look at a mug seen from the front reveals its back, and plan_trial's looks lead the plan.
#include <gtest/gtest.h>

#include <numbers>

#include "nodtamp/world/run_policy.hpp"
#include "nodtamp/world/wrist_camera.hpp"

namespace nodtamp::world {
namespace {

World mug_on_table() {
  World w;
  w.add(make_table());
  w.add(make_mug("mug", reference_mug(0), upright_pose(0.55, 0.0, 0.0, std::numbers::pi)));  // handle away from +x
  return w;
}

TEST(WristCamera, PoseFollowsTheToolFrame) {
  const robot::PandaArm arm;
  const policy::WristCamera wrist = panda_wrist_camera();
  const auto q = robot::PandaArm::ready();
  const DepthCamera camera = wrist.at(arm.tool_pose(q));
  EXPECT_TRUE(camera.world_T_camera.isApprox(arm.tool_pose(q) * wrist.tool_T_camera, 1e-12));
  // It looks along the tool's approach axis.
  EXPECT_NEAR(camera.world_T_camera.linear().col(2).dot(arm.tool_pose(q).linear().col(2)), 1.0, 1e-12);
  perception::validate(wrist.camera, "panda wrist camera");
}

// Points within d of the mug's true surface: not deeper than d inside it, not farther than d outside.
double fraction_near_surface(const Body& mug, const Eigen::Matrix3Xd& points, double d) {
  int near = 0;
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    const Eigen::Vector3d p = points.col(k);
    near += mug.inside(p, -d) && !mug.inside(p, d);
  }
  return points.cols() ? static_cast<double>(near) / static_cast<double>(points.cols()) : 0.0;
}

TEST(WristCamera, FusedCloudsLieOnTheSurfaceWithinTheNoise) {
  const World w = mug_on_table();
  const Body& mug = w.body("mug");
  for (double sigma : {0.0, 0.003}) {
    ObservationSettings fixed;
    fixed.noise_sigma = sigma;
    fixed.cameras.resize(1);  // the front camera only
    fixed.seed = 11;
    const auto front = observe(w, fixed);
    ASSERT_EQ(front.size(), 1u);
    // The wrist camera 0.35 m behind the mug, looking at it.
    const DepthCamera camera = [] {
      DepthCamera c = DepthCamera::look_at({0.25, -0.1, 0.3}, {0.55, 0.0, 0.05}, Eigen::Vector3d::UnitZ(), 192, 120);
      const policy::WristCamera wrist = panda_wrist_camera();
      c.vertical_fov = wrist.camera.vertical_fov;
      c.min_range = wrist.camera.min_range;
      c.max_range = wrist.camera.max_range;
      return c;
    }();
    const auto back = observe_wrist_view(w, camera, fixed, 0);
    ASSERT_TRUE(back.count("mug"));
    Rng rng(5);
    const Eigen::Matrix3Xd fused = perception::fuse_clouds(front[0].world_points, back.at("mug"), {}, rng);
    EXPECT_GT(fused.cols(), front[0].world_points.cols() + 100) << "the wrist camera adds the back";
    if (sigma == 0.0) {
      EXPECT_EQ(fraction_near_surface(mug, fused, 3e-4), 1.0);
    } else {
      // The offset along the surface normal is Gaussian with sigma: 99.7% within 3 sigma.
      EXPECT_GT(fraction_near_surface(mug, fused, 3 * sigma), 0.97);
      EXPECT_LT(fraction_near_surface(mug, fused, 0.5 * sigma), 0.6) << "the noise is there";
    }
    // The fused cloud covers the back half, which the front camera alone does not.
    int back_points = 0;
    for (Eigen::Index k = 0; k < fused.cols(); ++k) back_points += fused(0, k) < 0.55 - 0.02;
    int front_back_points = 0;
    for (Eigen::Index k = 0; k < front[0].world_points.cols(); ++k) front_back_points += front[0].world_points(0, k) < 0.55 - 0.02;
    EXPECT_GT(back_points, 2 * front_back_points + 50);  // the front camera sees only the inside of the back wall
  }
}

TEST(WristCamera, PlanTrialLooksAtAPoorlySeenMugAndTheLooksLeadThePlan) {
  const descriptor::AnalyticField field;
  TrialSettings settings;
  settings.observation.cameras.resize(1);
  settings.observation.noise_sigma = 0.001;
  settings.wrist_camera.enabled = true;
  const auto library = policy::make_feature_library(
      field, skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", settings.observation, {},
                                        settings.wrist_camera));
  int trials_with_looks = 0, planned = 0;
  for (std::uint64_t seed = 1000; seed < 1004; ++seed) {
    const Task task = make_task(TaskKind::kMugPicking, seed);
    TrialSettings s = settings;
    s.observation.seed = seed;
    s.policy.seed = seed;
    const auto trial = plan_trial(task, field, library, s);
    if (trial.looks.empty()) continue;
    ++trials_with_looks;
    for (const auto& look : trial.looks) {
      EXPECT_EQ(look.object, task.goals.front().object);
      EXPECT_GT(look.points_after, look.points_before);
      EXPECT_LT(look.unknown_after, look.unknown_before);
      EXPECT_FALSE(look.why.empty());
    }
    bool logged = false;
    for (const auto& line : trial.plan.log) logged = logged || line.rfind("look 1: ", 0) == 0;
    EXPECT_TRUE(logged);
    if (!trial.plan.success) continue;
    ++planned;
    using Kind = policy::PlanSegment<robot::PandaArm::Configuration>::Kind;
    // motion to the view, look, (motion, look)..., then the task's plan from where the last look stood.
    ASSERT_GE(trial.plan.segments.size(), 2 * trial.looks.size() + 1);
    for (std::size_t i = 0; i < trial.looks.size(); ++i) {
      EXPECT_EQ(trial.plan.segments[2 * i].kind, Kind::kMotion);
      EXPECT_EQ(trial.plan.segments[2 * i + 1].kind, Kind::kLook);
      EXPECT_TRUE(trial.plan.segments[2 * i].path.back().isApprox(trial.plan.segments[2 * i + 1].path.front()));
    }
  }
  // A mug seen from the front camera alone always has its back unknown.
  EXPECT_EQ(trials_with_looks, 4);
  EXPECT_GE(planned, 2);
}

}  // namespace
}  // namespace nodtamp::world
