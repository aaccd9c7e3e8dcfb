#pragma once
/// @file robot.hpp  The robot concept, the reference Panda, a planar arm, and IK.
#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/robot/planar_arm.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/line_following.hpp"
