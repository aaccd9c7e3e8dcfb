// How the uniform-cost skill search grows with library size (candidates per slot) and plan length (slots).
#include <benchmark/benchmark.h>

#include <random>

#include "nodtamp/planning/skill_search.hpp"

namespace {

using namespace nodtamp;

// Costs from a hash of the arguments: cheap, deterministic, and (as in NOD-TAMP) zero between different objects,
// here every other slot pair.
double hashed_cost(int slot, int a, int b) {
  if (slot % 2 == 1) return 0.0;
  std::uint64_t x = (static_cast<std::uint64_t>(slot) * 1000003u + static_cast<std::uint64_t>(a)) * 1000033u +
                    static_cast<std::uint64_t>(b);
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdULL;
  x ^= x >> 33;
  return static_cast<double>(x % 10000) / 10000.0;
}

void run(benchmark::State& state, int library_size, int plan_length) {
  // A library of `library_size` skills spread over the slot types: each slot has library_size / 2 candidates.
  const int per_slot = std::max(1, library_size / 2);
  std::vector<int> sizes(static_cast<std::size_t>(plan_length), per_slot);
  std::int64_t evaluations = 0;
  for (auto _ : state) {
    planning::UniformCostSkillSearch search(sizes, hashed_cost, {.max_plans = 1});
    benchmark::DoNotOptimize(search.next());
    evaluations = search.stats().cost_evaluations;
  }
  state.counters["cost_evaluations"] = static_cast<double>(evaluations);
  state.counters["candidates_per_slot"] = per_slot;
}

void BM_SkillSearchLibrarySize(benchmark::State& state) { run(state, static_cast<int>(state.range(0)), 4); }
BENCHMARK(BM_SkillSearchLibrarySize)->Arg(2)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMicrosecond);

void BM_SkillSearchPlanLength(benchmark::State& state) { run(state, 20, static_cast<int>(state.range(0))); }
BENCHMARK(BM_SkillSearchPlanLength)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Unit(benchmark::kMicrosecond);

}  // namespace
