#pragma once
/// @file looks.hpp
/// The stage before plan_task when a camera rides on the hand: deciding to look, choosing the view, moving there,
/// observing and fusing. Round after round, the goal object seen worst is the one to look at: an object with fewer
/// than min_object_points points is not seen at all; otherwise the unknown fraction of the voxels within
/// `neighbourhood` of its points (perception::VisibilityGrid over every cloud and every camera so far) says how much
/// of what surrounds it, where its unseen side and handle would be, no camera could see. Above
/// `unknown_fraction_to_look` it gets a look: candidate wrist-camera poses around it (around the unknown space of
/// the whole scene for an object not seen at all) ranked by the unknown voxels they would reveal; in that order,
/// the first whose tool pose has a collision-free IK solution and a motion plan from the arm's configuration is
/// taken; the camera observes there, and each object's cloud becomes the union of what it had and what the wrist
/// camera saw (perception::fuse_clouds; the noise estimate of plan_task's observed scene is then the fused cloud's).
/// The rounds stop when every goal object is seen well enough, after max_looks looks, or when no view of the worst
/// one can be reached (its reasons logged); each object gets at most max_looks_per_object looks.
/// Thread safety: reentrant; observe_view is called on the calling thread.

#include <chrono>
#include <cmath>
#include <concepts>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "nodtamp/collision/cloud_noise.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/motion/motion_planner.hpp"
#include "nodtamp/perception/cloud_fusion.hpp"
#include "nodtamp/perception/depth_camera.hpp"
#include "nodtamp/perception/view_selection.hpp"
#include "nodtamp/perception/visibility_grid.hpp"
#include "nodtamp/policy/observed_scene.hpp"
#include "nodtamp/policy/plan.hpp"
#include "nodtamp/robot/robot_concept.hpp"

namespace nodtamp::policy {

/// A depth camera rigidly mounted on the robot's tool frame: its pose at q is robot.tool_pose(q) * tool_T_camera.
struct WristCamera {
  se3::Pose tool_T_camera = se3::Pose::Identity();
  perception::DepthCamera camera{};  ///< image size, field of view and range (its pose is replaced)
  perception::DepthCamera at(const se3::Pose& world_T_tool) const {
    perception::DepthCamera c = camera;
    c.world_T_camera = world_T_tool * tool_T_camera;
    return c;
  }
};

struct LookSettings {
  int max_looks = 3;                      ///< looks per call in all
  int max_looks_per_object = 2;
  double unknown_fraction_to_look = 0.3;  ///< an object whose neighbourhood is more unknown than this gets a look
  double neighbourhood = 0.03;            ///< m about the object's points
  int min_object_points = 32;             ///< fewer: the object is not seen at all
  std::size_t min_gain = 30;              ///< a view revealing fewer unknown voxels is not worth the motion
  int max_view_attempts = 6;              ///< candidate views tried for reachability per look (each with both rolls)
  double region_margin = 0.25;            ///< m: the grid spans the goal objects' clouds and this much around them
  /// m: an object not seen at all is looked for in the unknown space up to this high above the known boxes' tops
  /// (the table), over the whole scene's clouds.
  double support_band = 0.2;
  perception::FusionSettings fusion{};    ///< how each object's clouds are joined
  double cloud_radius = 0.005;            ///< the look motions' collision scene: each point a sphere of this radius
  /// m kept between the arm and every observed point on the way to a view and at it: the look will see more of the
  /// objects near the view (their unseen sides), and the plan starts where the look stood.
  double clearance = 0.02;
  perception::VisibilityGridSettings grid{};
  perception::ViewCandidateSettings views{};
  motion::RrtConnectSettings rrt{.time_limit_s = 0.5};  ///< per view tried
  motion::GoalSamplingSettings goals{};
  std::uint64_t seed = 0;
};

/// Throws InvalidArgument naming the field (prefixed by `where`) unless every setting is usable.
inline void validate(const LookSettings& s, const std::string& where) {
  if (s.max_looks < 0) detail::fail(where + ".max_looks must be >= 0");
  if (s.max_looks_per_object < 1) detail::fail(where + ".max_looks_per_object must be >= 1");
  if (!(s.unknown_fraction_to_look >= 0.0 && s.unknown_fraction_to_look <= 1.0))
    detail::fail(where + ".unknown_fraction_to_look must lie in [0, 1]");
  if (!(s.neighbourhood > 0.0) || !std::isfinite(s.neighbourhood)) detail::fail(where + ".neighbourhood must be > 0 and finite");
  if (s.min_object_points < 1) detail::fail(where + ".min_object_points must be >= 1");
  if (s.max_view_attempts < 1) detail::fail(where + ".max_view_attempts must be >= 1");
  if (!(s.region_margin >= 0.0) || !std::isfinite(s.region_margin)) detail::fail(where + ".region_margin must be >= 0 and finite");
  if (!(s.cloud_radius > 0.0) || !std::isfinite(s.cloud_radius)) detail::fail(where + ".cloud_radius must be > 0 and finite");
  if (!(s.clearance >= 0.0) || !std::isfinite(s.clearance)) detail::fail(where + ".clearance must be >= 0 and finite");
  if (!(s.support_band > 0.0) || !std::isfinite(s.support_band)) detail::fail(where + ".support_band must be > 0 and finite");
  perception::validate(s.grid, where + ".grid");
  perception::validate(s.fusion, where + ".fusion");
  perception::validate(s.views, where + ".views");
  motion::validate(s.rrt.simplification);
}

/// One look taken.
struct LookRecord {
  std::string object;             ///< what it looked at
  std::string why;                ///< the decision in words
  perception::DepthCamera camera; ///< where the wrist camera observed from
  std::size_t gain = 0;           ///< unknown voxels the view was expected to reveal
  double unknown_before = 0.0, unknown_after = 0.0;  ///< the object's unknown fraction (1 when not seen at all)
  Eigen::Index points_before = 0, points_after = 0;  ///< the object's cloud
  double noise_before = 0.0, noise_after = 0.0;      ///< estimate_cloud_noise of its cloud (0 without one)
  double path_length = 0.0;       ///< joint-space length of the motion to the view (rad)
  double seconds = 0.0;           ///< choosing the view and planning the motion (not the observation)
};

template <class Configuration>
struct LookResult {
  Observation observation;                          ///< the fused clouds (the categories, fixtures and boxes as given)
  std::vector<perception::DepthCamera> cameras;     ///< the fixed cameras, then each look's
  Configuration q_end;                              ///< the arm after the looks (plan_task's start)
  std::vector<PlanSegment<Configuration>> segments; ///< per look: the motion there, then the look
  std::vector<LookRecord> looks;
  std::vector<std::string> log;                     ///< every decision, and why each skipped view was skipped
  double seconds = 0.0;
};

namespace detail_looks {

/// How much of an object is unknown, and the voxels it was measured over.
struct Need {
  double unknown = 0.0;
  perception::VoxelMask mask;
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  Eigen::Index points = 0;
};

inline Eigen::AlignedBox3d region_of(const Observation& observation, const std::vector<std::string>& objects,
                                     bool whole_scene, double margin) {
  Eigen::AlignedBox3d box;
  for (const auto& [name, cloud] : observation.clouds) {
    const bool goal = std::find(objects.begin(), objects.end(), name) != objects.end();
    if (!goal && !whole_scene) continue;
    for (Eigen::Index k = 0; k < cloud.cols(); ++k) box.extend(Eigen::Vector3d(cloud.col(k)));
  }
  if (box.isEmpty()) return box;
  box.min().array() -= margin;
  box.max().array() += margin;
  return box;
}

/// The open space of the grid up to `band` above the highest top of the boxes (all of it without boxes).
inline perception::VoxelMask support_space(const perception::VisibilityGrid& grid,
                                           const std::vector<collision::Box>& boxes, double band) {
  perception::VoxelMask mask = grid.open_space();
  if (boxes.empty()) return mask;
  double top = -std::numeric_limits<double>::infinity();
  for (const auto& box : boxes)
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d local((corner & 1 ? 1 : -1) * box.half_extents.x(), (corner & 2 ? 1 : -1) * box.half_extents.y(),
                                  (corner & 4 ? 1 : -1) * box.half_extents.z());
      top = std::max(top, (box.world_T_box * local).z());
    }
  for (std::size_t i = 0; i < mask.size(); ++i)
    if (mask[i] && grid.centre(static_cast<long>(i)).z() > top + band) mask[i] = 0;
  return mask;
}

inline std::string view_name(const perception::ViewCandidate& v) {
  char s[112];
  std::snprintf(s, sizeof s, "view at azimuth %.0f deg, elevation %.0f deg, %.2f m (reveals %zu voxels)",
                v.azimuth * 180.0 / std::numbers::pi, v.elevation * 180.0 / std::numbers::pi, v.distance, v.gain);
  return s;
}

inline double noise_of(const Observation& observation, const std::string& name) {
  const auto it = observation.clouds.find(name);
  if (it == observation.clouds.end() || it->second.cols() < 16) return 0.0;
  return collision::estimate_cloud_noise(it->second, {}, "point cloud '" + name + "'", 400);
}

}  // namespace detail_looks

/// The looks of the file comment. observe_view(camera, look index) returns the wrist camera's segmented clouds
/// (world frame, by name). Throws InvalidArgument for a bad start, settings or observation.
template <robot::SphereRobot R, class ObserveView>
  requires std::invocable<ObserveView&, const perception::DepthCamera&, int>
LookResult<typename R::Configuration> gather_views(const R& robot, const typename R::Configuration& q_start,
                                                   const Observation& observation,
                                                   const std::vector<perception::DepthCamera>& fixed_cameras,
                                                   const std::vector<std::string>& objects, const WristCamera& wrist,
                                                   ObserveView&& observe_view, const LookSettings& settings = {}) {
  using Configuration = typename R::Configuration;
  using Segment = PlanSegment<Configuration>;
  const auto t_begin = std::chrono::steady_clock::now();
  robot::require_configuration(robot, q_start, "gather_views start configuration");
  validate(settings, "LookSettings");
  validate(observation, "gather_views");
  perception::validate(wrist.camera, "gather_views wrist camera");
  se3::require_pose(wrist.tool_T_camera, "gather_views wrist camera mount");
  LookResult<Configuration> out{observation, fixed_cameras, q_start, {}, {}, {}, 0.0};
  std::vector<std::string> looked_at;
  std::vector<collision::Box> solids;
  for (const auto& named : observation.boxes) solids.push_back(named.second);
  Rng fusion_rng(derive_seed(settings.seed, seed_streams::kCloudFusion));

  for (int round = 0; round < settings.max_looks; ++round) {
    // The worst-seen goal object that has not had its look.
    bool any_unseen = false;
    for (const auto& o : objects) {
      const auto it = out.observation.clouds.find(o);
      any_unseen = any_unseen || it == out.observation.clouds.end() || it->second.cols() < settings.min_object_points;
    }
    const Eigen::AlignedBox3d region = detail_looks::region_of(out.observation, objects, any_unseen, settings.region_margin);
    if (region.isEmpty()) {
      out.log.push_back("looks: nothing observed to look around");
      break;
    }
    std::vector<const Eigen::Matrix3Xd*> clouds;
    for (const auto& [name, cloud] : out.observation.clouds) clouds.push_back(&cloud);
    const perception::VisibilityGrid grid(region, out.cameras, clouds, solids, settings.grid);
    std::string worst;
    detail_looks::Need need;
    for (const auto& o : objects) {
      if (std::count(looked_at.begin(), looked_at.end(), o) >= settings.max_looks_per_object) continue;
      detail_looks::Need n;
      const auto it = out.observation.clouds.find(o);
      n.points = it == out.observation.clouds.end() ? 0 : it->second.cols();
      if (n.points < settings.min_object_points) {
        n.unknown = 1.0;
        n.mask = detail_looks::support_space(grid, solids, settings.support_band);
        n.target = grid.unknown_centroid(n.mask);
      } else {
        n.mask = grid.neighbourhood(it->second, settings.neighbourhood);
        n.unknown = grid.unknown_fraction(n.mask);
        const Eigen::AlignedBox3d box(it->second.rowwise().minCoeff(), it->second.rowwise().maxCoeff());
        n.target = box.center();
      }
      if (worst.empty() || n.unknown > need.unknown) {
        worst = o;
        need = std::move(n);
      }
    }
    char measured[160];
    std::snprintf(measured, sizeof measured, "%.0f%% of the space around it is unknown (%ld points)",
                  100.0 * need.unknown, static_cast<long>(need.points));
    if (worst.empty() || need.unknown <= settings.unknown_fraction_to_look) {
      out.log.push_back(worst.empty() ? "looks: every goal object has had its look"
                                      : "looks: every goal object is seen well enough (the worst, '" + worst + "': " +
                                            measured + ")");
      break;
    }
    looked_at.push_back(worst);
    const std::string why = need.points < settings.min_object_points
                                ? "'" + worst + "' is not seen (" + std::to_string(need.points) + " points)"
                                : "'" + worst + "' is not seen well enough: " + measured;
    out.log.push_back("look " + std::to_string(round + 1) + ": " + why);
    const auto t_look = std::chrono::steady_clock::now();

    // Candidates in gain order; the first reachable one is taken.
    const auto views = perception::rank_views(grid, need.mask, need.target, wrist.camera, settings.views);
    collision::SceneSettings scene_settings;
    scene_settings.clearance = settings.clearance;
    collision::Scene<R> scene(robot, scene_settings);
    for (const auto& [name, cloud] : out.observation.clouds) scene.add_cloud(name, cloud, settings.cloud_radius);
    for (const auto& [name, box] : out.observation.boxes) scene.add_box(name, box.world_T_box, box.half_extents);
    std::optional<motion::PlanResult<Configuration>> reached;
    const perception::ViewCandidate* chosen = nullptr;
    int attempt = 0;
    for (const auto& view : views) {
      if (view.gain < settings.min_gain || attempt >= settings.max_view_attempts) break;
      ++attempt;
      std::string reasons;
      for (double roll : {0.0, std::numbers::pi}) {  // the image turned half a turn sees the same
        const se3::Pose world_T_camera =
            view.camera.world_T_camera * se3::make_pose(Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                                                        Eigen::Vector3d::Zero());
        const se3::Pose world_T_tool = world_T_camera * wrist.tool_T_camera.inverse();
        motion::RrtConnectSettings rrt = settings.rrt;
        motion::GoalSamplingSettings goals = settings.goals;
        const std::uint64_t index = static_cast<std::uint64_t>(2 * attempt + (roll > 0.0));
        rrt.seed = derive_seed(settings.seed, seed_streams::kLookMotion, index);
        goals.seed = derive_seed(settings.seed + 1, seed_streams::kLookMotion, index);
        auto plan = motion::plan_to_pose(robot, scene, out.q_end, world_T_tool, rrt, goals);
        if (plan.solved()) {
          reached = std::move(plan);
          break;
        }
        reasons += (reasons.empty() ? "" : "; turned: ") + plan.message;
      }
      if (reached) {
        chosen = &view;
        break;
      }
      out.log.push_back("  skipped " + detail_looks::view_name(view) + ": " + reasons);
    }
    if (!chosen) {
      out.log.push_back("  no look at '" + worst + "': " +
                        (views.empty() || views.front().gain < settings.min_gain
                             ? std::string("no view reveals ") + std::to_string(settings.min_gain) + " unknown voxels"
                             : "none of the " + std::to_string(attempt) + " best views can be reached"));
      continue;
    }
    LookRecord record;
    record.object = worst;
    record.why = why;
    record.gain = chosen->gain;
    record.unknown_before = need.unknown;
    record.points_before = need.points;
    record.noise_before = detail_looks::noise_of(out.observation, worst);
    const Configuration q_view = reached->path.back();
    record.camera = wrist.at(robot.tool_pose(q_view));  // where the camera is, from forward kinematics
    for (std::size_t i = 1; i < reached->path.size(); ++i) record.path_length += (reached->path[i] - reached->path[i - 1]).norm();
    record.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_look).count();
    out.log.push_back("  looking from " + detail_looks::view_name(*chosen));

    const std::map<std::string, Eigen::Matrix3Xd> seen = observe_view(record.camera, round);
    for (const auto& [name, cloud] : seen) {
      if (cloud.cols() == 0) continue;
      auto it = out.observation.clouds.find(name);
      if (it == out.observation.clouds.end()) {
        if (!out.observation.categories.count(name)) continue;  // not a body the planner knows
        out.observation.clouds.emplace(name, cloud);
      } else {
        it->second = perception::fuse_clouds(it->second, cloud, settings.fusion, fusion_rng);
      }
    }
    out.cameras.push_back(record.camera);
    const auto it = out.observation.clouds.find(worst);
    record.points_after = it == out.observation.clouds.end() ? 0 : it->second.cols();
    record.noise_after = detail_looks::noise_of(out.observation, worst);
    Segment motion;
    motion.kind = Segment::Kind::kMotion;
    motion.path = reached->path;
    motion.skill = "look";
    motion.object = worst;
    Segment look;
    look.kind = Segment::Kind::kLook;
    look.path = {q_view};
    look.skill = "look";
    look.object = worst;
    out.segments.push_back(std::move(motion));
    out.segments.push_back(std::move(look));
    out.q_end = q_view;
    out.looks.push_back(std::move(record));
  }
  // How much is still unknown about each looked-at object, with every camera.
  if (!out.looks.empty()) {
    const Eigen::AlignedBox3d region = detail_looks::region_of(out.observation, objects, false, settings.region_margin);
    std::vector<const Eigen::Matrix3Xd*> clouds;
    for (const auto& [name, cloud] : out.observation.clouds) clouds.push_back(&cloud);
    if (!region.isEmpty()) {
      const perception::VisibilityGrid grid(region, out.cameras, clouds, solids, settings.grid);
      for (LookRecord& r : out.looks) {
        const auto it = out.observation.clouds.find(r.object);
        r.unknown_after = it == out.observation.clouds.end() || it->second.cols() < settings.min_object_points
                              ? 1.0
                              : grid.unknown_fraction(grid.neighbourhood(it->second, settings.neighbourhood));
      }
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
  return out;
}

}  // namespace nodtamp::policy
