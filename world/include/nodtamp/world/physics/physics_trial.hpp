#pragma once
/// @file physics_trial.hpp
/// A trial judged in physics: observe and plan exactly as run_trial does (run_policy.hpp), then execute the plan
/// on the MuJoCo executor and read the task's success from the physics state once the scene is at rest.

#include "nodtamp/world/physics/mujoco_executor.hpp"
#include "nodtamp/world/run_policy.hpp"

namespace nodtamp::world::physics {

/// One seeded trial: plan_trial, then PhysicsExecutor, settle, evaluate. The same seed gives the same outcome
/// (the simulation is deterministic on one machine).
template <descriptor::DescriptorField Field>
TrialResult<robot::PandaArm::Configuration> run_physics_trial(const Task& task, const Field& field,
                                                              const policy::FeatureLibrary<Field>& library,
                                                              const TrialSettings& settings,
                                                              const PhysicsExecutorSettings& physics = {},
                                                              World* final_world = nullptr) {
  TrialResult<robot::PandaArm::Configuration> out = plan_trial(task, field, library, settings);
  PhysicsExecutor executor(task.scene.world, robot::PandaArm(), task.scene.start, physics);
  finish_trial(task, executor, out, final_world);
  return out;
}

}  // namespace nodtamp::world::physics
