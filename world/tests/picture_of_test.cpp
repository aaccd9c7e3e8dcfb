// world::picture_of fills the arm key frames: the Panda at the start and at each gripper event, as polylines through
// its link origins ending at the tool, and the page and the SVG of such a picture carry them.
#include <gtest/gtest.h>

#include "nodtamp/viz/plan_html.hpp"
#include "nodtamp/world/run_policy.hpp"

namespace {

using namespace nodtamp;
using Q = robot::PandaArm::Configuration;
using Segment = policy::PlanSegment<Q>;

TEST(PictureOf, ArmKeyFramesAtTheStartAndAtEveryGripperEvent) {
  const world::Task task = world::make_task(world::TaskKind::kMugPicking, 1);
  world::TrialResult<Q> trial;
  Q grasp_q = task.scene.start, lift_q = task.scene.start;
  grasp_q[0] += 0.3;
  grasp_q[3] += 0.2;
  lift_q[0] += 0.3;
  lift_q[1] -= 0.1;
  trial.clouds = world::observe(task.scene.world, world::ObservationSettings{});
  trial.plan.success = true;
  trial.plan.segments.push_back({Segment::Kind::kMotion, {task.scene.start, grasp_q}, {}, "grasp", "mug", 0.0});
  trial.plan.segments.push_back({Segment::Kind::kCloseGripper, {}, {}, "grasp", "mug", 0.0});
  trial.plan.segments.push_back({Segment::Kind::kInterpolation, {grasp_q, lift_q}, {}, "lift", "mug", 0.0});
  trial.plan.segments.push_back({Segment::Kind::kOpenGripper, {}, {}, "place", "mug", 0.0});
  trial.success = true;
  trial.reason = "all goals hold";
  const viz::PlanPicture pic = world::picture_of(task, trial, "test");

  const robot::PandaArm arm;
  ASSERT_EQ(pic.arm_key_frames.size(), 3u);  // start, close, open
  const Q expected[3] = {task.scene.start, grasp_q, lift_q};
  for (int k = 0; k < 3; ++k) {
    const auto& polyline = pic.arm_key_frames[k];
    ASSERT_EQ(polyline.size(), 10u);  // base, link1..link7, hand, TCP
    std::array<se3::Pose, robot::PandaArm::kNumLinks> frames;
    arm.link_poses(expected[k], frames);
    for (int link = 0; link <= robot::PandaArm::kHand; ++link)
      EXPECT_LT((polyline[link] - frames[link].translation()).norm(), 1e-12) << "frame " << k << " link " << link;
    EXPECT_LT((polyline.back() - arm.tool_pose(expected[k]).translation()).norm(), 1e-12);
    EXPECT_LT((polyline.back() - frames[robot::PandaArm::kHand].translation()).norm(), 0.11);  // the TCP is 0.1034 m out
  }
  ASSERT_EQ(pic.key_frames.size(), 2u);
  EXPECT_LT((pic.key_frames[0] - pic.arm_key_frames[1].back()).norm(), 1e-12);  // grasp point = the arm's tool
  EXPECT_LT((pic.key_frames[1] - pic.arm_key_frames[2].back()).norm(), 1e-12);
  EXPECT_FALSE(pic.failure.has_value());

  const std::string html = viz::render_html(pic);
  EXPECT_NE(html.find("arms: [\n    ["), std::string::npos);
  EXPECT_FALSE(pic.clouds.empty());
  EXPECT_FALSE(pic.outlines.empty());  // the true meshes of the mug (the table is left out)
  for (const auto& [name, cloud] : pic.clouds)
    EXPECT_NE(html.find("{name: \"" + name + "\""), std::string::npos) << name;
}

TEST(PictureOf, FailedTrialMarksWhereItStopped) {
  const world::Task task = world::make_task(world::TaskKind::kMugPicking, 2);
  world::TrialResult<Q> trial;
  trial.success = false;
  trial.reason = "collision: left finger with 'mug'";
  trial.final_tool_position = Eigen::Vector3d(0.5, 0.1, 0.2);
  const viz::PlanPicture pic = world::picture_of(task, trial, "test");
  ASSERT_TRUE(pic.failure.has_value());
  EXPECT_LT((*pic.failure - trial.final_tool_position).norm(), 1e-12);
  EXPECT_EQ(pic.failure_text, trial.reason);
  EXPECT_EQ(pic.arm_key_frames.size(), 1u);  // only the start: no plan
  EXPECT_NE(viz::render_html(pic).find("failureText: \"collision: left finger with 'mug'\""), std::string::npos);
}

}  // namespace
