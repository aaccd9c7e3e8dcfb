// Median IK time on random reachable Panda poses, for both local solvers; FK and Jacobian cost.
#include <benchmark/benchmark.h>

#include "nodtamp/robot.hpp"
#include "nodtamp/robot/ik_nlopt.hpp"

namespace {

using namespace nodtamp;
using robot::PandaArm;

void BM_PandaToolPose(benchmark::State& state) {
  const PandaArm arm;
  Rng rng(1);
  const auto q = arm.random_configuration(rng);
  for (auto _ : state) benchmark::DoNotOptimize(arm.tool_pose(q));
}
BENCHMARK(BM_PandaToolPose);

void BM_PandaToolJacobian(benchmark::State& state) {
  const PandaArm arm;
  Rng rng(1);
  const auto q = arm.random_configuration(rng);
  for (auto _ : state) benchmark::DoNotOptimize(arm.tool_jacobian(q));
}
BENCHMARK(BM_PandaToolJacobian);

void BM_PandaLinkPoses(benchmark::State& state) {
  const PandaArm arm;
  Rng rng(1);
  const auto q = arm.random_configuration(rng);
  std::array<se3::Pose, PandaArm::kNumLinks> links;
  for (auto _ : state) {
    arm.link_poses(q, links);
    benchmark::DoNotOptimize(links);
  }
}
BENCHMARK(BM_PandaLinkPoses);

// One IK call per iteration on a fresh random reachable pose from a random start (pose generation excluded).
void BM_PandaIk(benchmark::State& state) {
  const PandaArm arm;
  Rng rng(2);
  robot::IkSettings settings;
  settings.max_iterations = state.range(0) == 0 ? 100 : 200;
  int solved = 0, calls = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const se3::Pose target = arm.tool_pose(arm.random_configuration(rng));
    const auto start = arm.random_configuration(rng);
    settings.seed = static_cast<std::uint64_t>(calls);
    state.ResumeTiming();
    const auto result = state.range(0) == 0 ? robot::solve_ik(arm, target, settings, start)
                                            : robot::solve_ik_nlopt(arm, target, settings, start);
    solved += result.solved();
    ++calls;
  }
  state.counters["solved_rate"] = static_cast<double>(solved) / std::max(calls, 1);
  state.SetLabel(state.range(0) == 0 ? "damped least squares" : "nlopt slsqp");
}
BENCHMARK(BM_PandaIk)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace
