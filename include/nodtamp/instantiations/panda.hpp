#pragma once
/// @file panda.hpp
/// Explicit instantiation declarations of the heavy templates for the shipped types (PandaArm, its point-cloud
/// Scene, AnalyticField and NdfField): a file that includes this header and links nodtamp::instances (the optional
/// compiled library libnodtamp_instances) does not compile these templates itself, which is most of a planning
/// file's build time (benchmarks/compile_cost.sh measures it; docs/architecture.md has the numbers). Without this
/// header nothing changes: every template still compiles from the headers alone.

#include <functional>
#include <optional>
#include <span>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/neural/ndf_field.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/instantiations/panda_motion.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/policy/nodtamp_policy.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/panda.hpp"

// Two lists (each compiled in its own file of the library, so that a build compiles them in parallel), expanded inside
// namespace nodtamp as declarations here (extern) and as definitions in src/instantiations_panda_*.cpp.
#define NODTAMP_PANDA_ANALYTIC_POLICY_INSTANTIATIONS(PREFIX)                                                         \
  PREFIX template policy::PolicyPlan<robot::PandaArm::Configuration>                                                 \
  policy::plan_task(const robot::PandaArm&, const robot::PandaArm::Configuration&,                                   \
                               const policy::Observation&, const planning::Goal&,                                    \
                               const descriptor::AnalyticField&,                                                     \
                               const policy::FeatureLibrary<descriptor::AnalyticField>&,                             \
                               const policy::PolicySettings&);

#define NODTAMP_PANDA_NEURAL_POLICY_INSTANTIATIONS(PREFIX)                                                           \
  PREFIX template policy::PolicyPlan<robot::PandaArm::Configuration>                                                 \
  policy::plan_task(const robot::PandaArm&, const robot::PandaArm::Configuration&,                                   \
                               const policy::Observation&, const planning::Goal&,                                    \
                               const descriptor::neural::NdfField&,                                                  \
                               const policy::FeatureLibrary<descriptor::neural::NdfField>&,                          \
                               const policy::PolicySettings&);

namespace nodtamp {
NODTAMP_PANDA_ANALYTIC_POLICY_INSTANTIATIONS(extern)
NODTAMP_PANDA_NEURAL_POLICY_INSTANTIATIONS(extern)
}  // namespace nodtamp
