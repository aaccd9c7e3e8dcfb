// Stage 3 of plan_task, the plan enumerator, on a hand-made skill library (box clouds, top grasps, drops into a
// bin) under the analytic field: k-best order and limits against brute force over every skill combination, the
// memory of failed prefixes and of per-object nogoods, reordering when a later-moved object blocks a plan, seeded
// random plans without skill reasoning, and the settings checks. No world, no robot.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "policy_test_support.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/planning/skill_cost.hpp"
#include "nodtamp/planning/task.hpp"
#include "nodtamp/policy/feature_library.hpp"
#include "nodtamp/policy/method.hpp"
#include "nodtamp/policy/plan_enumerator.hpp"
#include "nodtamp/se3/se3.hpp"
#include "nodtamp/skills/skill.hpp"

namespace {

using namespace nodtamp;
using policy::CandidatePlan;
using policy::PlanEnumerationSettings;
using policy::PlanEnumerator;
using policy::PlanFailure;
using Field = descriptor::AnalyticField;

se3::Pose translation(double x, double y, double z) {
  return se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x, y, z));
}

/// A top grasp at height z (tool z pointing down), turned `yaw` about the vertical, shifted `dx` along x.
se3::Pose top_grasp(double z, double yaw, double dx) {
  const Eigen::Matrix3d down = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return se3::make_pose(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * down,
                        Eigen::Vector3d(dx, 0.0, z));
}

/// A grasp skill: 4 steps approaching along the tool's z to object_T_grasp (open), then 2 closed there.
skills::Skill grasp_skill(const std::string& name, const std::string& category, const descriptor::Points& cloud,
                          const se3::Pose& object_T_grasp) {
  skills::Skill s;
  s.name = name;
  s.label = "grasp";
  s.object = category;  // the demonstration's object is named after its category, as the reference world does
  s.frame = skills::kEndEffector;
  s.category = category;
  s.object_cloud = cloud;
  for (int t = 0; t < 6; ++t) {
    const double back = t < 4 ? 0.06 * (1.0 - t / 3.0) : 0.0;
    s.object_T_ee.push_back(object_T_grasp * translation(0, 0, -back));
    s.object_T_frame.push_back(s.object_T_ee.back());
    s.gripper.push_back(t < 4 ? 1.0 : 0.0);
  }
  return s;
}

/// A placement skill: the object, held at object_T_ee, lowered 4 cm onto bin_T_object_final (closed), then let go.
skills::Skill place_skill(const std::string& name, const std::string& category, const descriptor::Points& cloud,
                          const se3::Pose& object_T_ee, const se3::Pose& bin_T_object_final) {
  skills::Skill s;
  s.name = name;
  s.label = "place";
  s.object = category;
  s.frame = "bin";
  s.category = category;
  s.object_cloud = cloud;
  for (int t = 0; t < 6; ++t) {
    const double up = t < 4 ? 0.04 * (1.0 - t / 3.0) : 0.0;
    s.object_T_frame.push_back(se3::inverse(bin_T_object_final * translation(0, 0, up)));
    s.object_T_ee.push_back(object_T_ee);
    s.gripper.push_back(t < 4 ? 0.0 : 1.0);
  }
  return s;
}

/// grasps x places skills for each category: grasps at different heights, yaws and offsets, placements holding the
/// object by some of those grasps and by others, so that transition costs differ (and some are 0).
std::vector<skills::Skill> make_library(const std::map<std::string, std::pair<int, int>>& counts) {
  std::vector<skills::Skill> library;
  std::uint64_t seed = 11;
  for (const auto& [category, n] : counts) {
    const descriptor::Points cloud = test::box_cloud(Eigen::Vector3d(0.02, 0.035, 0.04), 300, ++seed);
    for (int g = 0; g < n.first; ++g)
      library.push_back(grasp_skill(category + "_grasp_" + std::to_string(g), category, cloud,
                                    top_grasp(0.07 - 0.01 * g, 0.5 * g, 0.004 * g)));
    for (int p = 0; p < n.second; ++p)
      library.push_back(place_skill(category + "_place_" + std::to_string(p), category, cloud,
                                    top_grasp(0.065 - 0.012 * p, 0.9 * p, -0.003 * p), translation(0.01 * p, 0, 0.02)));
  }
  return library;
}

/// A small library and goal with the enumerator's other inputs (all outlive the enumerators made from them).
struct Fixture {
  Field field;
  policy::FeatureLibrary<Field> library;
  planning::Categories categories;
  planning::Goal goal;

  Fixture(const std::map<std::string, std::pair<int, int>>& counts, std::vector<planning::Placement> placements,
          planning::Categories scene_categories)
      : library(policy::make_feature_library(field, make_library(counts))),
        categories(std::move(scene_categories)),
        goal{std::move(placements)} {}

  PlanEnumerator<Field> make(const PlanEnumerationSettings& settings,
                             const policy::MethodConfig& method = policy::config_of(policy::Method::kOurs),
                             std::uint64_t seed = 0) const {
    return PlanEnumerator<Field>(goal, library.skills, categories, field, library.queries.hand, method, settings, seed);
  }

  /// The paper's cost of a plan: sum of SkillTransitionCost between consecutive slots (computed afresh).
  double cost_of(const std::vector<int>& skills) const {
    planning::SkillTransitionCost<Field> transition(field, library.queries.hand);
    double c = 0.0;
    for (std::size_t i = 0; i + 1 < skills.size(); ++i)
      c += transition(library.skills[static_cast<std::size_t>(skills[i])],
                      library.skills[static_cast<std::size_t>(skills[i + 1])]);
    return c;
  }

  /// Every combination of a skeleton's candidates (library indices per slot).
  static std::vector<std::vector<int>> all_plans(const planning::Skeleton& skeleton) {
    std::vector<std::vector<int>> out{{}};
    for (const auto& slot : skeleton) {
      std::vector<std::vector<int>> longer;
      for (const auto& prefix : out)
        for (int k : slot.candidates) {
          longer.push_back(prefix);
          longer.back().push_back(k);
        }
      out = std::move(longer);
    }
    return out;
  }
};

/// Two objects of different categories (their demonstrations' objects differ, so cross-object transitions cost 0).
Fixture two_objects(int mug_grasps = 3, int mug_places = 2, int bowl_grasps = 2, int bowl_places = 2) {
  return Fixture({{"mug", {mug_grasps, mug_places}}, {"bowl", {bowl_grasps, bowl_places}}},
                 {{"mug_a", "bin_1"}, {"bowl_b", "bin_2"}},
                 {{"mug_a", "mug"}, {"bowl_b", "bowl"}, {"bin_1", "bin"}, {"bin_2", "bin"}});
}

Fixture one_object(int grasps = 4, int places = 3) {
  return Fixture({{"mug", {grasps, places}}}, {{"mug_a", "bin_1"}}, {{"mug_a", "mug"}, {"bin_1", "bin"}});
}

std::vector<CandidatePlan> drain(PlanEnumerator<Field>& enumerator) {
  std::vector<CandidatePlan> out;
  while (auto c = enumerator.next()) out.push_back(*c);
  return out;
}

/// The skills a plan gives `object` (in slot order).
std::vector<int> skills_of(const CandidatePlan& plan, const std::string& object) {
  std::vector<int> out;
  for (std::size_t i = 0; i < plan.skeleton->size(); ++i)
    if ((*plan.skeleton)[i].object == object) out.push_back(plan.skills[i]);
  return out;
}

using test::invalid_argument_message;

TEST(PlanEnumerator, AtMostMaxPlansPerOrderInNonDecreasingCostOverAtMostMaxOrders) {
  const Fixture f = two_objects();
  for (const int max_plans : {1, 3, 5}) {
    for (const int max_orders : {1, 2, 5}) {
      auto enumerator = f.make({.max_plans = max_plans, .max_orders = max_orders});
      EXPECT_EQ(enumerator.orders().size(), static_cast<std::size_t>(std::min(max_orders, 2)));
      const auto plans = drain(enumerator);
      std::map<std::size_t, std::vector<double>> costs;
      for (std::size_t n = 0; n < plans.size(); ++n) {
        const CandidatePlan& p = plans[n];
        EXPECT_EQ(p.number, static_cast<int>(n) + 1);
        ASSERT_LT(p.order, enumerator.orders().size());
        EXPECT_TRUE(p.skipped.empty()) << "nothing failed, nothing is skipped";
        ASSERT_NE(p.skeleton, nullptr);
        ASSERT_EQ(p.skills.size(), p.skeleton->size());
        for (std::size_t i = 0; i < p.skills.size(); ++i) {
          const auto& c = (*p.skeleton)[i].candidates;
          EXPECT_NE(std::find(c.begin(), c.end(), p.skills[i]), c.end()) << "slot " << i << " has a foreign skill";
        }
        costs[p.order].push_back(p.cost);
      }
      EXPECT_LE(costs.size(), static_cast<std::size_t>(max_orders));
      for (const auto& [order, c] : costs) {
        // 24 plans per order: each order yields exactly max_plans here.
        EXPECT_EQ(c.size(), static_cast<std::size_t>(max_plans)) << "order " << order;
        EXPECT_TRUE(std::is_sorted(c.begin(), c.end())) << "order " << order << " max_plans " << max_plans;
      }
      // Without failures the orders come one after the other, the given order first.
      for (std::size_t n = 1; n < plans.size(); ++n) EXPECT_LE(plans[n - 1].order, plans[n].order);
      if (!plans.empty()) {
        EXPECT_EQ(plans.front().order, 0u);
      }
      EXPECT_FALSE(enumerator.next().has_value()) << "an exhausted enumerator stays exhausted";
    }
  }
  // One placement has one order, whatever max_orders allows.
  const Fixture single = one_object();
  auto enumerator = single.make({.max_plans = 2, .max_orders = 6});
  EXPECT_EQ(enumerator.orders().size(), 1u);
  EXPECT_EQ(drain(enumerator).size(), 2u);
}

TEST(PlanEnumerator, CostsMatchBruteForceOverEverySkillCombination) {
  // Compare costs, not indices (ties may pick either plan), as OMPL's tests do.
  for (const Fixture& f : {one_object(), two_objects()}) {
    const auto orders = planning::skeleton_orders(f.goal, 2);
    for (const int max_plans : {1, 7, 1000}) {
      auto enumerator = f.make({.max_plans = max_plans, .max_orders = 2});
      const auto plans = drain(enumerator);
      for (std::size_t o = 0; o < orders.size(); ++o) {
        const planning::Skeleton skeleton = planning::make_skeleton(orders[o], f.library.skills, f.categories);
        std::vector<double> brute;
        for (const auto& combination : Fixture::all_plans(skeleton)) brute.push_back(f.cost_of(combination));
        std::sort(brute.begin(), brute.end());
        std::vector<double> enumerated;
        std::set<std::vector<int>> distinct;
        for (const auto& p : plans) {
          if (p.order != o) continue;
          enumerated.push_back(p.cost);
          distinct.insert(p.skills);
          // The cost it claims is the cost of the skills it names.
          EXPECT_NEAR(p.cost, f.cost_of(p.skills), 1e-9);
        }
        const std::size_t expected = std::min<std::size_t>(brute.size(), static_cast<std::size_t>(max_plans));
        ASSERT_EQ(enumerated.size(), expected) << "order " << o;
        EXPECT_EQ(distinct.size(), expected) << "no plan is yielded twice";
        for (std::size_t k = 0; k < expected; ++k) EXPECT_NEAR(enumerated[k], brute[k], 1e-9) << "plan " << k;
      }
    }
  }
}

TEST(PlanEnumerator, AFailedPrefixSkipsEveryLaterPlanThatStartsWithIt) {
  const Fixture f = one_object(4, 3);  // 12 plans, 3 per grasp
  for (const std::size_t failed_slot : {std::size_t{0}, std::size_t{1}}) {
    auto enumerator = f.make({.max_plans = 1000, .max_orders = 1});
    const auto first = enumerator.next();
    ASSERT_TRUE(first);
    // touched_movable: no object nogood, the prefix alone is learnt.
    PlanFailure failure;
    failure.last_failed_slot = failed_slot;
    failure.touched_movable = true;
    failure.failing_objects = {"mug_a"};
    EXPECT_EQ(enumerator.record_failure(*first, failure), "");
    const std::vector<int> prefix(first->skills.begin(), first->skills.begin() + static_cast<std::ptrdiff_t>(failed_slot) + 1);
    const auto rest = drain(enumerator);
    ASSERT_EQ(rest.size(), 11u) << "skipped plans are still enumerated";
    int skipped = 0;
    for (const auto& p : rest) {
      const bool starts_with = std::equal(prefix.begin(), prefix.end(), p.skills.begin());
      EXPECT_EQ(!p.skipped.empty(), starts_with) << "plan " << p.number << ": '" << p.skipped << "'";
      skipped += !p.skipped.empty();
    }
    // Failed at the grasp: the 2 other placements after that grasp; failed at the placement: the whole plan, which
    // is never yielded again.
    EXPECT_EQ(skipped, failed_slot == 0 ? 2 : 0);
  }
  // With skip_known_failures off every plan is simulated.
  auto enumerator = f.make({.max_plans = 1000, .max_orders = 1, .skip_known_failures = false});
  const auto first = enumerator.next();
  ASSERT_TRUE(first);
  PlanFailure failure;
  failure.touched_movable = true;
  failure.failing_objects = {"mug_a"};
  enumerator.record_failure(*first, failure);
  for (const auto& p : drain(enumerator)) EXPECT_TRUE(p.skipped.empty()) << "plan " << p.number;
}

// The enumeration of both orders of {mug_a -> bin_1, bowl_b -> bin_2} after the first plan of order 0 failed with
// `failure`; the first plan keeps a copy of its skeleton (the enumerator that owned it is gone).
struct AfterFailure {
  planning::Skeleton first_skeleton;
  CandidatePlan first;
  std::vector<CandidatePlan> rest;  // their skeleton pointers dangle: only order, skills and skipped are read
  std::vector<std::vector<int>> rest_bowl_skills;
};
AfterFailure after_failure_of_first(const Fixture& f, const PlanFailure& failure, const policy::MethodConfig& method) {
  AfterFailure out;
  auto enumerator = f.make({.max_plans = 1000, .max_orders = 2}, method);
  const auto first = enumerator.next();
  EXPECT_TRUE(first);
  if (!first) return out;
  EXPECT_EQ(first->order, 0u);
  out.first = *first;
  out.first_skeleton = *first->skeleton;
  enumerator.record_failure(*first, failure);
  out.rest = drain(enumerator);
  for (const auto& p : out.rest) out.rest_bowl_skills.push_back(skills_of(p, "bowl_b"));
  for (auto& p : out.rest) p.skeleton = nullptr;
  out.first.skeleton = nullptr;
  return out;
}

TEST(PlanEnumerator, AnObjectNogoodSkipsThatObjectsSkillsInTheOtherOrderToo) {
  const Fixture f = two_objects();  // order 0: mug_a then bowl_b (slots 0-1 mug, 2-3 bowl); order 1 the other way
  for (const std::size_t failed_slot : {std::size_t{2}, std::size_t{3}}) {
    PlanFailure failure;
    failure.last_failed_slot = failed_slot;  // bowl_b's grasp, or its placement
    failure.touched_movable = false;         // only the fixed scene: holds in every order
    failure.failing_objects = {"bowl_b"};
    AfterFailure r = after_failure_of_first(f, failure, policy::config_of(policy::Method::kOurs));
    ASSERT_EQ(r.rest.size(), 24u + 23u);
    // The nogood: bowl_b's skills of the failed plan up to the failed slot.
    r.first.skeleton = &r.first_skeleton;
    std::vector<int> nogood = skills_of(r.first, "bowl_b");
    nogood.resize(failed_slot == 2 ? 1 : 2);
    int skipped_in_other_order = 0, simulated_in_other_order = 0;
    for (std::size_t n = 0; n < r.rest.size(); ++n) {
      const CandidatePlan& p = r.rest[n];
      const std::vector<int>& bowl = r.rest_bowl_skills[n];
      const bool matches = std::equal(nogood.begin(), nogood.end(), bowl.begin());
      EXPECT_EQ(!p.skipped.empty(), matches) << "order " << p.order << " plan " << p.number << ": '" << p.skipped << "'";
      if (p.order == 1) (matches ? skipped_in_other_order : simulated_in_other_order)++;
    }
    EXPECT_GT(skipped_in_other_order, 0);
    EXPECT_GT(simulated_in_other_order, 0);
  }
}

TEST(PlanEnumerator, NoObjectNogoodWhenTheFailureTouchedAMovableObjectOrWithoutMotionPlanning) {
  const Fixture f = two_objects();
  struct Case {
    const char* what;
    bool touched_movable;
    std::set<std::string> failing;
    policy::Method method;
  };
  const Case cases[] = {
      {"touched a movable object", true, {"bowl_b"}, policy::Method::kOurs},
      {"two failing objects", false, {"bowl_b", "mug_a"}, policy::Method::kOurs},
      {"straight transitions depend on the order", false, {"bowl_b"}, policy::Method::kOursNoMotionPlanning},
  };
  for (const Case& c : cases) {
    PlanFailure failure;
    failure.last_failed_slot = 2;
    failure.touched_movable = c.touched_movable;
    failure.failing_objects = c.failing;
    const AfterFailure r = after_failure_of_first(f, failure, policy::config_of(c.method));
    ASSERT_EQ(r.rest.size(), 24u + 23u) << c.what;
    const std::vector<int> prefix(r.first.skills.begin(), r.first.skills.begin() + 3);
    for (const auto& p : r.rest) {
      // Only the failed prefix, in the failed plan's own order.
      const bool expected = p.order == 0 && std::equal(prefix.begin(), prefix.end(), p.skills.begin());
      EXPECT_EQ(!p.skipped.empty(), expected) << c.what << ": order " << p.order << " plan " << p.number;
    }
  }
}

TEST(PlanEnumerator, BlockedByAnObjectMovedLaterPutsTheOrderThatMovesItFirstNext) {
  const Fixture f = two_objects();
  for (const bool replan : {true, false}) {
    auto method = policy::config_of(policy::Method::kOurs);
    method.replan_on_failure = replan;
    const int max_plans = 4;
    auto enumerator = f.make({.max_plans = max_plans, .max_orders = 2}, method);
    ASSERT_EQ(enumerator.orders().size(), 2u);
    ASSERT_EQ(enumerator.orders()[0][0].object, "mug_a");
    const auto first = enumerator.next();
    ASSERT_TRUE(first);
    ASSERT_EQ(first->order, 0u);
    PlanFailure failure;
    failure.last_failed_slot = 0;  // mug_a's grasp, blocked by bowl_b, which order 0 moves later
    failure.touched_movable = true;
    failure.blocked_by = "bowl_b";
    failure.blocked_object = "mug_a";
    failure.failing_objects = {"mug_a"};
    const std::string line = enumerator.record_failure(*first, failure);
    const auto rest = drain(enumerator);
    ASSERT_EQ(rest.size(), static_cast<std::size_t>(2 * max_plans - 1));
    if (replan) {
      EXPECT_NE(line.find("'bowl_b'"), std::string::npos) << line;
      EXPECT_NE(line.find("'mug_a'"), std::string::npos) << line;
      EXPECT_LT(line.find("'bowl_b'"), line.find("'mug_a'")) << "moves 'bowl_b' before 'mug_a': " << line;
      // The remedy first (all of it), then the blocked order resumes where it stopped.
      for (int k = 0; k < max_plans; ++k) EXPECT_EQ(rest[static_cast<std::size_t>(k)].order, 1u) << "plan " << k + 2;
      for (std::size_t k = static_cast<std::size_t>(max_plans); k < rest.size(); ++k) EXPECT_EQ(rest[k].order, 0u);
      const auto& remedy = enumerator.orders()[1];
      EXPECT_EQ(remedy[0].object, "bowl_b");
    } else {
      EXPECT_EQ(line, "");
      for (int k = 0; k < max_plans - 1; ++k) EXPECT_EQ(rest[static_cast<std::size_t>(k)].order, 0u);
    }
  }
  // No order moves the blocker first (only one order is tried): nothing to reorder.
  auto enumerator = f.make({.max_plans = 4, .max_orders = 1});
  const auto first = enumerator.next();
  ASSERT_TRUE(first);
  PlanFailure failure;
  failure.blocked_by = "bowl_b";
  failure.blocked_object = "mug_a";
  failure.failing_objects = {"mug_a"};
  EXPECT_EQ(enumerator.record_failure(*first, failure), "");
  for (const auto& p : drain(enumerator)) EXPECT_EQ(p.order, 0u);
}

TEST(PlanEnumerator, TheRemedyIsTheFirstQueuedOrderThatMovesTheBlockerBeforeTheBlocked) {
  // Three objects, six orders. Blocked by cup_c while grasping mug_a in (mug, bowl, cup): the first later order
  // with cup_c before mug_a is (bowl, cup, mug); then the blocked order resumes, then the rest in their order.
  const Fixture f({{"mug", {2, 1}}, {"bowl", {1, 1}}, {"cup", {1, 1}}},
                  {{"mug_a", "bin_1"}, {"bowl_b", "bin_2"}, {"cup_c", "bin_3"}},
                  {{"mug_a", "mug"}, {"bowl_b", "bowl"}, {"cup_c", "cup"}, {"bin_1", "bin"}, {"bin_2", "bin"}, {"bin_3", "bin"}});
  auto enumerator = f.make({.max_plans = 2, .max_orders = 6});
  const auto& orders = enumerator.orders();
  ASSERT_EQ(orders.size(), 6u);
  auto position = [&](std::size_t o, const std::string& object) {
    for (std::size_t i = 0; i < orders[o].size(); ++i)
      if (orders[o][i].object == object) return i;
    return orders[o].size();
  };
  std::size_t remedy = 1;
  while (remedy < orders.size() && position(remedy, "cup_c") > position(remedy, "mug_a")) ++remedy;
  ASSERT_LT(remedy, orders.size());
  EXPECT_EQ(orders[remedy][0].object, "bowl_b");
  EXPECT_EQ(orders[remedy][1].object, "cup_c");
  const auto first = enumerator.next();
  ASSERT_TRUE(first);
  PlanFailure failure;
  failure.touched_movable = true;
  failure.blocked_by = "cup_c";
  failure.blocked_object = "mug_a";
  failure.failing_objects = {"mug_a"};
  EXPECT_FALSE(enumerator.record_failure(*first, failure).empty());
  std::vector<std::size_t> sequence;
  for (const auto& p : drain(enumerator)) sequence.push_back(p.order);
  std::vector<std::size_t> expected = {remedy, remedy, 0};
  for (std::size_t o = 1; o < orders.size(); ++o)
    if (o != remedy) expected.insert(expected.end(), {o, o});
  EXPECT_EQ(sequence, expected);
}

TEST(PlanEnumerator, RandomPlansWithoutSkillReasoningAreReproducibleFromTheSeedAndDifferAcrossSeeds) {
  const Fixture f = two_objects(3, 3, 3, 3);  // 81 plans per order
  const auto method = policy::config_of(policy::Method::kOursNoSkillReasoning);
  ASSERT_FALSE(method.skill_reasoning);
  auto sequence = [&](std::uint64_t seed) {
    auto enumerator = f.make({.max_plans = 4, .max_orders = 2}, method, seed);
    std::vector<std::vector<int>> out;
    for (const auto& p : drain(enumerator)) {
      EXPECT_EQ(p.cost, 0.0);
      EXPECT_TRUE(p.skipped.empty());
      for (std::size_t i = 0; i < p.skills.size(); ++i) {
        const auto& c = (*p.skeleton)[i].candidates;
        EXPECT_NE(std::find(c.begin(), c.end(), p.skills[i]), c.end());
      }
      out.push_back(p.skills);
    }
    EXPECT_EQ(out.size(), 8u) << "random plans never run out";
    return out;
  };
  std::set<std::vector<std::vector<int>>> distinct;
  const int seeds = 10;
  for (int seed = 0; seed < seeds; ++seed) {
    const auto a = sequence(static_cast<std::uint64_t>(seed));
    EXPECT_EQ(a, sequence(static_cast<std::uint64_t>(seed))) << "seed " << seed;
    distinct.insert(a);
  }
  // Two seeds agree on all 8 plans of 81 choices each with probability 81^-8 per pair if the draws are independent:
  // every pair of the 10 sequences differs.
  EXPECT_EQ(distinct.size(), static_cast<std::size_t>(seeds));
  // Without skill reasoning nothing is learnt from a failure: no plan is skipped, however many repeat.
  auto enumerator = f.make({.max_plans = 200, .max_orders = 1}, method, 3);
  const auto first = enumerator.next();
  ASSERT_TRUE(first);
  PlanFailure failure;
  failure.failing_objects = {"mug_a"};
  enumerator.record_failure(*first, failure);
  int repeats_of_prefix = 0;
  for (const auto& p : drain(enumerator)) {
    EXPECT_TRUE(p.skipped.empty());
    repeats_of_prefix += p.skills[0] == first->skills[0];
  }
  EXPECT_GT(repeats_of_prefix, 0) << "the random draws repeat the failed grasp (1 in 3 of 199 draws)";
}

TEST(PlanEnumerator, BadSettingsThrowNamingTheField) {
  const Fixture f = one_object();
  EXPECT_NE(invalid_argument_message([&] { f.make({.max_plans = 0}); }).find("max_plans"), std::string::npos);
  EXPECT_NE(invalid_argument_message([&] { f.make({.max_orders = 0}); }).find("max_orders"), std::string::npos);
  EXPECT_NE(invalid_argument_message([&] { f.make({.max_grasp_retries = -1}); }).find("max_grasp_retries"),
            std::string::npos);
  EXPECT_NO_THROW(f.make({.max_grasp_retries = 0}));
  EXPECT_NE(invalid_argument_message([] {
              policy::validate(PlanEnumerationSettings{.max_plans = -3}, "PolicySettings.enumeration");
            }).find("PolicySettings.enumeration.max_plans"),
            std::string::npos);
  // A goal object whose category no skill has: the error names the category when its order is first searched.
  Fixture unknown = one_object();
  unknown.goal.placements = {{"teapot", "bin_1"}};
  auto enumerator = unknown.make({});
  EXPECT_NE(invalid_argument_message([&] { enumerator.next(); }).find("'teapot'"), std::string::npos);
}

}  // namespace
