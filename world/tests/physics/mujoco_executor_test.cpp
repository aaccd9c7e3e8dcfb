// The MuJoCo model and executor on constructed scenes: kinematics against PandaArm, masses, a lift held for two
// seconds, a release into a bin, determinism, a blocked arm, a missed grasp, and bad input.
#include "nodtamp/world/physics/mujoco_executor.hpp"

#include <gtest/gtest.h>

#include <random>

#include "nodtamp/world/tasks.hpp"

namespace nodtamp::world::physics {
namespace {

using Configuration = robot::PandaArm::Configuration;

World table_with_mug(const MugParameters& mug, double x, double y) {
  World w;
  w.add(make_table());
  w.add(make_mug("mug", mug, upright_pose(x, y, 0.0, -0.5 * std::numbers::pi)));  // handle towards -y
  return w;
}

/// A rim grasp on the +x side of a mug standing at (x, y): tool z down, the fingers closing along world x.
se3::Pose rim_grasp(const MugParameters& m, double x, double y) {
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d::UnitY();
  R.col(1) = Eigen::Vector3d::UnitX();
  R.col(2) = -Eigen::Vector3d::UnitZ();
  return se3::make_pose(R, Eigen::Vector3d(x + m.top_radius - 0.5 * m.wall_thickness, y, m.height - 0.012));
}

se3::Pose raised(se3::Pose T, double dz) {
  T.translation().z() += dz;
  return T;
}

TEST(MujocoModel, LinkFramesAreThoseOfPandaArm) {
  const robot::PandaArm arm;
  const MujocoModel model = build_mujoco_model(table_with_mug(reference_mug(0), 0.5, 0.0), arm);
  std::unique_ptr<mjData, MjDataDeleter> data(mj_makeData(model.model.get()));
  Rng rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const Configuration q = arm.random_configuration(rng);
    for (int i = 0; i < 7; ++i) data->qpos[model.arm_qpos[static_cast<std::size_t>(i)]] = q[i];
    mj_forward(model.model.get(), data.get());
    std::array<se3::Pose, robot::PandaArm::kNumLinks> world_T_link;
    arm.link_poses(q, world_T_link);
    for (int link = 1; link <= 8; ++link) {
      const std::string name = link == 8 ? "hand" : "link" + std::to_string(link);
      const int body = mj_name2id(model.model.get(), mjOBJ_BODY, name.c_str());
      const Eigen::Map<const Eigen::Vector3d> p(data->xpos + 3 * body);
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(data->xmat + 9 * body);
      EXPECT_LT((p - world_T_link[static_cast<std::size_t>(link)].translation()).norm(), 1e-12) << name;
      EXPECT_LT((R - world_T_link[static_cast<std::size_t>(link)].linear()).norm(), 1e-12) << name;
    }
  }
}

TEST(MujocoModel, MugMassIsItsDensityTimesItsVolume) {
  const MugParameters m = reference_mug(4);
  const PhysicsModelSettings settings;
  const MujocoModel model = build_mujoco_model(table_with_mug(m, 0.5, 0.0), robot::PandaArm(), settings);
  // The exact volume by sampling the exact inside test (400k points: about 0.5 % error).
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r = std::max(m.bottom_radius, m.top_radius);
  const Eigen::Vector3d lo(-r, -r, 0.0), hi(mug_handle_outer_point(m).x() + m.handle_thickness, r, m.height);
  int inside = 0;
  const int n = 400000;
  for (int i = 0; i < n; ++i)
    inside += mug_inside(m, lo + (hi - lo).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng))));
  const double volume = (hi - lo).prod() * inside / n;
  const double mass = model.model->body_mass[model.body_of_world[1]];
  // The pieces overlap a little (the bottom inside the wall's foot, the handle's roots in the wall): a few percent.
  EXPECT_NEAR(mass / (settings.mug_density * volume), 1.0, 0.06);
  EXPECT_GT(mass, 0.1);
  EXPECT_LT(mass, 0.5);
}

/// Picks the mug up by its rim with the operational-space controller, lifts it 10 cm.
bool pick_and_lift(PhysicsExecutor& ex, const MugParameters& m, double x, double y) {
  const se3::Pose grasp = rim_grasp(m, x, y);
  return ex.move_to_pose(raised(grasp, 0.10)) && ex.move_to_pose(grasp) && ex.close_gripper() &&
         ex.move_to_pose(raised(grasp, 0.10), false);
}

TEST(PhysicsExecutor, MugLiftedTenCentimetresStaysInTheHandForTwoSeconds) {
  const MugParameters m = reference_mug(0);
  PhysicsExecutor ex(table_with_mug(m, 0.5, 0.0), robot::PandaArm(), robot::PandaArm::ready());
  ASSERT_TRUE(pick_and_lift(ex, m, 0.5, 0.0)) << ex.failure_message();
  const se3::Pose tool_T_mug = ex.tool_pose().inverse() * ex.world().body("mug").world_T_body;
  ASSERT_TRUE(ex.hold(2.0)) << ex.failure_message();
  ASSERT_TRUE(ex.held_object().has_value());
  EXPECT_EQ(*ex.held_object(), "mug");
  const World& w = ex.world();
  // Lifted by the commanded 10 cm less the move's tolerance (4 mm) and the grasp's give, and still in the hand.
  EXPECT_GT(w.body("mug").world_T_body.translation().z(), 0.085);
  const se3::Pose slip = tool_T_mug.inverse() * (ex.tool_pose().inverse() * w.body("mug").world_T_body);
  EXPECT_LT(slip.translation().norm(), 0.001) << "the mug slid in the hand during the two seconds";
  EXPECT_EQ(w.body("mug").resting, RestingState::kHeld);
  // The coupled fingers stay symmetric about the hand (with the equality's default softness they parted by 1.5 mm).
  EXPECT_NEAR(ex.data().qpos[ex.model().left_finger_qpos], ex.data().qpos[ex.model().right_finger_qpos], 2e-4);
  // The judge of the kinematic world agrees: lifted and held.
  std::string why;
  EXPECT_TRUE(mug_lifted(w, "mug", ex.held_object(), 0.05, &why)) << why;
}

TEST(PhysicsExecutor, MugReleasedOverABinComesToRestInIt) {
  const MugParameters m = reference_mug(0);
  World w = table_with_mug(m, 0.5, 0.0);
  w.add(make_bin("bin", BinParameters{}, se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5, 0.25, 0.0))));
  PhysicsExecutor ex(w, robot::PandaArm(), robot::PandaArm::ready());
  ASSERT_TRUE(pick_and_lift(ex, m, 0.5, 0.0)) << ex.failure_message();
  se3::Pose over_bin = raised(rim_grasp(m, 0.5, 0.25), 0.08);
  ASSERT_TRUE(ex.move_to_pose(over_bin, false)) << ex.failure_message();
  ASSERT_TRUE(ex.open_gripper()) << ex.failure_message();
  ASSERT_TRUE(ex.move_to_pose(raised(over_bin, 0.1), false)) << ex.failure_message();
  ASSERT_TRUE(ex.settle());
  const World& after = ex.world();
  EXPECT_FALSE(ex.held_object().has_value());
  EXPECT_EQ(after.body("mug").resting, RestingState::kResting);
  EXPECT_EQ(after.body("mug").support, "bin");
  std::string why;
  EXPECT_TRUE(mug_in(after, "mug", "bin", 0.2, &why)) << why;
}

TEST(PhysicsExecutor, TheSameCommandsGiveTheSameStateTwice) {
  const MugParameters m = reference_mug(2);
  std::vector<double> first;
  for (int run = 0; run < 2; ++run) {
    PhysicsExecutor ex(table_with_mug(m, 0.45, 0.1), robot::PandaArm(), robot::PandaArm::ready());
    ASSERT_TRUE(pick_and_lift(ex, m, 0.45, 0.1)) << ex.failure_message();
    std::vector<double> state(ex.data().qpos, ex.data().qpos + ex.model().model->nq);
    state.push_back(ex.simulated_time());
    if (run == 0) first = state;
    else EXPECT_EQ(state, first);  // bit for bit
  }
}

TEST(PhysicsExecutor, AnArmDrivenIntoAFixtureStopsWithACollision) {
  World w;
  w.add(make_table());
  w.add(make_box_body("post", Category::kBin, {Box{{0.15, 0.15, 0.2}, {0.3, 0.3, 1.0}}}, se3::Pose::Identity()));
  PhysicsExecutor ex(w, robot::PandaArm(), robot::PandaArm::ready());
  Configuration q = robot::PandaArm::ready();
  q[0] += 1.5;  // swings the hand through the post
  EXPECT_FALSE(ex.follow_joint_path({q}));
  EXPECT_EQ(ex.status(), ExecutionStatus::kCollision);
  EXPECT_NE(ex.failure_message().find("post"), std::string::npos) << ex.failure_message();
  EXPECT_FALSE(ex.close_gripper());  // every later command is refused
  // Without the post the same path runs.
  World free_world;
  free_world.add(make_table());
  PhysicsExecutor free_ex(free_world, robot::PandaArm(), robot::PandaArm::ready());
  EXPECT_TRUE(free_ex.follow_joint_path({q})) << free_ex.failure_message();
  EXPECT_LT((free_ex.configuration() - q).cwiseAbs().maxCoeff(), 0.005);
}

TEST(PhysicsExecutor, ClosingOnNothingIsAMissedGrasp) {
  PhysicsExecutor ex(table_with_mug(reference_mug(0), 0.5, 0.0), robot::PandaArm(), robot::PandaArm::ready());
  EXPECT_FALSE(ex.close_gripper());
  EXPECT_EQ(ex.status(), ExecutionStatus::kMissedGrasp);
  EXPECT_NE(ex.failure_message().find("left finger on nothing"), std::string::npos) << ex.failure_message();
}

TEST(PhysicsExecutor, BadInputIsNamed) {
  World w = table_with_mug(reference_mug(0), 0.5, 0.0);
  World nan_pose = w;
  nan_pose.body("mug").world_T_body.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(PhysicsExecutor(nan_pose, robot::PandaArm(), robot::PandaArm::ready()), InvalidArgument);
  World bad_mug = w;
  bad_mug.body("mug").mug->handle_radius = 0.08;  // a handle that does not fit between bottom and rim
  EXPECT_THROW(PhysicsExecutor(bad_mug, robot::PandaArm(), robot::PandaArm::ready()), InvalidArgument);
  PhysicsExecutorSettings bad;
  bad.model.timestep = 0.0;
  EXPECT_THROW(PhysicsExecutor(w, robot::PandaArm(), robot::PandaArm::ready(), bad), InvalidArgument);
  bad = {};
  bad.speed_scale = std::numeric_limits<double>::infinity();
  EXPECT_THROW(PhysicsExecutor(w, robot::PandaArm(), robot::PandaArm::ready(), bad), InvalidArgument);
  PhysicsExecutor ex(w, robot::PandaArm(), robot::PandaArm::ready());
  Configuration q = robot::PandaArm::ready();
  q[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ex.follow_joint_path({q}), InvalidArgument);
  se3::Pose target = ex.tool_pose();
  target.translation().y() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(ex.move_to_pose(target), InvalidArgument);
  EXPECT_THROW(ex.open_gripper(0.2), InvalidArgument);
}

}  // namespace
}  // namespace nodtamp::world::physics
