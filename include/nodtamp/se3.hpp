#pragma once
/// @file se3.hpp  SE(3) and SO(3) tools (depends on Eigen only).
#include "nodtamp/se3/so3.hpp"
#include "nodtamp/se3/se3.hpp"
