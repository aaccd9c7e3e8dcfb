#pragma once
/// @file grasp_closure.hpp
/// Whether a parallel-jaw grasp closes on something: the observed points of the object that lie between the finger
/// pads of a hand at a tool pose, and where their span is centred across the closing direction.
///
/// Descriptor matching places a grasp where the features look like the demonstration's. On a handle whose height
/// differs from the demonstrated mug's, the best match can sit 2-5 cm above or below the handle, where the fingers
/// close on air (docs/policy.md). The observed cloud says directly whether anything lies between the pads, so the
/// policy checks every grasp's contact pose this way and searches nearby poses when it fails (AdaptSettings::
/// anchor_check). The same finger boxes must also keep clear of the fixed obstacles (the table top, fixtures' clouds):
/// on short mugs the best descriptor match of a handle grasp can be the mug's bottom edge, where the pads close on
/// the wall and the lower finger is in the table (docs/policy.md). Thread safety: pure functions.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "nodtamp/collision/primitives.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::policy {

/// The region between the finger pads, a box in the tool frame: x along the fingers' width, y the closing
/// direction, z the approach. Defaults: the Panda hand (20 mm wide pads, 18 mm long, ending 9 mm beyond the TCP,
/// 80 mm fully open), as world::ExecutorSettings models it.
struct GraspRegion {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_extent{0.010, 0.040, 0.009};
};

/// The two fingers, fully open, and the volume they sweep on the approach: boxes in the tool frame. Defaults: the
/// Panda's 20 x 12 mm fingers with their inner faces 40 mm either side of the TCP, from their base (45 mm behind the
/// TCP) to the tip (9 mm beyond it), swept back 8 cm along the approach (the demonstrated pregrasp distance).
inline std::vector<GraspRegion> default_finger_sweep() {
  const double z_lo = -0.045 - 0.08, z_hi = 0.009;
  GraspRegion left, right;
  left.half_extent = right.half_extent = Eigen::Vector3d(0.010, 0.006, 0.5 * (z_hi - z_lo));
  left.center = Eigen::Vector3d(0.0, 0.046, 0.5 * (z_lo + z_hi));
  right.center = Eigen::Vector3d(0.0, -0.046, 0.5 * (z_lo + z_hi));
  return {left, right};
}

/// |p - center| <= half_extent on every axis: `tool_p` (tool frame) lies in the region.
inline bool contains(const GraspRegion& region, const Eigen::Vector3d& tool_p) {
  return ((tool_p - region.center).cwiseAbs() - region.half_extent).maxCoeff() <= 0.0;
}

struct GraspClosureSettings {
  bool enabled = true;  ///< check (and search) every grasp's contact pose
  GraspRegion region;
  /// Where the object's points must not be: a finger would run into it on the approach (a rim grasp turned 20 degrees
  /// off the radial direction reaches the far inner wall of a narrow mug with the inner finger's corner).
  std::vector<GraspRegion> keep_clear = default_finger_sweep();
  int max_keep_clear_points = 0;
  /// The keep_clear boxes must also hold no point of the fixed obstacles and overlap none of their known boxes
  /// (GraspObstacles; grasp_obstruction).
  bool keep_obstacles_clear = true;
  /// Fewest object points between the pads. A 5 mm handle tube shows 3-9 of 1500 observed mug points there.
  int min_points = 3;
  /// m: the enclosed points' span must be centred within this across the closing direction (the fingers push an
  /// object gripped farther off centre; world::ExecutorSettings::max_grasp_offset is 6 mm).
  double max_offset = 0.006;
  /// Move a passing pose by the offset, so that the fingers meet the span's middle. Off by default: a camera sees
  /// one side of a thin handle, and the visible span's middle sits off the tube's axis. On with
  /// use_learned_field_settings, whose passing grasps sat up to max_offset off that middle.
  bool centre = false;
  /// A pose whose pads enclose min_points or more but off centre (|offset| > max_offset) is moved along tool y by
  /// the offset and checked again there. A learned field can place a handle grasp 1-5 cm off along the closing
  /// direction, across the thin tube, where its features barely change (docs/neural.md); the pads' span (+-4 cm)
  /// finds the tube. The moved pose sits on the visible span's middle, up to the tube's radius off its axis.
  bool recentre_off_centre = true;
  /// Where a grasp fails, or a better one may lie: translations of the contact pose on a grid in the tool frame,
  /// `step` apart, within `search_half_extent` (x and z: along a handle and along the approach; y is centred).
  double search_step = 0.01;
  Eigen::Vector3d search_half_extent{0.05, 0.0, 0.02};
};

/// What the pads of a hand at a tool pose would close on.
struct GraspClosure {
  int points = 0;       ///< object points inside the region
  double offset = 0.0;  ///< m, along tool y: the middle of their span (0 when there are none)
  /// m: max |y| of those points (0 when there are none). Fingers closing symmetrically about the TCP stop no nearer
  /// to it than this: 2 reach is the narrowest opening that clears the observed points.
  double reach = 0.0;
  int keep_clear_points = 0;  ///< object points inside the keep_clear boxes
  /// points >= min_points, |offset| <= max_offset and keep_clear_points <= max_keep_clear_points
  bool closes = false;
};

/// The points of `object_cloud` (world frame) inside the region of a hand at world_T_tool.
inline GraspClosure grasp_closure(const descriptor::Points& object_cloud, const se3::Pose& world_T_tool,
                                  const GraspClosureSettings& settings = {}) {
  const se3::Pose tool_T_world = se3::inverse(world_T_tool);
  GraspClosure out;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (Eigen::Index i = 0; i < object_cloud.cols(); ++i) {
    const Eigen::Vector3d q = tool_T_world * Eigen::Vector3d(object_cloud.col(i));
    for (const auto& box : settings.keep_clear) out.keep_clear_points += contains(box, q);
    if (!contains(settings.region, q)) continue;
    const Eigen::Vector3d p = q - settings.region.center;
    ++out.points;
    lo = std::min(lo, p.y());
    hi = std::max(hi, p.y());
  }
  if (out.points > 0) {
    out.offset = 0.5 * (lo + hi);
    out.reach = std::max(std::abs(lo), std::abs(hi));
  }
  out.closes = out.points >= settings.min_points && std::abs(out.offset) <= settings.max_offset &&
               out.keep_clear_points <= settings.max_keep_clear_points;
  return out;
}

/// The contact pose to use instead of world_T_tool (moved along tool y by the closure's offset with `centre`, or
/// when it is off centre with `recentre_off_centre` and closes once moved), or nullopt when the pads would not close
/// on the object.
inline std::optional<se3::Pose> centred_grasp(const descriptor::Points& object_cloud, const se3::Pose& world_T_tool,
                                              const GraspClosureSettings& settings = {}) {
  const GraspClosure closure = grasp_closure(object_cloud, world_T_tool, settings);
  const se3::Pose centred =
      world_T_tool * se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, closure.offset, 0.0));
  if (!closure.closes) {
    const bool off_centre = closure.points >= settings.min_points && std::abs(closure.offset) > settings.max_offset;
    if (!settings.recentre_off_centre || !off_centre) return std::nullopt;
    const GraspClosure moved = grasp_closure(object_cloud, centred, settings);
    if (!moved.closes) return std::nullopt;
    return settings.centre ? centred * se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, moved.offset, 0.0))
                           : centred;
  }
  return settings.centre ? centred : world_T_tool;
}

/// What a grasp's fingers must keep clear of besides the object: the fixed obstacles near it. Movable objects are
/// left out: a plan may move them before the grasp.
struct GraspObstacles {
  descriptor::Points points = descriptor::Points(3, 0);  ///< world frame: observed points of fixed obstacles
  std::vector<collision::Box> boxes;                      ///< known primitives: the table top
};

/// The obstacles' points within `margin` of the axis-aligned bounding box of object_cloud (those a hand grasping
/// the object could reach), with every box. Throws InvalidArgument on an empty object cloud or a negative margin.
inline GraspObstacles nearby_obstacles(const descriptor::Points& object_cloud,
                                       const std::vector<const descriptor::Points*>& obstacle_clouds,
                                       const std::vector<collision::Box>& boxes, double margin) {
  if (object_cloud.cols() == 0) detail::fail("nearby_obstacles: the object cloud is empty");
  if (!(margin >= 0.0) || !std::isfinite(margin)) detail::fail("nearby_obstacles: margin must be finite and >= 0");
  const Eigen::Vector3d lo = object_cloud.rowwise().minCoeff().array() - margin;
  const Eigen::Vector3d hi = object_cloud.rowwise().maxCoeff().array() + margin;
  GraspObstacles out;
  out.boxes = boxes;
  std::vector<Eigen::Index> keep;
  for (const descriptor::Points* cloud : obstacle_clouds) {
    if (cloud == nullptr) continue;
    keep.clear();
    for (Eigen::Index i = 0; i < cloud->cols(); ++i) {
      const Eigen::Vector3d p = cloud->col(i);
      if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) keep.push_back(i);
    }
    const Eigen::Index start = out.points.cols();
    out.points.conservativeResize(3, start + static_cast<Eigen::Index>(keep.size()));
    for (std::size_t k = 0; k < keep.size(); ++k) out.points.col(start + static_cast<Eigen::Index>(k)) = cloud->col(keep[k]);
  }
  return out;
}

/// What the keep_clear boxes of a hand at world_T_tool run into among the obstacles.
struct GraspObstruction {
  int points = 0;  ///< obstacle points inside a keep_clear box
  int boxes = 0;   ///< obstacle boxes overlapping a keep_clear box
  bool clear() const { return points == 0 && boxes == 0; }
};

/// points = #{p in obstacles.points : p in some keep_clear box}, boxes = #{b : b overlaps some keep_clear box}, both
/// with the boxes placed at world_T_tool.
inline GraspObstruction grasp_obstruction(const GraspObstacles& obstacles, const se3::Pose& world_T_tool,
                                          const GraspClosureSettings& settings = {}) {
  GraspObstruction out;
  const se3::Pose tool_T_world = se3::inverse(world_T_tool);
  for (Eigen::Index i = 0; i < obstacles.points.cols(); ++i) {
    const Eigen::Vector3d q = tool_T_world * Eigen::Vector3d(obstacles.points.col(i));
    for (const auto& box : settings.keep_clear)
      if (contains(box, q)) {
        ++out.points;
        break;
      }
  }
  for (const auto& obstacle : obstacles.boxes)
    for (const auto& box : settings.keep_clear) {
      collision::Box finger;
      finger.world_T_box = world_T_tool * se3::make_pose(Eigen::Matrix3d::Identity(), box.center);
      finger.half_extents = box.half_extent;
      if (collision::boxes_intersect(obstacle, finger)) {
        ++out.boxes;
        break;
      }
    }
  return out;
}

/// The translations (tool frame) of the search grid: every multiple of `search_step` within search_half_extent,
/// the zero offset first.
inline std::vector<Eigen::Vector3d> closure_search_offsets(const GraspClosureSettings& settings) {
  if (!(settings.search_step > 0.0) || !std::isfinite(settings.search_step))
    detail::fail("GraspClosureSettings.search_step must be finite and > 0");
  if (!settings.search_half_extent.allFinite() || (settings.search_half_extent.array() < 0.0).any())
    detail::fail("GraspClosureSettings.search_half_extent must be finite and >= 0");
  int n[3];
  for (int a = 0; a < 3; ++a) {
    const double k = std::floor(settings.search_half_extent[a] / settings.search_step + 1e-9);
    if (k > 1000.0) detail::fail("GraspClosureSettings: more than 1000 search steps per axis");
    n[a] = static_cast<int>(k);
  }
  std::vector<Eigen::Vector3d> offsets{Eigen::Vector3d::Zero()};
  for (int x = -n[0]; x <= n[0]; ++x)
    for (int y = -n[1]; y <= n[1]; ++y)
      for (int z = -n[2]; z <= n[2]; ++z)
        if (x != 0 || y != 0 || z != 0) offsets.emplace_back(settings.search_step * Eigen::Vector3d(x, y, z));
  return offsets;
}

}  // namespace nodtamp::policy
