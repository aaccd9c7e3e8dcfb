#pragma once
/// @file wrist_camera.hpp
/// The reference arm's wrist camera: a depth camera on the Panda hand, 5 cm to the side of the fingers along the
/// hand's x axis and 5 cm behind the tool point, looking along the tool's approach axis (z). Its image is 192 x 120
/// pixels over 83 x 58 degrees, depths from 7 cm to 0.7 m: a short-range wrist depth camera (the field of view
/// and near range of a RealSense D405, its resolution reduced as the fixed cameras' are). It is rendered by the
/// world's ray caster (observe) against the objects' true meshes; the arm itself is not rendered (the fingers stay
/// outside the image in the real mount; the arm occludes nothing in this world, as for the fixed cameras).

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "nodtamp/policy/looks.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/world/camera.hpp"

namespace nodtamp::world {

inline policy::WristCamera panda_wrist_camera() {
  policy::WristCamera wrist;
  wrist.tool_T_camera = se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.05, 0.0, -0.05));
  wrist.camera.width = 192;
  wrist.camera.height = 120;
  wrist.camera.vertical_fov = 58.0 * 3.14159265358979323846 / 180.0;
  wrist.camera.min_range = 0.07;
  wrist.camera.max_range = 0.7;
  return wrist;
}

struct WristCameraSettings {
  bool enabled = false;  ///< with it, plan_trial looks before it plans (policy::gather_views)
  policy::WristCamera camera = panda_wrist_camera();
  policy::LookSettings looks{};  ///< its seed is replaced by the trial's policy seed
};

/// The wrist camera's segmented clouds from `camera` (its pose set), with the fixed cameras' noise and point budget;
/// the draw is seeded by the observation's seed and the look's index.
inline std::map<std::string, Eigen::Matrix3Xd> observe_wrist_view(const World& world, const DepthCamera& camera,
                                                                  const ObservationSettings& fixed, int look) {
  constexpr SeedStream kWristObservationSeeds{1, 0x77A1, 104723};  // index: the look
  ObservationSettings s = fixed;
  s.cameras = {camera};
  s.full_surface = false;
  s.include_table = false;
  s.seed = derive_seed(fixed.seed, kWristObservationSeeds, static_cast<std::uint64_t>(look));
  std::map<std::string, Eigen::Matrix3Xd> out;
  for (auto& c : observe(world, s))
    if (c.world_points.cols() > 0) out.emplace(c.name, std::move(c.world_points));
  return out;
}

/// policy::gather_views in `world`, the wrist camera's views rendered by observe_wrist_view with `fixed`'s noise,
/// point budget and seed.
inline policy::LookResult<robot::PandaArm::Configuration> look_with_wrist_camera(
    const World& world, const robot::PandaArm& arm, const robot::PandaArm::Configuration& q,
    const policy::Observation& observation, const ObservationSettings& fixed, const std::vector<std::string>& objects,
    const policy::WristCamera& camera, const policy::LookSettings& looks) {
  auto observe_view = [&](const DepthCamera& view, int look) { return observe_wrist_view(world, view, fixed, look); };
  return policy::gather_views(arm, q, observation, fixed.cameras, objects, camera, observe_view, looks);
}

}  // namespace nodtamp::world
