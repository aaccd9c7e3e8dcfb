#pragma once
/// @file panda_motion.hpp
/// Explicit instantiation declarations of IK and RRT-Connect for PandaArm and its point-cloud Scene: a file that
/// plans motions with the reference arm, includes this header and links nodtamp::instances (libnodtamp_instances)
/// does not compile them itself. panda.hpp adds plan_task for the shipped fields.

#include <functional>
#include <optional>
#include <span>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/panda.hpp"

// Expanded inside namespace nodtamp as declarations here (extern) and as definitions in
// src/instantiations_panda_motion.cpp.
#define NODTAMP_PANDA_MOTION_INSTANTIATIONS(PREFIX)                                                                         \
  PREFIX template robot::IkResult<robot::PandaArm> robot::solve_ik(                                                  \
      const robot::PandaArm&, const se3::Pose&, const robot::IkSettings&,                                            \
      const std::optional<robot::PandaArm::Configuration>&,                                                          \
      const std::function<bool(const robot::PandaArm::Configuration&)>&);                                            \
  PREFIX template motion::PlanResult<robot::PandaArm::Configuration>                                                 \
  motion::rrt_connect(const robot::PandaArm&,                                                                        \
                                 const collision::Scene<robot::PandaArm>&,                                           \
                                 const robot::PandaArm::Configuration&,                                              \
                                 std::span<const robot::PandaArm::Configuration>,                                    \
                                 const motion::RrtConnectSettings&);                                                 \
  PREFIX template motion::PlanResult<robot::PandaArm::Configuration>                                                 \
  motion::rrt_connect(const robot::PandaArm&,                                                                        \
                                 const collision::Scene<robot::PandaArm>&,                                           \
                                 const robot::PandaArm::Configuration&,                                              \
                                 const robot::PandaArm::Configuration&,                                              \
                                 const motion::RrtConnectSettings&);

namespace nodtamp {
NODTAMP_PANDA_MOTION_INSTANTIATIONS(extern)
}  // namespace nodtamp
