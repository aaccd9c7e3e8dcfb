#pragma once
/// @file visibility_grid.hpp
/// What the cameras have seen of a region, voxel by voxel: a voxel holding an observed point is surface; one that
/// some camera looked through, in front of the surface that camera observed along that pixel, is free; one
/// inside a known solid (the table top) is solid; every other voxel no camera could see (behind an observed surface,
/// outside every image or range) is unknown. Rays of a new view then count the unknown voxels of a region they would
/// reach before a surface or a solid: the next-best-view gain of occupancy mapping, over the observed clouds alone.
/// Lifetime and thread safety: the grid copies what it needs; const member functions may run on several threads.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "nodtamp/collision/primitives.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/perception/depth_camera.hpp"

namespace nodtamp::perception {

struct VisibilityGridSettings {
  double voxel_size = 0.01;     ///< m
  /// m along a camera's depth: a voxel this close in front of the surface a pixel observed is that surface's
  /// neighbourhood (seen), and farther behind it is hidden from that camera. About two noise sigmas.
  double surface_band = 0.01;
  /// m: each observed point stands for a disc of this radius in a camera's depth image (clouds are subsampled and
  /// sparser than pixels; holes in a surface must not look like free space behind it).
  double splat_radius = 0.015;
  std::size_t max_voxels = 4'000'000;  ///< a larger region is refused (memory: one byte per voxel, a few for masks)
};

/// Throws InvalidArgument naming the field (prefixed by `where`) unless every setting is usable.
inline void validate(const VisibilityGridSettings& s, const std::string& where) {
  if (!(s.voxel_size > 0.0) || !std::isfinite(s.voxel_size)) detail::fail(where + ".voxel_size must be > 0 and finite");
  if (!(s.surface_band >= 0.0) || !std::isfinite(s.surface_band)) detail::fail(where + ".surface_band must be >= 0 and finite");
  if (!(s.splat_radius >= 0.0) || !std::isfinite(s.splat_radius)) detail::fail(where + ".splat_radius must be >= 0 and finite");
  if (s.max_voxels < 1) detail::fail(where + ".max_voxels must be >= 1");
}

enum class Visibility : std::uint8_t { kUnknown, kFree, kSurface, kSolid };

/// A set of voxels of one grid, one byte each (1: in the set).
using VoxelMask = std::vector<std::uint8_t>;

class VisibilityGrid {
 public:
  /// `cameras`: every camera the clouds were observed with; `clouds`: every observed cloud (world frame), each
  /// points' owner seen by at least one of the cameras; `solids`: known solid boxes. Throws InvalidArgument for an
  /// empty or non-finite region, a region of more than max_voxels, non-finite points or a bad camera.
  VisibilityGrid(const Eigen::AlignedBox3d& region, std::span<const DepthCamera> cameras,
                 std::span<const Eigen::Matrix3Xd* const> clouds, std::span<const collision::Box> solids,
                 const VisibilityGridSettings& settings = {})
      : settings_(settings) {
    validate(settings, "VisibilityGridSettings");
    if (region.isEmpty() || !region.min().allFinite() || !region.max().allFinite())
      detail::fail("VisibilityGrid: the region must be a non-empty finite box");
    for (std::size_t i = 0; i < cameras.size(); ++i) validate(cameras[i], "VisibilityGrid camera " + std::to_string(i));
    origin_ = region.min();
    const Eigen::Vector3d extent = region.sizes() / settings.voxel_size;
    for (int a = 0; a < 3; ++a) size_[a] = std::max(1, static_cast<int>(std::ceil(extent[a])));
    const double voxels = static_cast<double>(size_[0]) * size_[1] * size_[2];
    if (voxels > static_cast<double>(settings.max_voxels))
      detail::fail("VisibilityGrid: the region needs " + std::to_string(static_cast<long long>(voxels)) +
                   " voxels, more than max_voxels = " + std::to_string(settings.max_voxels));
    cells_.assign(static_cast<std::size_t>(voxels), Visibility::kUnknown);
    for (const Eigen::Matrix3Xd* cloud : clouds) {
      detail::require_finite(*cloud, "VisibilityGrid cloud");
      for (Eigen::Index k = 0; k < cloud->cols(); ++k)
        if (const long i = index_of(cloud->col(k)); i >= 0) cells_[static_cast<std::size_t>(i)] = Visibility::kSurface;
    }
    mark_solids(solids);
    for (const DepthCamera& camera : cameras) carve_free(camera, depth_image(camera, clouds));
  }

  const Eigen::Vector3i& size() const { return size_; }
  std::size_t num_voxels() const { return cells_.size(); }
  double voxel_size() const { return settings_.voxel_size; }
  /// The voxel of a point, or -1 outside the region.
  long index_of(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d g = (p - origin_) / settings_.voxel_size;
    if (!(g.minCoeff() >= 0.0)) return -1;
    const int x = static_cast<int>(g.x()), y = static_cast<int>(g.y()), z = static_cast<int>(g.z());
    if (x >= size_[0] || y >= size_[1] || z >= size_[2]) return -1;
    return (static_cast<long>(z) * size_[1] + y) * size_[0] + x;
  }
  Eigen::Vector3d centre(long index) const {
    const long x = index % size_[0], y = (index / size_[0]) % size_[1], z = index / (static_cast<long>(size_[0]) * size_[1]);
    return origin_ + settings_.voxel_size * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5);
  }
  Visibility at(long index) const { return cells_[static_cast<std::size_t>(index)]; }
  /// Visibility of the voxel holding p (kUnknown outside the region).
  Visibility at(const Eigen::Vector3d& p) const {
    const long i = index_of(p);
    return i < 0 ? Visibility::kUnknown : at(i);
  }

  /// The voxels whose centres lie within `radius` of one of `points`, solids left out.
  VoxelMask neighbourhood(const Eigen::Matrix3Xd& points, double radius) const {
    if (!(radius >= 0.0) || !std::isfinite(radius)) detail::fail("VisibilityGrid::neighbourhood: radius must be >= 0");
    VoxelMask mask(cells_.size(), 0);
    const int reach = static_cast<int>(std::ceil(radius / settings_.voxel_size)) + 1;
    for (Eigen::Index k = 0; k < points.cols(); ++k) {
      const Eigen::Vector3d p = points.col(k);
      const Eigen::Vector3d g = (p - origin_) / settings_.voxel_size;
      const Eigen::Vector3i c(static_cast<int>(std::floor(g.x())), static_cast<int>(std::floor(g.y())),
                              static_cast<int>(std::floor(g.z())));
      for (int z = std::max(0, c.z() - reach); z <= std::min(size_[2] - 1, c.z() + reach); ++z)
        for (int y = std::max(0, c.y() - reach); y <= std::min(size_[1] - 1, c.y() + reach); ++y)
          for (int x = std::max(0, c.x() - reach); x <= std::min(size_[0] - 1, c.x() + reach); ++x) {
            const long i = (static_cast<long>(z) * size_[1] + y) * size_[0] + x;
            if (cells_[static_cast<std::size_t>(i)] == Visibility::kSolid) continue;
            if ((centre(i) - p).norm() <= radius) mask[static_cast<std::size_t>(i)] = 1;
          }
    }
    return mask;
  }
  /// Every voxel of the region but the solids.
  VoxelMask open_space() const {
    VoxelMask mask(cells_.size(), 0);
    for (std::size_t i = 0; i < cells_.size(); ++i) mask[i] = cells_[i] != Visibility::kSolid;
    return mask;
  }

  /// unknown(mask) / |mask|, 0 for an empty mask.
  double unknown_fraction(const VoxelMask& mask) const {
    std::size_t in = 0, unknown = 0;
    for (std::size_t i = 0; i < cells_.size(); ++i)
      if (mask[i]) {
        ++in;
        unknown += cells_[i] == Visibility::kUnknown;
      }
    return in == 0 ? 0.0 : static_cast<double>(unknown) / static_cast<double>(in);
  }
  /// The centroid of the unknown voxels of `mask` (the region's centre when there are none).
  Eigen::Vector3d unknown_centroid(const VoxelMask& mask) const {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::size_t n = 0;
    for (std::size_t i = 0; i < cells_.size(); ++i)
      if (mask[i] && cells_[i] == Visibility::kUnknown) {
        sum += centre(static_cast<long>(i));
        ++n;
      }
    return n ? Eigen::Vector3d(sum / static_cast<double>(n))
             : Eigen::Vector3d(origin_ + 0.5 * settings_.voxel_size * size_.cast<double>());
  }

  /// The unknown voxels of `mask` that `camera` would see: every `pixel_stride`-th pixel's ray, from the camera's
  /// min_range to its max_range, counts the unknown voxels of the mask it passes until a surface or solid voxel
  /// stops it; each voxel once. Optimistic: unknown space does not stop a ray (it may hold the surface to be seen).
  std::size_t view_gain(const DepthCamera& camera, const VoxelMask& mask, int pixel_stride = 4) const {
    validate(camera, "VisibilityGrid::view_gain camera");
    if (pixel_stride < 1) detail::fail("VisibilityGrid::view_gain: pixel_stride must be >= 1");
    if (mask.size() != cells_.size()) detail::fail("VisibilityGrid::view_gain: the mask is of another grid");
    std::vector<std::uint8_t> counted(cells_.size(), 0);
    std::size_t gain = 0;
    const Eigen::Vector3d eye = camera.world_T_camera.translation();
    const double step = 0.5 * settings_.voxel_size;
    for (int v = pixel_stride / 2; v < camera.height; v += pixel_stride)
      for (int u = pixel_stride / 2; u < camera.width; u += pixel_stride) {
        const Eigen::Vector3d d = camera.pixel_direction(u, v);
        const Eigen::Vector3d unit = d.normalized();
        for (double t = camera.min_range * d.norm(); t <= camera.max_range; t += step) {
          const long i = index_of(eye + t * unit);
          if (i < 0) continue;  // outside the region: nothing known there, nothing to count
          const Visibility c = cells_[static_cast<std::size_t>(i)];
          if (c == Visibility::kSurface || c == Visibility::kSolid) break;
          if (c == Visibility::kUnknown && mask[static_cast<std::size_t>(i)] && !counted[static_cast<std::size_t>(i)]) {
            counted[static_cast<std::size_t>(i)] = 1;
            ++gain;
          }
        }
      }
    return gain;
  }

 private:
  /// Per pixel, the depth of the nearest observed point (splatted): +infinity where the camera observed nothing.
  std::vector<float> depth_image(const DepthCamera& camera, std::span<const Eigen::Matrix3Xd* const> clouds) const {
    std::vector<float> depth(static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height),
                             std::numeric_limits<float>::infinity());
    const double f = camera.focal_px();
    const se3::Pose camera_T_world = camera.world_T_camera.inverse();
    for (const Eigen::Matrix3Xd* cloud : clouds)
      for (Eigen::Index k = 0; k < cloud->cols(); ++k) {
        const Eigen::Vector3d p = camera_T_world * Eigen::Vector3d(cloud->col(k));
        if (!(p.z() > 1e-6)) continue;
        const double x = f * p.x() / p.z() + 0.5 * camera.width, y = f * p.y() / p.z() + 0.5 * camera.height;
        const int r = static_cast<int>(std::ceil(f * settings_.splat_radius / p.z()));
        const int u0 = static_cast<int>(std::floor(x)), v0 = static_cast<int>(std::floor(y));
        if (u0 + r < 0 || v0 + r < 0 || u0 - r >= camera.width || v0 - r >= camera.height) continue;
        for (int v = std::max(0, v0 - r); v <= std::min(camera.height - 1, v0 + r); ++v)
          for (int u = std::max(0, u0 - r); u <= std::min(camera.width - 1, u0 + r); ++u) {
            if ((u - u0) * (u - u0) + (v - v0) * (v - v0) > r * r) continue;
            float& d = depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(camera.width) + static_cast<std::size_t>(u)];
            d = std::min(d, static_cast<float>(p.z()));
          }
      }
    return depth;
  }

  /// Unknown voxels the camera looked through, in front of (or at) the surface it observed there, become free.
  void carve_free(const DepthCamera& camera, const std::vector<float>& depth) {
    const se3::Pose camera_T_world = camera.world_T_camera.inverse();
    for (std::size_t i = 0; i < cells_.size(); ++i) {
      if (cells_[i] != Visibility::kUnknown) continue;
      const Eigen::Vector3d c = centre(static_cast<long>(i));
      const auto pixel = camera.project_camera_point(camera_T_world * c);
      if (!pixel) continue;
      const double z = pixel->z();
      if (z < camera.min_range || (c - camera.world_T_camera.translation()).norm() > camera.max_range) continue;
      const float observed = depth[static_cast<std::size_t>(pixel->y()) * static_cast<std::size_t>(camera.width) +
                                   static_cast<std::size_t>(pixel->x())];
      if (z <= observed + settings_.surface_band) cells_[i] = Visibility::kFree;
    }
  }

  void mark_solids(std::span<const collision::Box> solids) {
    for (const collision::Box& box : solids) {
      const se3::Pose box_T_world = box.world_T_box.inverse();
      for (std::size_t i = 0; i < cells_.size(); ++i) {
        const Eigen::Vector3d local = box_T_world * centre(static_cast<long>(i));
        if ((local.cwiseAbs() - box.half_extents).maxCoeff() <= 0.0) cells_[i] = Visibility::kSolid;
      }
    }
  }

  VisibilityGridSettings settings_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  Eigen::Vector3i size_ = Eigen::Vector3i::Ones();
  std::vector<Visibility> cells_;
};

}  // namespace nodtamp::perception
