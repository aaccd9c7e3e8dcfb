#pragma once
// The record of a reference-world trial, and trial settings whose outcome depends on the seed alone.
#include <string>

#include "nodtamp/world/evaluation/records.hpp"
#include "nodtamp/world/run_policy.hpp"

namespace nodtamp::world::evaluation {

/// The outcome-relevant content of a trial: the task's mugs with their shapes, the result, and where the time went.
template <class Configuration>
TrialRecord make_record(const TrialSpec& spec, const Task& task, const TrialResult<Configuration>& result,
                        const std::string& field, const std::string& executor) {
  TrialRecord r;
  r.index = spec.index;
  r.task = spec.task;
  r.method = spec.method;
  r.field = field;
  r.executor = executor;
  r.seed = spec.seed;
  std::size_t mug_number = 0;
  for (const Body& body : task.scene.world.bodies) {
    if (!body.mug) continue;
    const MugParameters& m = *body.mug;
    const int reference = mug_number < task.mug_indices.size() ? task.mug_indices[mug_number] : 0;
    ++mug_number;
    r.mugs.push_back({body.name, reference,
                      {{"bottom_radius", m.bottom_radius}, {"top_radius", m.top_radius}, {"height", m.height},
                       {"wall_thickness", m.wall_thickness}, {"bottom_thickness", m.bottom_thickness},
                       {"handle_radius", m.handle_radius}, {"handle_thickness", m.handle_thickness},
                       {"handle_height", m.handle_height}, {"radial_segments", static_cast<double>(m.radial_segments)}}});
  }
  r.success = result.success;
  r.failure_kind = result.failure_kind;
  r.reason = result.reason;
  r.plans_tried = result.plan.plans_tried;
  r.grasp_retries = result.plan.grasp_retries;
  r.looks = static_cast<int>(result.looks.size());
  double look_motion = 0.0;
  for (const auto& look : result.looks) look_motion += look.path_length;
  r.timing = {result.observe_ms, result.plan_ms, 1e3 * result.plan.timings.search_s, 1e3 * result.plan.timings.adapt_s,
              1e3 * result.plan.timings.motion_s, result.execute_ms, result.simulated_s, result.look_ms, look_motion};
  return r;
}

/// Replaces every wall-clock limit of a trial's planning (motion planning, goal and tracking IK, pose optimisation)
/// by `seconds`, so that only the iteration limits end a search: a trial's outcome then depends on its seed alone, not
/// on the machine's load or speed (what identical records across machines and job counts need). With the default
/// limits a loaded machine can end a search early and change an outcome.
inline void use_iteration_limits_only(TrialSettings& settings, double seconds = 3600.0) {
  policy::SkillSimulationSettings& sim = settings.policy.simulation;
  sim.rrt.time_limit_s = seconds;
  sim.goals.ik.time_limit_s = seconds;
  sim.tracking_ik.time_limit_s = seconds;
  for (optimize::OptimizeSettings* s :
       {&settings.policy.adapt.first_step, &settings.policy.adapt.next_steps, &settings.policy.adapt.placement_step})
    s->time_limit_s = seconds;
}

}  // namespace nodtamp::world::evaluation
