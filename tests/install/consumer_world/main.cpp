// Uses the installed world headers: one MugPicking trial (observe, plan, execute, evaluate) with the installed
// demonstrations. Exits non-zero when the trial cannot run; a failed trial is printed, and is a result.
#include <nodtamp/descriptor/analytic_field.hpp>
#include <nodtamp/world/run_policy.hpp>

#include <cstdio>

int main() {
  using namespace nodtamp;
  const descriptor::AnalyticField field;
  world::TrialSettings settings;
  const auto library =
      policy::make_feature_library(field, world::skills_from_demonstrations(NODTAMP_DEMOS_DIR, settings.observation));
  const world::Task task = world::make_task(world::TaskKind::kMugPicking, 1);
  const auto result = world::run_trial(task, field, library, settings);
  std::printf("consumer_world: %zu skills, MugPicking seed 1 %s (%s)\n", library.skills.size(),
              result.success ? "succeeded" : "failed", result.success ? "lifted" : result.reason.c_str());
  return library.skills.empty() ? 1 : 0;
}
