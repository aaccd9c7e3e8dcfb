#pragma once
/// @file cloud_noise.hpp
/// What sensor noise does to an observed point cloud, measured from the cloud itself, and a filter that removes
/// some of it. Both work on each point's neighbourhood N(p) = { p_j : |p_j - p| <= radius } and its least-squares
/// plane (centroid c, normal n = the least-variance axis of the neighbours' covariance).
///
/// estimate_cloud_noise: sigma^ = median over points of sqrt(lambda_min(cov N(p))), the RMS distance of the
///   neighbours from their plane. For isotropic Gaussian noise of sigma on a plane, sigma^ ~ sigma (the test measures
///   the ratio); on a noise-free surface of curvature radius rho it reads the surface's own bend, about
///   radius^2 / (4 sqrt(3) rho) (0.8 mm for a 4 cm mug at 15 mm).
///
/// smooth_cloud: moving least squares of degree 1 (Alexa et al. 2003): p' = p - ((p - c_w) . n_w) n_w with the
///   weighted centroid and normal, w_j = exp(-|p_j - p|^2 / (2 (radius / 2)^2)). Measured on a plane with 5 mm noise
///   at radius 15 mm it halves the noise along the normal (not sigma / sqrt(k): the weights favour neighbours on
///   p's side of the surface); a convex edge is rounded and a curved surface flattened by up to radius^2 / (2 rho).
///
/// Why: a planner that makes each observed point a sphere turns noise into false contacts (an observed wall is a
/// slab about 4 sigma thick); SkillSimulationSettings::noise_overlap_sigmas uses sigma^ to tell an overlap that the noise
/// explains from a collision, and ObservedSceneSettings::cloud_smoothing can thin the slabs.
///
/// Points with fewer than min_neighbours neighbours (the point itself included) are left out of the estimate and
/// kept unchanged by the filter. Deterministic: the results depend only on the points and their order. Thread
/// safety: pure functions.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "nodtamp/common.hpp"

namespace nodtamp::collision {

struct CloudNeighbourhoodSettings {
  double radius = 0.015;   ///< m: the neighbourhood fitted around each point; 0 turns smoothing off
  int min_neighbours = 8;  ///< fewer neighbours than this (the point included): the point is left as it is
};
/// The filter's settings; smoothing is off by default in the policy (ObservedSceneSettings::cloud_smoothing).
using CloudSmoothingSettings = CloudNeighbourhoodSettings;

/// Throws InvalidArgument naming the field that is out of range.
inline void validate(const CloudNeighbourhoodSettings& s, const std::string& name = "CloudNeighbourhoodSettings") {
  if (!std::isfinite(s.radius) || !(s.radius >= 0.0)) detail::fail(name + ": radius must be >= 0 and finite");
  if (s.min_neighbours < 3) detail::fail(name + ": min_neighbours must be >= 3 (a plane needs three points)");
}

namespace detail_cloud_noise {

inline void require_finite(const Eigen::Matrix3Xd& points, const std::string& name) {
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    if (!points.col(i).allFinite())
      detail::fail(name + ": point " + std::to_string(i) + " contains NaN or infinite coordinates");
}

/// Calls visit(i, neighbours, squared_distances) for every stride-th point i with at least min_neighbours neighbours
/// within radius (i itself included), in index order. radius > 0, stride >= 1.
template <class Visit>
void for_each_neighbourhood(const Eigen::Matrix3Xd& points, const CloudNeighbourhoodSettings& s, Visit&& visit,
                            Eigen::Index stride = 1) {
  if (points.cols() < s.min_neighbours) return;
  // Buckets of edge `radius`: a point's neighbours lie in its bucket and the 26 around it. Cells beyond 2^20 per axis
  // (a cloud spread over kilometres, an outlier far away) share the last cell: that bucket holds more points, and
  // the distance test still picks the true neighbours.
  const double h = s.radius;
  const Eigen::Vector3d lo = points.rowwise().minCoeff();
  auto cell_of = [&](const Eigen::Vector3d& p) {
    const auto axis = [&](int a) { return static_cast<int>(std::min(std::floor((p[a] - lo[a]) / h), 1048576.0)); };
    return Eigen::Vector3i(axis(0), axis(1), axis(2));
  };
  auto key_of = [](const Eigen::Vector3i& c) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.x() + 1)) << 42) ^
           (static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.y() + 1)) << 21) ^
           static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.z() + 1));
  };
  std::unordered_map<std::uint64_t, std::vector<Eigen::Index>> buckets;
  buckets.reserve(static_cast<std::size_t>(points.cols()));
  for (Eigen::Index i = 0; i < points.cols(); ++i) buckets[key_of(cell_of(points.col(i)))].push_back(i);
  const double r2 = h * h;
  std::vector<Eigen::Index> neighbours;
  std::vector<double> squared_distances;
  for (Eigen::Index i = 0; i < points.cols(); i += stride) {
    const Eigen::Vector3d p = points.col(i);
    const Eigen::Vector3i c = cell_of(p);
    neighbours.clear();
    squared_distances.clear();
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto b = buckets.find(key_of(c + Eigen::Vector3i(dx, dy, dz)));
          if (b == buckets.end()) continue;
          for (const Eigen::Index j : b->second) {
            const double d2 = (points.col(j) - p).squaredNorm();
            if (d2 <= r2) {
              neighbours.push_back(j);
              squared_distances.push_back(d2);
            }
          }
        }
    if (static_cast<int>(neighbours.size()) >= s.min_neighbours) visit(i, neighbours, squared_distances);
  }
}

/// The weighted least-squares plane of the neighbours: centroid, and the covariance's eigen-decomposition
/// (eigenvalues increasing: column 0 of the eigenvectors is the normal).
struct PlaneFit {
  Eigen::Vector3d centroid;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
};
template <class Weight>
PlaneFit fit_plane(const Eigen::Matrix3Xd& points, const std::vector<Eigen::Index>& neighbours,
                   const std::vector<double>& squared_distances, Weight&& weight) {
  double total = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < neighbours.size(); ++k) {
    const double w = weight(squared_distances[k]);
    centroid += w * points.col(neighbours[k]);
    total += w;
  }
  centroid /= total;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (std::size_t k = 0; k < neighbours.size(); ++k) {
    const Eigen::Vector3d d = points.col(neighbours[k]) - centroid;
    covariance.noalias() += weight(squared_distances[k]) * d * d.transpose();
  }
  return {centroid, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance / total)};
}

}  // namespace detail_cloud_noise

/// sigma^ = median_p sqrt(lambda_min(cov N(p))) in metres (see the file comment), over every point or, in a cloud
/// of more than max_samples points, over every ceil(N / max_samples)-th (the neighbourhoods still use every point);
/// 0 when no point has min_neighbours neighbours (a cloud too sparse to tell). Throws InvalidArgument for NaN or
/// infinite points, a radius of 0, max_samples < 1 or bad settings.
inline double estimate_cloud_noise(const Eigen::Matrix3Xd& points, const CloudNeighbourhoodSettings& settings = {},
                                   const std::string& name = "point cloud", Eigen::Index max_samples = 2000) {
  validate(settings, name + ": noise estimate settings");
  if (!(settings.radius > 0.0)) detail::fail(name + ": the noise estimate needs a neighbourhood radius > 0");
  if (max_samples < 1) detail::fail(name + ": the noise estimate needs max_samples >= 1");
  const Eigen::Index stride = std::max<Eigen::Index>(1, (points.cols() + max_samples - 1) / max_samples);
  detail_cloud_noise::require_finite(points, name);
  std::vector<double> residuals;
  detail_cloud_noise::for_each_neighbourhood(
      points, settings, [&](Eigen::Index, const std::vector<Eigen::Index>& nb, const std::vector<double>& d2) {
        const auto fit = detail_cloud_noise::fit_plane(points, nb, d2, [](double) { return 1.0; });
        if (fit.eigen.info() == Eigen::Success) residuals.push_back(std::sqrt(std::max(fit.eigen.eigenvalues()[0], 0.0)));
      },
      stride);
  if (residuals.empty()) return 0.0;
  const auto middle = residuals.begin() + static_cast<std::ptrdiff_t>(residuals.size() / 2);
  std::nth_element(residuals.begin(), middle, residuals.end());
  return *middle;
}

/// The cloud with each point projected onto its neighbourhood's weighted plane (see the file comment);
/// radius == 0 returns the points unchanged. Throws InvalidArgument for NaN or infinite points or bad settings.
inline Eigen::Matrix3Xd smooth_cloud(const Eigen::Matrix3Xd& points, const CloudSmoothingSettings& settings = {},
                                     const std::string& name = "point cloud") {
  validate(settings, name + ": cloud smoothing settings");
  detail_cloud_noise::require_finite(points, name);
  if (settings.radius == 0.0) return points;
  const double inv_two_sigma2 = 1.0 / (2.0 * 0.25 * settings.radius * settings.radius);  // sigma = radius / 2
  Eigen::Matrix3Xd smoothed = points;
  detail_cloud_noise::for_each_neighbourhood(
      points, settings, [&](Eigen::Index i, const std::vector<Eigen::Index>& nb, const std::vector<double>& d2) {
        const auto fit =
            detail_cloud_noise::fit_plane(points, nb, d2, [&](double s2) { return std::exp(-s2 * inv_two_sigma2); });
        if (fit.eigen.info() != Eigen::Success) return;
        const Eigen::Vector3d normal = fit.eigen.eigenvectors().col(0);
        const Eigen::Vector3d p = points.col(i);
        smoothed.col(i) = p - (p - fit.centroid).dot(normal) * normal;
      });
  return smoothed;
}

}  // namespace nodtamp::collision
