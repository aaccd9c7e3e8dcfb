#pragma once
/// @file path_clearance.hpp
/// An independent re-check of a joint-space path against point obstacles, for tests and benchmarks: every
/// segment is sampled so that no collision sphere of the robot moves more than `max_sphere_step` between two
/// samples (found by measuring the samples, not by a bound), and each sample's clearance is computed by brute
/// force over the points near each sphere (a plain hash grid, nothing of collision::Scene):
///   clearance(path) = min over samples, robot spheres s, points p of |c_s(q) - p| - r_s - point_radius.
/// A path "keeps margin m" when clearance(path) >= m. A sphere is searched again only once it may have come within
/// `reach`, so the result is exact where it is below reach (larger values are reported as at least reach).

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <unordered_map>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::testing {

/// Points in a hash grid of cubic cells, for the brute-force nearest-point search below.
class PointGrid {
 public:
  /// points: 3 x N (world frame); cell: the grid's cell edge (m), > 0.
  PointGrid(const Eigen::Matrix3Xd& points, double cell) : points_(points), cell_(cell) {
    if (!(cell > 0.0) || !std::isfinite(cell)) detail::fail("PointGrid cell must be positive and finite");
    if (!points.allFinite()) detail::fail("PointGrid points must be finite");
    for (Eigen::Index i = 0; i < points.cols(); ++i) cells_[key(points.col(i))].push_back(static_cast<int>(i));
  }
  /// min over points p within `reach` of c of |c - p|, or +inf when no point is that close.
  double nearest_within(const Eigen::Vector3d& c, double reach) const {
    double best = std::numeric_limits<double>::infinity();
    const auto lo = index(c.array() - reach), hi = index(c.array() + reach);
    for (long x = lo[0]; x <= hi[0]; ++x)
      for (long y = lo[1]; y <= hi[1]; ++y)
        for (long z = lo[2]; z <= hi[2]; ++z) {
          const auto it = cells_.find(pack(x, y, z));
          if (it == cells_.end()) continue;
          for (int i : it->second) best = std::min(best, (points_.col(i) - c).norm());
        }
    return best <= reach ? best : std::numeric_limits<double>::infinity();
  }

 private:
  std::array<long, 3> index(const Eigen::Array3d& p) const {
    return {static_cast<long>(std::floor(p.x() / cell_)), static_cast<long>(std::floor(p.y() / cell_)),
            static_cast<long>(std::floor(p.z() / cell_))};
  }
  static std::uint64_t pack(long x, long y, long z) {
    const auto u = [](long v) { return static_cast<std::uint64_t>(v + (1L << 20)) & ((1ULL << 21) - 1); };
    return u(x) << 42 | u(y) << 21 | u(z);
  }
  std::uint64_t key(const Eigen::Vector3d& p) const {
    const auto i = index(p.array());
    return pack(i[0], i[1], i[2]);
  }
  Eigen::Matrix3Xd points_;
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<int>> cells_;
};

struct PathClearance {
  double clearance = std::numeric_limits<double>::infinity();  ///< min over samples (m); +inf: nothing within reach
  std::size_t samples = 0;                                     ///< configurations checked
};

/// The clearance of `path` from the points of `grid` (each a sphere of point_radius), sampled at sphere steps of
/// at most max_sphere_step; exact where it is below reach (the margins of interest are far below it).
template <robot::SphereRobot R>
PathClearance path_clearance(const R& robot, std::span<const typename R::Configuration> path, const PointGrid& grid,
                             double point_radius, double max_sphere_step = 0.001, double reach = 0.02) {
  if (!(max_sphere_step > 0.0)) detail::fail("path_clearance max_sphere_step must be positive");
  using Configuration = typename R::Configuration;
  const auto spheres = robot.collision_spheres();
  std::vector<se3::Pose> links(static_cast<std::size_t>(robot.num_links()));
  auto centres = [&](const Configuration& q, std::vector<Eigen::Vector3d>& out) {
    robot.link_poses(q, links);
    out.resize(spheres.size());
    for (std::size_t s = 0; s < spheres.size(); ++s) out[s] = links[static_cast<std::size_t>(spheres[s].link)] * spheres[s].center;
  };
  PathClearance result;
  // Per sphere, a lower bound on its clearance: exact after a search, less the distance the sphere has moved since.
  // Only spheres whose bound falls below `reach` are searched again (a far sphere after it moved at least reach).
  std::vector<double> bound(spheres.size(), -1.0);
  std::vector<Eigen::Vector3d> previous, current, searched_at(spheres.size());
  auto check = [&] {
    ++result.samples;
    for (std::size_t s = 0; s < spheres.size(); ++s) {
      const double moved = bound[s] < 0.0 ? 0.0 : (current[s] - searched_at[s]).norm();
      if (bound[s] >= 0.0 && bound[s] - moved >= reach) continue;
      const double r = spheres[s].radius + point_radius;
      const double d = grid.nearest_within(current[s], r + 2.0 * reach) - r;  // +inf when nothing within 2 reach
      result.clearance = std::min(result.clearance, d);
      bound[s] = d < 0.0 ? -1.0 : std::min(d, 2.0 * reach);  // inside: search again at the next sample
      searched_at[s] = current[s];
    }
  };
  if (path.empty()) return result;
  centres(path[0], current);
  check();
  std::vector<std::vector<Eigen::Vector3d>> along;  // sphere centres at the samples of one segment
  for (std::size_t i = 1; i < path.size(); ++i) {
    // Enough samples that every sphere moves at most max_sphere_step between two of them, measured; the centres of
    // the accepted sampling are the ones checked.
    int n = 8;
    for (bool fine = false; !fine;) {
      fine = true;
      centres(path[i - 1], previous);
      along.resize(static_cast<std::size_t>(n));
      for (int k = 1; k <= n && fine; ++k) {
        auto& at = along[static_cast<std::size_t>(k - 1)];
        centres(path[i - 1] + (static_cast<double>(k) / n) * (path[i] - path[i - 1]), at);
        double step = 0.0;
        for (std::size_t s = 0; s < spheres.size(); ++s) step = std::max(step, (at[s] - previous[s]).norm());
        if (step > max_sphere_step) {
          n = static_cast<int>(std::ceil(n * step / max_sphere_step * 1.1));
          fine = false;
        }
        previous = at;
      }
    }
    for (int k = 0; k < n; ++k) {
      current.swap(along[static_cast<std::size_t>(k)]);
      check();
    }
  }
  return result;
}

}  // namespace nodtamp::testing
