// Determinism of whole trials: the same seed gives bit-identical plans and outcomes, run after run and from several
// threads at once on one shared const field and skill library.
#include <gtest/gtest.h>

#include <string>
#include <thread>
#include <vector>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/world/run_policy.hpp"

using namespace nodtamp;

namespace {

using Trial = world::TrialResult<robot::PandaArm::Configuration>;

/// Iteration limits bind, not the clock: a time limit that binds makes a result depend on the machine's load (as in
/// OMPL), so the limits are raised far above what these trials use.
world::TrialSettings untimed(std::uint64_t seed) {
  world::TrialSettings ts;
  ts.observation.seed = seed;
  ts.policy.seed = seed;
  ts.policy.simulation.rrt.time_limit_s = 120.0;
  ts.policy.simulation.goals.ik.time_limit_s = 60.0;
  ts.policy.simulation.tracking_ik.time_limit_s = 60.0;
  for (optimize::OptimizeSettings* s :
       {&ts.policy.adapt.first_step, &ts.policy.adapt.next_steps, &ts.policy.adapt.placement_step})
    s->time_limit_s = 120.0;
  return ts;
}

void expect_identical(const Trial& a, const Trial& b, const std::string& what) {
  EXPECT_EQ(a.success, b.success) << what;
  EXPECT_EQ(a.reason, b.reason) << what;
  EXPECT_EQ(a.plan.chosen_skills, b.plan.chosen_skills) << what;
  EXPECT_EQ(a.plan.plans_tried, b.plan.plans_tried) << what;
  EXPECT_EQ(a.plan.skill_cost, b.plan.skill_cost) << what;
  ASSERT_EQ(a.plan.segments.size(), b.plan.segments.size()) << what;
  for (std::size_t i = 0; i < a.plan.segments.size(); ++i) {
    const auto &sa = a.plan.segments[i], &sb = b.plan.segments[i];
    EXPECT_EQ(sa.kind, sb.kind) << what << " segment " << i;
    EXPECT_EQ(sa.skill, sb.skill) << what << " segment " << i;
    EXPECT_EQ(sa.opening, sb.opening) << what << " segment " << i;
    ASSERT_EQ(sa.path.size(), sb.path.size()) << what << " segment " << i;
    for (std::size_t k = 0; k < sa.path.size(); ++k)
      ASSERT_EQ(sa.path[k], sb.path[k]) << what << " segment " << i << " waypoint " << k;  // bit for bit
  }
  ASSERT_EQ(a.trace.size(), b.trace.size()) << what;
  for (std::size_t i = 0; i < a.trace.size(); ++i) EXPECT_EQ(a.trace[i].what, b.trace[i].what) << what;
  EXPECT_EQ(a.final_tool_position, b.final_tool_position) << what;
}

}  // namespace

TEST(Determinism, SameSeedGivesBitIdenticalTrialsAcrossRunsAndThreads) {
  const descriptor::AnalyticField field;
  const auto library = policy::make_feature_library(
      field, world::skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", world::ObservationSettings{}));
  // A two-bin task that succeeds and a cabinet insertion that goes through several plans (seeds from the harness).
  const std::vector<std::pair<world::TaskKind, std::uint64_t>> cases = {{world::TaskKind::kTableClear, 1004},
                                                                        {world::TaskKind::kMugInsertion, 1001}};
  for (const auto& [kind, seed] : cases) {
    const world::Task task = world::make_task(kind, seed);
    const world::TrialSettings settings = untimed(seed);
    const std::string what = std::string(world::to_string(kind)) + " seed " + std::to_string(seed);
    const Trial first = world::run_trial(task, field, library, settings);
    const Trial second = world::run_trial(task, field, library, settings);
    expect_identical(first, second, what + ", second run");
    Trial in_thread_a, in_thread_b;
    std::thread ta([&] { in_thread_a = world::run_trial(task, field, library, settings); });
    std::thread tb([&] { in_thread_b = world::run_trial(task, field, library, settings); });
    ta.join();
    tb.join();
    expect_identical(first, in_thread_a, what + ", thread a");
    expect_identical(first, in_thread_b, what + ", thread b");
    // A different seed is a different trial (the comparison above can see a difference).
    const Trial other = world::run_trial(task, field, library, untimed(seed + 1));
    EXPECT_FALSE(other.plan.segments.size() == first.plan.segments.size() && !first.plan.segments.empty() &&
                 other.plan.segments.front().path == first.plan.segments.front().path)
        << what;
  }
}
