// MugPicking (paper 5.1): grasp a test mug standing at a random pose on the table and lift it 10 cm. The planner
// sees only segmented point clouds; the reference world's executor checks every step against the true meshes.
//
//   mug_picking [--seed S] [--out DIR]      writes DIR/mug_picking.svg and DIR/mug_picking.html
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
      std::fprintf(stderr, "usage: mug_picking [--seed S] [--out DIR]\n");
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
    const world::Task task = world::make_task(world::TaskKind::kMugPicking, seed);
    const auto& mug = task.scene.world.body(task.goals.at(0).object);
    std::printf("MugPicking, seed %llu: test mug %d at (%.3f, %.3f) on the table; goal: held, lowest point >= 0.10 m\n",
                static_cast<unsigned long long>(seed), task.mug_indices.at(0), mug.world_T_body.translation().x(),
                mug.world_T_body.translation().y());
    const auto trial = world::run_trial(task, field, library, settings);
    examples::report_trial(task, trial, out_dir, "mug_picking");
    return 0;  // a failed trial is a result, not an error of the example
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mug_picking: %s\n", e.what());
    return 1;
  }
}
