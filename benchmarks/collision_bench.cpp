// Collision check per configuration: our Scene (sphere cage, tabletop clouds of 1k/10k/100k points) and the FCL
// checker, on random configurations (most collide: early exit) and on valid ones (every test runs). Also the
// point-cloud structure alone (one sphere query) and its build time.
#include <benchmark/benchmark.h>

#include "motion_problems.hpp"

namespace {

using namespace nodtamp;
using bench::Q;

collision::SceneSettings joint_resolution_only() {
  collision::SceneSettings s = bench::exact_geometry();
  s.max_sphere_step = 0.0;
  return s;
}

template <class Checker>
void run_checks(benchmark::State& state, const Checker& checker, const std::vector<Q>& qs) {
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(checker.valid(qs[i]));
    i = (i + 1 == qs.size()) ? 0 : i + 1;
  }
}

void BM_SceneCheck_Cage(benchmark::State& state) {
  const auto scene = bench::cage_scene(joint_resolution_only());
  run_checks(state, scene, bench::sample_configurations(scene, 2048, state.range(0) != 0));
}
BENCHMARK(BM_SceneCheck_Cage)->ArgName("valid_only")->Arg(0)->Arg(1);

void BM_FclCheck_Cage(benchmark::State& state) {
  collision::FclChecker<bench::PandaArm> fcl{bench::PandaArm{}};
  bench::add_cage(fcl);
  const auto scene = bench::cage_scene(joint_resolution_only());
  run_checks(state, fcl, bench::sample_configurations(scene, 2048, state.range(0) != 0));
}
BENCHMARK(BM_FclCheck_Cage)->ArgName("valid_only")->Arg(0)->Arg(1);

void BM_SceneCheck_Tabletop(benchmark::State& state) {
  const auto scene = bench::tabletop_scene(bench::tabletop(static_cast<int>(state.range(0))), joint_resolution_only());
  run_checks(state, scene, bench::sample_configurations(scene, 2048, true));
}
BENCHMARK(BM_SceneCheck_Tabletop)->ArgName("points")->Arg(1000)->Arg(10000)->Arg(100000);

void BM_FclCheck_Tabletop(benchmark::State& state) {
  const auto t = bench::tabletop(static_cast<int>(state.range(0)));
  collision::FclChecker<bench::PandaArm> fcl{bench::PandaArm{}};
  bench::add_tabletop(fcl, t);
  const auto scene = bench::tabletop_scene(t, joint_resolution_only());
  run_checks(state, fcl, bench::sample_configurations(scene, 2048, true));
}
BENCHMARK(BM_FclCheck_Tabletop)->ArgName("points")->Arg(1000)->Arg(10000)->Arg(100000);

void BM_SphereCloudQuery(benchmark::State& state) {
  const auto t = bench::tabletop(static_cast<int>(state.range(0)));
  const collision::SphereCloud cloud(t.clouds[0], t.point_radius);
  Rng rng(3);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  std::vector<Eigen::Vector3d> centers(4096);
  for (auto& c : centers) c = Eigen::Vector3d(0.5 + u(rng), u(rng), 0.12 + u(rng));
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cloud.collides(centers[i], 0.05));
    i = (i + 1) & 4095;
  }
}
BENCHMARK(BM_SphereCloudQuery)->ArgName("points")->Arg(1000)->Arg(10000)->Arg(100000);

void BM_SphereCloudBuild(benchmark::State& state) {
  const auto t = bench::tabletop(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(collision::SphereCloud(t.clouds[0], t.point_radius));
}
BENCHMARK(BM_SphereCloudBuild)->ArgName("points")->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

}  // namespace
