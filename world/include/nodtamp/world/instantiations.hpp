#pragma once
/// @file instantiations.hpp
/// The world's trials for the shipped fields, compiled once into the world library (world/src/instantiations.cpp)
/// together with the core's Panda instantiations (nodtamp/instantiations/panda.hpp): a test, example or harness
/// that runs trials does not compile the planner again. Included by run_policy.hpp.

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/neural/ndf_field.hpp"
#include "nodtamp/instantiations/panda.hpp"
#include "nodtamp/world/run_policy.hpp"

#define NODTAMP_WORLD_INSTANTIATIONS(PREFIX)                                                                         \
  PREFIX template world::TrialResult<robot::PandaArm::Configuration>                                                 \
  world::run_trial(const world::Task&, const descriptor::AnalyticField&,                                             \
                              const policy::FeatureLibrary<descriptor::AnalyticField>&,                              \
                              const world::TrialSettings&, world::World*);                                           \
  PREFIX template world::TrialResult<robot::PandaArm::Configuration>                                                 \
  world::run_trial(const world::Task&, const descriptor::neural::NdfField&,                                          \
                              const policy::FeatureLibrary<descriptor::neural::NdfField>&,                           \
                              const world::TrialSettings&, world::World*);                                           \
  PREFIX template world::TrialResult<robot::PandaArm::Configuration>                                                 \
  world::plan_trial(const world::Task&, const descriptor::AnalyticField&,                                            \
                               const policy::FeatureLibrary<descriptor::AnalyticField>&, const world::TrialSettings&); \
  PREFIX template world::TrialResult<robot::PandaArm::Configuration>                                                 \
  world::plan_trial(const world::Task&, const descriptor::neural::NdfField&,                                         \
                               const policy::FeatureLibrary<descriptor::neural::NdfField>&, const world::TrialSettings&);

namespace nodtamp {
NODTAMP_WORLD_INSTANTIATIONS(extern)
}  // namespace nodtamp
