// How long RRT-Connect, IK and NDF-OPTIMIZE actually run when their input can never succeed, against their time
// limit (0.01, 0.05, 0.2, 1.0 s). The target (issue 9): stop within 10% of the limit.
//
//   rrt_never_valid       RRT-Connect on the point-cloud tabletop, every motion fully checked and then refused
//                         (the trees never grow; each iteration costs what a real motion check costs)
//   ik_rejected           IK to a reachable pose whose every converged solution the accept predicate rejects
//   ik_unreachable        IK to a pose 3 m away with the unreachable early exit disabled
//   optimize_analytic     NDF-OPTIMIZE on the analytic field, 500 queries, 10^6 starts, tolerances 0 (never
//                         converges, the schedule is far longer than any limit)
//   optimize_ndf          the same on the NDF network (data/models/ndf_mug_small.safetensors): one field evaluation
//                         costs far more, so the work between two clock checks is larger
// Wall time is measured around the whole call (input checks included). Counters: limit_ms, mean_ms, max_ms,
// overshoot_pct ((mean - limit) / limit), median_overshoot_pct, max_overshoot_pct, cpu_share (thread CPU time /
// wall time: below 1 the machine was busy and the thread waited to be scheduled), stopped_by_clock (fraction of
// calls whose status says time limit; must be 1). 20 calls at 10 ms, 4 at 50 ms, 3 at 200 ms and 1 s.
// Run: build-rel/benchmarks/limits_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>
#include <limits>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/neural/ndf_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/panda.hpp"

namespace {

using namespace nodtamp;
using robot::PandaArm;
using Q = PandaArm::Configuration;
using Clock = std::chrono::steady_clock;

/// Repetitions per limit: about 2 s of measuring at the short limits, at least 3 calls at the long ones.
int repetitions(double limit_s) { return std::max(3, std::min(20, static_cast<int>(0.2 / limit_s + 0.5))); }

/// Times `call` (returning true when it stopped on its clock) state.iterations() times and sets the counters.
/// CPU time of the calling thread: with the wall time it shows how much of a core the call got (on a loaded
/// machine the clock check can only run when the thread is scheduled, which lengthens the overshoot).
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

template <class Call>
void measure(benchmark::State& state, double limit_s, Call&& call) {
  std::vector<double> elapsed_s;
  double cpu = 0.0;
  int by_clock = 0;
  for (auto _ : state) {
    const double c0 = thread_cpu_s();
    const auto t0 = Clock::now();
    const bool clock = call();
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    cpu += thread_cpu_s() - c0;
    state.SetIterationTime(elapsed);
    elapsed_s.push_back(elapsed);
    by_clock += clock;
  }
  const auto calls = static_cast<double>(elapsed_s.size());
  double total = 0.0;
  for (double e : elapsed_s) total += e;
  std::sort(elapsed_s.begin(), elapsed_s.end());
  const double mean = total / calls, median = elapsed_s[elapsed_s.size() / 2], worst = elapsed_s.back();
  state.counters["limit_ms"] = 1e3 * limit_s;
  state.counters["mean_ms"] = 1e3 * mean;
  state.counters["max_ms"] = 1e3 * worst;
  state.counters["overshoot_pct"] = 100.0 * (mean - limit_s) / limit_s;
  state.counters["median_overshoot_pct"] = 100.0 * (median - limit_s) / limit_s;
  state.counters["max_overshoot_pct"] = 100.0 * (worst - limit_s) / limit_s;
  state.counters["cpu_share"] = cpu / total;
  state.counters["stopped_by_clock"] = static_cast<double>(by_clock) / calls;
}

template <class Fn>
void register_limits(const char* name, Fn fn) {
  for (int ms : {10, 50, 200, 1000}) {
    const double limit_s = 1e-3 * ms;
    benchmark::RegisterBenchmark((std::string(name) + "/" + std::to_string(ms) + "ms").c_str(),
                                 [fn, limit_s](benchmark::State& state) { fn(state, limit_s); })
        ->Iterations(repetitions(limit_s))
        ->UseManualTime()
        ->Unit(benchmark::kMillisecond);
  }
}

// ---- RRT-Connect ---------------------------------------------------------------------------------------------

collision::Scene<PandaArm> tabletop() {
  collision::Scene<PandaArm> scene{PandaArm{}};
  se3::Pose table = se3::Pose::Identity();
  table.translation() = Eigen::Vector3d(0.5, 0.0, -0.02);
  scene.add_box("table", table, Eigen::Vector3d(0.4, 0.6, 0.015));
  Rng rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d centers[3] = {{0.5, 0.0, 0.12}, {0.45, 0.42, 0.1}, {0.45, -0.42, 0.1}};
  for (int o = 0; o < 3; ++o) {
    Eigen::Matrix3Xd cloud(3, 1500);
    for (int i = 0; i < 1500; ++i) {
      const double a = 2.0 * 3.14159265358979323846 * u(rng), h = (o == 0 ? 0.24 : 0.2) * (u(rng) - 0.5);
      cloud.col(i) = centers[o] + Eigen::Vector3d(0.05 * std::cos(a), 0.05 * std::sin(a), h);
    }
    scene.add_cloud("object" + std::to_string(o), cloud, 0.005);
  }
  return scene;
}

/// The scene's own checks, every motion then refused: no path can exist, yet each check costs its real price.
struct RefuseEveryMotion {
  using Configuration = Q;
  const collision::Scene<PandaArm>* scene;
  bool valid(const Q& q) const { return scene->valid(q); }
  bool motion_valid(const Q& a, const Q& b, double h) const {
    benchmark::DoNotOptimize(scene->motion_valid(a, b, h));
    return false;
  }
};

void rrt_never_valid(benchmark::State& state, double limit_s) {
  static const auto scene = tabletop();
  const RefuseEveryMotion checker{&scene};
  Q start, goal;
  start << -0.4, 0.5, 0.0, -2.2, 0.0, 2.5, 0.785;
  goal << 0.4, 0.5, 0.0, -2.2, 0.0, 2.5, 0.785;
  motion::RrtConnectSettings settings;
  settings.time_limit_s = limit_s;
  settings.max_iterations = std::numeric_limits<int>::max();
  std::uint64_t seed = 0;
  measure(state, settings.time_limit_s, [&] {
    settings.seed = seed++;
    return motion::rrt_connect(scene.robot(), checker, start, goal, settings).status == motion::PlanStatus::kTimeLimit;
  });
}
const bool kRegistered_rrt_never_valid = (register_limits("rrt_never_valid", rrt_never_valid), true);

// ---- IK --------------------------------------------------------------------------------------------------------

void ik_rejected(benchmark::State& state, double limit_s) {
  const PandaArm arm;
  const se3::Pose target = arm.tool_pose(PandaArm::ready());
  robot::IkSettings settings;
  settings.max_restarts = std::numeric_limits<int>::max();
  settings.time_limit_s = limit_s;
  const std::function<bool(const Q&)> reject_all = [](const Q&) { return false; };
  std::uint64_t seed = 0;
  measure(state, settings.time_limit_s, [&] {
    settings.seed = seed++;
    return robot::solve_ik(arm, target, settings, std::nullopt, reject_all).status == robot::IkStatus::kTimeLimit;
  });
}
const bool kRegistered_ik_rejected = (register_limits("ik_rejected", ik_rejected), true);

void ik_unreachable(benchmark::State& state, double limit_s) {
  const PandaArm arm;
  se3::Pose target = se3::Pose::Identity();
  target.translation() = Eigen::Vector3d(0.0, 3.0, 0.3);
  robot::IkSettings settings;
  settings.max_restarts = std::numeric_limits<int>::max();
  settings.unreachable_after_attempts = std::numeric_limits<int>::max();
  settings.time_limit_s = limit_s;
  std::uint64_t seed = 0;
  measure(state, settings.time_limit_s, [&] {
    settings.seed = seed++;
    return robot::solve_ik(arm, target, settings).status == robot::IkStatus::kTimeLimit;
  });
}
const bool kRegistered_ik_unreachable = (register_limits("ik_unreachable", ik_unreachable), true);

// ---- NDF-OPTIMIZE ----------------------------------------------------------------------------------------------

/// A cup-like cloud: a cylinder wall of radius 4 cm and height 10 cm with a bottom, 1500 points.
Eigen::Matrix3Xd cup_cloud() {
  Rng rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Matrix3Xd cloud(3, 1500);
  for (int i = 0; i < 1500; ++i) {
    const double a = 2.0 * 3.14159265358979323846 * u(rng);
    if (i % 5 == 0) {
      const double r = 0.04 * std::sqrt(u(rng));
      cloud.col(i) = Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0.0);
    } else {
      cloud.col(i) = Eigen::Vector3d(0.04 * std::cos(a), 0.04 * std::sin(a), 0.1 * u(rng));
    }
  }
  return cloud;
}

void optimize_analytic(benchmark::State& state, double limit_s) {
  static const descriptor::AnalyticField field;
  static const auto shape = field.encode(cup_cloud());
  static const auto X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), 500, 21);
  static const auto z = descriptor::features_at(field, shape, X, se3::make_pose(Eigen::Matrix3d::Identity(),
                                                                                  Eigen::Vector3d(-0.04, 0.0, 0.1)));
  optimize::OptimizeSettings settings;
  settings.num_starts = 1000000;
  settings.refine_starts = 1000000;
  settings.max_iterations = 100000;
  settings.step_tolerance = 0.0;
  settings.cost_tolerance = 0.0;
  settings.time_limit_s = limit_s;
  std::uint64_t seed = 0;
  measure(state, settings.time_limit_s, [&] {
    settings.seed = seed++;
    return optimize::optimize(field, shape, X, z, settings).status == optimize::OptimizeStatus::kTimeLimit;
  });
}
const bool kRegistered_optimize_analytic = (register_limits("optimize_analytic", optimize_analytic), true);

void optimize_ndf(benchmark::State& state, double limit_s) {
  static const auto field = [] {
    const auto path = std::filesystem::path(NODTAMP_SOURCE_DATA_DIR) / "models" / "ndf_mug_small.safetensors";
    return std::filesystem::exists(path)
               ? std::make_unique<descriptor::neural::NdfField>(descriptor::neural::NdfField::load(path))
               : nullptr;
  }();
  if (!field) {
    state.SkipWithError("data/models/ndf_mug_small.safetensors is missing");
    return;
  }
  static const auto shape = field->encode(cup_cloud());
  static const auto X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), 500, 21);
  static const auto z = descriptor::features_at(*field, shape, X, se3::make_pose(Eigen::Matrix3d::Identity(),
                                                                                   Eigen::Vector3d(-0.04, 0.0, 0.1)));
  optimize::OptimizeSettings settings;
  settings.num_starts = 1000000;
  settings.refine_starts = 1000000;
  settings.max_iterations = 100000;
  settings.step_tolerance = 0.0;
  settings.cost_tolerance = 0.0;
  settings.time_limit_s = limit_s;
  std::uint64_t seed = 0;
  measure(state, settings.time_limit_s, [&] {
    settings.seed = seed++;
    return optimize::optimize(*field, shape, X, z, settings).status == optimize::OptimizeStatus::kTimeLimit;
  });
}
const bool kRegistered_optimize_ndf = (register_limits("optimize_ndf", optimize_ndf), true);

}  // namespace
