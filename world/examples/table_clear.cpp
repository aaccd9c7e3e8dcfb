// TableClear (paper 5.1): two test mugs at random poses go into two bins (bin_a, bin_b). The planner
// sees only segmented point clouds; the reference world's executor checks every step against the true meshes.
//
//   table_clear [--seed S] [--out DIR]      writes DIR/table_clear.svg and DIR/table_clear.html
#include <cstdio>
#include <cstring>
#include <string>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/world/run_policy.hpp"
#include "trial_report.hpp"

int main(int argc, char** argv) {
  using namespace nodtamp;
  std::uint64_t seed = 1;
  std::string out_dir = ".";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = std::stoull(argv[++i]);
    else if (!std::strcmp(argv[i], "--out") && i + 1 < argc) out_dir = argv[++i];
    else {
      std::fprintf(stderr, "usage: table_clear [--seed S] [--out DIR]\n");
      return 2;
    }
  }
  try {
    const descriptor::AnalyticField field;  // the training-free descriptor field
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    // Skills from the two recorded demonstrations on mug 0 (a rim grasp into a bin, a handle grasp into a cabinet).
    const auto library = policy::make_feature_library(
        field, world::skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", settings.observation));
    std::printf("Skill library: %zu skills from data/demos\n", library.skills.size());
    const world::Task task = world::make_task(world::TaskKind::kTableClear, seed);
    std::printf("TableClear, seed %llu: goals", static_cast<unsigned long long>(seed));
    for (std::size_t g = 0; g < task.goals.size(); ++g)
      std::printf("%s %s (test mug %d) %s %s", g ? "," : "", task.goals[g].object.c_str(), task.mug_indices.at(g),
                  task.goals[g].relation.c_str(), task.goals[g].target.c_str());
    std::printf("\n");
    const auto trial = world::run_trial(task, field, library, settings);
    examples::report_trial(task, trial, out_dir, "table_clear");
    return 0;  // a failed trial is a result, not an error of the example
  } catch (const std::exception& e) {
    std::fprintf(stderr, "table_clear: %s\n", e.what());
    return 1;
  }
}
