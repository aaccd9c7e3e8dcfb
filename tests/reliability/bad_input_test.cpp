// The bad-input matrix (issue 9) over the public entry points that the part tests do not already cover: point
// clouds, poses, configurations, files (truncated and corrupted), planner settings. Every case asserts the
// exception type and that the message names the offending thing. docs/reliability.md has the table.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

#include "../descriptor/test_shapes.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/collision/sphere_cloud.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/neural/ndf_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/skills/demonstration_file.hpp"
#include "nodtamp/io/mesh.hpp"
#include "nodtamp/io/safetensors.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/robot/urdf_arm.hpp"
#include "nodtamp/skills/skill_library.hpp"

namespace {

using namespace nodtamp;
using ::testing::AllOf;
using ::testing::HasSubstr;
using robot::PandaArm;
using Q = PandaArm::Configuration;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// The message of the expected exception type E thrown by f; otherwise a text that no assertion matches.
template <class E>
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("<wrong exception type: ") + e.what() + ">";
  } catch (...) {
    return "<non-standard exception>";
  }
  return "<no exception>";
}
std::string invalid(const std::function<void()>& f) { return error_of<InvalidArgument>(f); }
std::string file_error(const std::function<void()>& f) { return error_of<FileError>(f); }

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
const std::filesystem::path kData = NODTAMP_SOURCE_DATA_DIR;

Eigen::Matrix3Xd cup(int n = 500) { return test::sample_cup({}, n, 7, 0.0005); }

// ---- point clouds ----------------------------------------------------------------------------------------------

TEST(BadInput, SphereCloudNamesTheBadPointAndAcceptsEmptyAndSinglePointClouds) {
  Eigen::Matrix3Xd points = cup(20);
  points(2, 4) = kInf;
  EXPECT_THAT(invalid([&] { collision::SphereCloud(points, 0.01, {}, "camera cloud"); }),
              AllOf(HasSubstr("camera cloud"), HasSubstr("point 4"), HasSubstr("NaN or infinite")));
  EXPECT_THAT(invalid([&] { collision::SphereCloud(cup(20), kNaN); }), HasSubstr("point radius"));
  // Empty: free space. One point: one sphere.
  const collision::SphereCloud empty(Eigen::Matrix3Xd(3, 0), 0.01);
  EXPECT_TRUE(empty.empty());
  const collision::SphereCloud one(Eigen::Matrix3Xd::Zero(3, 1), 0.01);
  EXPECT_EQ(one.size(), 1);
  // Points spread over 1e30 m must not overflow the grid (they are finite, so they are accepted).
  Eigen::Matrix3Xd spread = Eigen::Matrix3Xd::Zero(3, 2);
  spread(0, 1) = 1e30;
  collision::SphereCloudSettings small_grid;
  small_grid.max_cells = 4096;  // keeps the test fast: the grid's cells grow to cover the spread
  const collision::SphereCloud far(spread, 0.01, small_grid);  // found here: the grid counts used to overflow an int
  EXPECT_TRUE(far.collides(Eigen::Vector3d::Zero(), 0.001));
  EXPECT_FALSE(far.collides(Eigen::Vector3d(1.0, 0.0, 0.0), 0.001));
  spread(0, 0) = -1.7e308;
  spread(0, 1) = 1.7e308;
  EXPECT_THAT(invalid([&] { collision::SphereCloud(spread, 0.01, {}, "wide"); }),
              AllOf(HasSubstr("wide"), HasSubstr("largest finite distance")));
  EXPECT_THAT(invalid([&] { collision::SphereCloud(cup(20), 1e308); }), HasSubstr("no finite distance grid"));
  collision::SphereCloudSettings settings;
  settings.max_query_radius = kInf;
  EXPECT_THAT(invalid([&] { collision::SphereCloud(cup(20), 0.01, settings, "mug"); }),
              AllOf(HasSubstr("mug"), HasSubstr("max_query_radius")));
}

TEST(BadInput, SceneObstaclesNameThemselves) {
  collision::Scene<PandaArm> scene{PandaArm{}};
  Eigen::Matrix3Xd points = cup(30);
  points(0, 29) = -kInf;
  EXPECT_THAT(invalid([&] { scene.add_cloud("mug", points, 0.005); }),
              AllOf(HasSubstr("point cloud 'mug'"), HasSubstr("point 29")));
  EXPECT_FALSE(scene.contains("mug"));
  EXPECT_THAT(invalid([&] { scene.add_sphere("ball", Eigen::Vector3d(0, kNaN, 0), 0.1); }),
              AllOf(HasSubstr("sphere 'ball'"), HasSubstr("centre")));
  EXPECT_THAT(invalid([&] { scene.add_sphere("ball", Eigen::Vector3d::Zero(), -0.1); }),
              AllOf(HasSubstr("sphere 'ball'"), HasSubstr("radius")));
  se3::Pose nan_pose = se3::Pose::Identity();
  nan_pose.translation().z() = kNaN;
  EXPECT_THAT(invalid([&] { scene.add_box("table", nan_pose, Eigen::Vector3d::Constant(0.1)); }),
              AllOf(HasSubstr("box 'table'"), HasSubstr("pose")));
  EXPECT_THAT(invalid([&] { scene.add_box("table", se3::Pose::Identity(), Eigen::Vector3d(0.1, 0.0, 0.1)); }),
              AllOf(HasSubstr("box 'table'"), HasSubstr("half extents")));
  EXPECT_THAT(invalid([&] { scene.add_cloud("one", Eigen::Matrix3Xd::Zero(3, 1), 0.0); }),
              HasSubstr("point cloud 'one'"));
  EXPECT_NO_THROW(scene.add_cloud("one", Eigen::Matrix3Xd::Constant(3, 1, 2.0), 0.01));  // far from the arm
  EXPECT_TRUE(scene.valid(PandaArm::ready()));
}

TEST(BadInput, DescriptorEncodingRejectsNonFiniteAndTooSmallClouds) {
  const descriptor::AnalyticField field;
  Eigen::Matrix3Xd points = cup();
  points(1, 3) = kInf;
  EXPECT_THAT(invalid([&] { (void)field.encode(points); }), HasSubstr("NaN or infinite"));
  EXPECT_THAT(invalid([&] { (void)field.encode(Eigen::Matrix3Xd::Zero(3, 1)); }), HasSubstr("cloud"));
  const auto weights = kData / "models" / "ndf_mug_small.safetensors";
  if (!std::filesystem::exists(weights)) GTEST_SKIP() << weights << " is missing";
  const auto ndf = descriptor::neural::NdfField::load(weights);
  EXPECT_THAT(invalid([&] { (void)ndf.encode(points); }), HasSubstr("NDF field: point cloud"));
  EXPECT_THAT(invalid([&] { (void)ndf.encode(Eigen::Matrix3Xd::Zero(3, 1)); }),
              AllOf(HasSubstr("has 1 points"), HasSubstr("at least 20")));
  EXPECT_THAT(invalid([&] { (void)ndf.encode(Eigen::Matrix3Xd(3, 0)); }), HasSubstr("empty"));
}

TEST(BadInput, OptimizerNamesTheBadArgument) {
  const descriptor::AnalyticField field;
  const auto shape = field.encode(cup());
  const descriptor::Points X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), 50, 1);
  const descriptor::Features z = descriptor::features_at(field, shape, X, se3::Pose::Identity());
  descriptor::Points nan_X = X;
  nan_X(0, 7) = kNaN;
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, nan_X, z); }), HasSubstr("optimize: local_points"));
  descriptor::Features inf_z = z;
  inf_z(2, 3) = kInf;
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, X, inf_z); }), HasSubstr("optimize: target"));
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, X, descriptor::Features(z.rows(), 3)); }),
              HasSubstr("feature_dim x query count"));
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, descriptor::Points(3, 0), z); }),
              HasSubstr("query point set is empty"));
  se3::Pose nan_pose = se3::Pose::Identity();
  nan_pose.linear()(1, 1) = kNaN;
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, X, z, {}, nan_pose); }), HasSubstr("warm_start"));
  optimize::OptimizeSettings settings;
  settings.start_center = Eigen::Vector3d(kNaN, 0, 0);
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, X, z, settings); }), HasSubstr("start_center"));
  EXPECT_THAT(invalid([&] { (void)descriptor::features_at(field, shape, X, nan_pose); }), HasSubstr("world_T_local"));
}

// ---- planner and optimizer settings ----------------------------------------------------------------------------

TEST(BadInput, SettingsOutOfRangeAreRejectedByName) {
  const collision::Scene<PandaArm> scene{PandaArm{}};
  const PandaArm& arm = scene.robot();
  Q goal = PandaArm::ready();
  goal[0] += 0.3;
  const auto plan = [&](motion::RrtConnectSettings s) { motion::rrt_connect(arm, scene, PandaArm::ready(), goal, s); };
  motion::RrtConnectSettings rrt;
  rrt.time_limit_s = -1.0;
  EXPECT_THAT(invalid([&] { plan(rrt); }), HasSubstr("time_limit_s"));
  rrt.time_limit_s = kNaN;
  EXPECT_THAT(invalid([&] { plan(rrt); }), HasSubstr("time_limit_s"));
  rrt = {};
  rrt.max_iterations = 0;
  EXPECT_THAT(invalid([&] { plan(rrt); }), HasSubstr("max_iterations"));
  rrt = {};
  rrt.range = -0.1;
  EXPECT_THAT(invalid([&] { plan(rrt); }), HasSubstr("range"));
  rrt = {};
  rrt.edge_resolution = kInf;
  EXPECT_THAT(invalid([&] { plan(rrt); }), HasSubstr("edge_resolution"));

  const se3::Pose target = arm.tool_pose(goal);
  robot::IkSettings ik;
  ik.time_limit_s = -0.05;
  EXPECT_THAT(invalid([&] { robot::solve_ik(arm, target, ik); }), HasSubstr("IK time_limit_s"));
  ik = {};
  ik.max_restarts = 0;
  EXPECT_THAT(invalid([&] { robot::solve_ik(arm, target, ik); }), HasSubstr("max_restarts"));
  ik = {};
  ik.rotation_tolerance = kNaN;
  EXPECT_THAT(invalid([&] { robot::solve_ik(arm, target, ik); }), HasSubstr("tolerances"));

  motion::GoalSamplingSettings goals;
  goals.num_goals = 0;
  EXPECT_THAT(invalid([&] { motion::plan_to_pose(arm, scene, PandaArm::ready(), target, {}, goals); }),
              HasSubstr("num_goals"));

  const descriptor::AnalyticField field;
  const auto shape = field.encode(cup());
  const descriptor::Points X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), 20, 1);
  const descriptor::Features z = descriptor::features_at(field, shape, X, se3::Pose::Identity());
  optimize::OptimizeSettings opt;
  opt.time_limit_s = -1.0;
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, X, z, opt); }), HasSubstr("time_limit_s"));
  opt = {};
  opt.num_starts = 0;
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, X, z, opt); }), HasSubstr("no starts"));
  opt = {};
  opt.max_iterations = -1;
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, X, z, opt); }), HasSubstr("max_iterations"));
  opt = {};
  opt.refine_starts = 0;
  EXPECT_THAT(invalid([&] { optimize::optimize(field, shape, X, z, opt); }), HasSubstr("refine_starts"));
}

// ---- configurations: IK, FK, RRT, scene -----------------------------------------------------------------------

robot::UrdfArm urdf_panda() {
  return robot::UrdfArm::from_file((kData / "robots" / "panda.urdf").string(), "panda_link0", "panda_hand_tcp");
}

TEST(BadInput, ConfigurationsOfTheWrongSizeNaNOrOutsideTheLimits) {
  const PandaArm arm;
  const se3::Pose target = arm.tool_pose(PandaArm::ready());
  Q nan_q = PandaArm::ready();
  nan_q[4] = kNaN;
  EXPECT_THAT(invalid([&] { robot::solve_ik(arm, target, {}, nan_q); }),
              AllOf(HasSubstr("IK initial configuration"), HasSubstr("NaN")));
  Q outside = PandaArm::ready();
  outside[6] = 10.0;
  EXPECT_THAT(invalid([&] { robot::solve_ik(arm, target, {}, outside); }),
              AllOf(HasSubstr("IK initial configuration joint 6"), HasSubstr("limits")));

  // A robot with a run-time size (the URDF arm): wrong sizes into FK, the Jacobian, IK and the planner.
  const robot::UrdfArm urdf = urdf_panda();
  const Eigen::VectorXd six = Eigen::VectorXd::Zero(6);
  EXPECT_THAT(invalid([&] { (void)urdf.tool_pose(six); }), HasSubstr("has 6 joints, the arm has 7"));
  EXPECT_THAT(invalid([&] { (void)urdf.tool_jacobian(six); }), HasSubstr("has 6 joints, the arm has 7"));
  std::vector<se3::Pose> links(static_cast<std::size_t>(urdf.num_links()));
  EXPECT_THAT(invalid([&] { urdf.link_poses(six, links); }), HasSubstr("has 6 joints"));
  EXPECT_THAT(invalid([&] { robot::solve_ik(urdf, target, {}, std::optional<Eigen::VectorXd>(six)); }),
              AllOf(HasSubstr("IK initial configuration"), HasSubstr("6 joints")));
  const collision::JointLimitsChecker<Eigen::VectorXd> free_space{urdf.lower_limits(), urdf.upper_limits()};
  const Eigen::VectorXd start = Eigen::VectorXd(Q(PandaArm::ready()));
  EXPECT_THAT(invalid([&] { motion::rrt_connect(urdf, free_space, six, start); }),
              AllOf(HasSubstr("planner start"), HasSubstr("has 6 joints, the robot has 7")));
  EXPECT_THAT(invalid([&] { motion::rrt_connect(urdf, free_space, start, six); }),
              AllOf(HasSubstr("planner goal"), HasSubstr("has 6 joints")));
  EXPECT_THAT(invalid([&] { motion::rrt_connect(urdf, free_space, start, std::span<const Eigen::VectorXd>()); }),
              HasSubstr("at least one goal"));

  // NaN or out-of-limits goals are a result (kInvalidGoal), not an exception: they may come from IK or the user.
  const collision::Scene<PandaArm> scene{PandaArm{}};
  const auto r = motion::rrt_connect(arm, scene, PandaArm::ready(), nan_q);
  EXPECT_EQ(r.status, motion::PlanStatus::kInvalidGoal);
  EXPECT_THAT(r.message, AllOf(HasSubstr("goal"), HasSubstr("NaN")));
  const auto r2 = motion::rrt_connect(arm, scene, PandaArm::ready(), outside);
  EXPECT_EQ(r2.status, motion::PlanStatus::kInvalidGoal);
  EXPECT_THAT(r2.message, AllOf(HasSubstr("joint 6"), HasSubstr("outside its limits")));
  // The scene reads NaN as invalid, says why, and never reports it collision-free.
  EXPECT_FALSE(scene.valid(nan_q));
  ASSERT_TRUE(scene.first_contact(nan_q).has_value());
  EXPECT_THAT(scene.first_contact(nan_q)->describe(), HasSubstr("not finite"));
  collision::Scene<robot::UrdfArm> urdf_scene{urdf};
  EXPECT_THAT(invalid([&] { (void)urdf_scene.valid(six); }), HasSubstr("configuration has 6 joints"));
  EXPECT_THAT(invalid([&] { (void)scene.motion_valid(PandaArm::ready(), PandaArm::ready(), 0.0); }), HasSubstr("resolution"));
}

// ---- poses -----------------------------------------------------------------------------------------------------

TEST(BadInput, PosesWithNaNAreRejectedByName) {
  se3::Pose nan_pose = se3::Pose::Identity();
  nan_pose.translation().x() = kNaN;
  EXPECT_THAT(invalid([&] { (void)PandaArm{nan_pose}; }), HasSubstr("PandaArm base pose"));
  const std::string urdf_xml = read_text(kData / "robots" / "panda.urdf");
  EXPECT_THAT(invalid([&] { robot::UrdfArm::from_string(urdf_xml, "panda_link0", "panda_hand_tcp", nan_pose); }),
              HasSubstr("UrdfArm tip_T_tool"));
  EXPECT_THAT(invalid([&] { robot::solve_ik(PandaArm{}, nan_pose); }), HasSubstr("IK target pose"));
  const collision::Scene<PandaArm> scene{PandaArm{}};
  EXPECT_THAT(invalid([&] { motion::plan_to_pose(scene.robot(), scene, PandaArm::ready(), nan_pose); }),
              HasSubstr("goal tool pose"));
}

// ---- files: truncated and corrupted ----------------------------------------------------------------------------

TEST(BadInput, DemonstrationFilesTruncatedOrCorrupted) {
  const std::string text = read_text(kData / "demos" / "rim_grasp_to_bin.txt");
  ASSERT_FALSE(text.empty());
  const auto read = [](const std::string& s) {
    std::istringstream in(s);
    skills::read_demonstration(in, "demo.txt");
  };
  // Cut in the middle of the step lines.
  EXPECT_THAT(file_error([&] { read(text.substr(0, text.size() / 2)); }),
              AllOf(HasSubstr("demo.txt:"), HasSubstr("step")));
  // Cut after the header.
  EXPECT_THAT(file_error([&] { read(text.substr(0, text.find("steps"))); }),
              AllOf(HasSubstr("demo.txt:"), HasSubstr("truncated")));
  // A number corrupted into text, and one into inf.
  std::string corrupt = text;
  corrupt.replace(corrupt.find("rate_hz 20"), 10, "rate_hz 2x");
  EXPECT_THAT(file_error([&] { read(corrupt); }), AllOf(HasSubstr("demo.txt:3"), HasSubstr("'2x'")));
  corrupt = text;
  corrupt.replace(corrupt.find("rate_hz 20"), 10, "rate_hz inf");
  EXPECT_THAT(file_error([&] { read(corrupt); }), HasSubstr("not a finite number (rate_hz)"));
  // A line of vertical tabs only is blank (found by the fuzzer: it used to index an empty word list).
  std::string vt = text;
  vt.insert(vt.find("rate_hz"), "\v\f\n");
  EXPECT_NO_THROW(read(vt));
  EXPECT_THAT(file_error([] { skills::load_demonstration("/nonexistent/demo.txt"); }), HasSubstr("/nonexistent/demo.txt"));
}

TEST(BadInput, SkillLibrariesTruncatedOrCorrupted) {
  std::vector<skills::Skill> library(1);
  auto& s = library[0];
  s.name = "grasp_rim";
  s.label = "grasp";
  s.object = "mug";
  s.frame = "ee";
  s.category = "mug";
  s.object_cloud = cup(50);
  for (int t = 0; t < 4; ++t) {
    s.gripper.push_back(t < 2 ? 1.0 : 0.0);
    s.object_T_frame.push_back(se3::Pose::Identity());
    s.object_T_ee.push_back(se3::Pose::Identity());
  }
  std::stringstream out;
  skills::write_skills(out, library);
  const std::string text = out.str();
  const auto read = [](const std::string& t) {
    std::istringstream in(t);
    skills::read_skills(in, "'lib.txt'");
  };
  EXPECT_THAT(file_error([&] { read(text.substr(0, text.size() * 2 / 3)); }),
              AllOf(HasSubstr("skill library 'lib.txt'"), HasSubstr("truncated")));
  std::string corrupt = text;
  corrupt.replace(corrupt.find("cloud 50"), 8, "cloud 5e9");
  EXPECT_THAT(file_error([&] { read(corrupt); }), HasSubstr("cloud size must be a whole number in [0, 10000000]"));
  // A large count in a short file: an error, with nothing allocated up front.
  corrupt = text.substr(0, text.find("cloud 50")) + "cloud 9999999\n0 0 0\n";
  EXPECT_THAT(file_error([&] { read(corrupt); }), AllOf(HasSubstr("truncated"), HasSubstr("cloud point")));
  corrupt = text;
  corrupt.replace(corrupt.find("frame_demo ") + 11, 1, "nan ");
  EXPECT_THAT(file_error([&] { read(corrupt); }), HasSubstr("frame_demo pose is not finite"));
  EXPECT_THAT(file_error([] { skills::load_skills("/nonexistent/lib.txt"); }), HasSubstr("/nonexistent/lib.txt"));
}

TEST(BadInput, WeightFilesTruncatedOrCorrupted) {
  const auto path = kData / "models" / "ndf_mug_small.safetensors";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is missing";
  const std::string bytes = read_text(path);
  const auto load = [](const std::string& b) {
    std::vector<std::byte> v(b.size());
    std::memcpy(v.data(), b.data(), b.size());
    descriptor::neural::NdfWeights::from_safetensors(io::SafetensorsFile::parse(std::move(v), "w.safetensors"));
  };
  EXPECT_NO_THROW(load(bytes));
  EXPECT_THAT(file_error([&] { load(bytes.substr(0, bytes.size() - 100)); }), HasSubstr("w.safetensors"));
  EXPECT_THAT(file_error([&] { load(bytes.substr(0, 5)); }), HasSubstr("w.safetensors"));
  std::string corrupt = bytes;
  corrupt[20] = '\x01';  // inside the JSON header
  EXPECT_THAT(file_error([&] { load(corrupt); }), HasSubstr("w.safetensors"));
  // A valid safetensors file that is not an NDF: the missing parameter is named.
  io::SafetensorsWriter writer;
  const std::vector<float> w(6, 0.5f);
  writer.add<float>("encoder.conv_pos.map_to_feat.weight", {2, 3}, w);
  const auto image = writer.serialize();
  EXPECT_THAT(file_error([&] {
                descriptor::neural::NdfWeights::from_safetensors(io::SafetensorsFile::parse(image, "one.safetensors"));
              }),
              AllOf(HasSubstr("one.safetensors"), HasSubstr("encoder.")));
}

TEST(BadInput, UrdfFilesTruncatedOrCorrupted) {
  const std::string xml = read_text(kData / "robots" / "panda.urdf");
  const auto load = [](const std::string& text) {
    robot::UrdfArm::from_string(text, "panda_link0", "panda_hand_tcp", se3::Pose::Identity(), "'arm.urdf'");
  };
  EXPECT_NO_THROW(load(xml));
  EXPECT_THAT(file_error([&] { load(xml.substr(0, xml.size() / 2)); }), HasSubstr("URDF 'arm.urdf'"));
  // Found by the fuzzer: a joint from a link to itself (urdfdom leaked the model), an invalid UTF-8 byte at
  // the end (TinyXML read past the buffer).
  std::string loop = xml;
  loop.replace(loop.find("<parent link=\"panda_link2\"/>"), 28, "<parent link=\"panda_link3\"/>");
  EXPECT_THAT(file_error([&] { load(loop); }), AllOf(HasSubstr("panda_joint3"), HasSubstr("to itself")));
  std::string two_parents = xml;
  two_parents.replace(two_parents.find("<child link=\"panda_link3\"/>"), 27, "<child link=\"panda_link4\"/>");
  EXPECT_THAT(file_error([&] { load(two_parents); }), AllOf(HasSubstr("panda_link4"), HasSubstr("more than one")));
  EXPECT_THAT(file_error([&] { load(xml + "\xF0"); }), HasSubstr("not valid UTF-8"));
  const char with_nul[] = "<robot name=\"r\"><link name=\"a\"/>\0</robot>";
  EXPECT_THAT(file_error([&] { load(std::string(with_nul, sizeof with_nul - 1)); }), HasSubstr("NUL"));
  std::string no_limit = xml;
  const auto at = no_limit.find("<limit");
  no_limit.erase(at, no_limit.find("/>", at) + 2 - at);
  EXPECT_THAT(file_error([&] { load(no_limit); }),
              AllOf(HasSubstr("URDF 'arm.urdf'"), HasSubstr("panda_joint1"), HasSubstr("<limit>")));
  auto arm = urdf_panda();
  std::istringstream spheres("panda_link9 0 0 0 0.05\n");
  EXPECT_THAT(file_error([&] { arm.load_collision_spheres(spheres, "'s.txt'"); }),
              AllOf(HasSubstr("'s.txt' line 1"), HasSubstr("panda_link9")));
  EXPECT_THAT(file_error([] { robot::UrdfArm::from_file("/nonexistent/arm.urdf", "a", "b"); }),
              HasSubstr("/nonexistent/arm.urdf"));
}

TEST(BadInput, MeshFilesTruncatedOrCorrupted) {
  // Binary PLY whose vertex count would overflow the byte count (the message used to compute it in signed 64 bit).
  const std::string huge = "ply\nformat binary_little_endian 1.0\nelement vertex 4611686018427387904\n"
                           "property float x\nproperty float y\nproperty float z\nend_header\n" + std::string(24, '\0');
  EXPECT_THAT(file_error([&] { io::parse_ply_points(huge, "'huge.ply'"); }),
              AllOf(HasSubstr("'huge.ply'"), HasSubstr("truncated"), HasSubstr("4611686018427387904 vertices")));
  const std::string ascii = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                            "property float z\nend_header\n0 0 0\n1 0 0\n0 1";
  EXPECT_THAT(file_error([&] { io::parse_ply_points(ascii, "'cut.ply'"); }),
              AllOf(HasSubstr("'cut.ply'"), HasSubstr("vertex 2 of 3")));
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 -9\n";
  EXPECT_THAT(file_error([&] { io::parse_obj(obj, "'m.obj'"); }), AllOf(HasSubstr("'m.obj'"), HasSubstr("line 5")));
  std::string stl(84 + 50, '\0');
  stl[80] = 1;
  EXPECT_NO_THROW(io::parse_stl(stl));
  EXPECT_THAT(file_error([&] { io::parse_stl(stl.substr(0, 120), "'m.stl'"); }),
              AllOf(HasSubstr("'m.stl'"), HasSubstr("declares 1 triangles")));
}

}  // namespace
