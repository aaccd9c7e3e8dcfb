#pragma once
/// @file plan_enumerator.hpp
/// Stage 3 of plan_task: the plan enumerator. It yields skill plans in the order they should be simulated: for each
/// placement order of the goal (planning::skeleton_orders) the k best skill plans by feature cost
/// (planning::UniformCostSkillSearch), or seeded random ones without skill reasoning; and it remembers what failed:
/// - a plan that starts with the skills of a failed plan, up to its failed slot, fails the same way (simulation is
///   deterministic given its skills) and is skipped;
/// - one object's skills that failed against the fixed scene alone (fixtures, the table, IK; not another movable
///   object, whose place the order changes) fail in every order, and a plan giving that object those skills is
///   skipped;
/// - a plan blocked by an object the order moves later puts the order that moves that object first next.
/// It needs no world and no robot: only the goal, the skill library and the method.
/// Lifetime and thread safety: it refers to the goal, the library's skills and the field (which must outlive it);
/// one enumerator belongs to one plan_task call on one thread. It does not move (its searches refer to it).

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/planning/skill_cost.hpp"
#include "nodtamp/planning/skill_search.hpp"
#include "nodtamp/planning/task.hpp"
#include "nodtamp/policy/method.hpp"
#include "nodtamp/skills/skill.hpp"

namespace nodtamp::policy {

/// Which skill plans are tried (validated by validate()).
struct PlanEnumerationSettings {
  int max_plans = 4;   ///< skill plans tried per placement order
  int max_orders = 2;  ///< placement orders tried
  /// Skip a skill plan that an earlier failure already rules out (skill-reasoning methods; see the file comment).
  /// Off, every plan the search yields is simulated: slower, with the same outcomes (docs/policy.md).
  bool skip_known_failures = true;
  /// Retries of a failed skill plan before the next one, each holding the failed skill's object another way: the
  /// grasp's hand turned the other way (when a later skill failed; motion planning methods), then the grasp anchored
  /// at its contact step's next distinct optimum (AdaptSettings::anchor_optimum). 0 turns retries off.
  int max_grasp_retries = 3;
};

/// Throws InvalidArgument naming the field (prefixed by `where`) unless every setting is usable.
inline void validate(const PlanEnumerationSettings& s, const std::string& where) {
  if (s.max_plans < 1) detail::fail(where + ".max_plans must be >= 1");
  if (s.max_orders < 1) detail::fail(where + ".max_orders must be >= 1");
  if (s.max_grasp_retries < 0) detail::fail(where + ".max_grasp_retries must be >= 0");
}

/// One skill plan to simulate: a skill per slot of its order's skeleton.
struct CandidatePlan {
  int number = 0;                             ///< 1, 2, ...: how many plans were enumerated so far, this one included
  std::size_t order = 0;                      ///< index into the enumerator's placement orders
  const planning::Skeleton* skeleton = nullptr;  ///< the order's skeleton (owned by the enumerator)
  std::vector<int> skills;                    ///< library index per slot
  double cost = 0.0;                          ///< the search's feature cost (0 without skill reasoning)
  /// Non-empty: why this plan is not simulated (an earlier failure rules it out).
  std::string skipped;
};

/// What a simulated plan's failures (over its grasp retries) ran into: what the enumerator learns from it.
struct PlanFailure {
  std::size_t last_failed_slot = 0;     ///< the latest slot any retry failed at
  bool touched_movable = false;         ///< a failure met another movable object, or its cause is unknown
  std::string blocked_by;               ///< non-empty: a movable object the order moves later blocked the plan
  std::string blocked_object;           ///< the object whose skill was blocked
  std::set<std::string> failing_objects;  ///< the objects whose skills failed
};

template <descriptor::DescriptorField Field>
class PlanEnumerator {
 public:
  /// `seed` seeds the random plans of methods without skill reasoning (seed_streams::kRandomSkillChoice).
  PlanEnumerator(const planning::Goal& goal, const std::vector<skills::Skill>& library,
                 const planning::Categories& categories, const Field& field, const descriptor::Points& hand_queries,
                 const MethodConfig& method, const PlanEnumerationSettings& settings, std::uint64_t seed)
      : library_(library), categories_(categories), method_(method), settings_(settings),
        random_choice_(derive_seed(seed, seed_streams::kRandomSkillChoice)), transition_(field, hand_queries),
        orders_(planning::skeleton_orders(goal, settings.max_orders)) {
    validate(settings, "PlanEnumerationSettings");
    searches_.resize(orders_.size());
    for (std::size_t o = 0; o < orders_.size(); ++o) queue_.push_back(o);
    for (const auto& p : goal.placements) movable_objects_.insert(p.object);
  }
  PlanEnumerator(const PlanEnumerator&) = delete;
  PlanEnumerator& operator=(const PlanEnumerator&) = delete;

  /// The next plan to consider, or nullopt when every order has yielded max_plans plans or run out.
  std::optional<CandidatePlan> next() {
    while (!queue_.empty()) {
      const std::size_t o = queue_.front();
      if (!searches_[o]) searches_[o] = make_search(o);
      OrderSearch& current = *searches_[o];
      if (current.attempts >= settings_.max_plans) {
        queue_.erase(queue_.begin());
        continue;
      }
      ++current.attempts;
      CandidatePlan plan;
      plan.order = o;
      plan.skeleton = &current.skeleton;
      std::vector<int> choice;
      if (method_.skill_reasoning) {
        const auto t_next = Clock::now();
        const auto best = current.search->next();
        search_s_ += seconds_since(t_next);
        if (!best) {  // this order has no more plans
          current.attempts = settings_.max_plans;
          continue;
        }
        choice = best->choice;
        plan.cost = best->cost;
      } else {
        for (int n : current.sizes) choice.push_back(static_cast<int>(random_choice_() % static_cast<std::uint64_t>(n)));
      }
      plan.number = ++enumerated_;
      for (std::size_t i = 0; i < current.skeleton.size(); ++i)
        plan.skills.push_back(current.skeleton[i].candidates[static_cast<std::size_t>(choice[i])]);
      if (settings_.skip_known_failures) plan.skipped = known_failure(current, plan.skills);
      return plan;
    }
    return std::nullopt;
  }

  /// Learns from a simulated plan that failed (see the file comment). Returns a line for the log when the failure
  /// reorders the placement orders, else an empty string.
  std::string record_failure(const CandidatePlan& plan, const PlanFailure& failure) {
    if (!plan.skeleton || plan.order >= searches_.size() || !searches_[plan.order] ||
        plan.skills.size() != plan.skeleton->size() || failure.last_failed_slot >= plan.skills.size())
      detail::fail("PlanEnumerator::record_failure: the plan is not one this enumerator yielded, or its failed slot "
                   "is out of range");
    const planning::Skeleton& skeleton = *plan.skeleton;
    OrderSearch& current = *searches_[plan.order];
    if (method_.skill_reasoning) {
      current.failed_prefixes.emplace_back(
          plan.skills.begin(), plan.skills.begin() + static_cast<std::ptrdiff_t>(failure.last_failed_slot) + 1);
      // A failure that met only the fixed scene does not depend on where the other objects are, so it holds in
      // every order. Not without motion planning: a straight transition starts wherever the hand was, which the
      // order changes.
      if (method_.motion_planning && !failure.touched_movable && failure.blocked_by.empty() &&
          failure.failing_objects.size() == 1) {
        ObjectNogood nogood{*failure.failing_objects.begin(), {}};
        for (std::size_t j = 0; j <= failure.last_failed_slot && j < skeleton.size(); ++j)
          if (skeleton[j].object == nogood.object) nogood.skills.push_back(plan.skills[j]);
        object_nogoods_.push_back(std::move(nogood));
      }
    }
    // Blocked by an object this order moves later: the order that moves it first comes next, and this order
    // resumes after it.
    if (failure.blocked_by.empty() || !method_.replan_on_failure) return {};
    auto position_of = [&](std::size_t o, const std::string& object) {
      const auto& order = orders_[o];
      return std::find_if(order.begin(), order.end(), [&](const auto& p) { return p.object == object; }) - order.begin();
    };
    const auto remedy = std::find_if(queue_.begin() + 1, queue_.end(), [&](std::size_t o) {
      return position_of(o, failure.blocked_by) < position_of(o, failure.blocked_object);
    });
    if (remedy == queue_.end()) return {};
    std::rotate(queue_.begin(), remedy, remedy + 1);
    return "  next: the placement order that moves '" + failure.blocked_by + "' before '" + failure.blocked_object + "'";
  }

  const std::vector<std::vector<planning::Placement>>& orders() const { return orders_; }
  /// The goal's objects: what a failure may have met that a placement order moves.
  const std::set<std::string>& movable_objects() const { return movable_objects_; }
  /// Seconds spent making skeletons and searching so far.
  double search_seconds() const { return search_s_; }

 private:
  using Clock = std::chrono::steady_clock;
  static double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

  /// One placement order's search, made when the order is first tried and resumed where it stopped.
  struct OrderSearch {
    planning::Skeleton skeleton;
    std::vector<int> sizes;
    std::optional<planning::UniformCostSkillSearch> search;
    // Skill prefixes (slots 0..f) of plans that failed at slot f at most, whatever grasp they retried.
    std::vector<std::vector<int>> failed_prefixes;
    int attempts = 0;
  };
  /// One object's skills (its slots in plan order, up to the slot that failed) that failed against the fixed scene.
  struct ObjectNogood {
    std::string object;
    std::vector<int> skills;
  };

  std::unique_ptr<OrderSearch> make_search(std::size_t o) {
    auto created = std::make_unique<OrderSearch>();
    created->skeleton = planning::make_skeleton(orders_[o], library_, categories_);
    for (const auto& slot : created->skeleton) created->sizes.push_back(static_cast<int>(slot.candidates.size()));
    const auto t_search = Clock::now();
    const planning::Skeleton& sk = created->skeleton;
    created->search.emplace(
        created->sizes,
        [this, &sk](int slot, int a, int b) {
          const auto& sa = library_[static_cast<std::size_t>(sk[static_cast<std::size_t>(slot)].candidates[static_cast<std::size_t>(a)])];
          const auto& sb = library_[static_cast<std::size_t>(sk[static_cast<std::size_t>(slot) + 1].candidates[static_cast<std::size_t>(b)])];
          return transition_(sa, sb);
        },
        planning::SkillSearchSettings{.max_plans = settings_.max_plans});
    search_s_ += seconds_since(t_search);
    return created;
  }

  /// Why an earlier failure rules out `skills` in `current`'s order, or an empty string.
  std::string known_failure(const OrderSearch& current, const std::vector<int>& skills) const {
    for (const auto& prefix : current.failed_prefixes)
      if (std::equal(prefix.begin(), prefix.end(), skills.begin()))
        return "its first " + std::to_string(prefix.size()) + " skills failed in an earlier plan";
    for (const auto& nogood : object_nogoods_) {
      std::vector<int> skills_of_object;
      for (std::size_t i = 0; i < current.skeleton.size(); ++i)
        if (current.skeleton[i].object == nogood.object) skills_of_object.push_back(skills[i]);
      if (skills_of_object.size() >= nogood.skills.size() &&
          std::equal(nogood.skills.begin(), nogood.skills.end(), skills_of_object.begin()))
        return "its skills for '" + nogood.object + "' failed against the fixed scene in an earlier plan";
    }
    return {};
  }

  const std::vector<skills::Skill>& library_;
  const planning::Categories& categories_;
  MethodConfig method_;
  PlanEnumerationSettings settings_;
  Rng random_choice_;
  planning::SkillTransitionCost<Field> transition_;  // one for every order: it encodes each demonstration cloud once
  std::vector<std::vector<planning::Placement>> orders_;
  std::vector<std::unique_ptr<OrderSearch>> searches_;
  std::vector<std::size_t> queue_;
  std::vector<ObjectNogood> object_nogoods_;
  std::set<std::string> movable_objects_;
  int enumerated_ = 0;
  double search_s_ = 0.0;
};

}  // namespace nodtamp::policy
