/// Reference-world costs: cloud generation per camera view (ray casting, 160x120 and 320x240), a full-surface
/// sampling, one collision-checked executor state, and one executor control step while replaying a demonstration.
#include <benchmark/benchmark.h>

#include "nodtamp/world/camera.hpp"
#include "nodtamp/world/demonstrations.hpp"
#include "nodtamp/world/tasks.hpp"

using namespace nodtamp;
using namespace nodtamp::world;

static void BM_CloudPerView(benchmark::State& state) {
  const Task t = make_task(TaskKind::kTableClearHard, 3);
  ObservationSettings s;
  const int w = static_cast<int>(state.range(0));
  s.cameras = {default_cameras(w, w * 3 / 4)[0]};
  std::size_t points = 0;
  for (auto _ : state) {
    auto clouds = observe(t.scene.world, s);  // includes building the BVH over every mesh
    points = 0;
    for (const auto& c : clouds) points += static_cast<std::size_t>(c.world_points.cols());
    benchmark::DoNotOptimize(clouds);
  }
  state.counters["points"] = static_cast<double>(points);
}
BENCHMARK(BM_CloudPerView)->Arg(160)->Arg(320)->Unit(benchmark::kMillisecond);

static void BM_FullSurface(benchmark::State& state) {
  const Task t = make_task(TaskKind::kTableClearHard, 3);
  ObservationSettings s;
  s.full_surface = true;
  s.points_per_object = 2000;
  for (auto _ : state) benchmark::DoNotOptimize(observe(t.scene.world, s));
}
BENCHMARK(BM_FullSurface)->Unit(benchmark::kMillisecond);

static void BM_CollisionCheckState(benchmark::State& state) {
  const Task t = make_task(TaskKind::kTableClearHard, 3);
  const Executor ex(t.scene.world, robot::PandaArm(), t.scene.start);
  for (auto _ : state) benchmark::DoNotOptimize(ex.first_collision(ex.configuration(), 0.08));
}
BENCHMARK(BM_CollisionCheckState)->Unit(benchmark::kMicrosecond);

static void BM_ExecutorStepReplay(benchmark::State& state) {
  const DemoKind kind = state.range(0) == 0 ? DemoKind::kRimToBin : DemoKind::kHandleToCabinet;
  const Scene scene = make_demo_scene(kind);
  const ScriptedDemo demo = script_demonstration(kind, scene);
  double steps = 0, checks = 0;
  for (auto _ : state) {
    Executor ex(scene.world, robot::PandaArm(), scene.start);
    replay(demo.file.demonstration, ex, ReplayMode::kUnchanged);
    steps += ex.steps();
    checks += ex.checked_states();
  }
  state.counters["steps_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["checks_per_step"] = checks / std::max(1.0, steps);
}
BENCHMARK(BM_ExecutorStepReplay)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
