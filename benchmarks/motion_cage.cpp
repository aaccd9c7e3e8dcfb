// The sphere cage of ../shared/reference/panda.md (14 balls of 20 cm around the arm, exact geometry): RRT-Connect
// from ready to the goal behind the cage, from `seeds` seeds, with the library's default motion checks (the 1 cm
// sphere step) and with the joint-space resolution only. Prints per setting: solved, median and p95 plan time,
// the search's and simplification's medians and the median state checks. Times are thread CPU time.
//
// The program uses only settings that every version of the library has, so that it can be compiled against an
// older checkout's headers and run beside this one (docs/motion.md).
//
// Usage: motion_cage [seeds=50]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <vector>

#include "motion_problems.hpp"
#include "nodtamp/motion/rrt_connect.hpp"

using namespace nodtamp;

namespace {

double thread_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double median(std::vector<double> v, double q = 0.5) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::max(1, std::atoi(argv[1])) : 50;
  std::printf("| setting | solved | median ms | p95 ms | search ms | simplify ms | state checks |\n"
              "|---|---|---|---|---|---|---|\n");
  for (const bool sphere_step : {true, false}) {
    collision::SceneSettings settings = bench::exact_geometry();
    if (!sphere_step) settings.max_sphere_step = 0.0;
    const auto scene = bench::cage_scene(settings);
    std::vector<double> ms, search, simplify, checks;
    int solved = 0;
    for (int seed = 0; seed < seeds; ++seed) {
      motion::RrtConnectSettings s;
      s.seed = static_cast<std::uint64_t>(seed);
      s.time_limit_s = 10.0;
      const double t0 = thread_seconds();
      const auto r = motion::rrt_connect(scene.robot(), scene, bench::cage_start(), bench::cage_goal(), s);
      ms.push_back((thread_seconds() - t0) * 1e3);
      if (!r.solved()) continue;
      ++solved;
      search.push_back(r.stats.search_time_s * 1e3);
      simplify.push_back(r.stats.simplify_time_s * 1e3);
      checks.push_back(static_cast<double>(r.stats.state_checks));
    }
    std::printf("| %s | %d/%d | %.2f | %.2f | %.2f | %.2f | %.0f |\n", sphere_step ? "1 cm sphere step" : "joint resolution",
                solved, seeds, median(ms), median(ms, 0.95), median(search), median(simplify), median(checks));
  }
  return 0;
}
