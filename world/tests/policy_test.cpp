// Algorithm 1 (adaptation) and the task layer, on the reference world's mugs with the analytic field; then the
// planner's recovery mechanisms (grasp retries, reordering, known-failure skipping, goal selection, the grasp
// approach check, the noise allowance, the resting base, partial lifts, failure reports) in whole trials.
// Those hold over seed ranges, as invariants of every trial's log or as success counts with a stated margin, never
// as one seed's outcome: a better planner may solve any seed (or fail it another way), and these tests must not
// care which.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <numbers>
#include <optional>
#include <regex>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/policy/nodtamp_policy.hpp"
#include "nodtamp/world/run_policy.hpp"

namespace {

using namespace nodtamp;
using Trial = world::TrialResult<robot::PandaArm::Configuration>;

const std::string kDemos = std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos";

world::ObservationSettings full_surface() {
  world::ObservationSettings s;
  s.full_surface = true;
  s.noise_sigma = 0.0;
  s.points_per_object = 2000;
  return s;
}

// The range tests' seeds: outside the harness's evaluation seeds (table1 --seed 1000, 50 trials), on which the
// mechanisms were found and tuned. A trial is run once per process and shared by the tests that read it
// (PolicyTest::trial_of; under ctest each test has its own process and runs the trials it reads). The rates quoted
// below were measured with these seeds when this file was written.
constexpr std::uint64_t kFirstSeed = 3000;
constexpr int kSeedCount = 8;

std::vector<std::uint64_t> seed_range() {
  std::vector<std::uint64_t> seeds;
  for (int i = 0; i < kSeedCount; ++i) seeds.push_back(kFirstSeed + static_cast<std::uint64_t>(i));
  return seeds;
}

/// A change to the harness's trial settings (the defaults with the trial's seed), named: the trial cache's key.
struct Variant {
  std::string name;
  std::function<void(world::TrialSettings&)> apply;
};
const Variant kDefault{"default", [](world::TrialSettings&) {}};
const Variant kNoGraspRetries{"max_grasp_retries 0",
                              [](world::TrialSettings& s) { s.policy.enumeration.max_grasp_retries = 0; }};
const Variant kSimulateKnownFailures{"skip_known_failures off",
                                     [](world::TrialSettings& s) { s.policy.enumeration.skip_known_failures = false; }};
/// Goals chosen only for reaching the skill's first pose: no further sampling rounds, no lift check.
const Variant kNoGoalSelection{"untrackable_goal_rounds 0, goals_follow_lift off", [](world::TrialSettings& s) {
                                 s.policy.simulation.untrackable_goal_rounds = 0;
                                 s.policy.simulation.goals_follow_lift = false;
                               }};
/// No skill collision checks: neither the tracked skills nor a grasp's approach from its goal are checked.
const Variant kNoSkillCollisions{"check_skill_collisions off",
                                 [](world::TrialSettings& s) { s.policy.simulation.check_skill_collisions = false; }};
const Variant kNoisy{"noise 5 mm", [](world::TrialSettings& s) { s.observation.noise_sigma = 0.005; }};
const Variant kNoisyFullCheck{"noise 5 mm, noise_overlap_sigmas 0", [](world::TrialSettings& s) {
                                s.observation.noise_sigma = 0.005;
                                s.policy.simulation.noise_overlap_sigmas = 0.0;
                              }};
const Variant kNoRestingBase{"resting_base.band 0",
                             [](world::TrialSettings& s) { s.policy.observed.resting_base.band = 0.0; }};

// Whether a line of the trial's plan log contains `what`.
template <class T>
bool logged(const T& trial, const std::string& what) {
  return std::any_of(trial.plan.log.begin(), trial.plan.log.end(),
                     [&](const std::string& line) { return line.find(what) != std::string::npos; });
}

// The lines plan_task writes (nodtamp_policy.hpp, plan_enumerator.hpp).
const std::regex kPlanLine(R"(^plan (\d+): (.*), feature cost )");
const std::regex kFailedLine(R"(^plan (\d+) failed: (.*)$)");
const std::regex kSimulatedLine(R"(^plan (\d+) (failed: |is feasible$))");
const std::regex kRetryLine(R"(^  retrying plan (\d+) )");
const std::regex kBlockedLine(R"(^  plan (\d+) is blocked by '([^']+)')");
const std::regex kReorderLine(R"(^  next: the placement order that moves '([^']+)' before '([^']+)')");

/// The plans a trial simulated (at least once; a plan retried with other grasps counts once).
std::set<int> simulated_plans(const Trial& trial) {
  std::set<int> plans;
  std::smatch m;
  for (const auto& line : trial.plan.log)
    if (std::regex_search(line, m, kSimulatedLine)) plans.insert(std::stoi(m[1]));
  return plans;
}

/// The goal objects in the order a "plan N: skill(label object -> target), ..." line moves them.
std::vector<std::string> objects_in_order(const std::string& description) {
  static const std::regex kSlot(R"(\(\S+ ([^ ()]+))");
  std::vector<std::string> objects;
  for (auto it = std::sregex_iterator(description.begin(), description.end(), kSlot); it != std::sregex_iterator(); ++it)
    if (std::find(objects.begin(), objects.end(), (*it)[1].str()) == objects.end()) objects.push_back((*it)[1].str());
  return objects;
}

/// Whether `first` comes before `second` in `objects` (both present).
bool moved_before(const std::vector<std::string>& objects, const std::string& first, const std::string& second) {
  const auto a = std::find(objects.begin(), objects.end(), first), b = std::find(objects.begin(), objects.end(), second);
  return a != objects.end() && b != objects.end() && a < b;
}

std::string describe(world::TaskKind kind, std::uint64_t seed, const Variant& variant) {
  return std::string(world::to_string(kind)) + " seed " + std::to_string(seed) + " (" + variant.name + ")";
}

class PolicyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    field_ = new descriptor::AnalyticField();
    library_ = new policy::FeatureLibrary<descriptor::AnalyticField>(
        policy::make_feature_library(*field_, world::skills_from_demonstrations(kDemos, full_surface())));
    camera_library_ = new policy::FeatureLibrary<descriptor::AnalyticField>(
        policy::make_feature_library(*field_, world::skills_from_demonstrations(kDemos, world::ObservationSettings{})));
    trials_ = new std::map<std::tuple<world::TaskKind, std::uint64_t, std::string>, Trial>();
  }
  static void TearDownTestSuite() {
    delete trials_;
    delete camera_library_;
    delete library_;
    delete field_;
  }

  /// The trial of `kind` at `seed` with `variant`'s settings and the harness's library, run once for every test
  /// that reads it (a trial takes 0.3 to 1.5 s).
  static const Trial& trial_of(world::TaskKind kind, std::uint64_t seed, const Variant& variant) {
    const auto key = std::make_tuple(kind, seed, variant.name);
    auto it = trials_->find(key);
    if (it == trials_->end()) {
      world::TrialSettings settings;
      settings.observation.seed = seed;
      settings.policy.seed = seed;
      variant.apply(settings);
      it = trials_->emplace(key, world::run_trial(world::make_task(kind, seed), *field_, *camera_library_, settings)).first;
    }
    return it->second;
  }
  /// How many trials of `kind` over seed_range() succeed with `variant`, printed for the record.
  static int success_count(world::TaskKind kind, const Variant& variant) {
    int n = 0;
    for (const std::uint64_t seed : seed_range()) n += trial_of(kind, seed, variant).success;
    std::printf("[ rate     ] %s seeds %llu-%llu, %s: %d of %d succeed\n", world::to_string(kind),
                static_cast<unsigned long long>(kFirstSeed), static_cast<unsigned long long>(kFirstSeed + kSeedCount - 1),
                variant.name.c_str(), n, kSeedCount);
    return n;
  }

  static descriptor::AnalyticField* field_;
  static policy::FeatureLibrary<descriptor::AnalyticField>* library_;  ///< demonstrations seen whole
  /// The harness's library (table1, the demo): demonstrations seen by the cameras.
  static policy::FeatureLibrary<descriptor::AnalyticField>* camera_library_;
  static std::map<std::tuple<world::TaskKind, std::uint64_t, std::string>, Trial>* trials_;
};
descriptor::AnalyticField* PolicyTest::field_ = nullptr;
policy::FeatureLibrary<descriptor::AnalyticField>* PolicyTest::library_ = nullptr;
policy::FeatureLibrary<descriptor::AnalyticField>* PolicyTest::camera_library_ = nullptr;
std::map<std::tuple<world::TaskKind, std::uint64_t, std::string>, Trial>* PolicyTest::trials_ = nullptr;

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

// The margin of every floor on a success count below: a change of which seeds fail moves a count of 8 by a seed or
// two without anything being wrong; a mechanism that stops working loses more.
constexpr int kMarginSeeds = 2;

TEST_F(PolicyTest, GraspRetriesFollowAFailedPlanAndNeverLoseASeed) {
  // A skill plan that failed is simulated again holding an object another way (the hand turned, the next grasp
  // optimum) before the next plan, at most max_grasp_retries times per plan; with 0 it never is. Retries come before
  // the plans a run without them tries next, so over a range they cost no successes.
  // Measured on seeds 3000-3007, retries on / off: MugInsertion 7 / 7 of 8, TableClearHard 6 / 6 of 8 (3 trials
  // retried a grasp; none of them was saved by it on this range).
  const int max_retries = policy::PlanEnumerationSettings{}.max_grasp_retries;
  int retried = 0;
  for (const auto& [kind, measured] : {std::pair{world::TaskKind::kMugInsertion, 7}, std::pair{world::TaskKind::kTableClearHard, 6}}) {
    for (const std::uint64_t seed : seed_range()) {
      const Trial& with = trial_of(kind, seed, kDefault);
      const Trial& without = trial_of(kind, seed, kNoGraspRetries);
      EXPECT_EQ(without.plan.grasp_retries, 0) << describe(kind, seed, kNoGraspRetries);
      EXPECT_FALSE(logged(without, "retrying")) << describe(kind, seed, kNoGraspRetries);
      const std::string where = describe(kind, seed, kDefault);
      const auto& log = with.plan.log;
      int retry_lines = 0;
      std::smatch m, failed;
      for (std::size_t i = 0; i < log.size(); ++i) {
        if (!std::regex_search(log[i], m, kRetryLine)) continue;
        ++retry_lines;
        // Each retry follows its own plan's failure, on the line before it.
        ASSERT_GT(i, 0u) << where;
        ASSERT_TRUE(std::regex_search(log[i - 1], failed, kFailedLine)) << where << ": " << log[i - 1];
        EXPECT_EQ(failed[1].str(), m[1].str()) << where << ": " << log[i];
      }
      EXPECT_EQ(retry_lines, with.plan.grasp_retries) << where;
      EXPECT_LE(with.plan.grasp_retries, max_retries * static_cast<int>(simulated_plans(with).size())) << where;
      retried += with.plan.grasp_retries > 0;
    }
    const int on = success_count(kind, kDefault);
    EXPECT_GE(on, success_count(kind, kNoGraspRetries)) << world::to_string(kind);
    EXPECT_GE(on, measured - kMarginSeeds) << world::to_string(kind);
  }
  std::printf("[ count    ] %d of %d trials retried a grasp\n", retried, 2 * kSeedCount);
}

TEST_F(PolicyTest, ABlockedPlanIsNotRetriedAndTheOrderThatMovesTheBlockerFirstComesNext) {
  // TableClearHard: a plan whose skill is blocked by a goal object that the plan moves later ("plan N is blocked by
  // 'X'") gets no grasp retries (another grasp of the blocked object does not move X), and the placement order that
  // moves X before the blocked object comes next, unless no such order is left. (Seeds 3000-3007: 1 of 8 trials,
  // 3001, had a blocked plan, with and without retries; the count is printed, not asserted.)
  int blocked = 0, reordered = 0;
  for (const Variant* variant : {&kDefault, &kNoGraspRetries}) {
    for (const std::uint64_t seed : seed_range()) {
      const Trial& t = trial_of(world::TaskKind::kTableClearHard, seed, *variant);
      const std::string where = describe(world::TaskKind::kTableClearHard, seed, *variant);
      const auto& log = t.plan.log;
      std::map<int, std::vector<std::string>> plan_objects;  // by plan number: the objects in the order it moves them
      std::smatch m;
      for (const auto& line : log)
        if (std::regex_search(line, m, kPlanLine)) plan_objects[std::stoi(m[1])] = objects_in_order(m[2]);
      for (std::size_t i = 0; i < log.size(); ++i) {
        if (!std::regex_search(log[i], m, kBlockedLine)) continue;
        ++blocked;
        const int number = std::stoi(m[1]);
        const std::string blocker = m[2];
        ASSERT_GT(i, 0u) << where;
        std::smatch failed;
        ASSERT_TRUE(std::regex_search(log[i - 1], failed, kFailedLine)) << where << ": " << log[i - 1];
        EXPECT_EQ(std::stoi(failed[1]), number) << where;
        // The blocked object is among those the plan moves before the blocker.
        ASSERT_TRUE(plan_objects.count(number)) << where;
        const auto& order = plan_objects[number];
        const auto at = std::find(order.begin(), order.end(), blocker);
        ASSERT_NE(at, order.end()) << where << ": plan " << number << " does not move '" << blocker << "'";
        const std::vector<std::string> earlier(order.begin(), at);
        EXPECT_FALSE(earlier.empty()) << where << ": '" << blocker << "' is moved first";
        for (std::size_t j = i + 1; j < log.size(); ++j) {
          if (std::regex_search(log[j], m, kRetryLine)) {
            EXPECT_NE(std::stoi(m[1]), number) << where << ": " << log[j];
          }
        }
        std::smatch next;
        if (i + 1 < log.size() && std::regex_search(log[i + 1], next, kReorderLine)) {
          // The next line names the order that moves the blocker first, and the next plan comes from it.
          ++reordered;
          const std::string blocked_object = next[2];
          EXPECT_EQ(next[1].str(), blocker) << where;
          EXPECT_NE(std::find(earlier.begin(), earlier.end(), blocked_object), earlier.end()) << where << ": " << log[i + 1];
          for (std::size_t j = i + 2; j < log.size(); ++j) {
            if (!std::regex_search(log[j], m, kPlanLine)) continue;
            EXPECT_TRUE(moved_before(objects_in_order(m[2]), blocker, blocked_object)) << where << ": " << log[j];
            break;
          }
        } else {
          // No such order was left: no later plan moves the blocker before an object that plan N moved before it.
          for (const auto& [later, objects] : plan_objects) {
            if (later <= number) continue;
            for (const auto& e : earlier)
              EXPECT_FALSE(moved_before(objects, blocker, e)) << where << ": plan " << later << " was left to try";
          }
        }
      }
    }
  }
  std::printf("[ count    ] %d blocked plans over %d TableClearHard trials, %d followed by the reorder\n", blocked,
              2 * kSeedCount, reordered);
}

TEST_F(PolicyTest, KnownFailuresAreSkippedWithoutChangingTheOutcome) {
  // A plan that an earlier failure rules out (the same skills up to where an earlier plan failed; an object's skills
  // that failed against the fixed scene in another order) is skipped instead of simulated. The documented claim:
  // skipping changes no outcome, only the work. So on every seed of the range the trial has the same success and
  // failure kind either way, and skipping never simulates more plans. TableClearHard: its two placement orders give
  // the skipping something to rule out (seeds 3000-3007: 2 trials skipped plans; on 3004 skipping simulated 2 plans
  // where simulating everything took 8, with the same outcome).
  int skipping = 0;
  for (const std::uint64_t seed : seed_range()) {
    const Trial& skip = trial_of(world::TaskKind::kTableClearHard, seed, kDefault);
    const Trial& simulate = trial_of(world::TaskKind::kTableClearHard, seed, kSimulateKnownFailures);
    const std::string where = describe(world::TaskKind::kTableClearHard, seed, kDefault);
    EXPECT_FALSE(logged(simulate, "skipped")) << describe(world::TaskKind::kTableClearHard, seed, kSimulateKnownFailures);
    EXPECT_EQ(skip.success, simulate.success) << where << ": " << skip.reason << " / " << simulate.reason;
    EXPECT_EQ(skip.failure_kind, simulate.failure_kind) << where << ": " << skip.reason << " / " << simulate.reason;
    EXPECT_LE(simulated_plans(skip).size(), simulated_plans(simulate).size()) << where;
    skipping += logged(skip, "skipped");
  }
  std::printf("[ count    ] %d of %d trials skipped a plan\n", skipping, kSeedCount);
}

TEST_F(PolicyTest, GoalsAreSampledUntilIKFollowsTheSkillAndTheLiftAfterIt) {
  // When no sampled goal configuration lets IK follow a skill, more sampling rounds look for one
  // (untrackable_goal_rounds; TableClearHard 1026), and a grasp's goal must also let IK follow the lift after it
  // (goals_follow_lift; MugInsertion 1041). Off, a goal is chosen only for reaching the skill's first pose: no more
  // successes than with them. Measured on MugInsertion seeds 3000-3007, on / off: 7 / 7 of 8 (neither shows on this
  // range: no trial there needs a later sampling round).
  for (const std::uint64_t seed : seed_range()) {
    const Trial& off = trial_of(world::TaskKind::kMugInsertion, seed, kNoGoalSelection);
    EXPECT_FALSE(logged(off, "sampling round")) << describe(world::TaskKind::kMugInsertion, seed, kNoGoalSelection);
    // Rounds after the first are numbered 2 .. 1 + untrackable_goal_rounds.
    for (const auto& line : trial_of(world::TaskKind::kMugInsertion, seed, kDefault).plan.log) {
      const auto at = line.find("found in sampling round ");
      if (at == std::string::npos) continue;
      const int round = std::stoi(line.substr(at + 24));
      EXPECT_GE(round, 2) << line;
      EXPECT_LE(round, 1 + policy::SkillSimulationSettings{}.untrackable_goal_rounds) << line;
    }
  }
  const int on = success_count(world::TaskKind::kMugInsertion, kDefault);
  EXPECT_GE(on, success_count(world::TaskKind::kMugInsertion, kNoGoalSelection));
  EXPECT_GE(on, 7 - kMarginSeeds);
}

TEST_F(PolicyTest, AGraspApproachesFromAGoalWhoseWayInClearsTheScene) {
  // A grasp's goal configuration is chosen for an approach, up to the closing step, that clears the observed scene
  // (MugInsertion 1004, 1021 and 1048 swept the forearm through the table on the way in), and the tracked skills are
  // checked against it; check_skill_collisions off turns both off. Measured on MugInsertion seeds 3000-3007, on /
  // off: 7 / 6 of 8 (off, 3007's plan collides at execution; 3004 fails planning either way).
  const int on = success_count(world::TaskKind::kMugInsertion, kDefault);
  EXPECT_GE(on, success_count(world::TaskKind::kMugInsertion, kNoSkillCollisions));
  EXPECT_GE(on, 7 - kMarginSeeds);
}

TEST_F(PolicyTest, SkillChecksAllowTheOverlapThatSensorNoiseExplains) {
  // At 5 mm noise the observed mug overlaps the observed cabinet during insertions that clear the true meshes
  // (MugInsertion 1000 and 1001 failed every plan so with the full check); the noise-aware check passes the overlap
  // the noise explains. Measured on MugInsertion seeds 3000-3007 at 5 mm, noise-aware / full check: 6 / 0 of 8 (a
  // margin of 6 seeds; the two noise-aware failures are missed grasps at execution).
  const int aware = success_count(world::TaskKind::kMugInsertion, kNoisy);
  EXPECT_GE(aware, success_count(world::TaskKind::kMugInsertion, kNoisyFullCheck));
  EXPECT_GE(aware, 6 - kMarginSeeds);
}

TEST_F(PolicyTest, AHeldMugCarriesItsUnseenBaseAwayFromTheTable) {
  // The resting base (the bottom edge the cameras did not see, completed down to the support) travels with a held
  // mug, so that the planner sees it sink to the table (TableClearHard 1003 collided so without it): no fewer
  // successes with it than without. Measured on TableClearHard seeds 3000-3007, with / without: 6 / 6 of 8 (and
  // 10 / 10 of 12 on 3000-3011: it does not show on this range).
  const int with = success_count(world::TaskKind::kTableClearHard, kDefault);
  EXPECT_GE(with, success_count(world::TaskKind::kTableClearHard, kNoRestingBase));
  EXPECT_GE(with, 6 - kMarginSeeds);
}

TEST_F(PolicyTest, ALiftIKCannotFinishIsKeptWhenTheObjectIsOffItsSupport) {
  // After a grasp, a straight lift that IK cannot follow to its end is kept when the object got min_partial_lift off
  // its support, and the transition to the next skill goes on from there (MugInsertion 1033 and 1049). Over the
  // TableClearHard range every kept lift stopped at least min_partial_lift up and its plan went on to the motion to
  // the next skill (planned, or failed planning it). Seeds 3000-3007: 3003 keeps one (MugInsertion keeps none there,
  // with or without goals chosen for their lift); the count is printed, not asserted.
  const double min_partial_lift = policy::SkillSimulationSettings{}.min_partial_lift;
  const world::TaskKind kind = world::TaskKind::kTableClearHard;
  int kept = 0;
  for (const std::uint64_t seed : seed_range()) {
    const auto& log = trial_of(kind, seed, kDefault).plan.log;
    const std::string where = describe(kind, seed, kDefault);
    for (std::size_t i = 0; i < log.size(); ++i) {
      const auto at = log[i].find("stopped ");
      if (log[i].find("the lift after") == std::string::npos || at == std::string::npos) continue;
      ++kept;
      EXPECT_GE(std::stod(log[i].substr(at + 8)), min_partial_lift) << where << ": " << log[i];
      bool went_on = false;
      std::smatch m;
      for (std::size_t j = i + 1; j < log.size() && !went_on; ++j) {
        if (log[j].rfind("  motion to ", 0) == 0) went_on = true;
        if (std::regex_search(log[j], m, kSimulatedLine)) {
          went_on = log[j].find("motion planning to the start of") != std::string::npos;
          break;
        }
      }
      EXPECT_TRUE(went_on) << where << ": " << log[i];
    }
  }
  std::printf("[ count    ] %d lifts kept over %d TableClearHard trials\n", kept, kSeedCount);
  // The lift that ends a pick is the goal, never cut short: a planned pick lifts the hand the whole lift_height.
  // (MugPicking seed 1041 without motion planning stopped 4 cm up when the final lift could be partial.)
  for (const std::uint64_t seed : seed_range()) {
    if (seed >= kFirstSeed + 3) break;
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    settings.policy.method = policy::config_of(policy::Method::kOursNoMotionPlanning);
    const auto pick = world::run_trial(world::make_task(world::TaskKind::kMugPicking, seed), *field_, *camera_library_, settings);
    if (!pick.plan.success) continue;
    const auto& lift = pick.plan.segments.back();
    ASSERT_EQ(lift.skill, "lift");
    const robot::PandaArm arm;
    const double height = arm.tool_pose(lift.path.back()).translation().z() - lift.hand_targets.front().translation().z();
    EXPECT_NEAR(height, settings.policy.simulation.lift_height - settings.policy.simulation.lift_height / settings.policy.simulation.lift_steps, 2e-3)
        << "seed " << seed;
  }
}

TEST_F(PolicyTest, AFailedTaskReportsTheBestPlansFailure) {
  // The plans after the first are fallbacks: the reason a user reads is that of the first plan simulated ("plan K
  // failed: <reason>" in the log), with how many plans were tried; the log keeps every plan's. Over the ranges above
  // (run here when this test runs alone, as under ctest); seeds 3000-3007 give 5 failed trials that tried more than
  // one plan.
  int reported = 0;
  const std::vector<std::pair<world::TaskKind, const Variant*>> ranges = {
      {world::TaskKind::kMugInsertion, &kDefault},
      {world::TaskKind::kTableClearHard, &kDefault},
      {world::TaskKind::kTableClearHard, &kNoGraspRetries}};
  for (const auto& [kind, variant] : ranges) {
    for (const std::uint64_t seed : seed_range()) {
      const Trial& t = trial_of(kind, seed, *variant);
      const std::string where = describe(kind, seed, *variant);
      if (t.plan.success) {
        EXPECT_TRUE(t.plan.failure.empty()) << where << ": " << t.plan.failure;
        continue;
      }
      if (t.plan.plans_tried == 0) continue;  // not planned (an object the cameras did not see)
      const auto first = std::find_if(t.plan.log.begin(), t.plan.log.end(),
                                      [](const std::string& line) { return std::regex_search(line, kFailedLine); });
      ASSERT_NE(first, t.plan.log.end()) << where;
      std::smatch m;
      ASSERT_TRUE(std::regex_search(*first, m, kFailedLine));
      const std::string reason = m[2];
      if (t.plan.plans_tried == 1) {
        EXPECT_EQ(t.plan.failure, reason) << where;
        continue;
      }
      EXPECT_EQ(t.plan.failure.rfind(reason, 0), 0u) << where << ": " << t.plan.failure << " vs " << *first;
      EXPECT_NE(t.plan.failure.find(std::to_string(t.plan.plans_tried) + " plans tried"), std::string::npos)
          << where << ": " << t.plan.failure;
      ++reported;
    }
  }
  std::printf("[ count    ] %d failed trials tried more than one plan\n", reported);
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
  nan_sigmas.simulation.noise_overlap_sigmas = std::nan("");
  EXPECT_THROW(plan_with(nan_sigmas), InvalidArgument);
  policy::PolicySettings no_radius;
  no_radius.observed.noise_estimate.radius = 0.0;
  EXPECT_THROW(plan_with(no_radius), InvalidArgument);
  policy::PolicySettings bad_smoothing;
  bad_smoothing.observed.cloud_smoothing.radius = -0.01;
  EXPECT_THROW(plan_with(bad_smoothing), InvalidArgument);
  policy::PolicySettings no_samples;
  no_samples.observed.noise_samples = 0;
  EXPECT_THROW(plan_with(no_samples), InvalidArgument);
  policy::PolicySettings negative_rounds;
  negative_rounds.simulation.untrackable_goal_rounds = -1;
  EXPECT_THROW(plan_with(negative_rounds), InvalidArgument);
  policy::PolicySettings negative_starts;
  negative_starts.adapt.contact_starts.count = -2;
  EXPECT_THROW(plan_with(negative_starts), InvalidArgument);
  policy::PolicySettings nan_band;
  nan_band.observed.resting_base.band = std::nan("");
  EXPECT_THROW(plan_with(nan_band), InvalidArgument);
  policy::PolicySettings no_spacing;
  no_spacing.observed.resting_base.spacing = 0.0;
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
      EXPECT_LE(segment.opening, stopped + 2.0 * (settings.policy.observed.cloud_radius + settings.policy.grasp_closure.max_offset) + 2e-3)
          << "seed " << seed;
      ++grasps;
      break;
    }
  }
  EXPECT_GE(grasps, 3);
}

}  // namespace
