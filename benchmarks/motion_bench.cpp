// Our RRT-Connect on the sphere cage and the tabletop (one seed per iteration, cycling through seeds, so the
// reported mean is over seeds; motion_compare prints medians side by side with OMPL).
#include <benchmark/benchmark.h>

#include "motion_problems.hpp"
#include "nodtamp/motion/rrt_connect.hpp"

namespace {

using namespace nodtamp;

template <class Scene>
void run_plans(benchmark::State& state, const Scene& scene, const bench::Q& start, const bench::Q& goal) {
  std::uint64_t seed = 0;
  double checks = 0;
  int solved = 0, plans = 0;
  for (auto _ : state) {
    motion::RrtConnectSettings s;
    s.seed = seed++;
    s.simplify = state.range(0) != 0;
    const auto r = motion::rrt_connect(scene.robot(), scene, start, goal, s);
    checks += static_cast<double>(r.stats.state_checks);
    solved += r.solved();
    ++plans;
  }
  state.counters["state_checks"] = checks / plans;
  state.counters["success"] = static_cast<double>(solved) / plans;
}

void BM_RrtConnect_Cage(benchmark::State& state) {
  collision::SceneSettings settings = bench::exact_geometry();
  settings.max_sphere_step = state.range(1) ? 0.01 : 0.0;
  run_plans(state, bench::cage_scene(settings), bench::cage_start(), bench::cage_goal());
}
BENCHMARK(BM_RrtConnect_Cage)->ArgNames({"simplify", "sphere_step"})->Args({0, 0})->Args({1, 0})->Args({1, 1})
    ->Unit(benchmark::kMillisecond);

void BM_RrtConnect_Tabletop(benchmark::State& state) {
  collision::SceneSettings settings = bench::exact_geometry();
  settings.max_sphere_step = 0.0;
  run_plans(state, bench::tabletop_scene(bench::tabletop(static_cast<int>(state.range(1))), settings),
            bench::tabletop_start(), bench::tabletop_goal());
}
BENCHMARK(BM_RrtConnect_Tabletop)->ArgNames({"simplify", "points"})->Args({1, 1000})->Args({1, 10000})
    ->Args({1, 100000})->Unit(benchmark::kMillisecond);

}  // namespace
