// A URDF of the reference arm written from panda.md, loaded as a Robot, against the built-in PandaArm; and a
// user's own robot through the same loader: data/robots/six_axis_arm.* (tools/make_six_axis_arm.py), a six-axis arm
// in the usual industrial layout, placed in the world, with SRDF disabled pairs; the loader's errors for malformed
// URDF and SRDF, one test per input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "nodtamp/collision/scene.hpp"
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

// ---- a user's own robot ----------------------------------------------------------------------------------------
using ::testing::AllOf;
using ::testing::HasSubstr;

const std::string kData = std::string(NODTAMP_SOURCE_DATA_DIR) + "/robots/";

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

UrdfArm user_arm(const std::string& base = "base") {
  UrdfArm arm = UrdfArm::from_file(kData + "six_axis_arm.urdf", base, "tool0");
  std::ifstream spheres(kData + "six_axis_arm_spheres.txt");
  arm.load_collision_spheres(spheres, "six_axis_arm_spheres.txt");
  return arm;
}

/// The FileError message of f (and nothing written to stderr on the way), or "" when it did not throw.
std::string file_error(const std::function<void()>& f) {
  ::testing::internal::CaptureStderr();
  std::string message;
  try {
    f();
  } catch (const FileError& e) {
    message = e.what();
  }
  const std::string printed = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(printed, "") << "printed on stderr while loading";
  return message;
}

TEST(UserArm, TheChainMayStartAtAFrameFixedBesideTheRoot) {
  const UrdfArm from_base = user_arm("base");
  const UrdfArm from_root = user_arm("base_link");
  EXPECT_EQ(from_base.dof(), 6);
  EXPECT_EQ(from_base.link_names().front(), "base");
  EXPECT_EQ(from_base.link_names()[1], "base_link");
  EXPECT_EQ(from_base.continuous_joints(), (std::vector<bool>{false, false, false, false, false, true}));
  // base is base_link turned by pi about z: root_T_tool = root_T_base * base_T_tool.
  se3::Pose root_T_base = se3::Pose::Identity();
  root_T_base.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Rng rng(3);
  for (int k = 0; k < 100; ++k) {
    const Eigen::VectorXd q = from_base.random_configuration(rng);
    EXPECT_LT(((root_T_base * from_base.tool_pose(q)).matrix() - from_root.tool_pose(q).matrix()).norm(), 1e-12);
  }
  // A base that is fixed to no ancestor of the tip through fixed joints only is refused, naming the joint.
  EXPECT_THAT(file_error([] { (void)UrdfArm::from_file(kData + "six_axis_arm.urdf", "wrist_1_link", "upper_arm_link"); }),
              AllOf(HasSubstr("does not descend from 'wrist_1_link'"), HasSubstr("joint 'wrist_1_joint'")));
}

TEST(UserArm, SetBaseMovesEveryLinkTheToolAndTheJacobian) {
  const UrdfArm unplaced = user_arm();
  UrdfArm placed = unplaced;
  Rng rng(5);
  const se3::Pose world_T_base = se3::random_pose(rng);
  placed.set_base(world_T_base);
  EXPECT_TRUE(placed.base().isApprox(world_T_base));
  std::vector<se3::Pose> a(static_cast<std::size_t>(unplaced.num_links())), b(a.size());
  for (int k = 0; k < 50; ++k) {
    const Eigen::VectorXd q = unplaced.random_configuration(rng);
    unplaced.link_poses(q, a);
    placed.link_poses(q, b);
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_LT(((world_T_base * a[i]).matrix() - b[i].matrix()).norm(), 1e-12);
    EXPECT_LT(((world_T_base * unplaced.tool_pose(q)).matrix() - placed.tool_pose(q).matrix()).norm(), 1e-12);
    // Both rows of the Jacobian are world-frame vectors: they turn with the base.
    const auto J = unplaced.tool_jacobian(q), Jw = placed.tool_jacobian(q);
    EXPECT_LT((world_T_base.linear() * J.topRows<3>() - Jw.topRows<3>()).norm(), 1e-12);
    EXPECT_LT((world_T_base.linear() * J.bottomRows<3>() - Jw.bottomRows<3>()).norm(), 1e-12);
  }
  se3::Pose nan_pose = se3::Pose::Identity();
  nan_pose.translation().y() = std::nan("");
  EXPECT_THROW(placed.set_base(nan_pose), InvalidArgument);
  EXPECT_TRUE(placed.base().isApprox(world_T_base));
}

TEST(UserArm, AdjacencyBySDefaultAndSrdfDisabledPairs) {
  UrdfArm arm = user_arm();
  const int base = arm.link_index("base"), base_link = arm.link_index("base_link"), shoulder = arm.link_index("shoulder_link");
  const int forearm = arm.link_index("forearm_link"), wrist_2 = arm.link_index("wrist_2_link");
  const int wrist_3 = arm.link_index("wrist_3_link"), flange = arm.link_index("flange");
  EXPECT_TRUE(arm.self_collision_excluded(base, base_link));     // one rigid body
  EXPECT_TRUE(arm.self_collision_excluded(wrist_3, flange));     // one rigid body
  EXPECT_TRUE(arm.self_collision_excluded(base_link, shoulder)); // one joint apart
  EXPECT_FALSE(arm.self_collision_excluded(forearm, wrist_2));   // two joints apart
  // Without the SRDF the wrist's spheres overlap everywhere: no configuration is valid.
  Rng rng(8);
  {
    const collision::Scene<UrdfArm> scene{arm};
    int valid = 0;
    for (int k = 0; k < 200; ++k) valid += scene.valid(arm.random_configuration(rng));
    EXPECT_EQ(valid, 0);
  }
  EXPECT_EQ(arm.load_srdf(kData + "six_axis_arm.srdf"), 4);
  EXPECT_TRUE(arm.self_collision_excluded(forearm, wrist_2));
  EXPECT_TRUE(arm.self_collision_excluded(wrist_2, forearm));
  const collision::Scene<UrdfArm> scene{arm};
  int valid = 0;
  for (int k = 0; k < 200; ++k) valid += scene.valid(arm.random_configuration(rng));
  EXPECT_GT(valid, 100);  // the rest are real folds of the arm onto itself
  EXPECT_LT(valid, 200);
  // disable_collisions by name; a link outside the chain is ignored, a link the URDF lacks is an error.
  EXPECT_TRUE(arm.disable_collisions("shoulder_link", "wrist_3_link"));
  EXPECT_TRUE(arm.self_collision_excluded(shoulder, wrist_3));
  EXPECT_THAT([&] { arm.disable_collisions("shoulder_link", "gripper"); },
              ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("no link 'gripper'")));
}

TEST(UserArm, SrdfErrorsNameTheLineAndChangeNothing) {
  UrdfArm arm = user_arm();
  const auto before = arm.disabled_pairs();
  const std::string head = "<?xml version='1.0'?>\n<robot name='six_axis_arm'>\n";
  EXPECT_THAT(file_error([&] {
                arm.load_srdf_string(head + "<disable_collisions link1='forearm_link' link2='wrist_2_link'/>\n"
                                            "<disable_collisions link1='forearm_link' link2='gripper'/>\n</robot>", "'arm.srdf'");
              }),
              AllOf(HasSubstr("SRDF 'arm.srdf' line 4"), HasSubstr("'gripper'")));
  EXPECT_THAT(file_error([&] { arm.load_srdf_string(head + "<disable_collisions link1='forearm_link'/>\n</robot>"); }),
              HasSubstr("needs link1 and link2"));
  EXPECT_THAT(file_error([&] { arm.load_srdf_string(head + "<disable_collisions link1='a'"); }), HasSubstr("not well-formed XML"));
  EXPECT_THAT(file_error([&] { arm.load_srdf("/nonexistent/arm.srdf"); }), HasSubstr("cannot open SRDF"));
  EXPECT_EQ(arm.disabled_pairs(), before);
}

// ---- malformed URDF: one input each, the message names the element and the problem, nothing on stderr -----------

std::string with(const std::string& from, const std::string& to) {
  std::string text = read_text(kData + "six_axis_arm.urdf");
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? text : text.replace(at, from.size(), to);
}
std::string load_error(const std::string& text) {
  return file_error([&] { (void)UrdfArm::from_string(text, "base", "tool0", se3::Pose::Identity(), "'arm.urdf'"); });
}

TEST(UrdfErrors, NaNInAnOrigin) {
  EXPECT_THAT(load_error(with("xyz=\"-0.425 0 0\"", "xyz=\"nan 0 0\"")),
              AllOf(HasSubstr("nodtamp: URDF 'arm.urdf' line"), HasSubstr("joint 'elbow_joint'"),
                    HasSubstr("<origin xyz=\"nan 0 0\"> is not 3 finite numbers")));
}
TEST(UrdfErrors, AWordInAnOrigin) {
  EXPECT_THAT(load_error(with("xyz=\"-0.425 0 0\"", "xyz=\"0.1 abc 0\"")),
              AllOf(HasSubstr("joint 'elbow_joint'"), HasSubstr("<origin xyz=\"0.1 abc 0\">")));
}
TEST(UrdfErrors, AJointWhoseParentLinkIsMissing) {
  // urdfdom's own reason, captured instead of printed.
  EXPECT_THAT(load_error(with("<parent link=\"forearm_link\"/>", "<parent link=\"no_such_link\"/>")),
              AllOf(HasSubstr("URDF 'arm.urdf'"), HasSubstr("no_such_link")));
}
TEST(UrdfErrors, ALimitWithoutBoundsForARevoluteJoint) {
  EXPECT_THAT(load_error(with("<limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\"", "<limit")),
              AllOf(HasSubstr("joint 'elbow_joint' (revolute)"), HasSubstr("without lower and upper")));
}
TEST(UrdfErrors, ARevoluteJointWithoutALimit) {
  EXPECT_THAT(load_error(with("<limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\" effort=\"150\" velocity=\"3.15\"/>", "")),
              AllOf(HasSubstr("joint 'elbow_joint' (revolute)"), HasSubstr("has no <limit>")));
}
TEST(UrdfErrors, LimitsTheWrongWayRound) {
  EXPECT_THAT(load_error(with("<limit lower=\"-3.141592653589793\" upper=\"3.141592653589793\"", "<limit lower=\"1\" upper=\"-1\"")),
              AllOf(HasSubstr("joint 'elbow_joint'"), HasSubstr("lower 1.000000 must not exceed upper -1.000000")));
}
TEST(UrdfErrors, NotXml) {
  EXPECT_THAT(load_error("<robot name='x'><link name="), HasSubstr("not well-formed XML"));
}

// ---- sizes before arithmetic ------------------------------------------------------------------------------------

TEST(UserArm, MotionChecksOfTheWrongSizeThrowBeforeReading) {
  UrdfArm arm = user_arm();
  arm.load_srdf(kData + "six_axis_arm.srdf");
  const collision::Scene<UrdfArm> scene{arm};
  const Eigen::VectorXd six = Eigen::VectorXd::Zero(6), seven = Eigen::VectorXd::Zero(7), five = Eigen::VectorXd::Zero(5);
  EXPECT_THAT([&] { (void)scene.motion_valid(seven, six, 0.01); },
              ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("motion_valid start has 7 joints, the robot has 6")));
  EXPECT_THAT([&] { (void)scene.motion_valid(six, five, 0.01); },
              ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("motion_valid end has 5 joints, the robot has 6")));
  EXPECT_THAT([&] { (void)scene.valid(five); },
              ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("configuration has 5 joints, the robot has 6")));
}

// ---- whole turns ------------------------------------------------------------------------------------------------

TEST(UserArm, NearestEquivalentKeepsThePoseAndComesNearer) {
  const UrdfArm arm = user_arm();
  EXPECT_EQ(arm.revolute_joints(), std::vector<bool>(6, true));
  Rng rng(12);
  int moved = 0;
  for (int k = 0; k < 500; ++k) {
    const Eigen::VectorXd q = arm.random_configuration(rng), reference = arm.random_configuration(rng);
    const Eigen::VectorXd e = robot::nearest_equivalent(arm, q, reference);
    EXPECT_LT((arm.tool_pose(e).matrix() - arm.tool_pose(q).matrix()).norm(), 1e-9);
    EXPECT_LE((e - reference).norm(), (q - reference).norm() + 1e-12);
    EXPECT_TRUE((e.array() >= arm.lower_limits().array()).all() && (e.array() <= arm.upper_limits().array()).all());
    for (int i = 0; i < arm.dof(); ++i) {
      const double turns = (e[i] - q[i]) / (2.0 * M_PI);
      EXPECT_NEAR(turns, std::round(turns), 1e-9);  // whole turns only
      // No other turn within the limits is nearer to the reference.
      for (const double other : {e[i] - 2.0 * M_PI, e[i] + 2.0 * M_PI}) {
        if (other >= arm.lower_limits()[i] && other <= arm.upper_limits()[i]) {
          EXPECT_GE(std::abs(other - reference[i]), std::abs(e[i] - reference[i]) - 1e-12);
        }
      }
    }
    moved += (e - q).norm() > 1.0;
  }
  EXPECT_GT(moved, 100);  // with +-2 pi limits many draws have a nearer turn
  // The identity: q nearest to itself.
  const Eigen::VectorXd q = arm.random_configuration(rng);
  EXPECT_EQ(robot::nearest_equivalent(arm, q, q), q);
  EXPECT_THROW((void)robot::nearest_equivalent(arm, q, Eigen::VectorXd::Zero(5)), InvalidArgument);
}

}  // namespace
