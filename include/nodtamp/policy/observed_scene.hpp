#pragma once
/// @file observed_scene.hpp
/// Stage 2 of plan_task: the observed scene, built once per call and shared by every plan it simulates: the
/// goal objects' clouds encoded by the descriptor field, every cloud as a collision obstacle (SphereCloud distance
/// grids; the clouds of upright objects to move completed at their unseen base), the fixed obstacles each goal
/// object's grasps must keep clear of, and each cloud's sensor noise, estimated when first asked for.
/// Lifetime and thread safety: an ObservedScene refers to the Observation it was made from (which must outlive
/// it); noise() fills a cache, so one ObservedScene belongs to one thread. The collision scenes it makes share its
/// clouds (immutable) and may be used on other threads.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nodtamp/collision/cloud_noise.hpp"
#include "nodtamp/collision/primitives.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/collision/sphere_cloud.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/planning/task.hpp"
#include "nodtamp/policy/cloud_completion.hpp"
#include "nodtamp/policy/grasp_closure.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::policy {

/// What the planner is given: segmented clouds and categories, never meshes or poses of movable objects.
struct Observation {
  std::map<std::string, descriptor::Points> clouds;  ///< per segmented object and fixture, world frame
  planning::Categories categories;                   ///< name -> category ("mug_a" -> "mug")
  std::map<std::string, se3::Pose> fixtures;         ///< poses of the static fixtures (bins, cabinet): known
  std::vector<std::pair<std::string, collision::Box>> boxes;  ///< known primitives, e.g. the table top
};


/// How observed clouds become the planning scene (validated by validate()).
struct ObservedSceneSettings {
  double cloud_radius = 0.005;  ///< each observed point is a sphere of this radius (paper 4.3)
  /// radius > 0: the observed clouds are smoothed (collision::smooth_cloud) before they become the planning scene's
  /// obstacles; the descriptor field and the grasp checks see them as observed. Off by default: it halves the noise
  /// along the surface normal, and at 5 mm noise that changed no Table 1 row measurably (docs/reliability.md).
  collision::CloudSmoothingSettings cloud_smoothing{0.0, 8};
  /// The observed clouds of the objects to move, resting upright (AdaptSettings::upright_objects), are completed at
  /// their base for collision checking (complete_resting_base: the bottom edge the cameras do not see). band 0 turns
  /// it off.
  BaseCompletionSettings resting_base{};
  collision::CloudNeighbourhoodSettings noise_estimate{};  ///< the neighbourhoods the noise is estimated over
  /// The noise estimate's median is taken over at most this many points of a cloud (every point's neighbourhood
  /// still uses the whole cloud): a 4-view cabinet cloud has tens of thousands of points.
  int noise_samples = 400;
  /// The planning scene. Held clouds are covered by one sphere per 5 mm voxel (the scene's default is 1 cm): each
  /// cover sphere adds up to half a voxel diagonal to the 5 mm point radius, and a mug passing a cabinet's opening
  /// with 15 mm to spare collided in the model at 1 cm. No added clearance: the observed clouds carry their own
  /// (cloud_radius over the point spacing, the noise overlaps of the skill simulator), and grasps and insertions
  /// that pass with a few millimetres to spare are what the skills demonstrate.
  collision::SceneSettings scene = [] {
    collision::SceneSettings s;
    s.attached_voxel_size = 0.005;
    s.clearance = 0.0;
    return s;
  }();
  /// The fingers of a grasp reach at most this far beyond the object's observed box (the finger sweep's 13.4 cm plus
  /// the closure search's extent): fixed obstacles farther away cannot obstruct its grasps.
  double grasp_obstacle_margin = 0.25;
};

/// Throws InvalidArgument naming the field (prefixed by `where`) unless every setting is usable.
inline void validate(const ObservedSceneSettings& s, const std::string& where) {
  if (!(s.cloud_radius > 0.0) || !std::isfinite(s.cloud_radius)) detail::fail(where + ".cloud_radius must be > 0 and finite");
  collision::validate(s.cloud_smoothing, where + ".cloud_smoothing");
  collision::validate(s.noise_estimate, where + ".noise_estimate");
  validate(s.resting_base, where + ".resting_base");
  if (s.noise_samples < 1) detail::fail(where + ".noise_samples must be >= 1");
  if (!(s.grasp_obstacle_margin >= 0.0) || !std::isfinite(s.grasp_obstacle_margin))
    detail::fail(where + ".grasp_obstacle_margin must be >= 0 and finite");
}

/// Throws InvalidArgument unless every observed cloud is non-empty and finite.
inline void validate(const Observation& observation, const std::string& where) {
  for (const auto& [name, cloud] : observation.clouds) {
    if (cloud.cols() < 1) detail::fail(where + ": the observed cloud of '" + name + "' is empty");
    detail::require_finite(cloud, (where + ": observed cloud of '" + name + "'").c_str());
  }
}

/// The observed scene of one plan_task call (see the file comment).
template <descriptor::DescriptorField Field>
class ObservedScene {
 public:
  /// moved_objects: the goal's objects (encoded, completed at their base when upright_objects). With
  /// closure.keep_obstacles_clear, each moved object gets the fixtures' clouds and the known boxes near it as the
  /// obstacles its grasps must keep clear of (not the other movable objects: the plan order may move them first).
  ObservedScene(const Observation& observation, const std::vector<std::string>& moved_objects, const Field& field,
                const ObservedSceneSettings& settings, bool upright_objects, const GraspClosureSettings& closure)
      : observation_(observation), settings_(settings) {
    validate(settings, "ObservedSceneSettings");
    validate(observation, "ObservedScene");
    for (const auto& object : moved_objects) {
      if (!observation.clouds.count(object)) detail::fail("ObservedScene: no observed cloud for goal object '" + object + "'");
      shapes_.emplace(object, field.encode(observation.clouds.at(object)));
    }
    if (closure.keep_obstacles_clear) {
      std::vector<const descriptor::Points*> fixture_clouds;
      for (const auto& [name, cloud] : observation.clouds)
        if (observation.fixtures.count(name) && !shapes_.count(name)) fixture_clouds.push_back(&cloud);
      std::vector<collision::Box> boxes;
      for (const auto& named : observation.boxes) boxes.push_back(named.second);
      for (const auto& [name, shape] : shapes_)
        grasp_obstacles_.emplace(
            name, nearby_obstacles(observation.clouds.at(name), fixture_clouds, boxes, settings.grasp_obstacle_margin));
    }
    for (const auto& [name, cloud] : observation.clouds) {
      std::optional<descriptor::Points> completed;
      if (upright_objects && settings.resting_base.band > 0.0 && shapes_.count(name) > 0)
        completed = complete_resting_base(cloud, settings.resting_base);
      const descriptor::Points& observed = completed ? *completed : cloud;
      clouds_.emplace(name, std::make_shared<const collision::SphereCloud>(
                                collision::smooth_cloud(observed, settings.cloud_smoothing, "point cloud '" + name + "'"),
                                settings.cloud_radius, settings.scene.cloud, "point cloud '" + name + "'"));
    }
  }

  const Observation& observation() const { return observation_; }
  const ObservedSceneSettings& settings() const { return settings_; }
  /// The field's encoding of a moved object's observed cloud.
  const typename Field::Shape& shape(const std::string& object) const { return shapes_.at(object); }
  /// The collision obstacle of an observed cloud (completed, smoothed, as a distance grid).
  const std::shared_ptr<const collision::SphereCloud>& cloud(const std::string& name) const { return clouds_.at(name); }
  /// The fixed obstacles near a moved object, or nullptr when its grasps need not keep clear of any.
  const GraspObstacles* grasp_obstacles(const std::string& object) const {
    const auto it = grasp_obstacles_.find(object);
    return it == grasp_obstacles_.end() ? nullptr : &it->second;
  }
  /// The sensor noise sigma^ of an observed cloud (collision::estimate_cloud_noise), estimated once when first asked
  /// for; nullopt for a name without a cloud.
  std::optional<double> noise(const std::string& name) const {
    if (name.empty()) return std::nullopt;
    const auto cloud = observation_.clouds.find(name);
    if (cloud == observation_.clouds.end()) return std::nullopt;
    auto it = noise_.find(name);
    if (it == noise_.end())
      it = noise_
               .emplace(name, collision::estimate_cloud_noise(cloud->second, settings_.noise_estimate,
                                                              "point cloud '" + name + "'", settings_.noise_samples))
               .first;
    return it->second;
  }
  /// A planning scene for `robot` holding every observed cloud and known box.
  template <robot::SphereRobot R>
  collision::Scene<R> planning_scene(const R& robot) const {
    collision::Scene<R> scene(robot, settings_.scene);
    for (const auto& [name, cloud] : clouds_) scene.add_cloud(name, cloud);
    for (const auto& [name, box] : observation_.boxes) scene.add_box(name, box);
    return scene;
  }

 private:
  const Observation& observation_;
  ObservedSceneSettings settings_;
  std::map<std::string, typename Field::Shape> shapes_;
  std::map<std::string, GraspObstacles> grasp_obstacles_;
  std::map<std::string, std::shared_ptr<const collision::SphereCloud>> clouds_;
  mutable std::map<std::string, double> noise_;
};

}  // namespace nodtamp::policy
