#pragma once
/// @file skill_search.hpp
/// Algorithm 2 of the paper as a lazy uniform-cost search over plan space.
///
/// A plan skeleton has h slots; slot i may be filled by any of its candidate skills. The cost of a plan is the sum
/// of transition costs between consecutive slots, c = sum_i cost(i, a_i, a_{i+1}) >= 0 (the paper's feature
/// distance between consecutive skills on the same object, 0 between skills on different objects). Brute force
/// (the paper's PRODUCT) evaluates (h - 1) costs for each of prod_i |C_i| plans. The search here is Dijkstra on the
/// layered graph whose nodes are (slot, candidate), with each node popped at most k times: it yields the k best
/// plans in nondecreasing cost order, evaluating a transition cost only when a node is expanded, and never twice.
///
/// Thread safety: a search object is single-threaded; the cost function is called from the calling thread only.

#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <queue>
#include <string>
#include <unordered_map>
#include <vector>

#include "nodtamp/common.hpp"

namespace nodtamp::planning {

/// A complete plan: one candidate index per slot, and its total cost.
struct SkillPlan {
  std::vector<int> choice;  ///< choice[i] indexes the candidates of slot i
  double cost = 0.0;
};

struct SkillSearchSettings {
  int max_plans = 8;  ///< k: how many plans next() may yield in all
};

struct SkillSearchStats {
  std::int64_t cost_evaluations = 0;  ///< distinct transition costs computed
  std::int64_t expansions = 0;        ///< nodes popped and expanded
  std::int64_t pushes = 0;
};

/// Transition cost between candidate a of slot i and candidate b of slot i + 1; must be finite and >= 0.
using TransitionCost = std::function<double(int slot, int a, int b)>;

class UniformCostSkillSearch {
 public:
  /// candidates_per_slot[i] = |C_i| >= 1 for each of the h >= 1 slots.
  UniformCostSkillSearch(std::vector<int> candidates_per_slot, TransitionCost cost, SkillSearchSettings settings = {})
      : sizes_(std::move(candidates_per_slot)), cost_(std::move(cost)), settings_(settings) {
    if (sizes_.empty()) detail::fail("skill search: the plan skeleton has no slots");
    for (std::size_t i = 0; i < sizes_.size(); ++i)
      if (sizes_[i] < 1)
        detail::fail("skill search: slot " + std::to_string(i) + " has no candidate skill (nothing in the library "
                     "matches its label, object and frame)");
    if (settings_.max_plans < 1) detail::fail("skill search: max_plans must be >= 1");
    if (!cost_) detail::fail("skill search: no cost function");
    offsets_.resize(sizes_.size() + 1, 0);
    for (std::size_t i = 0; i < sizes_.size(); ++i) offsets_[i + 1] = offsets_[i] + sizes_[i];
    pops_.assign(static_cast<std::size_t>(offsets_.back()), 0);
    for (int a = 0; a < sizes_[0]; ++a) push(0.0, 0, a, -1);
  }

  /// The next best plan, or nullopt when k plans were yielded or none is left.
  std::optional<SkillPlan> next() {
    while (!open_.empty() && yielded_ < settings_.max_plans) {
      const Entry top = open_.top();
      open_.pop();
      int& pops = pops_[static_cast<std::size_t>(offsets_[top.slot] + top.candidate)];
      if (pops >= settings_.max_plans) continue;
      ++pops;
      if (top.slot + 1 == static_cast<int>(sizes_.size())) {
        ++yielded_;
        return reconstruct(top);
      }
      ++stats_.expansions;
      const int node = static_cast<int>(nodes_.size());
      nodes_.push_back(Node{top.slot, top.candidate, top.parent});
      for (int b = 0; b < sizes_[top.slot + 1]; ++b)
        push(top.cost + transition(top.slot, top.candidate, b), top.slot + 1, b, node);
    }
    return std::nullopt;
  }

  const SkillSearchStats& stats() const { return stats_; }

 private:
  struct Node {
    int slot, candidate, parent;
  };
  struct Entry {
    double cost;
    int slot, candidate, parent;  // parent indexes nodes_ (the expanded prefix), -1 at slot 0
    std::int64_t order;           // insertion order: ties go deeper first, then first in
  };
  struct Worse {
    bool operator()(const Entry& a, const Entry& b) const {
      if (a.cost != b.cost) return a.cost > b.cost;
      if (a.slot != b.slot) return a.slot < b.slot;
      return a.order > b.order;
    }
  };

  double transition(int slot, int a, int b) {
    const std::uint64_t key = (static_cast<std::uint64_t>(offsets_[slot] + a) << 32) |
                              static_cast<std::uint64_t>(static_cast<std::uint32_t>(b));
    auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
    const double c = cost_(slot, a, b);
    ++stats_.cost_evaluations;
    if (!(c >= 0.0) || !std::isfinite(c))
      detail::fail("skill search: transition cost between slot " + std::to_string(slot) + " and " +
                   std::to_string(slot + 1) + " is negative or not finite");
    cache_.emplace(key, c);
    return c;
  }

  void push(double cost, int slot, int candidate, int parent) {
    open_.push(Entry{cost, slot, candidate, parent, stats_.pushes++});
  }

  SkillPlan reconstruct(const Entry& leaf) const {
    SkillPlan plan;
    plan.cost = leaf.cost;
    plan.choice.assign(sizes_.size(), 0);
    plan.choice.back() = leaf.candidate;
    for (int n = leaf.parent; n >= 0; n = nodes_[static_cast<std::size_t>(n)].parent)
      plan.choice[static_cast<std::size_t>(nodes_[static_cast<std::size_t>(n)].slot)] =
          nodes_[static_cast<std::size_t>(n)].candidate;
    return plan;
  }

  std::vector<int> sizes_, offsets_, pops_;
  TransitionCost cost_;
  SkillSearchSettings settings_;
  SkillSearchStats stats_;
  std::priority_queue<Entry, std::vector<Entry>, Worse> open_;
  std::vector<Node> nodes_;
  std::unordered_map<std::uint64_t, double> cache_;
  int yielded_ = 0;
};

/// The paper's PRODUCT over all plans, for reference and tests: the best plan and the costs it evaluated.
inline SkillPlan brute_force_best_plan(const std::vector<int>& sizes, const TransitionCost& cost,
                                       std::int64_t* evaluations = nullptr) {
  SkillPlan best;
  best.cost = std::numeric_limits<double>::infinity();
  std::vector<int> choice(sizes.size(), 0);
  std::int64_t evals = 0;
  while (true) {
    double c = 0.0;
    for (std::size_t i = 0; i + 1 < sizes.size(); ++i) {
      c += cost(static_cast<int>(i), choice[i], choice[i + 1]);
      ++evals;
    }
    if (c < best.cost) best = SkillPlan{choice, c};
    std::size_t i = 0;
    for (; i < sizes.size(); ++i) {
      if (++choice[i] < sizes[i]) break;
      choice[i] = 0;
    }
    if (i == sizes.size()) break;
  }
  if (evaluations) *evaluations = evals;
  return best;
}

}  // namespace nodtamp::planning
