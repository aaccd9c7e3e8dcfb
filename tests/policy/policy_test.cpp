// Algorithm 1 (adaptation) and the task layer, on the reference world's mugs with the analytic field.
#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/policy/nodtamp_policy.hpp"
#include "nodtamp/world/run_policy.hpp"

namespace {

using namespace nodtamp;

const std::string kDemos = std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos";

world::ObservationSettings full_surface() {
  world::ObservationSettings s;
  s.full_surface = true;
  s.noise_sigma = 0.0;
  s.points_per_object = 2000;
  return s;
}

// Whether a line of the trial's plan log contains `what`.
template <class Trial>
bool logged(const Trial& trial, const std::string& what) {
  return std::any_of(trial.plan.log.begin(), trial.plan.log.end(),
                     [&](const std::string& line) { return line.find(what) != std::string::npos; });
}

class PolicyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    field_ = new descriptor::AnalyticField();
    library_ = new policy::FeatureLibrary<descriptor::AnalyticField>(
        policy::make_feature_library(*field_, world::skills_from_demonstrations(kDemos, full_surface())));
    camera_library_ = new policy::FeatureLibrary<descriptor::AnalyticField>(
        policy::make_feature_library(*field_, world::skills_from_demonstrations(kDemos, world::ObservationSettings{})));
  }
  static void TearDownTestSuite() {
    delete camera_library_;
    delete library_;
    delete field_;
  }
  static descriptor::AnalyticField* field_;
  static policy::FeatureLibrary<descriptor::AnalyticField>* library_;  ///< demonstrations seen whole
  /// The harness's library (table1, the demo): demonstrations seen by the cameras, as the seeds below were studied.
  static policy::FeatureLibrary<descriptor::AnalyticField>* camera_library_;
};
descriptor::AnalyticField* PolicyTest::field_ = nullptr;
policy::FeatureLibrary<descriptor::AnalyticField>* PolicyTest::library_ = nullptr;
policy::FeatureLibrary<descriptor::AnalyticField>* PolicyTest::camera_library_ = nullptr;

TEST_F(PolicyTest, LibraryHasAGraspAndAPlacementFromEachDemonstration) {
  int grasps = 0, places = 0;
  for (const auto& s : library_->skills) {
    (s.grasps() ? grasps : places) += 1;
    EXPECT_EQ(s.category, "mug");
    EXPECT_GT(s.object_cloud.cols(), 100);
  }
  EXPECT_EQ(grasps, 2);
  EXPECT_EQ(places, 2);
  // The demonstrated grasp is compatible with its own demonstration's placement: the transition cost
  // from the rim grasp to the bin placement is lower than to the cabinet insertion, and vice versa.
  planning::SkillTransitionCost<descriptor::AnalyticField> cost(*field_, library_->queries.hand);
  auto find = [&](const std::string& prefix, bool grasp) -> const skills::Skill& {
    for (const auto& s : library_->skills)
      if (s.name.rfind(prefix, 0) == 0 && s.grasps() == grasp) return s;
    throw std::runtime_error("missing skill " + prefix);
  };
  const auto& rim = find("rim_grasp_to_bin", true);
  const auto& bin = find("rim_grasp_to_bin", false);
  const auto& handle = find("handle_grasp_to_cabinet", true);
  const auto& cabinet = find("handle_grasp_to_cabinet", false);
  EXPECT_LT(cost(rim, bin), cost(rim, cabinet));
  EXPECT_LT(cost(handle, cabinet), cost(handle, bin));
  // The same grasp is held throughout a demonstration: far below the cost of switching grasps.
  EXPECT_LT(10.0 * cost(rim, bin), cost(rim, cabinet));
}

TEST_F(PolicyTest, AdaptingOnTheMovedDemonstrationMugMovesTheGraspRigidly) {
  // Alg. 1 on mug 0 itself, moved by G and sampled anew: the adapted grasp must land where G moves the
  // demonstrated one, up to what does not matter to the grasp. Tolerances are those of the executor's finger
  // model (the grasp centre must be within 6 mm of the wall or handle): a rim grasp may slide along the rim
  // (the rim is symmetric about the mug axis), so only its radius, height and the downward tool axis count; a
  // handle grasp counts in full, up to swapping the two fingers (a half turn about the tool axis).
  const se3::Pose world_T_mug = world::upright_pose(0.5, -0.1, 0.0, 1.3);
  world::World w;
  w.add(world::make_mug("mug", world::reference_mug(0), world_T_mug));
  const auto clouds = world::observe(w, full_surface());
  const auto shape = field_->encode(clouds.front().world_points);
  for (std::size_t k = 0; k < library_->skills.size(); ++k) {
    const skills::Skill& skill = library_->skills[k];
    if (!skill.grasps()) continue;
    const auto adapted = policy::adapt_skill(*field_, shape, skill, library_->trajectories[k],
                                             library_->queries.per_skill[k], std::nullopt, std::nullopt);
    ASSERT_EQ(adapted.world_T_ee.size(), skill.size());
    const std::size_t c = policy::contact_index(skill);
    const se3::Pose demo = world_T_mug * skill.object_T_ee[c];
    const se3::Pose& got = adapted.world_T_ee[c];
    if (skill.name.rfind("rim", 0) == 0) {
      const Eigen::Vector3d p_got = se3::inverse(world_T_mug) * got.translation();
      const Eigen::Vector3d p_demo = skill.object_T_ee[c].translation();
      EXPECT_LT(std::abs(p_got.head<2>().norm() - p_demo.head<2>().norm()), 0.003) << "rim radius";
      EXPECT_LT(std::abs(p_got.z() - p_demo.z()), 0.003) << "rim height";
      EXPECT_GT(got.linear().col(2).dot(demo.linear().col(2)), 0.95) << "approach axis";
    } else {
      se3::Pose swapped = demo;
      swapped.linear() = demo.linear() * Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const auto d = se3::distance(got, demo);
      EXPECT_LT(d.translation, 0.006) << skill.name;
      EXPECT_LT(std::min(d.rotation, se3::distance(got, swapped).rotation), 0.15) << skill.name;
    }
  }
}

TEST_F(PolicyTest, AnchorOptimaAreDistinctAndOrderedByCost) {
  // The grasp's contact step keeps its distinct local optima: the k-th alternative lies at least the separation
  // from the best, costs no less, and a k past the last uses the last.
  world::World w;
  w.add(world::make_mug("mug", world::reference_mug(4), world::upright_pose(0.5, 0.1, 0.0, 2.0)));
  const auto shape = field_->encode(world::observe(w, full_surface()).front().world_points);
  std::size_t k = 0;
  while (library_->skills[k].name.rfind("handle", 0) != 0 || !library_->skills[k].grasps()) ++k;
  const skills::Skill& skill = library_->skills[k];
  auto adapt = [&](int optimum) {
    policy::AdaptSettings settings;
    settings.anchor_optimum = optimum;
    return policy::adapt_skill(*field_, shape, skill, library_->trajectories[k], library_->queries.per_skill[k],
                               std::nullopt, std::nullopt, settings);
  };
  const auto best = adapt(0);
  ASSERT_GE(best.anchor_optima, 2) << "mug 4 has more than one grasp basin";
  EXPECT_EQ(best.anchor_optimum, 0);
  const auto second = adapt(1);
  EXPECT_EQ(second.anchor_optimum, 1);
  EXPECT_EQ(second.anchor_optima, best.anchor_optima);
  EXPECT_GE(second.first_cost, best.first_cost);
  const std::size_t c = policy::contact_index(skill);
  const auto gap = se3::distance(best.world_T_ee[c], second.world_T_ee[c]);
  const policy::AdaptSettings defaults;
  EXPECT_TRUE(gap.translation >= defaults.alternative_separation || gap.rotation >= defaults.alternative_separation_rad)
      << gap.translation << " m, " << gap.rotation << " rad";
  const auto past = adapt(1000);
  EXPECT_EQ(past.anchor_optimum, best.anchor_optima - 1);
  EXPECT_TRUE(past.world_T_ee[c].isApprox(adapt(best.anchor_optima - 1).world_T_ee[c], 0.0));
  EXPECT_THROW(adapt(-1), InvalidArgument);
}

TEST_F(PolicyTest, HeldObjectPlacementComposesThroughTheAttachment) {
  // A place skill adapted on the demonstration's own cloud, with the demonstrated grasp and fixture pose,
  // reproduces the demonstrated hand targets: world_T_ee = world_T_f * T_z^-1 * world_T_ee_grasp.
  for (std::size_t k = 0; k < library_->skills.size(); ++k) {
    const skills::Skill& skill = library_->skills[k];
    if (skill.grasps()) continue;
    const se3::Pose world_T_mug0 = world::upright_pose(0.45, 0.1, 0.0, -0.4);
    const descriptor::Points cloud = descriptor::place_points(world_T_mug0, skill.object_cloud);
    const auto shape = field_->encode(cloud);
    const policy::Attachment held{world_T_mug0 * skill.object_T_ee.front(), std::nullopt};
    const se3::Pose world_T_fixture = skill.world_T_frame_demo;
    const auto adapted = policy::adapt_skill(*field_, shape, skill, library_->trajectories[k],
                                             library_->queries.per_skill[k], held, world_T_fixture);
    // The fixture frame relative to the held mug at the last step it is held, then the hand through the grasp.
    ASSERT_TRUE(policy::releases_at_contact(skill)) << skill.name;
    const std::size_t a = policy::anchor_index(skill);
    EXPECT_EQ(a + 1, policy::contact_index(skill));
    const se3::Pose expected = world_T_fixture * se3::inverse(skill.object_T_frame[a]) * skill.object_T_ee.front();
    const auto d = se3::distance(adapted.world_T_ee[a], expected);
    EXPECT_LT(d.translation, 0.004) << skill.name;
    EXPECT_LT(d.rotation, 0.07) << skill.name;
    // After the release the hand repeats the demonstrated motion relative to the fixture:
    // world_T_ee(a)^-1 world_T_ee(t) = f_T_ee(a)^-1 f_T_ee(t).
    auto frame_T_ee = [&](std::size_t t) { return se3::inverse(skill.object_T_frame[t]) * skill.object_T_ee[t]; };
    for (std::size_t t = a + 1; t < skill.size(); ++t) {
      const auto m = se3::distance(se3::inverse(adapted.world_T_ee[a]) * adapted.world_T_ee[t],
                                   se3::inverse(frame_T_ee(a)) * frame_T_ee(t));
      // Exact up to rounding; an angle read back from a rotation near the identity resolves ~sqrt(eps) = 1.5e-8.
      EXPECT_LT(m.translation, 1e-9) << skill.name << " step " << t;
      EXPECT_LT(m.rotation, 1e-6) << skill.name << " step " << t;
    }
    // The demonstrated retreat moves the hand away (the demonstrations lift or back out by 10 cm).
    EXPECT_GT((adapted.world_T_ee.back().translation() - adapted.world_T_ee[a].translation()).norm(), 0.03) << skill.name;
  }
}

TEST_F(PolicyTest, HandAnchoredPlacementKeepsTheDemonstratedHandRotationAndHonoursTheGraspRoll) {
  // A hand-anchored placement searches translation only from T_z = G f_T_ee(a)^-1, so the release hand's rotation
  // is exactly the demonstrated one relative to the fixture: R(world_T_ee(a)) = R(world_T_f f_T_ee(a)). With the
  // grasp executed half a turn about the approach axis (G' = G roll), every hand target turns the same way:
  // world_T_ee'(t) = world_T_ee(t) roll.
  const se3::Pose roll = se3::make_pose(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                                        Eigen::Vector3d::Zero());
  for (std::size_t k = 0; k < library_->skills.size(); ++k) {
    const skills::Skill& skill = library_->skills[k];
    if (skill.grasps()) continue;
    const se3::Pose world_T_mug = world::upright_pose(0.5, -0.1, 0.0, 1.1);
    const descriptor::Points cloud = descriptor::place_points(world_T_mug, skill.object_cloud);
    const auto shape = field_->encode(cloud);
    const se3::Pose grasp = world_T_mug * skill.object_T_ee.front();
    const se3::Pose world_T_fixture = skill.world_T_frame_demo;
    const auto plain = policy::adapt_skill(*field_, shape, skill, library_->trajectories[k],
                                           library_->queries.per_skill[k], policy::Attachment{grasp}, world_T_fixture);
    const std::size_t a = policy::anchor_index(skill);
    const se3::Pose demonstrated = world_T_fixture * se3::inverse(skill.object_T_frame[a]) * skill.object_T_ee[a];
    EXPECT_LT((plain.world_T_ee[a].linear() - demonstrated.linear()).norm(), 1e-9) << skill.name;
    EXPECT_LT((plain.world_T_ee[a].translation() - demonstrated.translation()).norm(), 0.01) << skill.name;
    // Naming the grasp's demonstration (here the same one: the held grasp of the placement's demonstration) changes
    // nothing; a grasp demonstrated elsewhere on the object moves the start by the difference (not checked here).
    policy::Attachment named{grasp};
    named.object_T_ee_demo = skill.object_T_ee[a];
    const auto same = policy::adapt_skill(*field_, shape, skill, library_->trajectories[k],
                                          library_->queries.per_skill[k], named, world_T_fixture);
    for (std::size_t t = 0; t < skill.size(); ++t)
      EXPECT_LT(se3::distance(same.world_T_ee[t], plain.world_T_ee[t]).translation, 1e-9) << skill.name << " step " << t;
    policy::Attachment turned{grasp * roll};
    turned.grasp_roll = roll;
    const auto rolled = policy::adapt_skill(*field_, shape, skill, library_->trajectories[k],
                                            library_->queries.per_skill[k], turned, world_T_fixture);
    ASSERT_EQ(rolled.world_T_ee.size(), plain.world_T_ee.size());
    for (std::size_t t = 0; t < skill.size(); ++t) {
      const auto d = se3::distance(rolled.world_T_ee[t], plain.world_T_ee[t] * roll);
      EXPECT_LT(d.translation, 1e-6) << skill.name << " step " << t;
      EXPECT_LT(d.rotation, 1e-6) << skill.name << " step " << t;
    }
  }
}

TEST_F(PolicyTest, SupportAlignmentPutsTheBottomAtTheDemonstratedHeight) {
  // The same placement with the held object's bottom observed 1 cm higher must put the hand 1 cm lower (and
  // leave x, y and the orientation alone); on the demonstration's own cloud the shift is near zero.
  for (std::size_t k = 0; k < library_->skills.size(); ++k) {
    const skills::Skill& skill = library_->skills[k];
    if (skill.grasps()) continue;
    const se3::Pose world_T_mug0 = world::upright_pose(0.45, 0.1, 0.0, -0.4);
    const descriptor::Points cloud = descriptor::place_points(world_T_mug0, skill.object_cloud);
    const auto shape = field_->encode(cloud);
    const double bottom = policy::lowest_height(cloud);
    const se3::Pose grasp = world_T_mug0 * skill.object_T_ee.front();
    auto adapt = [&](double bottom_z) {
      return policy::adapt_skill(*field_, shape, skill, library_->trajectories[k], library_->queries.per_skill[k],
                                 policy::Attachment{grasp, bottom_z}, skill.world_T_frame_demo);
    };
    const auto same = adapt(bottom), higher = adapt(bottom + 0.01);
    EXPECT_LT(std::abs(same.support_shift), 0.003) << skill.name;
    EXPECT_NEAR(higher.support_shift - same.support_shift, 0.01, 1e-9) << skill.name;
    const std::size_t a = policy::anchor_index(skill);
    const Eigen::Vector3d moved = higher.world_T_ee[a].translation() - same.world_T_ee[a].translation();
    EXPECT_NEAR(moved.z(), -0.01, 1e-6) << skill.name;
    EXPECT_NEAR(moved.head<2>().norm(), 0.0, 1e-6) << skill.name;
  }
}

TEST_F(PolicyTest, TaskLayerBuildsSkeletonsAndNamesWhatIsMissing) {
  planning::Categories categories = {{"mug_a", "mug"}, {"mug_b", "mug"}, {"cabinet", "cabinet"}, {"bin", "bin"}};
  planning::Goal goal{{{"mug_a", "cabinet"}, {"mug_b", "bin"}}};
  const auto orders = planning::skeleton_orders(goal);
  ASSERT_EQ(orders.size(), 2u);
  const auto skeleton = planning::make_skeleton(orders.front(), library_->skills, categories);
  ASSERT_EQ(skeleton.size(), 4u);
  EXPECT_TRUE(skeleton[0].grasp);
  EXPECT_EQ(skeleton[1].target, "cabinet");
  EXPECT_EQ(skeleton[1].candidates.size(), 1u);  // only the cabinet insertion places into a cabinet
  EXPECT_EQ(skeleton[0].candidates.size(), 2u);  // both grasps are candidates
  const auto pick = planning::make_skeleton({{"mug_a", ""}}, library_->skills, categories);
  EXPECT_EQ(pick.size(), 1u);
  categories["shelf"] = "shelf";
  try {
    planning::make_skeleton({{"mug_a", "shelf"}}, library_->skills, categories);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("into a 'shelf'"), std::string::npos) << e.what();
  }
  categories["teapot"] = "teapot";
  EXPECT_THROW(planning::make_skeleton({{"teapot", "bin"}}, library_->skills, categories), InvalidArgument);
}

TEST_F(PolicyTest, MugPickingEndToEndIsSeededAndReproducible) {
  world::TrialSettings settings;
  settings.observation.seed = 1003;
  settings.policy.seed = 1003;
  const world::Task task = world::make_task(world::TaskKind::kMugPicking, 1003);
  const auto a = world::run_trial(task, *field_, *library_, settings);
  const auto b = world::run_trial(task, *field_, *library_, settings);
  EXPECT_TRUE(a.plan.success) << a.plan.failure;
  EXPECT_EQ(a.success, b.success);
  EXPECT_EQ(a.reason, b.reason);
  ASSERT_EQ(a.plan.segments.size(), b.plan.segments.size());
  for (std::size_t i = 0; i < a.plan.segments.size(); ++i) EXPECT_EQ(a.plan.segments[i].path, b.plan.segments[i].path);
  EXPECT_TRUE(a.success) << a.reason;
}

TEST_F(PolicyTest, FailedPlansRetryOtherGrasps) {
  // MugInsertion seed 1007: the handle plan fails, and is retried with other grasps (the hand turned, the next
  // grasp optimum) before the rim plan; with max_grasp_retries = 0 it is not. The outcome is seeded either way.
  auto run = [&](world::TaskKind kind, std::uint64_t seed, int retries) {
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    settings.policy.max_grasp_retries = retries;
    // The full skill check: with the noise-aware one (the default) seed 1007's first plan no longer fails.
    settings.policy.noise_overlap_sigmas = 0.0;
    return world::run_trial(world::make_task(kind, seed), *field_, *library_, settings);
  };
  const auto with = run(world::TaskKind::kMugInsertion, 1007, 3);
  const auto without = run(world::TaskKind::kMugInsertion, 1007, 0);
  EXPECT_GT(with.plan.grasp_retries, 0);
  EXPECT_LE(with.plan.grasp_retries, 3 * with.plan.plans_tried);
  EXPECT_TRUE(logged(with, "retrying plan 1"));
  EXPECT_EQ(without.plan.grasp_retries, 0);
  EXPECT_FALSE(logged(without, "retrying"));
}

TEST_F(PolicyTest, ABlockedPlanTriesTheOrderThatMovesTheBlockerFirst) {
  // TableClearHard seed 1005: mug_b stands where the arm must be to insert mug_a into the cabinet. The plan that
  // moves mug_a first is blocked by mug_b, so the next plan comes from the order that moves mug_b first (before the
  // rest of the first order's plans), and it succeeds.
  world::TrialSettings settings;
  settings.observation.seed = 1005;
  settings.policy.seed = 1005;
  const auto trial =
      world::run_trial(world::make_task(world::TaskKind::kTableClearHard, 1005), *field_, *camera_library_, settings);
  ASSERT_TRUE(trial.plan.success) << trial.plan.failure;
  EXPECT_TRUE(logged(trial, "plan 1 is blocked by 'mug_b'"));
  EXPECT_TRUE(logged(trial, "next: the placement order that moves 'mug_b' before 'mug_a'"));
  EXPECT_EQ(trial.plan.plans_tried, 2);
  ASSERT_FALSE(trial.plan.segments.empty());
  EXPECT_EQ(trial.plan.segments.front().object, "mug_b");
}

TEST_F(PolicyTest, KnownFailuresAreSkippedWithoutChangingTheOutcome) {
  // TableClearHard seed 1000: mug_a's handle grasp hits the table, and its rim grasp cannot enter the cabinet. The
  // plans that start the same way, and the other order's plans that give mug_a those skills, are skipped; simulated
  // instead (skip_known_failures off), they fail as predicted, and the outcome is the same.
  auto run = [&](std::uint64_t seed, bool skip) {
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    settings.policy.skip_known_failures = skip;
    // Random starts only, and no obstacle check on grasps, as when this seed was studied: the handle grasp's contact
    // pose then lands on the mug's bottom edge and its finger in the table (docs/policy.md). With the aimed starts
    // (the default) the seed succeeds on its first plan.
    settings.policy.adapt.contact_starts.count = 0;
    settings.policy.grasp_closure.keep_obstacles_clear = false;
    return world::run_trial(world::make_task(world::TaskKind::kTableClearHard, seed), *field_, *camera_library_, settings);
  };
  const auto skipping = run(1000, true);
  const auto simulating = run(1000, false);
  EXPECT_TRUE(logged(skipping, "plan 2 skipped: its first 1 skills failed in an earlier plan"));
  EXPECT_TRUE(logged(skipping, "plan 5 skipped: its skills for 'mug_a' failed against the fixed scene"));
  EXPECT_FALSE(logged(simulating, "skipped"));
  EXPECT_EQ(skipping.success, simulating.success);
  EXPECT_EQ(skipping.plan.plans_tried, simulating.plan.plans_tried);
  EXPECT_LT(skipping.plan.grasp_retries, simulating.plan.grasp_retries);
  // Plan 5 (mug_b first) gives mug_a the handle grasp that failed in plan 1: simulated, it fails on it.
  EXPECT_TRUE(logged(simulating, "plan 5 failed: skill handle_grasp_to_cabinet/1 collides with the observed scene"));
}

TEST_F(PolicyTest, GoalsAreSampledUntilIKFollowsTheSkillAndTheLiftAfterIt) {
  // TableClearHard 1026: IK cannot follow the handle grasp from any of the first 3 goal configurations; a second
  // sampling round finds one that it can. MugInsertion 1041: the grasp's goal reaches the handle at a joint limit
  // and the lift after it stops 1 cm up; a goal chosen to follow the lift too lifts the mug. Both fail without the
  // mechanism (the harness's library).
  auto run = [&](world::TaskKind kind, std::uint64_t seed, int rounds, bool follow_lift) {
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    settings.policy.untrackable_goal_rounds = rounds;
    settings.policy.goals_follow_lift = follow_lift;
    return world::run_trial(world::make_task(kind, seed), *field_, *camera_library_, settings);
  };
  const auto rounds = run(world::TaskKind::kTableClearHard, 1026, 2, true);
  EXPECT_TRUE(rounds.success) << rounds.reason;
  EXPECT_TRUE(logged(rounds, "found in sampling round 2"));
  const auto one_round = run(world::TaskKind::kTableClearHard, 1026, 0, true);
  EXPECT_FALSE(one_round.success);
  EXPECT_TRUE(logged(one_round, "tracking of handle_grasp_to_cabinet/1 failed"));
  const auto lift = run(world::TaskKind::kMugInsertion, 1041, 2, true);
  EXPECT_TRUE(lift.success) << lift.reason;
  const auto no_lift_check = run(world::TaskKind::kMugInsertion, 1041, 2, false);
  EXPECT_FALSE(no_lift_check.success);
  EXPECT_TRUE(logged(no_lift_check, "interpolation of the lift failed"));
}

TEST_F(PolicyTest, AGraspApproachesFromAGoalWhoseWayInClearsTheScene) {
  // MugInsertion seeds 1004, 1021 and 1048 (the harness's library): the first goal configuration IK found for the
  // handle grasp swept the forearm (link 5) through the table on the way in, and every retry failed so. Goals whose
  // approach, tracked up to the closing step, clears the scene now come first: the plans hold and execute.
  for (const std::uint64_t seed : {1004u, 1021u, 1048u}) {
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    const auto trial = world::run_trial(world::make_task(world::TaskKind::kMugInsertion, seed), *field_, *camera_library_, settings);
    EXPECT_TRUE(trial.success) << "seed " << seed << ": " << trial.reason;
    EXPECT_FALSE(logged(trial, "link 5 (sphere 18) collides with 'table_0'")) << "seed " << seed;
  }
}

TEST_F(PolicyTest, SkillChecksAllowTheOverlapThatSensorNoiseExplains) {
  // MugInsertion seeds 1000 and 1001 at 5 mm noise (the harness's library, 4 views): with the full check every plan
  // fails on the observed mug against the observed cabinet during the insertion, although the plans insert the mug
  // against the true meshes; with the noise-aware check (the default) they are planned and executed.
  for (const std::uint64_t seed : {1000u, 1001u}) {
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.observation.noise_sigma = 0.005;
    settings.policy.seed = seed;
    const auto task = world::make_task(world::TaskKind::kMugInsertion, seed);
    const auto noise_aware = world::run_trial(task, *field_, *camera_library_, settings);
    EXPECT_TRUE(noise_aware.success) << "seed " << seed << ": " << noise_aware.reason;
    settings.policy.noise_overlap_sigmas = 0.0;
    const auto full_check = world::run_trial(task, *field_, *camera_library_, settings);
    EXPECT_FALSE(full_check.success) << "seed " << seed;
    EXPECT_NE(full_check.reason.find("held object 'mug' collides with 'cabinet'"), std::string::npos)
        << "seed " << seed << ": " << full_check.reason;
  }
}

TEST_F(PolicyTest, BadInputGetsClearErrors) {
  const robot::PandaArm arm;
  policy::Observation obs;
  obs.clouds["mug"] = Eigen::Matrix3Xd::Random(3, 50);
  obs.clouds["mug"](0, 3) = std::nan("");
  obs.categories["mug"] = "mug";
  planning::Goal goal{{{"mug", ""}}};
  EXPECT_THROW(policy::plan_task(arm, robot::PandaArm::ready(), obs, goal, *field_, *library_), InvalidArgument);
  obs.clouds["mug"] = Eigen::Matrix3Xd(3, 0);
  EXPECT_THROW(policy::plan_task(arm, robot::PandaArm::ready(), obs, goal, *field_, *library_), InvalidArgument);
  obs.clouds.clear();
  EXPECT_THROW(policy::plan_task(arm, robot::PandaArm::ready(), obs, goal, *field_, *library_), InvalidArgument);
  robot::PandaArm::Configuration bad = robot::PandaArm::ready();
  bad[1] = 5.0;
  obs.clouds["mug"] = Eigen::Matrix3Xd::Random(3, 50);
  EXPECT_THROW(policy::plan_task(arm, bad, obs, goal, *field_, *library_), InvalidArgument);
  planning::Goal to_nowhere{{{"mug", "bin"}}};
  EXPECT_THROW(policy::plan_task(arm, robot::PandaArm::ready(), obs, to_nowhere, *field_, *library_), InvalidArgument);
  // Bad noise settings: named, before any planning.
  auto plan_with = [&](const policy::PolicySettings& s) {
    return policy::plan_task(arm, robot::PandaArm::ready(), obs, goal, *field_, *library_, s);
  };
  policy::PolicySettings nan_sigmas;
  nan_sigmas.noise_overlap_sigmas = std::nan("");
  EXPECT_THROW(plan_with(nan_sigmas), InvalidArgument);
  policy::PolicySettings no_radius;
  no_radius.noise_estimate.radius = 0.0;
  EXPECT_THROW(plan_with(no_radius), InvalidArgument);
  policy::PolicySettings bad_smoothing;
  bad_smoothing.cloud_smoothing.radius = -0.01;
  EXPECT_THROW(plan_with(bad_smoothing), InvalidArgument);
  policy::PolicySettings no_samples;
  no_samples.noise_samples = 0;
  EXPECT_THROW(plan_with(no_samples), InvalidArgument);
  policy::PolicySettings negative_rounds;
  negative_rounds.untrackable_goal_rounds = -1;
  EXPECT_THROW(plan_with(negative_rounds), InvalidArgument);
  policy::PolicySettings negative_starts;
  negative_starts.adapt.contact_starts.count = -2;
  EXPECT_THROW(plan_with(negative_starts), InvalidArgument);
  policy::PolicySettings nan_band;
  nan_band.resting_base.band = std::nan("");
  EXPECT_THROW(plan_with(nan_band), InvalidArgument);
  policy::PolicySettings no_spacing;
  no_spacing.resting_base.spacing = 0.0;
  EXPECT_THROW(plan_with(no_spacing), InvalidArgument);
}


TEST_F(PolicyTest, AGraspModelsTheFingersWhereTheExecutorsStop) {
  // The planner models the fingers closed from a grasp to its release, at the gap the observed points between the
  // pads leave (each point a cloud_radius sphere). That gap must not be narrower than where the executor's fingers
  // stop on the true mesh (else the planner would clear obstacles the fingers hit), nor much wider (the fingers left
  // open reach 3 cm past a handle on each side).
  int grasps = 0;
  for (std::uint64_t seed = 1000; seed < 1004; ++seed) {
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    const world::Task task = world::make_task(world::TaskKind::kMugInsertion, seed);
    const auto trial = world::run_trial(task, *field_, *library_, settings);
    if (!trial.plan.success) continue;
    world::Executor executor(task.scene.world, robot::PandaArm(), task.scene.start);
    for (const auto& segment : trial.plan.segments) {
      using Kind = policy::PlanSegment<robot::PandaArm::Configuration>::Kind;
      if (segment.kind != Kind::kCloseGripper) {
        ASSERT_TRUE(segment.kind != Kind::kOpenGripper) << "a release before the first grasp";
        ASSERT_TRUE(executor.follow_joint_path(segment.path)) << executor.failure_message();
        continue;
      }
      ASSERT_TRUE(executor.close_gripper()) << executor.failure_message();
      const double stopped = executor.finger_opening();
      EXPECT_GE(segment.opening, stopped - 1e-3) << "seed " << seed;
      EXPECT_LE(segment.opening, stopped + 2.0 * (settings.policy.cloud_radius + settings.policy.grasp_closure.max_offset) + 2e-3)
          << "seed " << seed;
      ++grasps;
      break;
    }
  }
  EXPECT_GE(grasps, 3);
}

TEST_F(PolicyTest, AFailedTaskReportsTheBestPlansFailure) {
  // The plans after the first are fallbacks (a rim grasp for the cabinet mug, which the cabinet's roof refuses): the
  // reason a user reads is the best plan's, not the last fallback's. The log keeps every plan's.
  // TableClearHard 1012, 1046 and 1048 fail while planning in the harness (docs/policy.md, 490f59f).
  int failed = 0;
  for (const std::uint64_t seed : {1012u, 1046u, 1048u}) {
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    const auto trial = world::run_trial(world::make_task(world::TaskKind::kTableClearHard, seed), *field_, *camera_library_, settings);
    if (trial.plan.success) {
      EXPECT_TRUE(trial.plan.failure.empty()) << trial.plan.failure;
      continue;
    }
    ASSERT_GT(trial.plan.plans_tried, 1);
    const std::string prefix = "plan 1 failed: ";
    const auto first = std::find_if(trial.plan.log.begin(), trial.plan.log.end(),
                                    [&](const std::string& line) { return line.rfind(prefix, 0) == 0; });
    ASSERT_NE(first, trial.plan.log.end());
    EXPECT_EQ(trial.plan.failure.rfind(first->substr(prefix.size()), 0), 0u) << trial.plan.failure;
    EXPECT_NE(trial.plan.failure.find(std::to_string(trial.plan.plans_tried) + " plans tried"), std::string::npos);
    ++failed;
  }
  EXPECT_GE(failed, 1);
}

TEST_F(PolicyTest, AHeldMugCarriesItsUnseenBaseAwayFromTheTable) {
  // TableClearHard seed 1003 (the harness's library): on the way to the cabinet the held mug tilts, and its bottom edge
  // where the cameras did not see it sank to the table (the executor's collision) while its lowest observed point
  // stayed 5.5 mm above. With the resting base completed, the planner sees that edge and the trial succeeds.
  auto run = [&](double band) {
    world::TrialSettings settings;
    settings.observation.seed = 1003;
    settings.policy.seed = 1003;
    settings.policy.resting_base.band = band;
    return world::run_trial(world::make_task(world::TaskKind::kTableClearHard, 1003), *field_, *camera_library_, settings);
  };
  const auto without = run(0.0);
  EXPECT_FALSE(without.success);
  EXPECT_NE(without.reason.find("held 'mug_a' with 'table'"), std::string::npos) << without.reason;
  const auto with = run(policy::BaseCompletionSettings{}.band);
  EXPECT_TRUE(with.success) << with.reason;
}

TEST_F(PolicyTest, ALiftIKCannotFinishIsKeptWhenTheObjectIsOffItsSupport) {
  // MugInsertion seeds 1033 and 1049 (with the harness's library): after the handle grasp IK cannot follow the straight
  // lift to its end. Without partial lifts (min_partial_lift beyond the lift) that grasp fails; with them the lift
  // is kept from where the object is 2 cm up, and the motion planner goes on to the insertion.
  int kept = 0;
  for (const std::uint64_t seed : {1033u, 1049u}) {
    auto run = [&](double min_partial_lift) {
      world::TrialSettings settings;
      settings.observation.seed = seed;
      settings.policy.seed = seed;
      settings.policy.min_partial_lift = min_partial_lift;
      // The full skill check, as when these seeds were found: the noise-aware one picks grasps whose lift IK follows.
      settings.policy.noise_overlap_sigmas = 0.0;
      // Goals are not chosen for their lift: with goals_follow_lift the strict run's goal lifts all the way.
      settings.policy.goals_follow_lift = false;
      return world::run_trial(world::make_task(world::TaskKind::kMugInsertion, seed), *field_, *library_, settings);
    };
    const auto strict = run(1.0);
    const auto partial = run(0.02);
    EXPECT_FALSE(logged(strict, "stopped"));
    if (!logged(partial, "the lift after")) continue;
    ++kept;
    EXPECT_TRUE(logged(strict, "interpolation of the lift failed"));
    for (const auto& line : partial.plan.log) {
      const auto at = line.find("stopped ");
      if (line.find("the lift after") == std::string::npos || at == std::string::npos) continue;
      EXPECT_GE(std::stod(line.substr(at + 8)), 0.02) << line;
    }
    // The plan goes on from the kept lift: the motion to the next skill is planned.
    const auto lift_line = std::find_if(partial.plan.log.begin(), partial.plan.log.end(),
                                        [](const std::string& line) { return line.find("the lift after") != std::string::npos; });
    EXPECT_TRUE(std::any_of(lift_line, partial.plan.log.end(), [](const std::string& line) {
      return line.find("motion to handle_grasp_to_cabinet/3") != std::string::npos;
    }));
  }
  EXPECT_GE(kept, 1);
  // The lift that ends a pick is the goal, never cut short: a planned pick lifts the hand the whole lift_height.
  // (MugPicking seed 1041 without motion planning stopped 4 cm up when the final lift could be partial, with the
  // library table1 builds: skills from the cameras' clouds.)
  const auto& camera_library = *camera_library_;
  for (const std::uint64_t seed : {1040u, 1041u, 1042u}) {
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    settings.policy.method = policy::config_of(policy::Method::kOursNoMotionPlanning);
    const auto pick = world::run_trial(world::make_task(world::TaskKind::kMugPicking, seed), *field_, camera_library, settings);
    if (!pick.plan.success) continue;
    const auto& lift = pick.plan.segments.back();
    ASSERT_EQ(lift.skill, "lift");
    const robot::PandaArm arm;
    const double height = arm.tool_pose(lift.path.back()).translation().z() - lift.hand_targets.front().translation().z();
    EXPECT_NEAR(height, settings.policy.lift_height - settings.policy.lift_height / settings.policy.lift_steps, 2e-3)
        << "seed " << seed;
  }
}

}  // namespace
