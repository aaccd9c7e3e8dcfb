// Grasp closure: which observed points lie between the finger pads, and the policy's search for grasps that close.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/policy/grasp_closure.hpp"
#include "nodtamp/policy/nodtamp_policy.hpp"
#include "nodtamp/world/run_policy.hpp"

namespace {

using namespace nodtamp;

/// Points on a tube of radius r along the tool x axis, centred at (0, y0, 0) in the frame `world_T_tool`.
descriptor::Points tube(const se3::Pose& world_T_tool, double y0, double radius = 0.005, double length = 0.06,
                        int n = 400) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  descriptor::Points p(3, n);
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * std::numbers::pi * u(rng);
    const Eigen::Vector3d local((u(rng) - 0.5) * length, y0 + radius * std::cos(a), radius * std::sin(a));
    p.col(i) = world_T_tool * local;
  }
  return p;
}

se3::Pose some_pose() {
  return se3::make_pose(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                        Eigen::Vector3d(0.4, -0.2, 0.3));
}

TEST(GraspClosure, AHandleBetweenThePadsClosesAndOneBesideThemDoesNot) {
  const se3::Pose world_T_tool = some_pose();
  const auto centred = policy::grasp_closure(tube(world_T_tool, 0.0), world_T_tool);
  EXPECT_TRUE(centred.closes);
  EXPECT_GT(centred.points, 20);
  EXPECT_NEAR(centred.offset, 0.0, 1e-3);
  // The same hand 4 cm along the tube's axis beyond its end (the tube spans +-3 cm): nothing between the pads.
  const se3::Pose beyond = world_T_tool * se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.045, 0, 0));
  const auto missed = policy::grasp_closure(tube(world_T_tool, 0.0), beyond);
  EXPECT_FALSE(missed.closes);
  EXPECT_EQ(missed.points, 0);
  // 9 mm off the closing centre: the fingers would push it (limit 6 mm); the offset says by how much.
  const auto off = policy::grasp_closure(tube(world_T_tool, 0.009), world_T_tool);
  EXPECT_FALSE(off.closes);
  EXPECT_NEAR(off.offset, 0.009, 1e-3);
  // Centring moves the hand onto the tube's middle, where the closure is centred.
  policy::GraspClosureSettings centring;
  centring.centre = true;
  const descriptor::Points near_tube = tube(world_T_tool, 0.004);
  const auto moved = policy::centred_grasp(near_tube, world_T_tool, centring);
  ASSERT_TRUE(moved.has_value());
  EXPECT_NEAR(policy::grasp_closure(near_tube, *moved).offset, 0.0, 1e-3);
  EXPECT_NEAR((moved->translation() - world_T_tool.translation()).norm(), 0.004, 1e-3);
  // Without centring a passing pose is returned as it is; a failing one is rejected.
  EXPECT_TRUE(policy::centred_grasp(near_tube, world_T_tool)->isApprox(world_T_tool, 0.0));
  EXPECT_FALSE(policy::centred_grasp(near_tube, beyond).has_value());
}

TEST(GraspClosure, AnOffCentreHandleIsCentredWhereTheMovedPadsCloseOnIt) {
  const se3::Pose world_T_tool = some_pose();
  // 25 mm off along the closing direction, between the open pads: the hand is moved onto the tube.
  const descriptor::Points beside = tube(world_T_tool, 0.025);
  ASSERT_FALSE(policy::grasp_closure(beside, world_T_tool).closes);
  const auto moved = policy::centred_grasp(beside, world_T_tool);
  ASSERT_TRUE(moved.has_value());
  EXPECT_NEAR((se3::inverse(world_T_tool) * moved->translation() - Eigen::Vector3d(0.0, 0.025, 0.0)).norm(), 0.0, 1e-3);
  EXPECT_NEAR(policy::grasp_closure(beside, *moved).offset, 0.0, 1e-3);
  policy::GraspClosureSettings as_it_is;
  as_it_is.recentre_off_centre = false;
  EXPECT_FALSE(policy::centred_grasp(beside, world_T_tool, as_it_is).has_value());
  // The moved pose is checked again: a wall 45 mm beyond the tube, clear of the pads and fingers where the hand is,
  // lies in the left finger's path once the hand is centred on the tube.
  const descriptor::Points wall = tube(world_T_tool, 0.07, 0.002);
  descriptor::Points both(3, beside.cols() + wall.cols());
  both << beside, wall;
  EXPECT_EQ(policy::grasp_closure(both, world_T_tool).keep_clear_points, 0);
  EXPECT_FALSE(policy::centred_grasp(both, world_T_tool).has_value());
  // Too few points between the pads is no handle: nothing to centre on.
  EXPECT_FALSE(policy::centred_grasp(descriptor::Points(beside.leftCols(1)), world_T_tool).has_value());
}

TEST(GraspClosure, PointsInAFingersPathRejectTheGrasp) {
  // A handle between the pads, and a wall 45 mm to its side, parallel to it: where the open left finger descends.
  const se3::Pose world_T_tool = some_pose();
  descriptor::Points cloud = tube(world_T_tool, 0.0);
  const descriptor::Points wall = tube(world_T_tool, 0.045, 0.002);
  descriptor::Points both(3, cloud.cols() + wall.cols());
  both << cloud, wall;
  const auto blocked = policy::grasp_closure(both, world_T_tool);
  EXPECT_GT(blocked.keep_clear_points, 0);
  EXPECT_FALSE(blocked.closes);
  EXPECT_EQ(policy::grasp_closure(cloud, world_T_tool).keep_clear_points, 0);
  policy::GraspClosureSettings tolerant;
  tolerant.max_keep_clear_points = static_cast<int>(both.cols());
  EXPECT_TRUE(policy::grasp_closure(both, world_T_tool, tolerant).closes);
  tolerant.keep_clear.clear();
  EXPECT_EQ(policy::grasp_closure(both, world_T_tool, tolerant).keep_clear_points, 0);
}

TEST(GraspClosure, MovesWithTheCloudAndTheHand) {
  // g(T P, T H) = g(P, H): a rigid motion of cloud and hand together changes nothing.
  const se3::Pose world_T_tool = some_pose();
  const descriptor::Points cloud = tube(world_T_tool, 0.002);
  const se3::Pose motion = se3::make_pose(Eigen::AngleAxisd(-1.9, Eigen::Vector3d(0.3, -1, 0.2).normalized()).toRotationMatrix(),
                                          Eigen::Vector3d(-0.3, 0.8, 0.1));
  const descriptor::Points moved = descriptor::place_points(motion, cloud);
  const auto a = policy::grasp_closure(cloud, world_T_tool), b = policy::grasp_closure(moved, motion * world_T_tool);
  EXPECT_EQ(a.points, b.points);
  EXPECT_NEAR(a.offset, b.offset, 1e-12);
  // An empty cloud closes on nothing.
  EXPECT_FALSE(policy::grasp_closure(descriptor::Points(3, 0), world_T_tool).closes);
}

TEST(GraspClosure, SearchGridStartsAtZeroAndStaysInItsBox) {
  policy::GraspClosureSettings s;  // 1 cm steps within +-5 cm (x) and +-2 cm (z)
  const auto offsets = policy::closure_search_offsets(s);
  ASSERT_EQ(offsets.size(), 11u * 1u * 5u);
  EXPECT_TRUE(offsets.front().isZero(0.0));
  for (const auto& o : offsets)
    for (int a = 0; a < 3; ++a) EXPECT_LE(std::abs(o[a]), s.search_half_extent[a] + 1e-12);
  for (std::size_t i = 0; i < offsets.size(); ++i)
    for (std::size_t j = i + 1; j < offsets.size(); ++j) EXPECT_GT((offsets[i] - offsets[j]).norm(), 1e-6);
  s.search_step = 0.0;
  EXPECT_THROW(policy::closure_search_offsets(s), InvalidArgument);
  s.search_step = std::nan("");
  EXPECT_THROW(policy::closure_search_offsets(s), InvalidArgument);
  s.search_step = 1e-6;
  EXPECT_THROW(policy::closure_search_offsets(s), InvalidArgument);  // 50,000 steps per axis
}

/// The mug's cloud as the policy observes it in `task` (the harness's cameras, observation seed `seed`).
descriptor::Points observed_mug(const world::Task& task, std::uint64_t seed) {
  world::ObservationSettings observation;
  observation.seed = seed;
  return world::policy_observation(task.scene.world, world::observe(task.scene.world, observation)).clouds.at("mug");
}

/// The harness's library and its handle grasp: skill index k, its contact step c, the closure search as the policy
/// runs it.
struct HandleGraspSetup {
  descriptor::AnalyticField field;
  policy::FeatureLibrary<descriptor::AnalyticField> library = policy::make_feature_library(
      field, world::skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", {}));
  std::size_t k = [this] {
    std::size_t i = 0;
    while (library.skills[i].name.rfind("handle", 0) != 0 || !library.skills[i].grasps()) ++i;
    return i;
  }();
  const skills::Skill& skill = library.skills[k];
  std::size_t c = policy::contact_index(skill);
  policy::GraspClosureSettings closure;
  std::vector<Eigen::Vector3d> offsets = policy::closure_search_offsets(closure);
};

TEST(GraspClosure, HandleGraspsSearchedForClosureLandOnTheHandle) {
  // MugInsertion's observed mugs (4 views, 1 mm noise): the handle grasp's best descriptor match sits above or
  // below the handle on some mugs (mostly mug 4), where the fingers close on air. With the closure check and
  // search (AdaptSettings::anchor_check) the contact pose closes on the handle's points wherever it passes, and
  // lies within 2 cm of the true handle grasp more often.
  const HandleGraspSetup setup;
  const auto& [field, library, k, skill, c, closure, offsets] = setup;
  int near_plain = 0, near_checked = 0, passed = 0, closes_when_passed = 0;
  for (int seed = 1000; seed < 1016; ++seed) {
    const auto task = world::make_task(world::TaskKind::kMugInsertion, static_cast<std::uint64_t>(seed));
    const descriptor::Points cloud = observed_mug(task, static_cast<std::uint64_t>(seed));
    const auto shape = field.encode(cloud);
    const auto& mug = task.scene.world.body("mug");
    const se3::Pose truth = mug.world_T_body * world::handle_grasp_mug_T_tool(*mug.mug);
    policy::AdaptSettings plain;
    plain.seed = static_cast<std::uint64_t>(seed);
    policy::AdaptSettings checked = plain;
    checked.anchor_check = [&](const se3::Pose& T) { return policy::centred_grasp(cloud, T, closure); };
    checked.anchor_search_offsets = offsets;
    const auto a = policy::adapt_skill(field, shape, skill, library.trajectories[k], library.queries.per_skill[k],
                                       std::nullopt, std::nullopt, plain);
    const auto b = policy::adapt_skill(field, shape, skill, library.trajectories[k], library.queries.per_skill[k],
                                       std::nullopt, std::nullopt, checked);
    EXPECT_EQ(a.anchor_passing, 0);
    EXPECT_FALSE(a.anchor_passed);
    EXPECT_LE(b.anchor_passing, b.anchor_optima);
    auto near = [&](const se3::Pose& T) {
      const auto d = se3::distance(T, truth);
      return d.translation < 0.02 && d.rotation < 0.3;
    };
    near_plain += near(a.world_T_ee[c]);
    near_checked += near(b.world_T_ee[c]);
    if (b.anchor_passed) {
      ++passed;
      closes_when_passed += policy::grasp_closure(cloud, b.world_T_ee[c], closure).closes;
    }
  }
  EXPECT_EQ(closes_when_passed, passed);
  EXPECT_GE(passed, 12);
  EXPECT_GE(near_checked, near_plain + 2) << "plain " << near_plain << ", checked " << near_checked << " of 16";
}

/// m: how far a tool point (world frame) lies from the centre line of the mug's handle, on the arc's outer half
/// (the part outside the body, where a handle grasp closes).
double distance_to_handle(const world::Body& mug, const Eigen::Vector3d& world_p) {
  const world::MugParameters& m = *mug.mug;
  const Eigen::Vector3d p = se3::inverse(mug.world_T_body) * world_p;
  const Eigen::Vector2d in_plane(p.x() - world::mug_handle_center_x(m), p.z() - m.handle_height);
  if (in_plane.x() < 0.0) return std::numeric_limits<double>::infinity();
  return std::hypot(in_plane.norm() - m.handle_radius, p.y());
}

TEST(ContactStarts, HandleGraspsLandOnTheHandle) {
  // MugInsertion's observed mugs (4 views, 1 mm noise), the closure check on as in the policy: random starts miss
  // the handle's basin on some mugs and the contact pose lands on the body's bottom edge or rim; the starts aimed
  // where the demonstration touched (demonstrated_contact_starts) find it.
  const HandleGraspSetup setup;
  const auto& [field, library, k, skill, c, closure, offsets] = setup;
  // Off the handle: more than 12 mm from its centre line (the tube is 5 to 8 mm thick; the misses sit 2 cm and more
  // away, on the body's bottom edge).
  int off_handle_random = 0, off_handle_aimed = 0;
  const int seeds = 40;
  for (int seed = 1000; seed < 1000 + seeds; ++seed) {
    const auto task = world::make_task(world::TaskKind::kMugInsertion, static_cast<std::uint64_t>(seed));
    const descriptor::Points cloud = observed_mug(task, static_cast<std::uint64_t>(seed));
    const auto shape = field.encode(cloud);
    policy::AdaptSettings random_only;
    // As the policy seeds the adaptation of skill k (trial seed = task seed).
    random_only.seed = derive_seed(static_cast<std::uint64_t>(seed), seed_streams::kSkillAdaptation, k);
    random_only.anchor_check = [&](const se3::Pose& T) { return policy::centred_grasp(cloud, T, closure); };
    random_only.anchor_search_offsets = offsets;
    policy::AdaptSettings aimed = random_only;
    aimed.anchor_seed_starts = policy::demonstrated_contact_starts(skill, cloud, aimed.contact_starts);
    ASSERT_EQ(static_cast<int>(aimed.anchor_seed_starts.size()), aimed.contact_starts.count);
    const auto a = policy::adapt_skill(field, shape, skill, library.trajectories[k], library.queries.per_skill[k],
                                       std::nullopt, std::nullopt, random_only);
    const auto b = policy::adapt_skill(field, shape, skill, library.trajectories[k], library.queries.per_skill[k],
                                       std::nullopt, std::nullopt, aimed);
    const auto& mug = task.scene.world.body("mug");
    off_handle_random += !(distance_to_handle(mug, a.world_T_ee[c].translation()) < 0.012);
    off_handle_aimed += !(distance_to_handle(mug, b.world_T_ee[c].translation()) < 0.012);
  }
  std::printf("handle grasps off the handle: random starts %d, with aimed starts %d of %d\n", off_handle_random,
              off_handle_aimed, seeds);
  EXPECT_EQ(off_handle_aimed, 0);
  EXPECT_GT(off_handle_random, off_handle_aimed) << "these seeds include mugs where random starts miss the handle";
}

/// The demonstration's object pose turned about the vertical by `turn` (rad) and moved on the table.
se3::Pose turned_demonstration(const skills::Skill& skill, double turn) {
  return se3::make_pose(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(0.1, -0.2, 0.0)) *
         skill.world_T_object_demo;
}

TEST(ContactStarts, FindTheDemonstratedPlaceOnTheDemonstrationsOwnObjectTurned) {
  // On the demonstration's own cloud the best-matching point is where the demonstration touched; turning the object
  // about its vertical axis turns the starts with it.
  const auto skills = world::skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", {});
  for (const auto& skill : skills) {
    if (!skill.grasps()) continue;
    const std::size_t t = policy::anchor_index(skill);
    const se3::Pose demo_frame = skill.world_T_object_demo * skill.object_T_frame[t];
    for (double turn : {0.0, 1.0, -2.5}) {
      const se3::Pose world_T_turned = turned_demonstration(skill, turn);
      const descriptor::Points cloud = descriptor::place_points(world_T_turned, skill.object_cloud);
      const auto starts = policy::demonstrated_contact_starts(skill, cloud);
      ASSERT_EQ(starts.size(), 8u);
      const se3::Pose expected = world_T_turned * se3::inverse(skill.world_T_object_demo) * demo_frame;
      const auto d = se3::distance(starts.front(), expected);
      EXPECT_LT(d.translation, 0.008) << skill.name << " turned " << turn;
      EXPECT_LT(d.rotation, 0.25) << skill.name << " turned " << turn;
      for (std::size_t i = 1; i < starts.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
          EXPECT_GE((starts[i].translation() - starts[j].translation()).norm(), 0.01 - 1e-12);
    }
  }
  const skills::Skill& any = skills.front();
  policy::ContactStartSettings none;
  none.count = 0;
  EXPECT_TRUE(policy::demonstrated_contact_starts(any, any.object_cloud, none).empty());
  policy::ContactStartSettings bad;
  bad.count = -1;
  EXPECT_THROW(policy::demonstrated_contact_starts(any, any.object_cloud, bad), InvalidArgument);
  bad = {};
  bad.radius_scale = 0.0;
  EXPECT_THROW(policy::demonstrated_contact_starts(any, any.object_cloud, bad), InvalidArgument);
  EXPECT_THROW(policy::demonstrated_contact_starts(any, descriptor::Points(3, 3), policy::ContactStartSettings{}),
               InvalidArgument);
}

TEST(DemonstratedBearing, TurnsAGraspToFaceTheObjectsAxisAsDemonstrated) {
  // The demonstration's own object turned about the vertical: the demonstrated frame moved with it keeps its pose;
  // the same frame turned 0.6 rad about the vertical through its origin is turned back; its origin is kept.
  const auto skills = world::skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", {});
  int checked = 0;
  for (const auto& skill : skills) {
    if (!skill.grasps()) continue;
    const se3::Pose demo_frame = skill.world_T_object_demo * skill.object_T_frame[policy::anchor_index(skill)];
    for (double turn : {0.0, 1.0, -2.5}) {
      const se3::Pose world_T_turned = turned_demonstration(skill, turn);
      const descriptor::Points cloud = descriptor::place_points(world_T_turned, skill.object_cloud);
      const policy::DemonstratedBearing bearing(skill, cloud);
      const se3::Pose expected = world_T_turned * se3::inverse(skill.world_T_object_demo) * demo_frame;
      EXPECT_LT(se3::distance(bearing(expected), expected).rotation, 1e-9) << skill.name << " turned " << turn;
      const se3::Pose wrong_yaw = se3::make_pose(
          Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()).toRotationMatrix() * expected.linear(), expected.translation());
      const se3::Pose corrected = bearing(wrong_yaw);
      EXPECT_LT(se3::distance(corrected, expected).rotation, 1e-9) << skill.name << " turned " << turn;
      EXPECT_LT((corrected.translation() - expected.translation()).norm(), 1e-12);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 6);  // the rim grasp and the handle grasp, three turns each
  // An origin on the object's axis has no bearing: the pose is kept.
  const skills::Skill& skill = skills.front();
  const descriptor::Points demo_cloud = descriptor::place_points(skill.world_T_object_demo, skill.object_cloud);
  const policy::DemonstratedBearing bearing(skill, demo_cloud);
  const se3::Pose on_axis = se3::make_pose(Eigen::AngleAxisd(0.9, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                                           Eigen::Vector3d(demo_cloud.row(0).mean(), demo_cloud.row(1).mean(), 0.05));
  EXPECT_TRUE(bearing(on_axis).isApprox(on_axis, 0.0));
  EXPECT_THROW(policy::DemonstratedBearing(skills.front(), descriptor::Points(3, 3)), InvalidArgument);
}

TEST(GraspObstruction, FingersInTheTableOrAFixturesPointsObstructTheGrasp) {
  // A top-down grasp over a table top (z <= 0): clear 3 cm up, obstructed once the finger tips (9 mm beyond the TCP)
  // reach into the table; a fixture's point between the finger's boxes obstructs, one far away does not.
  collision::Box table;
  table.world_T_box.translation() = Eigen::Vector3d(0.5, 0.0, -0.02);
  table.half_extents = Eigen::Vector3d(0.4, 0.4, 0.02);
  const Eigen::Matrix3d down = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  policy::GraspObstacles obstacles;
  obstacles.boxes = {table};
  const policy::GraspClosureSettings settings;
  auto at_height = [&](double z) { return se3::make_pose(down, Eigen::Vector3d(0.5, 0.0, z)); };
  EXPECT_TRUE(policy::grasp_obstruction(obstacles, at_height(0.03), settings).clear());
  EXPECT_TRUE(policy::grasp_obstruction(obstacles, at_height(0.0095), settings).clear());
  const auto low = policy::grasp_obstruction(obstacles, at_height(0.0085), settings);
  EXPECT_FALSE(low.clear());
  EXPECT_EQ(low.boxes, 1);
  EXPECT_EQ(low.points, 0);
  policy::GraspObstacles points;
  points.points = descriptor::Points(3, 2);
  points.points.col(0) = at_height(0.05) * Eigen::Vector3d(0.0, 0.046, 0.0);  // inside the left finger
  points.points.col(1) = at_height(0.05) * Eigen::Vector3d(0.0, 0.0, 0.0);    // between the pads: the object's place
  const auto hit = policy::grasp_obstruction(points, at_height(0.05), settings);
  EXPECT_EQ(hit.points, 1);
  EXPECT_EQ(hit.boxes, 0);
  EXPECT_TRUE(policy::grasp_obstruction(points, at_height(0.5), settings).clear());
  // nearby_obstacles keeps the points within the margin of the object's box, and every box.
  descriptor::Points object(3, 2);
  object.col(0) = Eigen::Vector3d(0.0, 0.0, 0.0);
  object.col(1) = Eigen::Vector3d(0.1, 0.1, 0.1);
  descriptor::Points fixture(3, 3);
  fixture.col(0) = Eigen::Vector3d(0.2, 0.05, 0.05);   // 0.1 beyond the box along x
  fixture.col(1) = Eigen::Vector3d(0.35, 0.05, 0.05);  // 0.25 beyond
  fixture.col(2) = Eigen::Vector3d(-0.05, -0.05, 0.0);
  const auto near = policy::nearby_obstacles(object, {&fixture}, {table}, 0.15);
  EXPECT_EQ(near.points.cols(), 2);
  EXPECT_EQ(near.boxes.size(), 1u);
  EXPECT_THROW(policy::nearby_obstacles(descriptor::Points(3, 0), {&fixture}, {}, 0.1), InvalidArgument);
  EXPECT_THROW(policy::nearby_obstacles(object, {&fixture}, {}, -0.1), InvalidArgument);
}

}  // namespace
