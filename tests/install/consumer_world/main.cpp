// Uses the installed world headers: one MugPicking trial (observe, plan, execute, evaluate) with the installed
// demonstrations, and its record (evaluation/, nlohmann/json through the installed config). Exits non-zero when the
// trial cannot run or its record does not read back; a failed trial is printed, and is a result.
#include <nodtamp/descriptor/analytic_field.hpp>
#include <nodtamp/world/evaluation/world_trials.hpp>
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
  namespace eval = world::evaluation;
  const eval::TrialRecord record = eval::make_record(eval::TrialSpec{0, "MugPicking", "Ours", 1}, task, result, "analytic", "kinematic");
  const bool reads_back = eval::record_from_json(eval::Json::parse(eval::to_json(record).dump())) == record;
  std::printf("consumer_world: record of %zu mug(s), %s\n", record.mugs.size(), reads_back ? "reads back" : "does not read back");
  return library.skills.empty() || !reads_back ? 1 : 0;
}
