// table1: the paper's Table 1 reproduced in the reference world, side by side with the paper's numbers.
//
//   table1 [--trials N] [--tasks MugPicking,MugInsertion,TableClear,TableClearHard] [--methods Ours,NDF+,...]
//          [--field analytic|neural] [--model PATH] [--seed S] [--views K] [--noise METRES] [--mug-set S] [--mug-spread F] [--csv PATH]
//          [--grasp-retries N] [--smoothing M] [--overlap-sigmas K] [--cloud-radius M] [--skill-collisions on|off] [--grasp-closure on|off] [--finger-spheres panda-md|finger-box] [--demos DIR] [--quiet] [--min-success-rate R]
//
// Progress (with an estimate of the time left) goes to stderr; the table, 95% Wilson confidence intervals,
// failure reasons per method and the median planning time per trial go to stdout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/neural/ndf_field.hpp"
#include "nodtamp/world/run_policy.hpp"

namespace {

using namespace nodtamp;

const std::map<std::string, std::map<std::string, int>> kPaper = {
    {"MugPicking", {{"NDF+", 80}, {"MimicGen+", 70}, {"NSC", 85}, {"Ours(-MP)", 80}, {"Ours(-SR)", 85}, {"Ours", 85}}},
    {"MugInsertion", {{"NDF+", 75}, {"MimicGen+", 55}, {"NSC", 80}, {"Ours(-MP)", 85}, {"Ours(-SR)", 80}, {"Ours", 90}}},
    {"TableClear", {{"NDF+", 60}, {"MimicGen+", 75}, {"NSC", 80}, {"Ours(-MP)", 75}, {"Ours(-SR)", 85}, {"Ours", 85}}},
    {"TableClearHard", {{"NDF+", 40}, {"MimicGen+", 55}, {"NSC", 15}, {"Ours(-MP)", 50}, {"Ours(-SR)", 10}, {"Ours", 80}}}};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) if (!item.empty()) out.push_back(item);
  return out;
}

/// 95% Wilson score interval for k successes in n trials.
std::pair<double, double> wilson(int k, int n) {
  if (n == 0) return {0, 0};
  const double z = 1.96, p = static_cast<double>(k) / n;
  const double denom = 1 + z * z / n;
  const double centre = (p + z * z / (2 * n)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / n + z * z / (4.0 * n * n)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

struct Cell {
  int trials = 0, successes = 0;
  std::vector<double> plan_ms;
  std::map<std::string, int> failures;
  std::vector<std::string> examples;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

struct Options {
  int trials = 50;
  std::vector<std::string> tasks = {"MugPicking", "MugInsertion", "TableClear", "TableClearHard"};
  std::vector<std::string> methods = {"NDF+", "MimicGen+", "NSC", "Ours(-MP)", "Ours(-SR)", "Ours"};
  std::string field = "analytic";
  std::string model = std::string(NODTAMP_SOURCE_DATA_DIR) + "/models/ndf_mug_small.safetensors";
  std::string demos = std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos";
  std::uint64_t seed = 1000;
  int views = 4;
  std::uint64_t mug_set = 0;  ///< world::TaskSettings::mug_set: 0 = test mugs 1..9, s > 0 = mugs 9s+1..9s+9
  double mug_spread = 1.0;  ///< world::TaskSettings::mug_spread: > 1 widens the mugs' shape ranges (at most 1.5)
  double noise = 0.001;
  int grasp_retries = policy::PolicySettings{}.enumeration.max_grasp_retries;  ///< PlanEnumerationSettings::max_grasp_retries
  double smoothing = policy::PolicySettings{}.observed.cloud_smoothing.radius;  ///< ObservedSceneSettings::cloud_smoothing.radius
  double cloud_radius = policy::PolicySettings{}.observed.cloud_radius;         ///< ObservedSceneSettings::cloud_radius
  double overlap_sigmas = policy::PolicySettings{}.simulation.noise_overlap_sigmas;  ///< SkillSimulationSettings::noise_overlap_sigmas
  bool skill_collisions = policy::PolicySettings{}.simulation.check_skill_collisions;  ///< SkillSimulationSettings::check_skill_collisions
  bool grasp_closure = policy::PolicySettings{}.grasp_closure.enabled;  ///< PolicySettings::grasp_closure.enabled
  /// world::TrialSettings::planning_fingers: the planner's finger spheres
  robot::PandaArm::FingerSpheres planning_fingers = world::TrialSettings{}.planning_fingers;
  std::string csv;
  bool quiet = false;
  int examples = 3;  ///< failure examples printed per cell
  double min_success_rate = -1.0;  ///< exit 3 when any cell falls below it (for the CI-sized run)
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "table1: %s\nusage: table1 [--trials N] [--tasks A,B] [--methods A,B] [--field analytic|neural] "
               "[--model PATH] [--seed S] [--views K] [--noise M] [--mug-set S] [--mug-spread F] [--grasp-retries N] [--smoothing M] [--overlap-sigmas K] [--cloud-radius M] [--skill-collisions on|off] [--grasp-closure on|off] [--finger-spheres panda-md|finger-box] [--csv PATH] [--demos DIR] [--examples N] [--quiet]\n", why);
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing value for " + a).c_str());
      return argv[++i];
    };
    try {
      if (a == "--trials") o.trials = std::stoi(value());
      else if (a == "--tasks") o.tasks = split(value());
      else if (a == "--methods") o.methods = split(value());
      else if (a == "--field") o.field = value();
      else if (a == "--model") o.model = value();
      else if (a == "--demos") o.demos = value();
      else if (a == "--seed") o.seed = std::stoull(value());
      else if (a == "--views") o.views = std::stoi(value());
      else if (a == "--mug-set") o.mug_set = std::stoull(value());
      else if (a == "--mug-spread") o.mug_spread = std::stod(value());
      else if (a == "--noise") o.noise = std::stod(value());
      else if (a == "--grasp-retries") o.grasp_retries = std::stoi(value());
      else if (a == "--smoothing") o.smoothing = std::stod(value());
      else if (a == "--cloud-radius") o.cloud_radius = std::stod(value());
      else if (a == "--overlap-sigmas") o.overlap_sigmas = std::stod(value());
      else if (a == "--skill-collisions") {
        const std::string v = value();
        if (v != "on" && v != "off") usage("--skill-collisions must be on or off");
        o.skill_collisions = v == "on";
      }
      else if (a == "--grasp-closure") {
        const std::string v = value();
        if (v != "on" && v != "off") usage("--grasp-closure must be on or off");
        o.grasp_closure = v == "on";
      } else if (a == "--finger-spheres") {
        const std::string v = value();
        if (v != "panda-md" && v != "finger-box") usage("--finger-spheres must be panda-md or finger-box");
        o.planning_fingers = v == "panda-md" ? robot::PandaArm::FingerSpheres::kPandaMd
                                             : robot::PandaArm::FingerSpheres::kFingerBox;
      }
      else if (a == "--csv") o.csv = value();
      else if (a == "--quiet") o.quiet = true;
      else if (a == "--examples") o.examples = std::stoi(value());
      else if (a == "--min-success-rate") o.min_success_rate = std::stod(value());
      else usage(("unknown option " + a).c_str());
    } catch (const std::logic_error&) {
      usage(("bad value for " + a).c_str());
    }
  }
  if (o.trials < 1) usage("--trials must be >= 1");
  if (o.examples < 0) usage("--examples must be >= 0");
  if (o.views < 1 || o.views > 4) usage("--views must be 1 to 4");
  if (!(o.noise >= 0.0)) usage("--noise must be >= 0");
  if (!(o.mug_spread > 0.0 && o.mug_spread <= 1.5)) usage("--mug-spread must lie in (0, 1.5]");
  if (o.grasp_retries < 0) usage("--grasp-retries must be >= 0");
  if (!(o.smoothing >= 0.0) || !std::isfinite(o.smoothing)) usage("--smoothing must be >= 0 metres");
  if (!(o.cloud_radius > 0.0) || !std::isfinite(o.cloud_radius)) usage("--cloud-radius must be > 0 metres");
  if (!(o.overlap_sigmas >= 0.0) || !std::isfinite(o.overlap_sigmas)) usage("--overlap-sigmas must be >= 0");
  if (o.field != "analytic" && o.field != "neural") usage("--field must be analytic or neural");
  for (const auto& t : o.tasks) if (!kPaper.count(t)) usage(("unknown task " + t).c_str());
  for (const auto& m : o.methods) if (!kPaper.at("MugPicking").count(m)) usage(("unknown method " + m).c_str());
  return o;
}

world::TaskKind task_kind(const std::string& name) {
  if (name == "MugPicking") return world::TaskKind::kMugPicking;
  if (name == "MugInsertion") return world::TaskKind::kMugInsertion;
  if (name == "TableClear") return world::TaskKind::kTableClear;
  return world::TaskKind::kTableClearHard;
}

policy::Method method_of(const std::string& name) {
  for (policy::Method m : policy::kAllMethods)
    if (name == policy::to_string(m)) return m;
  return policy::Method::kOurs;
}

void print_header(const std::vector<std::string>& methods) {
  std::printf("| task |");
  for (const auto& m : methods) std::printf(" %s |", m.c_str());
  std::printf("\n|---|");
  for (std::size_t i = 0; i < methods.size(); ++i) std::printf("---|");
  std::printf("\n");
}

template <class Field>
int run(const Options& o, const Field& field) {
  world::ObservationSettings observation;
  observation.cameras.resize(static_cast<std::size_t>(o.views));
  observation.noise_sigma = o.noise;
  const auto library = policy::make_feature_library(field, world::skills_from_demonstrations(o.demos, observation));
  std::map<std::string, std::map<std::string, Cell>> cells;
  const int total = static_cast<int>(o.tasks.size() * o.methods.size()) * o.trials;
  int done = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& task_name : o.tasks) {
    for (const auto& method_name : o.methods) {
      Cell& cell = cells[task_name][method_name];
      for (int trial = 0; trial < o.trials; ++trial) {
        const std::uint64_t seed = o.seed + static_cast<std::uint64_t>(trial);
        world::TaskSettings task_settings;
        task_settings.mug_set = o.mug_set;
        task_settings.mug_spread = o.mug_spread;
        const world::Task task = world::make_task(task_kind(task_name), seed, task_settings);
        world::TrialSettings settings;
        settings.observation = observation;
        settings.observation.seed = seed;
        settings.policy.method = policy::config_of(method_of(method_name));
        settings.policy.seed = seed;
        settings.policy.enumeration.max_grasp_retries = o.grasp_retries;
        settings.policy.grasp_closure.enabled = o.grasp_closure;
        settings.policy.observed.cloud_smoothing.radius = o.smoothing;
        settings.policy.observed.cloud_radius = o.cloud_radius;
        settings.policy.simulation.noise_overlap_sigmas = o.overlap_sigmas;
        settings.policy.simulation.check_skill_collisions = o.skill_collisions;
        settings.planning_fingers = o.planning_fingers;
        const auto result = world::run_trial(task, field, library, settings);
        ++cell.trials;
        cell.successes += result.success;
        cell.plan_ms.push_back(result.plan_ms);
        if (!result.success) {
          ++cell.failures[result.failure_kind];
          if (cell.examples.size() < static_cast<std::size_t>(o.examples)) cell.examples.push_back("seed " + std::to_string(seed) + ": " + result.reason);
        }
        ++done;
        if (!o.quiet) {
          const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          std::fprintf(stderr, "\r[%d/%d] %-14s %-10s %3d/%3d ok, %.0f s elapsed, ~%.0f s left   ", done, total,
                       task_name.c_str(), method_name.c_str(), cell.successes, cell.trials, elapsed,
                       elapsed / done * (total - done));
        }
      }
    }
  }
  if (!o.quiet) std::fprintf(stderr, "\n");

  std::printf("Table 1 in the nodtamp reference world: success rate %% [95%% CI] (paper's number), %d trials per cell, "
              "field %s, %d camera view(s), noise %.1f mm, mug set %llu, mug spread %.2f\n\n", o.trials, o.field.c_str(),
              o.views, 1e3 * o.noise, static_cast<unsigned long long>(o.mug_set), o.mug_spread);
  print_header(o.methods);
  for (const auto& t : o.tasks) {
    std::printf("| %s |", t.c_str());
    for (const auto& m : o.methods) {
      const Cell& c = cells[t][m];
      const auto [lo, hi] = wilson(c.successes, c.trials);
      std::printf(" %.0f [%.0f-%.0f] (%d) |", 100.0 * c.successes / c.trials, 100 * lo, 100 * hi, kPaper.at(t).at(m));
    }
    std::printf("\n");
  }
  std::printf("\nMedian planning time per trial (ms):\n\n");
  print_header(o.methods);
  for (const auto& t : o.tasks) {
    std::printf("| %s |", t.c_str());
    for (const auto& m : o.methods) std::printf(" %.0f |", median(cells[t][m].plan_ms));
    std::printf("\n");
  }
  std::printf("\nFailure reasons (count by kind; first examples):\n");
  for (const auto& t : o.tasks)
    for (const auto& m : o.methods) {
      const Cell& c = cells[t][m];
      if (c.failures.empty()) continue;
      std::printf("- %s / %s:", t.c_str(), m.c_str());
      for (const auto& [kind, n] : c.failures) std::printf(" %s %d;", kind.c_str(), n);
      std::printf("\n");
      for (const auto& e : c.examples) std::printf("    %s\n", e.c_str());
    }
  int status = 0;
  for (const auto& t : o.tasks)
    for (const auto& m : o.methods) {
      const Cell& c = cells[t][m];
      if (static_cast<double>(c.successes) / c.trials < o.min_success_rate) {
        std::fprintf(stderr, "table1: %s / %s succeeded in %d of %d trials, below --min-success-rate %.2f\n", t.c_str(),
                     m.c_str(), c.successes, c.trials, o.min_success_rate);
        status = 3;
      }
    }
  if (!o.csv.empty()) {
    std::ofstream csv(o.csv);
    if (!csv) {
      std::fprintf(stderr, "table1: cannot write %s\n", o.csv.c_str());
      return 1;
    }
    csv << "task,method,field,trials,successes,success_rate,median_plan_ms\n";
    for (const auto& t : o.tasks)
      for (const auto& m : o.methods) {
        const Cell& c = cells[t][m];
        csv << t << ',' << m << ',' << o.field << ',' << c.trials << ',' << c.successes << ','
            << static_cast<double>(c.successes) / c.trials << ',' << median(c.plan_ms) << '\n';
      }
  }
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  try {
    if (o.field == "neural") {
      const auto field = descriptor::neural::NdfField::load(o.model);
      return run(o, field);
    }
    const descriptor::AnalyticField field;
    return run(o, field);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "table1: %s\n", e.what());
    return 1;
  }
}
