#pragma once
/// @file nodtamp.hpp
/// Umbrella header: the core library (Eigen only). Not included: the components, each with its own dependency and
/// target (robot/ik_nlopt.hpp: nodtamp::nlopt; collision/fcl_checker.hpp: nodtamp::fcl; robot/urdf_arm.hpp:
/// nodtamp::urdf), and the reference world (nodtamp/world/, nodtamp::world), which uses the library like a user's
/// own simulator.
#include "nodtamp/common.hpp"
#include "nodtamp/se3.hpp"
#include "nodtamp/robot.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/collision/sphere_cloud.hpp"
#include "nodtamp/collision/validity_checker.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/motion/path.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/field_jacobian.hpp"
#include "nodtamp/descriptor/neural/ndf_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"
#include "nodtamp/skills/demonstration_file.hpp"
#include "nodtamp/skills/skill.hpp"
#include "nodtamp/skills/skill_library.hpp"
#include "nodtamp/planning/skill_cost.hpp"
#include "nodtamp/planning/skill_search.hpp"
#include "nodtamp/planning/task.hpp"
#include "nodtamp/policy/adapt.hpp"
#include "nodtamp/policy/nodtamp_policy.hpp"
#include "nodtamp/io/mesh.hpp"
#include "nodtamp/io/safetensors.hpp"
#include "nodtamp/viz/plan_html.hpp"
#include "nodtamp/viz/plan_svg.hpp"
