#pragma once
/// Completion of an observed object cloud where the cameras cannot see it: the base of an object resting upright.

#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"

namespace nodtamp::policy {

/// Settings of complete_resting_base (defaults beside the algorithm, as everywhere).
struct BaseCompletionSettings {
  /// m: observed points up to this far above the lowest one are the object's lower wall, and are repeated in the
  /// plane of the lowest point. 0 turns the completion off.
  double band = 0.01;
  /// m: the projected points are thinned to one per square of this edge (x-y) in that plane.
  double spacing = 0.003;
};

/// Throws InvalidArgument naming `who` unless band is finite and >= 0 and spacing finite and > 0.
inline void validate(const BaseCompletionSettings& settings, const std::string& who) {
  if (!(settings.band >= 0.0) || !std::isfinite(settings.band))
    detail::fail(who + ": BaseCompletionSettings::band must be finite and >= 0");
  if (!(settings.spacing > 0.0) || !std::isfinite(settings.spacing))
    detail::fail(who + ": BaseCompletionSettings::spacing must be finite and > 0");
}

/// An object resting upright on a horizontal support has its base in the plane of its lowest observed point, and
/// cameras above it see its wall down to that plane on some sides only: carried tilted, the unseen part of the
/// bottom edge is what hangs lowest (TableClearHard seed 1003: a held mug's true bottom edge met the table while its
/// lowest observed point was 5.5 mm above it). The completion is
///   cloud ∪ { (x, y, z_min) : (x, y, z) in cloud, z <= z_min + band },
/// thinned to one added point per `spacing` square. For a wall that is vertical or narrows downwards (a mug, a
/// cup, a box) the added points lie on or just outside the true bottom edge: conservative for collision checks.
/// Throws InvalidArgument on an empty cloud, a non-finite point or bad settings.
inline descriptor::Points complete_resting_base(const descriptor::Points& cloud, const BaseCompletionSettings& settings = {}) {
  if (cloud.cols() == 0) detail::fail("complete_resting_base: the cloud is empty");
  if (!cloud.allFinite()) detail::fail("complete_resting_base: the cloud has a non-finite point");
  validate(settings, "complete_resting_base");
  if (settings.band == 0.0) return cloud;
  const double z_min = cloud.row(2).minCoeff();
  std::unordered_set<std::uint64_t> taken;
  std::vector<Eigen::Vector3d> added;
  for (Eigen::Index i = 0; i < cloud.cols(); ++i) {
    if (cloud(2, i) > z_min + settings.band) continue;
    const auto ix = static_cast<std::int64_t>(std::floor(cloud(0, i) / settings.spacing));
    const auto iy = static_cast<std::int64_t>(std::floor(cloud(1, i) / settings.spacing));
    const std::uint64_t key = (static_cast<std::uint64_t>(ix) << 32) ^ (static_cast<std::uint64_t>(iy) & 0xffffffffULL);
    if (!taken.insert(key).second) continue;
    added.emplace_back(cloud(0, i), cloud(1, i), z_min);
  }
  descriptor::Points out(3, cloud.cols() + static_cast<Eigen::Index>(added.size()));
  out.leftCols(cloud.cols()) = cloud;
  for (std::size_t k = 0; k < added.size(); ++k) out.col(cloud.cols() + static_cast<Eigen::Index>(k)) = added[k];
  return out;
}

}  // namespace nodtamp::policy
