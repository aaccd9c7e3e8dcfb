#pragma once
/// @file skill.hpp
/// Skill data (paper 3.2-3.3, 4.3): labelled demonstrations <l, o, f, S, a>, their segmentation into skills
/// <l, o, f, tau>, trimming to the contact-rich part, and feature trajectories Z = [F(o_T_f(t) | P_o)].
///
/// Frames: a skill keeps every pose relative to its object o (object_T_frame, object_T_ee), and the object's
/// demonstration cloud in the object frame, so that a skill does not depend on where the demonstration happened.

#include <Eigen/Core>
#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::skills {

using descriptor::Features;
using descriptor::Points;

/// The frame name of the end effector (the robot's tool frame) in labels and states.
inline constexpr const char* kEndEffector = "ee";

/// One recorded step <l, o, f, S, a>.
struct DemoStep {
  std::string label;   ///< l: interaction type, e.g. "grasp", "place", or a motion label ("transit", "transfer")
  std::string object;  ///< o: the object being manipulated (or interacted with)
  std::string frame;   ///< f: the target frame: "ee" for grasps, a fixture such as "bin" or "cabinet" for placing
  std::map<std::string, se3::Pose> world_T_frames;  ///< S: every object and fixture frame, and "ee"
  se3::Pose world_T_ee_target = se3::Pose::Identity();  ///< a: the commanded end-effector (tool) pose
  double gripper = 1.0;  ///< a: gripper command, 1 = open, 0 = closed
};

/// A labelled demonstration recorded at a fixed rate.
struct Demonstration {
  std::string name;
  double rate_hz = 10.0;
  std::vector<DemoStep> steps;
};

/// A skill <l, o, f, tau> cut from a demonstration, every pose relative to its object.
struct Skill {
  std::string name;      ///< "<demonstration>/<segment>"
  std::string label, object, frame;
  std::string category;  ///< the object's category (e.g. "mug"): skills transfer within a category
  Points object_cloud;   ///< P_o in the object frame, as observed at the start of the demonstration (3 x N)
  std::vector<se3::Pose> object_T_frame;  ///< per step: the target frame f relative to o
  std::vector<se3::Pose> object_T_ee;     ///< per step: the end-effector target relative to o
  std::vector<double> gripper;            ///< per step: the gripper command
  se3::Pose world_T_frame_demo = se3::Pose::Identity();  ///< where f stood in the demonstration (fixtures)
  se3::Pose world_T_object_demo = se3::Pose::Identity();  ///< where o stood at the start of the demonstration

  std::size_t size() const { return object_T_ee.size(); }
  bool grasps() const { return frame == kEndEffector; }
};

struct SegmentationSettings {
  std::vector<std::string> motion_labels = {"transit", "transfer"};  ///< replaced by motion planning, not skills
  /// Labels that continue the preceding segment when object and frame agree (a retreat after a release belongs
  /// to the placement: it is how the hand leaves the object it just let go).
  std::vector<std::string> continuation_labels = {"retreat"};
  int trim_steps = 50;  ///< keep the trim_steps steps nearest to the contact (paper 4.3); <= 0 keeps all
};

namespace detail_skill {
inline const se3::Pose& frame_of(const DemoStep& step, const std::string& name, const std::string& demo, std::size_t i) {
  const auto it = step.world_T_frames.find(name);
  if (it == step.world_T_frames.end())
    detail::fail("demonstration '" + demo + "' step " + std::to_string(i) + " has no pose for frame '" + name + "'");
  return it->second;
}
}  // namespace detail_skill

/// Contact step of a segment [begin, end): the first step whose gripper command differs from the one before
/// (closing on a grasp, opening on a release); the last step when the command never changes.
inline std::size_t contact_step(const std::vector<DemoStep>& steps, std::size_t begin, std::size_t end) {
  for (std::size_t i = std::max<std::size_t>(begin, 1); i < end; ++i)
    if (std::abs(steps[i].gripper - steps[i - 1].gripper) > 0.5) return i;
  if (end < steps.size() && std::abs(steps[end].gripper - steps[end - 1].gripper) > 0.5) return end - 1;
  return end - 1;
}

/// Segments a demonstration into skills: contiguous steps with the same <l, o, f> form one segment; segments
/// with a motion label are dropped; each kept segment is trimmed to the trim_steps steps nearest its contact.
/// `world_clouds` holds each object's observed cloud (world frame) at the first step; `categories` its category.
inline std::vector<Skill> segment(const Demonstration& demo, const std::map<std::string, Points>& world_clouds,
                                  const std::map<std::string, std::string>& categories = {},
                                  const SegmentationSettings& settings = {}) {
  if (demo.steps.empty()) detail::fail("demonstration '" + demo.name + "' has no steps");
  for (std::size_t i = 0; i < demo.steps.size(); ++i) {
    se3::require_pose(demo.steps[i].world_T_ee_target, "demonstration end-effector target");
    for (const auto& [name, pose] : demo.steps[i].world_T_frames) se3::require_pose(pose, "demonstration frame pose");
    if (!std::isfinite(demo.steps[i].gripper)) detail::fail("demonstration gripper command is not finite");
  }
  std::vector<Skill> skills;
  std::size_t begin = 0;
  int segment_index = 0;
  while (begin < demo.steps.size()) {
    const DemoStep& first = demo.steps[begin];
    std::size_t end = begin + 1;
    auto continues = [&](const DemoStep& s) {
      if (s.object != first.object || s.frame != first.frame) return false;
      return s.label == first.label || std::find(settings.continuation_labels.begin(), settings.continuation_labels.end(),
                                                 s.label) != settings.continuation_labels.end();
    };
    while (end < demo.steps.size() && continues(demo.steps[end])) ++end;
    const bool motion = std::find(settings.motion_labels.begin(), settings.motion_labels.end(), first.label) !=
                        settings.motion_labels.end();
    if (!motion) {
      const auto cloud_it = world_clouds.find(first.object);
      if (cloud_it == world_clouds.end())
        detail::fail("no observed cloud for object '" + first.object + "' of demonstration '" + demo.name + "'");
      if (cloud_it->second.cols() < 1) detail::fail("the cloud of object '" + first.object + "' is empty");
      detail::require_finite(cloud_it->second, "demonstration object cloud");
      std::size_t lo = begin, hi = end;
      if (settings.trim_steps > 0 && end - begin > static_cast<std::size_t>(settings.trim_steps)) {
        const std::size_t c = contact_step(demo.steps, begin, end);
        const std::size_t n = static_cast<std::size_t>(settings.trim_steps);
        lo = c >= n / 2 ? c - n / 2 : 0;
        lo = std::clamp(lo, begin, end - n);
        hi = lo + n;
      }
      Skill skill;
      skill.name = demo.name + "/" + std::to_string(segment_index);
      skill.label = first.label;
      skill.object = first.object;
      skill.frame = first.frame;
      const auto cat = categories.find(first.object);
      skill.category = cat == categories.end() ? first.object : cat->second;
      skill.world_T_object_demo = detail_skill::frame_of(demo.steps[0], first.object, demo.name, 0);
      const se3::Pose object0_T_world = se3::inverse(skill.world_T_object_demo);
      skill.object_cloud = descriptor::place_points(object0_T_world, cloud_it->second);
      for (std::size_t i = lo; i < hi; ++i) {
        const DemoStep& s = demo.steps[i];
        const se3::Pose object_T_world = se3::inverse(detail_skill::frame_of(s, first.object, demo.name, i));
        const se3::Pose world_T_frame =
            first.frame == kEndEffector ? s.world_T_ee_target : detail_skill::frame_of(s, first.frame, demo.name, i);
        skill.object_T_frame.push_back(object_T_world * world_T_frame);
        skill.object_T_ee.push_back(object_T_world * s.world_T_ee_target);
        skill.gripper.push_back(s.gripper);
        skill.world_T_frame_demo = world_T_frame;
      }
      skills.push_back(std::move(skill));
    }
    ++segment_index;
    begin = end;
  }
  return skills;
}

/// Z = [F(o_T_f(t) | P_o)]: the feature trajectory of a skill for query points X_f (local to frame f).
template <descriptor::DescriptorField Field>
std::vector<Features> feature_trajectory(const Field& field, const typename Field::Shape& object_shape,
                                         const Skill& skill, const Points& frame_queries) {
  std::vector<Features> z;
  z.reserve(skill.size());
  for (const se3::Pose& object_T_frame : skill.object_T_frame)
    z.push_back(descriptor::features_at(field, object_shape, frame_queries, object_T_frame));
  return z;
}

}  // namespace nodtamp::skills
