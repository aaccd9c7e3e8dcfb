// The main example: TableClearHard planned with NOD-TAMP and executed in the reference world.
// One test mug goes into the cabinet through its side opening, another into a bin. The planner sees only
// segmented point clouds; the executor checks every step against the true meshes.
//
//   table_clear_hard [--seed S] [--out DIR] [--executor kinematic|mujoco]
// --executor mujoco executes the same plan in MuJoCo instead (docs/physics.md; builds with libmujoco-dev).
#include <cstdio>
#include <filesystem>
#include <cstring>
#include <fstream>
#include <string>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/viz/plan_html.hpp"
#include "nodtamp/world/run_policy.hpp"
#if NODTAMP_WITH_MUJOCO
#include "nodtamp/world/physics/physics_trial.hpp"
#endif

int main(int argc, char** argv) {
  using namespace nodtamp;
  std::uint64_t seed = 0;
  std::string out_dir = ".";
  std::string executor = "kinematic";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = std::stoull(argv[++i]);
    else if (!std::strcmp(argv[i], "--out") && i + 1 < argc) out_dir = argv[++i];
    else if (!std::strcmp(argv[i], "--executor") && i + 1 < argc) executor = argv[++i];
    else {
      std::fprintf(stderr, "usage: table_clear_hard [--seed S] [--out DIR] [--executor kinematic|mujoco]\n");
      return 2;
    }
  }
#if NODTAMP_WITH_MUJOCO
  if (executor != "kinematic" && executor != "mujoco") {
    std::fprintf(stderr, "table_clear_hard: --executor must be kinematic or mujoco, got '%s'\n", executor.c_str());
    return 2;
  }
#else
  if (executor != "kinematic") {
    std::fprintf(stderr, "table_clear_hard: --executor must be kinematic (this build has no MuJoCo: install libmujoco-dev)\n");
    return 2;
  }
#endif
  try {
    const descriptor::AnalyticField field;
    world::TrialSettings settings;
    settings.observation.seed = seed;
    settings.policy.seed = seed;
    std::printf("Building the skill library from the two demonstrations on mug 0 (%s/demos)...\n", NODTAMP_SOURCE_DATA_DIR);
    const auto library = policy::make_feature_library(
        field, world::skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", settings.observation));
    for (const auto& s : library.skills)
      std::printf("  skill %-28s %-6s object %-4s frame %-8s %zu steps\n", s.name.c_str(), s.label.c_str(), s.category.c_str(),
                  s.frame.c_str(), s.size());
    const world::Task task = world::make_task(world::TaskKind::kTableClearHard, seed);
    std::printf("\nTableClearHard, seed %llu: mug_a (test mug %d) -> cabinet, mug_b (test mug %d) -> bin\n",
                static_cast<unsigned long long>(seed), task.mug_indices.at(0), task.mug_indices.at(1));
#if NODTAMP_WITH_MUJOCO
    const auto trial = executor == "mujoco" ? world::physics::run_physics_trial(task, field, library, settings)
                                            : world::run_trial(task, field, library, settings);
#else
    const auto trial = world::run_trial(task, field, library, settings);
#endif
    std::printf("\nPlanning (%.0f ms in all: skill search %.1f ms, adaptation %.1f ms, motion planning %.1f ms; "
                "observation %.0f ms):\n", trial.plan_ms, 1e3 * trial.plan.timings.search_s,
                1e3 * trial.plan.timings.adapt_s, 1e3 * trial.plan.timings.motion_s, trial.observe_ms);
    for (const auto& line : trial.plan.log) std::printf("  %s\n", line.c_str());
    if (trial.plan.success) {
      std::printf("\nChosen skills (uniform-cost search, feature cost %.4f):\n", trial.plan.skill_cost);
      for (const auto& s : trial.plan.chosen_skills) std::printf("  %s\n", s.c_str());
      std::printf("Plan: %zu segments\n", trial.plan.segments.size());
      for (const auto& seg : trial.plan.segments)
        std::printf("  %-14s %-28s %-6s %zu waypoints\n", policy::segment_kind_name(static_cast<int>(seg.kind)),
                    seg.skill.c_str(), seg.object.c_str(), seg.path.size());
    }
    std::printf("\nExecution trace:\n");
    for (const auto& e : trial.trace) std::printf("  step %5d: %s\n", e.step, e.what.c_str());
    std::printf("\nOutcome: %s (%s), executed by the %s executor\n", trial.success ? "SUCCESS" : "FAILURE", trial.reason.c_str(),
                executor.c_str());
    if (trial.simulated_s > 0.0)
      std::printf("Physics: %.1f s simulated in %.0f ms (%.0fx real time)\n", trial.simulated_s, trial.execute_ms,
                  1e3 * trial.simulated_s / trial.execute_ms);
    const viz::PlanPicture picture = world::picture_of(task, trial, "Ours");
    const std::string svg_path = out_dir + "/table_clear_hard.svg";
    const std::string html_path = out_dir + "/table_clear_hard.html";
    std::filesystem::create_directories(out_dir);  // --out may name a folder not made yet
    viz::save_page(svg_path, viz::render_svg(picture));
    viz::save_page(html_path, viz::render_html(picture));  // interactive 3D: open it in any browser
    std::printf("Pictures: %s, %s\n", svg_path.c_str(), html_path.c_str());
    return 0;  // the outcome is printed above; a failed trial is a result, not an error of the example
  } catch (const std::exception& e) {
    std::fprintf(stderr, "table_clear_hard: %s\n", e.what());
    return 1;
  }
}
