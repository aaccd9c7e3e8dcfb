// Segmentation, trimming, relative poses and the skill-library file format.
#include <gtest/gtest.h>

#include <sstream>

#include "nodtamp/skills/skill.hpp"
#include "nodtamp/skills/skill_library.hpp"

namespace {

using namespace nodtamp;
using skills::DemoStep;

// A pick-and-place: 10 transit, 80 grasp (close at step 80 of the demo), 20 transfer, 60 place (open at step 150).
skills::Demonstration synthetic_demo(const se3::Pose& world_T_bin) {
  skills::Demonstration demo;
  demo.name = "demo";
  Rng rng(3);
  const se3::Pose world_T_mug0 = se3::make_pose(so3::exp(Eigen::Vector3d(0, 0, 0.4)), Eigen::Vector3d(0.5, 0.1, 0));
  const se3::Pose mug_T_grasp = se3::make_pose(so3::exp(Eigen::Vector3d(M_PI, 0, 0)), Eigen::Vector3d(0.04, 0, 0.1));
  auto add = [&](const char* label, const char* frame, int n, double gripper, bool held, double lift) {
    for (int i = 0; i < n; ++i) {
      DemoStep s;
      s.label = label;
      s.object = "mug";
      s.frame = frame;
      s.gripper = gripper;
      se3::Pose world_T_mug = world_T_mug0;
      if (held) world_T_mug.translation() += Eigen::Vector3d(0.01 * (i + lift), 0, 0.05);
      s.world_T_frames["mug"] = world_T_mug;
      s.world_T_frames["bin"] = world_T_bin;
      s.world_T_ee_target = world_T_mug * mug_T_grasp;
      if (!held) s.world_T_ee_target.translation().z() += 0.002 * (n - i);  // approach from above
      demo.steps.push_back(s);
    }
  };
  add("transit", "ee", 10, 1.0, false, 0);
  add("grasp", "ee", 70, 1.0, false, 0);
  add("grasp", "ee", 10, 0.0, false, 0);  // same label: the close happens inside the segment, at demo step 80
  add("transfer", "bin", 20, 0.0, true, 0);
  add("place", "bin", 40, 0.0, true, 20);
  add("place", "bin", 20, 1.0, true, 60);  // release at demo step 150
  return demo;
}

TEST(Segmentation, CutsTrimsAndExpressesPosesRelativeToTheObject) {
  Rng rng(4);
  const se3::Pose world_T_bin = se3::random_pose(rng);
  const auto demo = synthetic_demo(world_T_bin);
  descriptor::Points cloud = Eigen::Matrix3Xd::Random(3, 30);
  cloud = descriptor::place_points(demo.steps[0].world_T_frames.at("mug"), cloud);
  const auto skills = skills::segment(demo, {{"mug", cloud}}, {{"mug", "mug_category"}});
  ASSERT_EQ(skills.size(), 2u);
  EXPECT_EQ(skills[0].label, "grasp");
  EXPECT_EQ(skills[1].label, "place");
  EXPECT_TRUE(skills[0].grasps());
  EXPECT_FALSE(skills[1].grasps());
  EXPECT_EQ(skills[0].category, "mug_category");
  EXPECT_EQ(skills[0].size(), 50u);
  EXPECT_EQ(skills[1].size(), 50u);
  // The trimmed grasp window holds the close (open then closed commands), centred on it.
  EXPECT_EQ(std::count(skills[0].gripper.begin(), skills[0].gripper.end(), 0.0), 10);
  EXPECT_EQ(std::count(skills[1].gripper.begin(), skills[1].gripper.end(), 1.0), 20);
  // Grasp poses relative to the mug are the demonstrated ones; the place frame is the bin relative to the held mug.
  const se3::Pose world_T_mug_last = demo.steps[89].world_T_frames.at("mug");
  EXPECT_LT((skills[0].object_T_ee.back().matrix() -
             (se3::inverse(world_T_mug_last) * demo.steps[89].world_T_ee_target).matrix()).norm(), 1e-12);
  const se3::Pose world_T_mug_place = demo.steps.back().world_T_frames.at("mug");
  EXPECT_LT((skills[1].object_T_frame.back().matrix() - (se3::inverse(world_T_mug_place) * world_T_bin).matrix()).norm(),
            1e-12);
  // The cloud is stored in the object frame.
  const descriptor::Points back = descriptor::place_points(demo.steps[0].world_T_frames.at("mug"), skills[0].object_cloud);
  EXPECT_LT((back - cloud).norm(), 1e-12);
}

TEST(Segmentation, TrimZeroKeepsEverySegmentStep) {
  Rng rng(5);
  const auto demo = synthetic_demo(se3::random_pose(rng));
  const auto skills = skills::segment(demo, {{"mug", Eigen::Matrix3Xd::Random(3, 5)}}, {}, {.trim_steps = 0});
  ASSERT_EQ(skills.size(), 2u);
  EXPECT_EQ(skills[0].size(), 80u);
  EXPECT_EQ(skills[1].size(), 60u);
}

TEST(Segmentation, BadDemonstrationsGetClearErrors) {
  Rng rng(6);
  auto demo = synthetic_demo(se3::random_pose(rng));
  EXPECT_THROW(skills::segment(demo, {}), InvalidArgument);  // no cloud for the mug
  EXPECT_THROW(skills::segment(skills::Demonstration{}, {}), InvalidArgument);
  auto nan_demo = demo;
  nan_demo.steps[3].world_T_ee_target.translation().x() = std::nan("");
  EXPECT_THROW(skills::segment(nan_demo, {{"mug", Eigen::Matrix3Xd::Random(3, 5)}}), InvalidArgument);
  auto missing = demo;
  missing.steps[140].world_T_frames.erase("bin");
  try {
    skills::segment(missing, {{"mug", Eigen::Matrix3Xd::Random(3, 5)}});
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("no pose for frame 'bin'"), std::string::npos) << e.what();
  }
}

TEST(SkillLibrary, RoundTripsExactly) {
  Rng rng(7);
  const auto demo = synthetic_demo(se3::random_pose(rng));
  const auto original = skills::segment(demo, {{"mug", Eigen::Matrix3Xd::Random(3, 40)}});
  std::stringstream buffer;
  skills::write_skills(buffer, original);
  const auto loaded = skills::read_skills(buffer);
  ASSERT_EQ(loaded.size(), original.size());
  for (std::size_t k = 0; k < loaded.size(); ++k) {
    EXPECT_EQ(loaded[k].name, original[k].name);
    EXPECT_EQ(loaded[k].frame, original[k].frame);
    EXPECT_EQ(loaded[k].object_cloud, original[k].object_cloud);
    ASSERT_EQ(loaded[k].size(), original[k].size());
    for (std::size_t t = 0; t < loaded[k].size(); ++t) {
      EXPECT_LT((loaded[k].object_T_ee[t].matrix() - original[k].object_T_ee[t].matrix()).norm(), 1e-14);
      EXPECT_EQ(loaded[k].gripper[t], original[k].gripper[t]);
    }
  }
}

TEST(SkillLibrary, MalformedFilesGetClearErrors) {
  Rng rng(8);
  const auto demo = synthetic_demo(se3::random_pose(rng));
  std::stringstream buffer;
  skills::write_skills(buffer, skills::segment(demo, {{"mug", Eigen::Matrix3Xd::Random(3, 4)}}));
  const std::string good = buffer.str();
  auto expect_error = [](const std::string& text, const std::string& fragment) {
    std::stringstream in(text);
    try {
      skills::read_skills(in, "test");
      ADD_FAILURE() << "accepted: " << fragment;
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error(good.substr(0, good.size() / 2), "truncated");
  expect_error("nodtamp-skills 2\n", "unsupported version");
  expect_error("something else", "expected 'nodtamp-skills'");
  std::string nan_text = good;
  const std::size_t first_point = nan_text.find("cloud 4\n") + 8;
  nan_text.replace(first_point, nan_text.find(' ', first_point) - first_point, "nan");
  expect_error(nan_text, "not finite");
  std::string bad_number = good;
  bad_number.replace(bad_number.find("steps 50\n") + 9, 1, "x");
  expect_error(bad_number, "expected a number");
  expect_error("nodtamp-skills 1\nskills -3\n", "whole number");
  EXPECT_THROW(skills::load_skills("/nonexistent/skills.txt"), FileError);
}

}  // namespace
