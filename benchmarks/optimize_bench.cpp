// NDF-OPTIMIZE with the analytic field: one cold optimization (random starts) and one warm-started trajectory
// step, against cloud size and query count, on the test cup (a handle or rim grasp, 8 cm gripper query box).
#include <benchmark/benchmark.h>

#include "../tests/descriptor/test_shapes.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"

namespace {

using namespace nodtamp;
using descriptor::AnalyticField;

struct Problem {
  AnalyticField field;
  AnalyticField::Shape shape;
  descriptor::Points X;
  descriptor::Features z;
  se3::Pose T_star;
};

Problem make_problem(int cloud_size, int queries) {
  Problem p;
  const test::CupParams cup;
  p.shape = p.field.encode(test::sample_cup(cup, cloud_size, 1, 0.0005));
  p.X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), queries, 2);
  p.T_star = se3::make_pose(so3::exp(Eigen::Vector3d(0.3, 1.2, -0.4)), cup.handle_apex());
  p.z = descriptor::features_at(p.field, p.shape, p.X, p.T_star);
  return p;
}

// args: cloud size, query count, random starts
void BM_ColdOptimize(benchmark::State& state) {
  const Problem p = make_problem(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  optimize::OptimizeSettings settings;
  settings.num_starts = static_cast<int>(state.range(2));
  std::uint64_t seed = 0;
  int recovered = 0, runs = 0;
  for (auto _ : state) {
    settings.seed = seed++;
    const auto r = optimize::optimize(p.field, p.shape, p.X, p.z, settings);
    const auto d = se3::distance(r.world_T_local, p.T_star);
    recovered += d.translation < 0.002 && d.rotation < 0.035;
    ++runs;
  }
  state.counters["recovered"] = static_cast<double>(recovered) / runs;
}
BENCHMARK(BM_ColdOptimize)
    ->Args({2000, 500, 10})->Args({2000, 500, 30})
    ->Args({500, 500, 10})->Args({5000, 500, 10})
    ->Args({2000, 100, 10})->Args({2000, 2000, 10})
    ->Unit(benchmark::kMillisecond);

// One trajectory step: the target moved by ~3 mm / ~2 degrees since the last solution (the warm start).
void BM_WarmStep(benchmark::State& state) {
  const Problem p = make_problem(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  Rng rng(3);
  std::vector<se3::Pose> warm;
  for (int i = 0; i < 64; ++i) warm.push_back(se3::perturb(p.T_star, se3::random_tangent(rng, 0.002, 0.02)));
  std::size_t k = 0;
  double iterations = 0;
  for (auto _ : state) {
    const auto r = optimize::optimize(p.field, p.shape, p.X, p.z, {}, warm[k++ % warm.size()]);
    iterations += r.iterations;
    benchmark::DoNotOptimize(r.cost);
  }
  state.counters["iterations"] = iterations / static_cast<double>(state.iterations());
}
BENCHMARK(BM_WarmStep)
    ->ArgsProduct({{500, 2000, 5000}, {500}})
    ->ArgsProduct({{2000}, {100, 2000}})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
