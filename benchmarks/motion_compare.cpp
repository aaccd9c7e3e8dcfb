// One run, side by side: our collision check per configuration, our RRT-Connect, OMPL RRTConnect with our checker
// and OMPL RRTConnect with an FCL checker, on the sphere cage and a 10,000-point tabletop; then how check and plan
// time grow with the cloud size (1k, 10k, 100k points). Prints medians and ratios (docs/motion.md records them).
//
// Same start, goal, robot spheres, range (OMPL's default, 20% of the joint-limit diagonal) and joint-space edge
// resolution (1/32 rad) for every planner. "ours (joint res)" samples edges like OMPL does; "ours (1 cm)" adds the
// Scene's default bound of 1 cm sphere motion between checked states (safer, more checks).
// Usage: motion_compare [trials_scale=1]
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "motion_problems.hpp"
#include "nodtamp/motion/rrt_connect.hpp"

namespace ob = ompl::base;
namespace og = ompl::geometric;
using namespace nodtamp;
using bench::Q;
using WallClock = std::chrono::steady_clock;

// Thread CPU time: the machine that produced docs/motion.md's numbers is shared, and wall-clock time there counts
// the time other processes held the core. Every planner and checker here is timed the same way.
struct Clock {
  using duration = std::chrono::nanoseconds;
  using time_point = std::chrono::time_point<Clock, duration>;
  static time_point now() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return time_point(duration(static_cast<long long>(ts.tv_sec) * 1000000000LL + ts.tv_nsec));
  }
};

namespace {

constexpr double kResolution = 1.0 / 32.0;

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

template <class Checker>
double ns_per_check(const Checker& checker, const std::vector<Q>& qs, int repeats) {
  int valid = 0;
  const auto t0 = Clock::now();
  for (int r = 0; r < repeats; ++r)
    for (const auto& q : qs) valid += checker.valid(q);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (valid < 0) std::printf("impossible\n");
  return s * 1e9 / (static_cast<double>(qs.size()) * repeats);
}

struct PlanStats {
  double median_ms = 0, median_checks = 0;
  int solved = 0, trials = 0;
};

template <class Checker>
PlanStats ours(const Checker& scene, const Q& start, const Q& goal, int trials, bool simplify) {
  std::vector<double> ms, checks;
  PlanStats out;
  for (int seed = 0; seed < trials; ++seed) {
    motion::RrtConnectSettings s;
    s.seed = seed;
    s.time_limit_s = 10.0;
    s.edge_resolution = kResolution;
    s.simplify = simplify;
    const auto t0 = Clock::now();
    const auto r = motion::rrt_connect(scene.robot(), scene, start, goal, s);
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    ++out.trials;
    out.solved += r.solved();
    ms.push_back(t * 1e3);
    checks.push_back(static_cast<double>(r.stats.state_checks));
  }
  out.median_ms = median(ms);
  out.median_checks = median(checks);
  return out;
}

template <class Checker>
PlanStats ompl_rrtc(const Checker& checker, const Q& start, const Q& goal, int trials) {
  auto space = std::make_shared<ob::RealVectorStateSpace>(7);
  ob::RealVectorBounds bounds(7);
  for (int i = 0; i < 7; ++i) {
    bounds.setLow(i, bench::PandaArm::lower_limits()[i]);
    bounds.setHigh(i, bench::PandaArm::upper_limits()[i]);
  }
  space->setBounds(bounds);
  std::vector<double> ms, checks;
  PlanStats out;
  for (int seed = 0; seed < trials; ++seed) {
    og::SimpleSetup ss(space);
    long count = 0;
    ss.setStateValidityChecker([&](const ob::State* state) {
      ++count;
      const double* v = state->as<ob::RealVectorStateSpace::StateType>()->values;
      return checker.valid(Eigen::Map<const Q>(v));
    });
    ss.getSpaceInformation()->setStateValidityCheckingResolution(kResolution / space->getMaximumExtent());
    auto planner = std::make_shared<og::RRTConnect>(ss.getSpaceInformation());
    planner->setRange(0.2 * space->getMaximumExtent());
    ss.setPlanner(planner);
    ob::ScopedState<> s(space), g(space);
    for (int i = 0; i < 7; ++i) {
      s[i] = start[i];
      g[i] = goal[i];
    }
    ss.setStartAndGoalStates(s, g);
    ss.setup();
    const auto t0 = Clock::now();
    const auto status = ss.solve(10.0);
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    ++out.trials;
    out.solved += (status == ob::PlannerStatus::EXACT_SOLUTION);
    ms.push_back(t * 1e3);
    checks.push_back(static_cast<double>(count));
  }
  out.median_ms = median(ms);
  out.median_checks = median(checks);
  return out;
}

void row(const char* problem, const char* method, const PlanStats& s, double baseline_ms) {
  std::printf("| %s | %s | %d/%d | %.3f | %.0f | %.1fx |\n", problem, method, s.solved, s.trials, s.median_ms,
              s.median_checks, s.median_ms / baseline_ms);
}

}  // namespace

int main(int argc, char** argv) {
  const int scale = argc > 1 ? std::max(1, std::atoi(argv[1])) : 1;
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  ompl::RNG::setSeed(1);
  collision::SceneSettings joint_res = bench::exact_geometry();
  joint_res.max_sphere_step = 0.0;

  // ---- per-configuration checks -------------------------------------------------------------------------
  std::printf("## Collision check per configuration (ns of thread CPU time; median of 5 timing rounds)\n\n");
  std::printf("| problem | checker | random q | valid q only |\n|---|---|---|---|\n");
  auto check_rows = [&](const char* name, const auto& ours_checker, const auto& fcl_checker, int repeats) {
    const auto random_q = bench::sample_configurations(ours_checker, 2000, false);
    const auto valid_q = bench::sample_configurations(ours_checker, 2000, true);
    std::vector<double> a, b, c, d;
    for (int round = 0; round < 5; ++round) {
      a.push_back(ns_per_check(ours_checker, random_q, repeats));
      b.push_back(ns_per_check(ours_checker, valid_q, repeats));
      c.push_back(ns_per_check(fcl_checker, random_q, 1));
      d.push_back(ns_per_check(fcl_checker, valid_q, 1));
    }
    std::printf("| %s | ours (Scene, with self-collision) | %.0f | %.0f |\n", name, median(a), median(b));
    std::printf("| %s | FCL (59 fcl::Sphere vs DynamicAABBTree, no self-collision) | %.0f | %.0f |\n", name, median(c),
                median(d));
  };
  const auto cage = bench::cage_scene(joint_res);
  collision::FclChecker<bench::PandaArm> cage_fcl{bench::PandaArm{}};
  bench::add_cage(cage_fcl);
  check_rows("sphere cage", cage, cage_fcl, 20);
  const auto table10k = bench::tabletop(10000);
  const auto tabletop = bench::tabletop_scene(table10k, joint_res);
  collision::FclChecker<bench::PandaArm> tabletop_fcl{bench::PandaArm{}};
  bench::add_tabletop(tabletop_fcl, table10k);
  check_rows("tabletop 10k points", tabletop, tabletop_fcl, 20);

  // ---- planning ----------------------------------------------------------------------------------------
  std::printf("\n## RRT-Connect, median solve time over seeds (ms); ratio to ours (joint res, with simplification)\n\n");
  std::printf("| problem | planner + checker | solved | median ms | median state checks | ratio |\n|---|---|---|---|---|---|\n");
  {
    const auto cage_default = bench::cage_scene();
    const PlanStats base = ours(cage, bench::cage_start(), bench::cage_goal(), 100 * scale, true);
    row("sphere cage", "ours (joint res), simplified", base, base.median_ms);
    row("sphere cage", "ours (joint res), search only", ours(cage, bench::cage_start(), bench::cage_goal(), 100 * scale, false), base.median_ms);
    row("sphere cage", "ours (1 cm sphere step), simplified", ours(cage_default, bench::cage_start(), bench::cage_goal(), 100 * scale, true), base.median_ms);
    row("sphere cage", "OMPL RRTConnect + our Scene", ompl_rrtc(cage, bench::cage_start(), bench::cage_goal(), 50 * scale), base.median_ms);
    row("sphere cage", "OMPL RRTConnect + FCL", ompl_rrtc(cage_fcl, bench::cage_start(), bench::cage_goal(), 20 * scale), base.median_ms);
  }
  {
    const auto tabletop_default = bench::tabletop_scene(table10k);
    const PlanStats base = ours(tabletop, bench::tabletop_start(), bench::tabletop_goal(), 50 * scale, true);
    row("tabletop 10k", "ours (joint res), simplified", base, base.median_ms);
    row("tabletop 10k", "ours (joint res), search only", ours(tabletop, bench::tabletop_start(), bench::tabletop_goal(), 50 * scale, false), base.median_ms);
    row("tabletop 10k", "ours (1 cm sphere step), simplified", ours(tabletop_default, bench::tabletop_start(), bench::tabletop_goal(), 50 * scale, true), base.median_ms);
    row("tabletop 10k", "OMPL RRTConnect + our Scene", ompl_rrtc(tabletop, bench::tabletop_start(), bench::tabletop_goal(), 30 * scale), base.median_ms);
    row("tabletop 10k", "OMPL RRTConnect + FCL", ompl_rrtc(tabletop_fcl, bench::tabletop_start(), bench::tabletop_goal(), 10 * scale), base.median_ms);
  }

  // ---- growth with the cloud size ------------------------------------------------------------------------
  std::printf("\n## Growth with the number of cloud points (tabletop)\n\n");
  std::printf("| points | build ms | grid cells | ours ns/check (valid q) | FCL ns/check (valid q) | ours plan median ms | solved |\n|---|---|---|---|---|---|---|\n");
  for (int n : {1000, 10000, 100000}) {
    const auto t = bench::tabletop(n);
    const auto t0 = Clock::now();
    const auto scene = bench::tabletop_scene(t, joint_res);
    const double build_ms = std::chrono::duration<double>(Clock::now() - t0).count() * 1e3;
    std::size_t cells = 0;
    for (int o = 0; o < 3; ++o) cells += scene.cloud(bench::numbered("object", o))->num_cells();
    collision::FclChecker<bench::PandaArm> fcl{bench::PandaArm{}};
    bench::add_tabletop(fcl, t);
    const auto valid_q = bench::sample_configurations(scene, 1000, true);
    const double ours_ns = ns_per_check(scene, valid_q, 20);
    const double fcl_ns = ns_per_check(fcl, valid_q, 1);
    const PlanStats p = ours(scene, bench::tabletop_start(), bench::tabletop_goal(), 30 * scale, true);
    std::printf("| %d | %.1f | %zu | %.0f | %.0f | %.3f | %d/%d |\n", n, build_ms, cells, ours_ns, fcl_ns, p.median_ms,
                p.solved, p.trials);
  }
  return 0;
}
