// Trials judged in physics end to end: plan with the library, execute in MuJoCo, read success from the physics
// state; a seeded success-rate check and reproducibility.
#include "nodtamp/world/physics/physics_trial.hpp"

#include <gtest/gtest.h>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/world/evaluation/world_trials.hpp"

namespace nodtamp::world::physics {
namespace {

const descriptor::AnalyticField& field() {
  static const descriptor::AnalyticField f;
  return f;
}
const policy::FeatureLibrary<descriptor::AnalyticField>& library() {
  static const auto lib = policy::make_feature_library(
      field(), skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", ObservationSettings{}));
  return lib;
}

TrialSettings seeded(std::uint64_t seed) {
  TrialSettings s;
  s.observation.seed = seed;
  s.policy.seed = seed;
  evaluation::use_iteration_limits_only(s);  // the plan depends on the seed alone, not on the machine's load
  return s;
}

TEST(PhysicsTrial, MugPickingSucceedsInPhysicsOnMostSeeds) {
  int successes = 0, executed = 0;
  std::string failures;
  for (std::uint64_t seed = 1000; seed < 1006; ++seed) {
    const Task task = make_task(TaskKind::kMugPicking, seed);
    const auto trial = run_physics_trial(task, field(), library(), seeded(seed));
    successes += trial.success;
    executed += trial.plan.success;
    EXPECT_GT(trial.simulated_s, 1.0) << "seed " << seed << ": a picked mug takes seconds of simulated motion";
    if (!trial.success) failures += "seed " + std::to_string(seed) + ": " + trial.reason + "\n";
  }
  EXPECT_GE(executed, 5) << failures;
  EXPECT_GE(successes, 5) << failures;  // 10 of 10 on seeds 1000-1009 when measured (docs/physics.md)
}

TEST(PhysicsTrial, TheSameSeedGivesTheSameOutcomeTwice) {
  const Task task = make_task(TaskKind::kTableClear, 1001);
  TrialSettings settings = seeded(1001);
  World first_world, second_world;
  const auto first = run_physics_trial(task, field(), library(), settings, {}, &first_world);
  const auto second = run_physics_trial(task, field(), library(), settings, {}, &second_world);
  EXPECT_EQ(first.success, second.success);
  EXPECT_EQ(first.reason, second.reason);
  EXPECT_EQ(first.simulated_s, second.simulated_s);
  for (std::size_t i = 0; i < first_world.bodies.size(); ++i)
    EXPECT_TRUE(first_world.bodies[i].world_T_body.isApprox(second_world.bodies[i].world_T_body, 0.0))
        << first_world.bodies[i].name;
}

}  // namespace
}  // namespace nodtamp::world::physics
