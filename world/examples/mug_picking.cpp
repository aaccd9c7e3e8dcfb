// MugPicking (paper 5.1): grasp a test mug standing at a random pose on the table and lift it 10 cm. The planner
// sees only segmented point clouds; the reference world's executor checks every step against the true meshes.
//
//   mug_picking [--seed S] [--out DIR]      writes DIR/mug_picking.svg and DIR/mug_picking.html
#include <cstdio>
#include <filesystem>
#include <cstring>
#include <fstream>
#include <string>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/viz/plan_html.hpp"
#include "nodtamp/world/run_policy.hpp"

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
    std::printf("Planned in %.0f ms (skill search %.1f ms, adaptation %.1f ms, motion planning %.1f ms)\n", trial.plan_ms,
                1e3 * trial.plan.timings.search_s, 1e3 * trial.plan.timings.adapt_s, 1e3 * trial.plan.timings.motion_s);
    if (trial.plan.success) {
      std::printf("Chosen skills (feature cost %.4f):", trial.plan.skill_cost);
      for (const auto& s : trial.plan.chosen_skills) std::printf(" %s", s.c_str());
      std::printf("\nPlan: %zu segments\n", trial.plan.segments.size());
      for (const auto& seg : trial.plan.segments)
        std::printf("  %-14s %-28s %zu waypoints\n", policy::segment_kind_name(static_cast<int>(seg.kind)),
                    seg.skill.c_str(), seg.path.size());
    } else {
      std::printf("No plan: %s\n", trial.plan.failure.c_str());
    }
    std::printf("Execution (every step checked against the true meshes):\n");
    for (const auto& e : trial.trace) std::printf("  step %5d: %s\n", e.step, e.what.c_str());
    std::printf("Outcome: %s (%s)\n", trial.success ? "SUCCESS" : "FAILURE", trial.reason.c_str());
    const viz::PlanPicture picture = world::picture_of(task, trial, "Ours");
    std::filesystem::create_directories(out_dir);  // --out may name a folder not made yet
    viz::save_page(out_dir + "/mug_picking.svg", viz::render_svg(picture));
    viz::save_page(out_dir + "/mug_picking.html", viz::render_html(picture));
    std::printf("Pictures: %s/mug_picking.svg, %s/mug_picking.html\n", out_dir.c_str(), out_dir.c_str());
    return 0;  // a failed trial is a result, not an error of the example
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mug_picking: %s\n", e.what());
    return 1;
  }
}
