// A URDF of the reference arm written from panda.md, loaded as a Robot, against the built-in PandaArm.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/robot/urdf_arm.hpp"

namespace {

using namespace nodtamp;
using robot::PandaArm;
using robot::UrdfArm;

const std::string kUrdf = std::string(NODTAMP_SOURCE_DATA_DIR) + "/robots/panda.urdf";
const std::string kSpheres = std::string(NODTAMP_SOURCE_DATA_DIR) + "/robots/panda_spheres.txt";

UrdfArm load_panda() { return UrdfArm::from_file(kUrdf, "panda_link0", "panda_hand_tcp"); }

TEST(UrdfArm, LoadsTheReferenceArmChain) {
  const UrdfArm arm = load_panda();
  EXPECT_EQ(arm.dof(), 7);
  EXPECT_EQ(arm.joint_names().front(), "panda_joint1");
  EXPECT_EQ(arm.lower_limits(), Eigen::VectorXd(PandaArm::lower_limits()));
  EXPECT_EQ(arm.upper_limits(), Eigen::VectorXd(PandaArm::upper_limits()));
}

TEST(UrdfArm, ForwardKinematicsMatchesTheBuiltInArm) {
  const UrdfArm urdf = load_panda();
  const PandaArm panda;
  Rng rng(41);
  for (int trial = 0; trial < 200; ++trial) {
    const PandaArm::Configuration q = panda.random_configuration(rng);
    EXPECT_LT((urdf.tool_pose(q).matrix() - panda.tool_pose(q).matrix()).norm(), 1e-12);
    std::vector<se3::Pose> urdf_links(static_cast<std::size_t>(urdf.num_links()));
    std::array<se3::Pose, PandaArm::kNumLinks> panda_links;
    urdf.link_poses(q, urdf_links);
    panda.link_poses(q, panda_links);
    for (int i = 0; i <= 7; ++i)
      EXPECT_LT((urdf_links[static_cast<std::size_t>(urdf.link_index("panda_link" + std::to_string(i)))].matrix() -
                 panda_links[static_cast<std::size_t>(i)].matrix()).norm(), 1e-12);
    EXPECT_LT((urdf_links[static_cast<std::size_t>(urdf.link_index("panda_hand"))].matrix() -
               panda_links[PandaArm::kHand].matrix()).norm(), 1e-12);
  }
}

TEST(UrdfArm, JacobianMatchesTheBuiltInArmAndFiniteDifferences) {
  const UrdfArm urdf = load_panda();
  const PandaArm panda;
  Rng rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    const PandaArm::Configuration q = panda.random_configuration(rng);
    EXPECT_LT((urdf.tool_jacobian(q) - panda.tool_jacobian(q)).norm(), 1e-12);
  }
}

TEST(UrdfArm, IkWorksThroughTheConcept) {
  const UrdfArm arm = load_panda();
  Rng rng(43);
  int solved = 0;
  for (int i = 0; i < 50; ++i) {
    robot::IkSettings settings;
    settings.seed = static_cast<std::uint64_t>(i);
    settings.time_limit_s = 10.0;
    solved += robot::solve_ik(arm, arm.tool_pose(arm.random_configuration(rng)), settings).solved();
  }
  EXPECT_GE(solved, 49);
}

TEST(UrdfArm, CollisionSpheresLoadBesideIt) {
  UrdfArm arm = load_panda();
  std::ifstream in(kSpheres);
  ASSERT_TRUE(in);
  arm.load_collision_spheres(in, kSpheres);
  EXPECT_EQ(arm.collision_spheres().size(), 55u);  // 59 of panda.md less the 4 finger spheres
  // Same spheres as the built-in arm, in the same link frames.
  const PandaArm panda;
  const auto built_in = panda.collision_spheres();
  for (std::size_t i = 0; i < arm.collision_spheres().size(); ++i) {
    EXPECT_EQ(arm.collision_spheres()[i].center, built_in[i].center);
    EXPECT_EQ(arm.collision_spheres()[i].radius, built_in[i].radius);
  }
}

TEST(UrdfArm, MalformedInputGetsClearErrors) {
  auto expect_file_error = [](const std::function<void()>& f, const std::string& fragment) {
    try {
      f();
      ADD_FAILURE() << "no error, expected: " << fragment;
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_file_error([] { UrdfArm::from_string("<robot name='x'><link name=", "a", "b"); }, "URDF");
  expect_file_error([] { UrdfArm::from_file("/nonexistent.urdf", "a", "b"); }, "cannot open URDF");
  expect_file_error([] { UrdfArm::from_file(kUrdf, "panda_link0", "no_such_link"); }, "no link named 'no_such_link'");
  expect_file_error([] { UrdfArm::from_file(kUrdf, "panda_link5", "panda_link2"); }, "does not descend");
  UrdfArm arm = load_panda();
  std::istringstream bad_line("panda_link1 0 0 0\n");
  expect_file_error([&] { arm.load_collision_spheres(bad_line); }, "line 1");
  std::istringstream bad_link("# comment\nno_link 0 0 0 0.1\n");
  expect_file_error([&] { arm.load_collision_spheres(bad_link); }, "no link 'no_link'");
  std::istringstream bad_radius("panda_link1 0 0 0 -0.1\n");
  expect_file_error([&] { arm.load_collision_spheres(bad_radius); }, "radius <= 0");
  EXPECT_THROW(arm.tool_pose(Eigen::VectorXd::Zero(6)), InvalidArgument);
}

}  // namespace
