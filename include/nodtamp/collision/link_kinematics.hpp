#pragma once
/// @file link_kinematics.hpp
/// Forward kinematics for collision checking: world_R_link and world_p_link for every link, the same frames as
/// robot.link_poses(q). A robot with a cheaper way to compute them offers link_frames (robot::RobotWithLinkFrames:
/// PandaArm does, about 3x fewer operations) and is used through it; any other robot through link_poses.

#include <Eigen/Core>
#include <span>
#include <vector>

#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::collision {

/// One link frame: world_p = R * link_p + t.
using LinkFrame = robot::LinkFrame;

template <robot::Robot R>
struct LinkKinematics {
  /// Writes robot.num_links() frames. `scratch` is reused between calls (robots without link_frames only).
  static void compute(const R& robot, const typename R::Configuration& q, std::vector<se3::Pose>& scratch,
                      std::span<LinkFrame> frames) {
    if constexpr (robot::RobotWithLinkFrames<R>) {
      robot.link_frames(q, frames);
    } else {
      scratch.resize(static_cast<std::size_t>(robot.num_links()));
      robot.link_poses(q, scratch);
      for (std::size_t i = 0; i < frames.size(); ++i) {
        frames[i].R = scratch[i].linear();
        frames[i].t = scratch[i].translation();
      }
    }
  }
};

}  // namespace nodtamp::collision
