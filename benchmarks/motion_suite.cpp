// The motion planner on a seeded problem set (motion_suite_problems.hpp: tabletop and shelf families, every
// obstacle a box given as a surface cloud or as the exact box), each problem planned from several seeds. Prints per
// problem: points, scene build time, solved, median and p95 plan time, the search's and simplification's medians,
// state checks, the median joint-space path length, and how many paths an independent checker
// (testing::path_clearance: brute force over the surface points at 1 mm sphere steps) finds penetrating a point by
// more than 1 micron. Then one summary row per family and configuration. Times are thread CPU time (the machines
// are shared).
//
// Configurations: default (library defaults), search (no simplification), joint (joint-space resolution only, no
// sphere-step bound), boxes (the obstacles as exact boxes), holding (a cylinder of points held between the fingers,
// bench::hold_object, as every transit with an object has; problems whose start or goal it makes invalid are
// skipped, and the solved column counts the planned ones), lean and smooth (simplification settings traded for time
// or for length; docs/motion.md); uncertified, holding-uncertified, boxes-uncertified: every state of a motion
// checked (SceneSettings::certify_motions off), for the side-by-side figure of certified motion checks.
//
// Usage: motion_suite [seeds=10] [problems_per_family=10] [configurations=all of them: default,search,joint,boxes,...]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <sstream>
#include <string>
#include <vector>

#include "motion_suite_problems.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/testing/path_clearance.hpp"

using namespace nodtamp;

namespace {

double thread_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double at = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(at));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

struct Configuration {
  std::string name;
  bool clouds = true;      ///< obstacles as surface clouds (else exact boxes)
  bool simplify = true;
  double max_sphere_step = collision::SceneSettings{}.max_sphere_step;
  bool holding = false;    ///< a held object between the fingers
  bool lean = false;       ///< partial shortcuts only where they gain 2%, 20 fruitless tries (see main)
  bool smooth = false;     ///< one round of corner cutting after the shortcuts
  bool certify = collision::SceneSettings{}.certify_motions;  ///< skip states a checked state's clearance proves
};

struct Totals {
  int solved = 0, plans = 0, rejected = 0;
  std::vector<double> plan_ms, build_ms, lengths;
};

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::max(1, std::atoi(argv[1])) : 10;
  const int per_family = argc > 2 ? std::max(1, std::atoi(argv[2])) : 10;
  const std::vector<Configuration> all = {{.name = "default"},
                                          {.name = "search", .simplify = false},
                                          {.name = "joint", .max_sphere_step = 0.0},
                                          {.name = "boxes", .clouds = false},
                                          {.name = "holding", .holding = true},
                                          {.name = "lean", .lean = true},
                                          {.name = "smooth", .smooth = true},
                                          {.name = "uncertified", .certify = false},
                                          {.name = "holding-uncertified", .holding = true, .certify = false},
                                          {.name = "boxes-uncertified", .clouds = false, .certify = false}};
  std::vector<Configuration> configurations;
  if (argc > 3) {
    std::stringstream list(argv[3]);
    for (std::string item; std::getline(list, item, ',');) {
      const auto it = std::find_if(all.begin(), all.end(), [&](const Configuration& c) { return c.name == item; });
      if (it == all.end()) {
        std::string known;
        for (const auto& c : all) known += (known.empty() ? "" : ", ") + c.name;
        std::fprintf(stderr, "motion_suite: unknown configuration '%s' (%s)\n", item.c_str(), known.c_str());
        return 2;
      }
      configurations.push_back(*it);
    }
  } else {
    configurations = all;
  }

  std::printf("| problem | configuration | points | build ms | solved | median ms | p95 ms | search ms | simplify ms | "
              "state checks | length rad | rejected |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<std::pair<std::string, Totals>> summary;
  for (const auto family : {bench::Family::kTabletop, bench::Family::kShelf}) {
    const auto problems = bench::generate_problems(family, per_family, family == bench::Family::kTabletop ? 11 : 23);
    if (static_cast<int>(problems.size()) < per_family)
      std::fprintf(stderr, "motion_suite: only %zu %s problems generated\n", problems.size(), bench::to_string(family));
    for (const auto& config : configurations) {
      Totals totals;
      for (const auto& problem : problems) {
        collision::SceneSettings settings;
        settings.max_sphere_step = config.max_sphere_step;
        settings.certify_motions = config.certify;
        const double t0 = thread_seconds();
        auto scene = bench::suite_scene(problem, config.clouds, settings);
        const double build_ms = (thread_seconds() - t0) * 1e3;
        if (config.holding) {
          bench::hold_object(scene);
          if (!scene.valid(problem.start) || !scene.valid(problem.goal)) continue;
        }
        Eigen::Matrix3Xd all_points(3, 0);
        for (const auto& b : problem.boxes) {
          const Eigen::Matrix3Xd p = bench::surface_points(b, bench::kSuitePointSpacing);
          all_points.conservativeResize(3, all_points.cols() + p.cols());
          all_points.rightCols(p.cols()) = p;
        }
        const testing::PointGrid grid(all_points, 0.02);
        std::vector<double> ms, search_ms, simplify_ms, checks, lengths;
        int solved = 0, rejected = 0;
        for (int seed = 0; seed < seeds; ++seed) {
          motion::RrtConnectSettings s;
          s.seed = static_cast<std::uint64_t>(seed);
          s.time_limit_s = 10.0;
          s.simplify = config.simplify;
          if (config.lean) {  // the faster trade documented in docs/motion.md
            s.simplification.min_partial_gain = 0.02;
            s.simplification.partial_patience = 20;
          }
          if (config.smooth) s.simplification.smoothing_rounds = 1;
          const double p0 = thread_seconds();
          const auto r = motion::rrt_connect(scene.robot(), scene, problem.start, problem.goal, s);
          ms.push_back((thread_seconds() - p0) * 1e3);
          if (!r.solved()) continue;
          ++solved;
          search_ms.push_back(r.stats.search_time_s * 1e3);
          simplify_ms.push_back(r.stats.simplify_time_s * 1e3);
          checks.push_back(static_cast<double>(r.stats.state_checks));
          lengths.push_back(r.stats.path_length);
          if (config.clouds) {
            const auto c = testing::path_clearance(scene.robot(), std::span(r.path), grid, bench::kSuitePointRadius);
            rejected += c.clearance < -1e-6;
          }
        }
        std::printf("| %s | %s | %zu | %.1f | %d/%d | %.2f | %.2f | %.2f | %.2f | %.0f | %.2f | %s |\n", problem.name.c_str(),
                    config.name.c_str(), config.clouds ? static_cast<std::size_t>(all_points.cols()) : problem.boxes.size(),
                    build_ms, solved, seeds, quantile(ms, 0.5), quantile(ms, 0.95), quantile(search_ms, 0.5),
                    quantile(simplify_ms, 0.5), quantile(checks, 0.5), quantile(lengths, 0.5),
                    config.clouds ? std::to_string(rejected).c_str() : "-");
        std::fflush(stdout);
        totals.solved += solved;
        totals.plans += seeds;
        totals.rejected += rejected;
        totals.plan_ms.insert(totals.plan_ms.end(), ms.begin(), ms.end());
        totals.build_ms.push_back(build_ms);
        totals.lengths.insert(totals.lengths.end(), lengths.begin(), lengths.end());
      }
      summary.emplace_back(std::string(bench::to_string(family)) + " | " + config.name, std::move(totals));
    }
  }
  std::printf("\n| family | configuration | solved | median ms | p95 ms | median build ms | median length rad | rejected |\n"
              "|---|---|---|---|---|---|---|---|\n");
  for (const auto& [name, t] : summary)
    std::printf("| %s | %d/%d | %.2f | %.2f | %.1f | %.2f | %d |\n", name.c_str(), t.solved, t.plans,
                quantile(t.plan_ms, 0.5), quantile(t.plan_ms, 0.95), quantile(t.build_ms, 0.5), quantile(t.lengths, 0.5),
                t.rejected);
  return 0;
}
