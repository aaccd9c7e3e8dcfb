#pragma once
/// @file view_selection.hpp
/// Candidate camera poses around a target, ranked by the unknown space they would reveal (VisibilityGrid::view_gain).
/// A candidate sits on a sphere about the target at one of `distances`, at `azimuths` bearings evenly spaced about the
/// world's vertical (the first along +x) and at one of `elevations` above the horizontal, and looks at the target
/// with its image up as close to the world's up as the direction allows.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/perception/depth_camera.hpp"
#include "nodtamp/perception/visibility_grid.hpp"

namespace nodtamp::perception {

struct ViewCandidateSettings {
  std::vector<double> distances{0.3, 0.42};  ///< m from the target (a wrist camera sees well from 0.2 to 0.6 m)
  std::vector<double> elevations{0.55, 0.95};  ///< rad above the horizontal (looking down at a table)
  int azimuths = 12;
  int pixel_stride = 4;  ///< the gain's rays: every pixel_stride-th pixel in both directions
};

/// Throws InvalidArgument naming the field (prefixed by `where`) unless every setting is usable.
inline void validate(const ViewCandidateSettings& s, const std::string& where) {
  if (s.distances.empty() || s.elevations.empty()) detail::fail(where + ": distances and elevations must not be empty");
  for (double d : s.distances)
    if (!(d > 0.0) || !std::isfinite(d)) detail::fail(where + ".distances must be > 0 and finite");
  for (double e : s.elevations)
    if (!(std::abs(e) <= 0.5 * std::numbers::pi)) detail::fail(where + ".elevations must lie in [-pi/2, pi/2]");
  if (s.azimuths < 1) detail::fail(where + ".azimuths must be >= 1");
  if (s.pixel_stride < 1) detail::fail(where + ".pixel_stride must be >= 1");
}

struct ViewCandidate {
  DepthCamera camera;      ///< the candidate's pose with the given camera's image and range
  double azimuth = 0.0;    ///< rad about the vertical, from +x
  double elevation = 0.0;  ///< rad above the horizontal
  double distance = 0.0;   ///< m from the target
  std::size_t gain = 0;    ///< unknown voxels of the mask it would see
};

/// Every candidate of `settings` about `target` (camera: the image size and range to give them), best gain first;
/// equal gains keep the candidates' order (distance, elevation, azimuth).
inline std::vector<ViewCandidate> rank_views(const VisibilityGrid& grid, const VoxelMask& mask,
                                             const Eigen::Vector3d& target, const DepthCamera& camera,
                                             const ViewCandidateSettings& settings = {}) {
  validate(settings, "ViewCandidateSettings");
  if (!target.allFinite()) detail::fail("rank_views: the target must be finite");
  std::vector<ViewCandidate> views;
  for (double distance : settings.distances)
    for (double elevation : settings.elevations)
      for (int k = 0; k < settings.azimuths; ++k) {
        const double azimuth = 2.0 * std::numbers::pi * k / settings.azimuths;
        const Eigen::Vector3d eye =
            target + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
        ViewCandidate view;
        view.camera = DepthCamera::look_at(eye, target, Eigen::Vector3d::UnitZ(), camera.width, camera.height);
        view.camera.vertical_fov = camera.vertical_fov;
        view.camera.min_range = camera.min_range;
        view.camera.max_range = camera.max_range;
        view.azimuth = azimuth;
        view.elevation = elevation;
        view.distance = distance;
        view.gain = grid.view_gain(view.camera, mask, settings.pixel_stride);
        views.push_back(view);
      }
  std::stable_sort(views.begin(), views.end(), [](const ViewCandidate& a, const ViewCandidate& b) { return a.gain > b.gain; });
  return views;
}

}  // namespace nodtamp::perception
