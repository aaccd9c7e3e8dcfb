// The uniform-cost skill search against the brute-force product on small libraries.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "nodtamp/planning/skill_search.hpp"

namespace {

using namespace nodtamp;
using planning::UniformCostSkillSearch;

// Random transition costs, some exactly zero (skills on different objects), fixed by a seed.
struct RandomCosts {
  std::vector<std::vector<std::vector<double>>> table;  // [slot][a][b]
  RandomCosts(const std::vector<int>& sizes, std::uint64_t seed) {
    Rng rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (std::size_t i = 0; i + 1 < sizes.size(); ++i) {
      const bool same_object = u(rng) < 0.7;
      table.emplace_back(sizes[i], std::vector<double>(sizes[i + 1]));
      for (auto& row : table.back())
        for (double& c : row) c = same_object ? u(rng) : 0.0;
    }
  }
  double operator()(int slot, int a, int b) const { return table[slot][a][b]; }
};

// Every plan's cost, sorted: the reference for the k-best order.
std::vector<double> all_plan_costs(const std::vector<int>& sizes, const RandomCosts& costs) {
  std::vector<double> out;
  std::vector<int> choice(sizes.size(), 0);
  while (true) {
    double c = 0.0;
    for (std::size_t i = 0; i + 1 < sizes.size(); ++i) c += costs(static_cast<int>(i), choice[i], choice[i + 1]);
    out.push_back(c);
    std::size_t i = 0;
    for (; i < sizes.size(); ++i) {
      if (++choice[i] < sizes[i]) break;
      choice[i] = 0;
    }
    if (i == sizes.size()) break;
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(SkillSearch, SameOptimumAsBruteForceWithFewerCostEvaluations) {
  Rng rng(31);
  for (int trial = 0; trial < 200; ++trial) {
    const int slots = 2 + static_cast<int>(rng() % 4);
    std::vector<int> sizes;
    for (int i = 0; i < slots; ++i) sizes.push_back(1 + static_cast<int>(rng() % 5));
    const RandomCosts costs(sizes, 1000 + trial);
    std::int64_t brute_evaluations = 0;
    const auto brute = planning::brute_force_best_plan(sizes, costs, &brute_evaluations);
    UniformCostSkillSearch search(sizes, costs);
    const auto best = search.next();
    ASSERT_TRUE(best.has_value());
    EXPECT_NEAR(best->cost, brute.cost, 1e-12);  // compare costs, not indices: ties may pick another plan
    // The plan it returns really has the cost it claims.
    double recomputed = 0.0;
    for (int i = 0; i + 1 < slots; ++i) recomputed += costs(i, best->choice[i], best->choice[i + 1]);
    EXPECT_NEAR(recomputed, best->cost, 1e-12);
    EXPECT_LE(search.stats().cost_evaluations, brute_evaluations);
  }
}

TEST(SkillSearch, StrictlyFewerEvaluationsOnALargerLibrary) {
  const std::vector<int> sizes = {6, 6, 6, 6, 6};
  const RandomCosts costs(sizes, 77);
  std::int64_t brute_evaluations = 0;
  const auto brute = planning::brute_force_best_plan(sizes, costs, &brute_evaluations);
  UniformCostSkillSearch search(sizes, costs);
  const auto best = search.next();
  ASSERT_TRUE(best);
  EXPECT_NEAR(best->cost, brute.cost, 1e-12);
  EXPECT_LT(search.stats().cost_evaluations * 10, brute_evaluations);
}

TEST(SkillSearch, YieldsTheKBestPlansInOrder) {
  Rng rng(32);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<int> sizes;
    const int slots = 2 + static_cast<int>(rng() % 3);
    for (int i = 0; i < slots; ++i) sizes.push_back(1 + static_cast<int>(rng() % 4));
    const RandomCosts costs(sizes, 5000 + trial);
    const auto reference = all_plan_costs(sizes, costs);
    const int k = std::min<int>(6, static_cast<int>(reference.size()));
    UniformCostSkillSearch search(sizes, costs, {.max_plans = k});
    std::vector<std::vector<int>> seen;
    for (int j = 0; j < k; ++j) {
      const auto plan = search.next();
      ASSERT_TRUE(plan) << "plan " << j << " of " << k;
      EXPECT_NEAR(plan->cost, reference[static_cast<std::size_t>(j)], 1e-12);
      EXPECT_EQ(std::count(seen.begin(), seen.end(), plan->choice), 0) << "a plan was yielded twice";
      seen.push_back(plan->choice);
    }
    EXPECT_FALSE(search.next().has_value());
  }
}

TEST(SkillSearch, ExhaustsWhenFewerPlansExist) {
  UniformCostSkillSearch search({1, 2}, [](int, int, int b) { return static_cast<double>(b); }, {.max_plans = 10});
  EXPECT_DOUBLE_EQ(search.next()->cost, 0.0);
  EXPECT_DOUBLE_EQ(search.next()->cost, 1.0);
  EXPECT_FALSE(search.next());
}

TEST(SkillSearch, BadInputGetsClearErrors) {
  const auto zero = [](int, int, int) { return 0.0; };
  EXPECT_THROW(UniformCostSkillSearch({}, zero), InvalidArgument);
  try {
    UniformCostSkillSearch({2, 0, 1}, zero);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("slot 1 has no candidate"), std::string::npos);
  }
  UniformCostSkillSearch negative({2, 2}, [](int, int, int) { return -1.0; });
  EXPECT_THROW(negative.next(), InvalidArgument);
  UniformCostSkillSearch nan_cost({2, 2}, [](int, int, int) { return std::nan(""); });
  EXPECT_THROW(nan_cost.next(), InvalidArgument);
}

}  // namespace
