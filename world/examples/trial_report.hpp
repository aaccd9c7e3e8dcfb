#pragma once
// The report that the short world examples (mug_picking, table_clear) print after a trial, and their pictures.
#include <cstdio>
#include <filesystem>
#include <string>

#include "nodtamp/viz/plan_html.hpp"
#include "nodtamp/world/run_policy.hpp"

namespace nodtamp::examples {

/// Prints the planning times, the chosen skills and segments (or why there is no plan), the execution trace and the
/// outcome of `trial`, and writes out_dir/<name>.svg and out_dir/<name>.html.
inline void report_trial(const world::Task& task, const world::TrialResult<robot::PandaArm::Configuration>& trial,
                         const std::string& out_dir, const std::string& name) {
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
  viz::save_page(out_dir + "/" + name + ".svg", viz::render_svg(picture));
  viz::save_page(out_dir + "/" + name + ".html", viz::render_html(picture));
  std::printf("Pictures: %s/%s.svg, %s/%s.html\n", out_dir.c_str(), name.c_str(), out_dir.c_str(), name.c_str());
}

}  // namespace nodtamp::examples
