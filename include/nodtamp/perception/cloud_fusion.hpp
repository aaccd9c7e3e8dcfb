#pragma once
/// @file cloud_fusion.hpp
/// Clouds of one object seen from several camera poses, joined in the world frame. The cameras' poses are known
/// (fixed cameras calibrated, a wrist camera from forward kinematics), so the clouds need no registration: the
/// fused cloud is their union thinned to one point per voxel (a point drawn at random among the voxel's, so that each
/// kept point carries its camera's noise as it was), then to a point budget by a uniform random subset.
/// Why thin: a wrist camera 0.3 m from an object samples it at a third of the spacing of a fixed camera a metre
/// away, and descriptors, centroids and radii computed from points weight the densely seen side: one look at a mug
/// seen well by four fixed cameras turned 3 of 6 handle grasps into misses before fusion thinned its clouds.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <random>
#include <string>
#include <unordered_set>
#include <vector>

#include "nodtamp/common.hpp"

namespace nodtamp::perception {

struct FusionSettings {
  double voxel_size = 0.006;     ///< m; one point per voxel (about a fixed camera's pixel at a metre); 0: no thinning
  std::size_t max_points = 3000; ///< then at most this many points; 0: no budget
};

/// Throws InvalidArgument naming the field (prefixed by `where`) unless every setting is usable.
inline void validate(const FusionSettings& s, const std::string& where) {
  if (!(s.voxel_size >= 0.0) || !std::isfinite(s.voxel_size)) detail::fail(where + ".voxel_size must be >= 0 and finite");
}

/// The union of a and b, thinned as the file comment says (every point of both when voxel_size and max_points are
/// 0); every returned point is a point of a or b. Throws InvalidArgument for non-finite points or settings.
inline Eigen::Matrix3Xd fuse_clouds(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b, const FusionSettings& settings,
                                    Rng& rng) {
  validate(settings, "FusionSettings");
  detail::require_finite(a, "fuse_clouds: first cloud");
  detail::require_finite(b, "fuse_clouds: second cloud");
  const auto n = static_cast<std::size_t>(a.cols() + b.cols());
  auto point = [&](std::size_t i) -> Eigen::Vector3d {
    return i < static_cast<std::size_t>(a.cols()) ? Eigen::Vector3d(a.col(static_cast<Eigen::Index>(i)))
                                                  : Eigen::Vector3d(b.col(static_cast<Eigen::Index>(i - a.cols())));
  };
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin(), order.end(), rng);  // the first point met in a voxel is a uniform draw among its points
  std::vector<std::size_t> kept;
  if (settings.voxel_size > 0.0) {
    std::unordered_set<std::uint64_t> occupied;
    for (std::size_t i : order) {
      const Eigen::Vector3d g = (point(i) / settings.voxel_size).array().floor();
      // 21 bits per axis (+-1e6 voxels: +-6 km at 6 mm): a key per voxel of any scene a camera sees.
      const auto key = [](double c) { return static_cast<std::uint64_t>(static_cast<std::int64_t>(c) + (1 << 20)) & 0x1FFFFF; };
      if (occupied.insert(key(g.x()) | key(g.y()) << 21 | key(g.z()) << 42).second) kept.push_back(i);
    }
  } else {
    kept = order;
  }
  if (settings.max_points > 0 && kept.size() > settings.max_points) kept.resize(settings.max_points);  // still shuffled
  std::sort(kept.begin(), kept.end());  // the cameras' order
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(kept.size()));
  for (std::size_t k = 0; k < kept.size(); ++k) out.col(static_cast<Eigen::Index>(k)) = point(kept[k]);
  return out;
}

}  // namespace nodtamp::perception
