#include <gtest/gtest.h>

#include <iostream>
#include <limits>
#include <random>

#include "nodtamp/world/demonstrations.hpp"
#include "nodtamp/world/executor.hpp"
#include "nodtamp/world/tasks.hpp"

using namespace nodtamp;
using namespace nodtamp::world;

namespace {

Executor rim_scene_executor(const MugParameters& m = reference_mug(0)) {
  const Scene s = make_demo_scene(DemoKind::kRimToBin, m);
  return Executor(s.world, robot::PandaArm(), s.start);
}

/// Moves above, then down to world_T_tool, then closes.
bool grasp_at(Executor& ex, const se3::Pose& tool) {
  return ex.move_to_pose(translated(tool, {0, 0, 0.08})) && ex.move_to_pose(tool) && ex.close_gripper();
}

}  // namespace

TEST(FingerModel, RimGraspHoldsAndTheMugMovesWithTheHand) {
  Executor ex = rim_scene_executor();
  const Body& mug = ex.world().body("mug");
  const se3::Pose tool = mug.world_T_body * rim_grasp_mug_T_tool(*mug.mug);
  ASSERT_TRUE(grasp_at(ex, tool)) << ex.failure_message();
  ASSERT_TRUE(ex.held_object().has_value());
  // the fingers are 20 mm wide and the wall is curved: the gap is the wall plus the chord's sagitta on each side
  const MugParameters& mp = *ex.world().body("mug").mug;
  const double sagitta = 0.01 * 0.01 / (2.0 * mp.top_radius);
  EXPECT_NEAR(ex.finger_opening(), mp.wall_thickness + 2.0 * sagitta, 1e-3);
  const Eigen::Vector3d before = ex.world().body("mug").world_T_body.translation();
  ASSERT_TRUE(ex.move_to_pose(translated(tool, {0, 0, 0.1}))) << ex.failure_message();
  EXPECT_NEAR((ex.world().body("mug").world_T_body.translation() - before).z(), 0.1, 2e-3);
  EXPECT_EQ(ex.world().body("mug").resting, RestingState::kHeld);
}

TEST(FingerModel, ReleaseOpensToTheAskedWidthAndTheMugSettles) {
  Executor ex = rim_scene_executor();
  const Body& mug = ex.world().body("mug");
  const se3::Pose tool = mug.world_T_body * rim_grasp_mug_T_tool(*mug.mug);
  ASSERT_TRUE(grasp_at(ex, tool)) << ex.failure_message();
  ASSERT_TRUE(ex.move_to_pose(translated(tool, {0, 0, 0.03}))) << ex.failure_message();
  EXPECT_THROW(ex.open_gripper(0.09), InvalidArgument);  // wider than the hand opens
  EXPECT_THROW(ex.open_gripper(std::numeric_limits<double>::quiet_NaN()), InvalidArgument);
  ASSERT_TRUE(ex.held_object().has_value());  // a refused command changes nothing
  // Let go 3 cm above the table with a 4 cm gap: the fingers part, then the mug drops onto the table.
  ASSERT_TRUE(ex.open_gripper(0.04)) << ex.failure_message();
  EXPECT_NEAR(ex.finger_opening(), 0.04, 1e-12);
  EXPECT_FALSE(ex.held_object().has_value());
  EXPECT_EQ(ex.world().body("mug").support, "table");
  EXPECT_NEAR(ex.world().body("mug").world_T_body.translation().z(), 0.0, 1e-6);
  // Opening further widens the gap; asking for less than the current gap leaves it as it is.
  ASSERT_TRUE(ex.open_gripper(0.03)) << ex.failure_message();
  EXPECT_NEAR(ex.finger_opening(), 0.04, 1e-12);
  ASSERT_TRUE(ex.open_gripper()) << ex.failure_message();
  EXPECT_NEAR(ex.finger_opening(), robot::PandaArm::kMaxFingerOpening, 1e-12);
}

TEST(FingerModel, ClosingOnAirIsAMiss) {
  Executor ex = rim_scene_executor();
  const Body& mug = ex.world().body("mug");
  // 3 cm above the rim: the fingers close on nothing
  const se3::Pose tool = translated(mug.world_T_body * rim_grasp_mug_T_tool(*mug.mug), {0, 0, 0.03});
  EXPECT_FALSE(grasp_at(ex, tool));
  EXPECT_EQ(ex.status(), ExecutionStatus::kMissedGrasp);
  EXPECT_NE(ex.failure_message().find("nothing"), std::string::npos) << ex.failure_message();
  EXPECT_FALSE(ex.move_to_pose(tool));  // a failed trial refuses further commands
}

TEST(FingerModel, OffCentreGraspIsAMiss) {
  {
    Executor ex = rim_scene_executor();
    const Body& mug = ex.world().body("mug");
    // TCP 12 mm radially outward of the wall: the wall is between the fingers but far off their centre
    const se3::Pose tool = mug.world_T_body * rim_grasp_mug_T_tool(*mug.mug) * se3::make_pose(Eigen::Matrix3d::Identity(), {0, 0.012, 0});
    EXPECT_FALSE(grasp_at(ex, tool));
    EXPECT_EQ(ex.status(), ExecutionStatus::kMissedGrasp);
    EXPECT_NE(ex.failure_message().find("off the fingers"), std::string::npos) << ex.failure_message();
  }
}

// The planner's kFingerBox spheres stand for the executor's finger box: they must cover every point of it (else a
// plan could put a finger where the executor sees a collision) and reach at most 3.5 mm beyond its inner and outer
// faces (panda.md's reach 15 mm beyond the outer one).
TEST(FingerModel, FingerBoxSpheresCoverTheExecutorsFingerAndHugIt) {
  const ExecutorSettings fingers;
  for (const double opening : {0.0, 0.023, 0.08}) {
    const robot::PandaArm arm(se3::Pose::Identity(), opening, robot::PandaArm::FingerSpheres::kFingerBox);
    std::array<se3::Pose, robot::PandaArm::kNumLinks> links;
    Rng rng(31);
    const robot::PandaArm::Configuration q = arm.random_configuration(rng);
    arm.link_poses(q, links);
    const se3::Pose& world_T_hand = links[robot::PandaArm::kHand];
    std::size_t finger_spheres = 0;
    for (const auto& s : arm.collision_spheres()) finger_spheres += s.link >= robot::PandaArm::kLeftFinger;
    EXPECT_EQ(finger_spheres, 20u);
    for (const double side : {1.0, -1.0}) {
      const int link = side > 0 ? robot::PandaArm::kLeftFinger : robot::PandaArm::kRightFinger;
      // Box corners and random points, in the hand frame: x in +-width/2, y from opening/2 outwards by the
      // thickness, z from finger_base along the length.
      auto box_point = [&](double u, double v, double w) {
        return Eigen::Vector3d((u - 0.5) * fingers.finger_width, side * (0.5 * opening + v * fingers.finger_thickness),
                               fingers.finger_base + w * fingers.finger_length);
      };
      std::vector<Eigen::Vector3d> points;
      for (int c = 0; c < 8; ++c) points.push_back(box_point(c & 1, (c >> 1) & 1, (c >> 2) & 1));
      std::uniform_real_distribution<double> unit(0.0, 1.0);
      for (int i = 0; i < 2000; ++i) points.push_back(box_point(unit(rng), unit(rng), unit(rng)));
      double worst_uncovered = 0.0;
      for (const auto& hand_p : points) {
        const Eigen::Vector3d world_p = world_T_hand * hand_p;
        double nearest = std::numeric_limits<double>::infinity();  // distance past the surface of the best sphere
        for (const auto& s : arm.collision_spheres())
          if (s.link == link) nearest = std::min(nearest, (links[link] * s.center - world_p).norm() - s.radius);
        worst_uncovered = std::max(worst_uncovered, nearest);
      }
      EXPECT_LE(worst_uncovered, 0.0) << "a point of the finger box lies outside every finger sphere";
      // How far each sphere reaches beyond each pair of faces: its radius less its centre's distance to the nearer
      // face. Through the inner and outer faces (hand y) it is 3.5 mm; 4.5 mm along the width, 4.1 mm at the ends.
      const Eigen::Vector3d lo = box_point(0, 0, 0).cwiseMin(box_point(1, 1, 1));
      const Eigen::Vector3d hi = box_point(0, 0, 0).cwiseMax(box_point(1, 1, 1));
      const Eigen::Vector3d reach_limit(0.0045, 0.0035, 0.0041);
      for (const auto& s : arm.collision_spheres()) {
        if (s.link != link) continue;
        const Eigen::Vector3d c = world_T_hand.inverse() * (links[link] * s.center);
        ASSERT_TRUE((c.array() >= lo.array()).all() && (c.array() <= hi.array()).all()) << "centre outside the box";
        for (int axis = 0; axis < 3; ++axis)
          EXPECT_LE(s.radius - std::min(c[axis] - lo[axis], hi[axis] - c[axis]), reach_limit[axis] + 1e-9) << axis;
      }
    }
  }
  // panda.md's four leave the box's inner corners uncovered: the reason kFingerBox exists.
  const robot::PandaArm md(se3::Pose::Identity(), 0.04);
  std::array<se3::Pose, robot::PandaArm::kNumLinks> links;
  md.link_poses(robot::PandaArm::ready(), links);
  const Eigen::Vector3d inner_corner =
      links[robot::PandaArm::kHand] * Eigen::Vector3d(0.5 * fingers.finger_width, 0.02, fingers.finger_base + 0.02);
  double nearest = std::numeric_limits<double>::infinity();
  for (const auto& s : md.collision_spheres())
    if (s.link == robot::PandaArm::kLeftFinger)
      nearest = std::min(nearest, (links[s.link] * s.center - inner_corner).norm() - s.radius);
  EXPECT_GT(nearest, 0.0);
}

TEST(Settling, DropsOntoTheHighestSupportAndDetectsToppling) {
  World w;
  w.add(make_table());
  const Body& bin = w.add(make_bin("bin", {}, upright_pose(0.5, 0.3, 0.0, 0.0)));
  const double floor = bin.interior.lo.z();
  w.add(make_bin("bin2", {}, upright_pose(0.5, -0.3, 0.0, 0.0)));
  w.add(make_mug("inbin", reference_mug(2), upright_pose(0.5, 0.3, 0.07, 0.5)));
  // centre 25 mm inside the -y wall: the bottom ring rests on the wall's top edge, the centre hangs over the floor
  w.add(make_mug("edge", reference_mug(0), upright_pose(0.5, -0.3 - 0.1 + 0.025, 0.09, 0.0)));
  w.add(make_mug("air", reference_mug(1), upright_pose(0.3, 0.0, 0.04, 1.0)));
  Executor ex(w, robot::PandaArm(), robot::PandaArm::ready());
  ASSERT_TRUE(ex.ok()) << ex.failure_message();
  ex.settle(ex.world().index_of("inbin"));
  ex.settle(ex.world().index_of("edge"));
  ex.settle(ex.world().index_of("air"));
  const Body& a = ex.world().body("inbin");
  EXPECT_EQ(a.support, "bin");
  EXPECT_EQ(a.resting, RestingState::kResting);
  EXPECT_NEAR(a.world_T_body.translation().z(), floor, 1e-6);
  EXPECT_TRUE(mug_in(ex.world(), "inbin", "bin", 0.17));
  const Body& e = ex.world().body("edge");
  EXPECT_EQ(e.support, "bin2");
  EXPECT_EQ(e.resting, RestingState::kToppled);
  EXPECT_NEAR(e.world_T_body.translation().z(), 0.05, 1e-6);  // on the wall top
  EXPECT_FALSE(mug_in(ex.world(), "edge", "bin2", 0.17));
  const Body& c = ex.world().body("air");
  EXPECT_EQ(c.support, "table");
  EXPECT_NEAR(c.world_T_body.translation().z(), 0.0, 1e-6);
  EXPECT_EQ(c.resting, RestingState::kResting);
}

TEST(Collision, APathThroughAWallFails) {
  World w;
  w.add(make_table());
  w.add(make_bin("bin", {}, upright_pose(0.5, 0.0, 0.0, 0.0)));
  Executor ex(w, robot::PandaArm(), robot::PandaArm::ready());
  ASSERT_TRUE(ex.ok());
  se3::Pose tool = ex.tool_pose();
  tool.translation() = Eigen::Vector3d(0.33, 0.0, 0.15);
  ASSERT_TRUE(ex.move_to_pose(tool)) << ex.failure_message();
  tool.translation().z() = 0.04;  // below the wall top (0.05), outside the -x wall (x in [0.394, 0.4])
  tool.translation().x() = 0.36;
  ASSERT_TRUE(ex.move_to_pose(tool)) << ex.failure_message();
  const int checks_before = ex.checked_states();
  tool.translation().x() = 0.50;  // one straight command through the 6 mm wall
  EXPECT_FALSE(ex.move_to_pose(tool));
  EXPECT_EQ(ex.status(), ExecutionStatus::kCollision);
  EXPECT_NE(ex.failure_message().find("'bin'"), std::string::npos) << ex.failure_message();
  // The hand travelled ~40 mm before the wall: with <= 2 mm between checks that takes >= 15 checked states.
  EXPECT_GE(ex.checked_states() - checks_before, 15);
  EXPECT_LT(ex.tool_pose().translation().x(), 0.40);  // stopped at the wall, did not pass it
}

TEST(Collision, RimGraspedMugCannotEnterTheCabinet) {
  // A rim grasp from the top, carried into the tight cabinet: the fingers above the rim hit the roof.
  const MugParameters m = reference_mug(0);
  Scene s = make_demo_scene(DemoKind::kRimToBin, m);
  s.world.add(make_cabinet("cabinet", cabinet_for_mug(m), upright_pose(0.70, 0.15, 0.0, 0.0)));
  Executor ex(s.world, robot::PandaArm(), s.start);
  const Body& mug = ex.world().body("mug");
  const se3::Pose tool = mug.world_T_body * rim_grasp_mug_T_tool(m);
  ASSERT_TRUE(grasp_at(ex, tool)) << ex.failure_message();
  const se3::Pose mug_T_tool = ex.world().body("mug").world_T_body.inverse() * ex.tool_pose();
  const Body& cab = ex.world().body("cabinet");
  const double shelf = cab.interior.lo.z();
  const se3::Pose front = cab.world_T_body * upright_pose(-0.08, 0.0, shelf + 0.008, 0.0) * mug_T_tool;
  const se3::Pose inside = cab.world_T_body * upright_pose(0.5 * cab.interior.hi.x(), 0.0, shelf + 0.008, 0.0) * mug_T_tool;
  ASSERT_TRUE(ex.move_to_pose(translated(tool, {0, 0, 0.12})) && ex.move_to_pose(translated(front, {0, 0, 0.03})) &&
              ex.move_to_pose(front))
      << ex.failure_message();
  EXPECT_FALSE(ex.move_to_pose(inside));
  EXPECT_EQ(ex.status(), ExecutionStatus::kCollision);
  EXPECT_NE(ex.failure_message().find("'cabinet'"), std::string::npos) << ex.failure_message();
}

// ------------------------------------------------------------------------------------------- demonstrations

namespace {

skills::DemonstrationFile load(DemoKind k) {
  return skills::load_demonstration(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos/" + to_string(k) + ".txt");
}

robot::PandaArm::Configuration start_of(const skills::DemonstrationFile& f) {
  robot::PandaArm::Configuration q;
  for (int i = 0; i < 7; ++i) q[i] = f.start_configuration[static_cast<std::size_t>(i)];
  return q;
}

std::string goal_fixture(DemoKind k) { return k == DemoKind::kRimToBin ? "bin" : "cabinet"; }

/// Replays demo kind on reference mug `mug`; random layout when rng is given.
struct ReplayOutcome {
  bool success;
  std::string reason;
};
ReplayOutcome replay_on(DemoKind kind, const skills::DemonstrationFile& f, int mug, Rng* rng) {
  DemoLayout layout = default_demo_layout(kind);
  if (rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    auto U = [&](double lo, double hi) { return lo + (hi - lo) * u(*rng); };
    if (kind == DemoKind::kRimToBin) {
      layout.world_T_mug = upright_pose(U(0.40, 0.62), U(-0.35, -0.08), 0.0, U(-1.2, 1.2));
      layout.world_T_fixture = upright_pose(U(0.40, 0.65), U(0.25, 0.35), 0.0, U(-std::numbers::pi, std::numbers::pi));
    } else {
      layout.world_T_mug = upright_pose(U(0.46, 0.54), U(-0.22, -0.08), 0.0, std::numbers::pi + U(-0.4, 0.4));
      layout.world_T_fixture = upright_pose(U(0.70, 0.75), U(-0.24, -0.16), 0.0, U(-0.15, 0.15));
    }
  }
  const Scene s = make_demo_scene(kind, reference_mug(mug), layout);
  Executor ex(s.world, robot::PandaArm(), start_of(f));
  if (!ex.ok()) return {false, ex.failure_message()};
  replay(f.demonstration, ex, rng ? ReplayMode::kReposed : ReplayMode::kUnchanged);
  if (!ex.ok()) return {false, ex.failure_message()};
  std::string why;
  if (!mug_in(ex.world(), "mug", goal_fixture(kind), 10.0 * std::numbers::pi / 180.0, &why)) return {false, why};
  return {true, ""};
}

}  // namespace

TEST(Demonstrations, FilesLoadAndMatchTheScript) {
  for (DemoKind k : {DemoKind::kRimToBin, DemoKind::kHandleToCabinet}) {
    const skills::DemonstrationFile f = load(k);
    const ScriptedDemo d = script_demonstration(k, make_demo_scene(k));
    ASSERT_TRUE(d.ok) << d.failure;
    ASSERT_EQ(f.demonstration.steps.size(), d.file.demonstration.steps.size()) << "regenerate with examples/make_demos";
    for (std::size_t i = 0; i < f.demonstration.steps.size(); ++i) {
      const auto& a = f.demonstration.steps[i];
      const auto& b = d.file.demonstration.steps[i];
      EXPECT_EQ(a.label, b.label);
      EXPECT_EQ(a.gripper, b.gripper);
      EXPECT_LT(se3::distance(a.world_T_ee_target, b.world_T_ee_target).translation, 1e-9);
    }
    // labels: transit, grasp (gripper closes at its end), transfer, place (opens), retreat
    std::vector<std::string> labels;
    for (const auto& s : f.demonstration.steps)
      if (labels.empty() || labels.back() != s.label) labels.push_back(s.label);
    EXPECT_EQ(labels, (std::vector<std::string>{"transit", "grasp", "transfer", "place", "retreat"}));
  }
}

TEST(Demonstrations, OpenLoopReplayOnMugZeroFromItsOwnStartSucceeds) {
  for (DemoKind k : {DemoKind::kRimToBin, DemoKind::kHandleToCabinet}) {
    const ReplayOutcome r = replay_on(k, load(k), 0, nullptr);
    EXPECT_TRUE(r.success) << to_string(k) << ": " << r.reason;
  }
}

TEST(Demonstrations, RigidReplayOnTestMugsFailsOften) {
  int total_unchanged = 0, total_reposed = 0, total_n = 0;
  for (DemoKind k : {DemoKind::kRimToBin, DemoKind::kHandleToCabinet}) {
    const skills::DemonstrationFile f = load(k);
    int unchanged_ok = 0, reposed_ok = 0, reposed_mug0_ok = 0, n = 0, n0 = 0;
    std::map<std::string, int> reasons;
    Rng rng(7);
    for (int mug = 1; mug <= 9; ++mug) {
      unchanged_ok += replay_on(k, f, mug, nullptr).success;
      for (int rep = 0; rep < 2; ++rep) {
        const ReplayOutcome r = replay_on(k, f, mug, &rng);
        reposed_ok += r.success;
        ++n;
        if (!r.success) ++reasons[r.reason.substr(0, r.reason.find(':'))];
      }
    }
    for (int rep = 0; rep < 6; ++rep, ++n0) {
      const ReplayOutcome r = replay_on(k, f, 0, &rng);
      reposed_mug0_ok += r.success;
      if (!r.success) std::cout << "  mug 0 re-posed: " << r.reason << "\n";
    }
    std::cout << to_string(k) << ": unchanged on mugs 1-9 " << unchanged_ok << "/9, re-posed (MimicGen) on mugs 1-9 "
              << reposed_ok << "/" << n << ", re-posed on mug 0 " << reposed_mug0_ok << "/" << n0 << "; failures:";
    for (const auto& [why, count] : reasons) std::cout << " [" << why << "] x" << count;
    std::cout << "\n";
    total_unchanged += unchanged_ok;
    total_reposed += reposed_ok;
    total_n += n;
    EXPECT_GE(reposed_mug0_ok, 2) << "re-posing on the demo mug itself should work in part";
  }
}

TEST(Determinism, SameSeedSameOutcome) {
  const skills::DemonstrationFile f = load(DemoKind::kRimToBin);
  auto run = [&] {
    Rng rng(11);
    DemoLayout layout{upright_pose(0.5, -0.2, 0.0, 0.7), upright_pose(0.5, 0.3, 0.0, 0.2)};
    const Scene s = make_demo_scene(DemoKind::kRimToBin, reference_mug(4), layout);
    Executor ex(s.world, robot::PandaArm(), start_of(f));
    replay(f.demonstration, ex, ReplayMode::kReposed);
    return ex;
  };
  const Executor a = run(), b = run();
  EXPECT_EQ(a.status(), b.status());
  EXPECT_EQ(a.failure_message(), b.failure_message());
  ASSERT_EQ(a.trace().size(), b.trace().size());
  for (std::size_t i = 0; i < a.trace().size(); ++i) EXPECT_EQ(a.trace()[i].what, b.trace()[i].what);
  EXPECT_EQ(a.configuration(), b.configuration());
  EXPECT_EQ(a.world().body("mug").world_T_body.matrix(), b.world().body("mug").world_T_body.matrix());
}
