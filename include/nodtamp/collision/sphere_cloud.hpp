#pragma once
/// @file sphere_cloud.hpp
/// A point cloud as a union of spheres of radius r (paper 4.3), built for fast sphere queries:
///   collides(c, R)  <=>  min_p |p - c| <= R + r.
///
/// Two structures answer the query exactly:
/// - a dense distance grid of cell edge h over the cloud's bounding box plus a margin. D(k) is the exact Euclidean
///   distance from the centre of cell k to the centre of the nearest cell that holds a point (a squared Euclidean
///   distance transform, Felzenszwalb and Huttenlocher 2012). For a query centre c in cell k, the true distance
///   d(c) satisfies |d(c) - D(k)| <= h sqrt(3) (c and the nearest point are each within h sqrt(3) / 2 of their cell
///   centres). So D(k) - h sqrt(3) > R + r proves "free" and D(k) + h sqrt(3) <= R + r proves "collides" with one
///   memory read; only queries within that band of the surface go on to
/// - a bucket grid (points sorted by coarse cell, compressed row storage) scanned exactly, with early exit.
/// Queries whose centre is outside the distance grid are free when their distance to the bounding box exceeds R + r
/// (the margin makes that the common case) and go to the exact scan otherwise.
///
/// An empty cloud is free space. Thread safety: immutable after construction; queries are const and thread-safe.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"

namespace nodtamp::collision {

struct SphereCloudSettings {
  double cell_size = 0.005;                        ///< distance-grid cell edge h (m); grows to respect max_cells
  std::size_t max_cells = std::size_t{1} << 22;    ///< cap on distance-grid cells (4 bytes each)
  double max_query_radius = 0.1;                   ///< grid margin: query spheres up to this radius stay in the grid
  double bucket_size = 0.0;                        ///< exact-scan bucket edge (m); 0 picks max(4 h, 2 r)
};

class SphereCloud {
 public:
  /// Empty cloud: free space.
  SphereCloud() = default;

  /// points: 3 x N, world frame (or the frame the queries use); radius r > 0 of every point sphere.
  /// Throws InvalidArgument for NaN or infinite points, a non-positive radius or bad settings.
  SphereCloud(const Eigen::Matrix3Xd& points, double radius, const SphereCloudSettings& settings = {},
              const std::string& name = "point cloud") {
    if (!std::isfinite(radius) || !(radius > 0.0))
      detail::fail(name + ": point radius must be positive and finite, got " + std::to_string(radius));
    if (!(settings.cell_size > 0.0) || !std::isfinite(settings.cell_size) || settings.max_cells < 8 ||
        !(settings.max_query_radius >= 0.0) || !std::isfinite(settings.max_query_radius) ||
        !(settings.bucket_size >= 0.0) || !std::isfinite(settings.bucket_size))
      detail::fail(name + ": SphereCloudSettings need cell_size > 0, max_cells >= 8, max_query_radius >= 0, "
                          "bucket_size >= 0 (all finite)");
    for (Eigen::Index i = 0; i < points.cols(); ++i)
      if (!points.col(i).allFinite())
        detail::fail(name + ": point " + std::to_string(i) + " contains NaN or infinite coordinates");
    radius_ = radius;
    points_ = points;
    if (points.cols() == 0) return;
    lo_ = points.rowwise().minCoeff();
    hi_ = points.rowwise().maxCoeff();
    if (!(hi_ - lo_).allFinite()) detail::fail(name + ": the points span more than the largest finite distance");
    build_buckets(settings);
    build_distance_grid(settings);
  }

  bool empty() const { return points_.cols() == 0; }
  Eigen::Index size() const { return points_.cols(); }
  double radius() const { return radius_; }
  const Eigen::Matrix3Xd& points() const { return points_; }
  /// Axis-aligned bounds of the point centres (meaningless when empty).
  const Eigen::Vector3d& lower_bound() const { return lo_; }
  const Eigen::Vector3d& upper_bound() const { return hi_; }
  double cell_size() const { return h_; }
  std::size_t num_cells() const { return distance_.size(); }

  /// collides(c, R) <=> exists p: |p - c| <= R + r.
  bool collides(const Eigen::Vector3d& c, double query_radius) const {
    if (empty()) return false;
    const double reach = query_radius + radius_;
    const int verdict = grid_verdict(c, reach);
    if (verdict != kUnknown) return verdict == kCollides;
    return exact_scan(c, reach);
  }

  /// True only when the grid alone proves the sphere (c, R) free; false means "collides or not sure". No scan.
  bool surely_free(const Eigen::Vector3d& c, double query_radius) const {
    if (empty()) return true;
    return grid_verdict(c, query_radius + radius_) == kFree;
  }

  /// A lower bound on min_p |p - c|, the distance from c to the nearest point centre, from one grid read:
  /// max(distance to the points' bounding box, D(k) - h sqrt(3) where c is in the grid). +inf for an empty cloud.
  /// So collides(c, R) is false whenever distance_lower_bound(c) > R + r. A box distance of at least
  /// `sufficient` is returned without reading the grid.
  double distance_lower_bound(const Eigen::Vector3d& c,
                              double sufficient = std::numeric_limits<double>::infinity()) const {
    if (empty()) return std::numeric_limits<double>::infinity();
    const double gap = (lo_ - c).cwiseMax(c - hi_).cwiseMax(0.0).norm();
    if (gap >= sufficient) return gap;
    const float* d = grid_cell(c);
    return d ? std::max(gap, *d - band_) : gap;
  }

  /// The reference answer: a scan of every point.
  bool collides_brute_force(const Eigen::Vector3d& c, double query_radius) const {
    const double reach = query_radius + radius_;
    const double reach2 = reach * reach;
    for (Eigen::Index i = 0; i < points_.cols(); ++i)
      if ((points_.col(i) - c).squaredNorm() <= reach2) return true;
    return false;
  }

  /// min_p |p - c| - r, the signed clearance of a point c from the cloud (exact scan; +inf for an empty cloud).
  double clearance(const Eigen::Vector3d& c) const {
    if (empty()) return std::numeric_limits<double>::infinity();
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < points_.cols(); ++i) best = std::min(best, (points_.col(i) - c).squaredNorm());
    return std::sqrt(best) - radius_;
  }

 private:
  static constexpr int kFree = 0, kCollides = 1, kUnknown = 2;

  int grid_verdict(const Eigen::Vector3d& c, double reach) const {
    // Far from the points' bounding box: free without touching the grid (a few flops against a likely cache miss;
    // a scene holds several clouds and most of them are far from most links).
    const Eigen::Vector3d gap = (lo_ - c).cwiseMax(c - hi_).cwiseMax(0.0);
    if (gap.squaredNorm() > reach * reach) return kFree;
    if (const float* cell = grid_cell(c)) {
      const double d = *cell;
      if (d - band_ > reach) return kFree;
      if (d + band_ <= reach) return kCollides;
      return kUnknown;
    }
    return kUnknown;  // outside the grid, within reach of the bounding box (or NaN): the exact scan decides
  }

  /// The distance-grid cell holding c, or nullptr outside the grid. The comparisons are written so that NaN falls
  /// through to "outside".
  const float* grid_cell(const Eigen::Vector3d& c) const {
    const double fx = (c.x() - grid_origin_.x()) * inv_h_;
    const double fy = (c.y() - grid_origin_.y()) * inv_h_;
    const double fz = (c.z() - grid_origin_.z()) * inv_h_;
    if (!(fx >= 0.0 && fy >= 0.0 && fz >= 0.0 && fx < nx_ && fy < ny_ && fz < nz_)) return nullptr;
    const auto ix = static_cast<std::size_t>(fx), iy = static_cast<std::size_t>(fy), iz = static_cast<std::size_t>(fz);
    return &distance_[ix + static_cast<std::size_t>(nx_) * (iy + static_cast<std::size_t>(ny_) * iz)];
  }

  bool exact_scan(const Eigen::Vector3d& c, double reach) const {
    const double reach2 = reach * reach;
    int first[3], last[3];
    for (int a = 0; a < 3; ++a) {
      const double lo = std::floor((c[a] - reach - bucket_origin_[a]) * inv_b_);
      const double hi = std::floor((c[a] + reach - bucket_origin_[a]) * inv_b_);
      if (!(hi >= 0.0) || !(lo < nb_[a])) return false;  // no bucket overlaps (NaN lands here too)
      first[a] = static_cast<int>(std::max(lo, 0.0));
      last[a] = static_cast<int>(std::min(hi, static_cast<double>(nb_[a] - 1)));
    }
    for (int bz = first[2]; bz <= last[2]; ++bz) {
      const double gz = axis_gap(c.z(), bz, 2);
      for (int by = first[1]; by <= last[1]; ++by) {
        const double gy = axis_gap(c.y(), by, 1);
        if (gz + gy > reach2) continue;
        const std::size_t row = static_cast<std::size_t>(nb_[0]) * (by + static_cast<std::size_t>(nb_[1]) * bz);
        for (int bx = first[0]; bx <= last[0]; ++bx) {
          const double gx = axis_gap(c.x(), bx, 0);
          if (gx + gy + gz > reach2) continue;  // the bucket's box is out of reach
          const std::size_t cell = row + bx;
          if (scan_range(bucket_start_[cell], bucket_start_[cell + 1], c, reach2)) return true;
        }
      }
    }
    return false;
  }

  /// Squared distance along axis a from coordinate x to bucket slab i.
  double axis_gap(double x, int i, int a) const {
    const double lo = bucket_origin_[a] + i * b_;
    const double g = std::max({lo - x, x - (lo + b_), 0.0});
    return g * g;
  }

  /// Any point with index in [begin, end) within reach of c? Blocks of 4 without branches so that the compiler can
  /// vectorize, then one test per block.
  bool scan_range(std::uint32_t begin, std::uint32_t end, const Eigen::Vector3d& c, double reach2) const {
    const double* xs = xs_.data();
    const double* ys = ys_.data();
    const double* zs = zs_.data();
    std::uint32_t i = begin;
    for (; i + 4 <= end; i += 4) {
      int hit = 0;
      for (std::uint32_t j = i; j < i + 4; ++j) {
        const double dx = xs[j] - c.x(), dy = ys[j] - c.y(), dz = zs[j] - c.z();
        hit |= (dx * dx + dy * dy + dz * dz <= reach2);
      }
      if (hit) return true;
    }
    for (; i < end; ++i) {
      const double dx = xs[i] - c.x(), dy = ys[i] - c.y(), dz = zs[i] - c.z();
      if (dx * dx + dy * dy + dz * dz <= reach2) return true;
    }
    return false;
  }

  void build_buckets(const SphereCloudSettings& settings) {
    b_ = settings.bucket_size > 0.0 ? settings.bucket_size : std::max(4.0 * settings.cell_size, 2.0 * radius_);
    const Eigen::Vector3d extent = hi_ - lo_;
    // Keep the bucket count bounded (about 8 per point at most) however spread the points are.
    // Counted in double: a far-spread cloud (1e30 m) would overflow an int before the bucket size grows.
    for (;;) {
      double total = 1.0;
      for (int a = 0; a < 3; ++a) total *= std::floor(extent[a] / b_) + 1.0;
      if (total <= 8.0 * static_cast<double>(points_.cols()) + 64.0) break;
      b_ *= 1.5;
    }
    for (int a = 0; a < 3; ++a) nb_[a] = static_cast<int>(std::floor(extent[a] / b_)) + 1;
    bucket_origin_ = lo_;
    inv_b_ = 1.0 / b_;
    const std::size_t num_buckets = static_cast<std::size_t>(nb_[0]) * nb_[1] * nb_[2];
    std::vector<std::uint32_t> bucket_of(points_.cols());
    bucket_start_.assign(num_buckets + 1, 0);
    for (Eigen::Index i = 0; i < points_.cols(); ++i) {
      std::size_t idx[3];
      for (int a = 0; a < 3; ++a)
        idx[a] = std::min<std::size_t>(static_cast<std::size_t>((points_(a, i) - lo_[a]) * inv_b_), nb_[a] - 1);
      bucket_of[i] = static_cast<std::uint32_t>(idx[0] + nb_[0] * (idx[1] + nb_[1] * idx[2]));
      ++bucket_start_[bucket_of[i] + 1];
    }
    for (std::size_t k = 0; k < num_buckets; ++k) bucket_start_[k + 1] += bucket_start_[k];
    std::vector<std::uint32_t> fill(bucket_start_.begin(), bucket_start_.end() - 1);
    xs_.resize(points_.cols());
    ys_.resize(points_.cols());
    zs_.resize(points_.cols());
    for (Eigen::Index i = 0; i < points_.cols(); ++i) {
      const std::uint32_t slot = fill[bucket_of[i]]++;
      xs_[slot] = points_(0, i);
      ys_[slot] = points_(1, i);
      zs_[slot] = points_(2, i);
    }
  }

  void build_distance_grid(const SphereCloudSettings& settings) {
    h_ = settings.cell_size;
    const double margin_base = settings.max_query_radius + radius_;
    const Eigen::Vector3d extent = hi_ - lo_;
    for (;;) {
      const double margin = margin_base + std::sqrt(3.0) * h_;
      double cells = 1.0;
      Eigen::Vector3d span = extent + Eigen::Vector3d::Constant(2.0 * margin);
      // Counted in double first, as the buckets: the int casts happen only once the count is bounded.
      const Eigen::Array3d counts = (span / h_).array().ceil() + 1.0;
      cells = counts.prod();
      if (!std::isfinite(cells))  // a radius near the largest double: no grid can cover its margin
        detail::fail("point cloud: radius " + std::to_string(radius_) + " and spread leave no finite distance grid");
      if (cells <= static_cast<double>(settings.max_cells)) {
        nx_ = static_cast<int>(counts.x());
        ny_ = static_cast<int>(counts.y());
        nz_ = static_cast<int>(counts.z());
        grid_origin_ = lo_ - Eigen::Vector3d::Constant(margin);
        break;
      }
      h_ *= std::cbrt(cells / static_cast<double>(settings.max_cells)) * 1.01;
    }
    inv_h_ = 1.0 / h_;
    // |d(c) - D(k)| <= h sqrt(3); the small term covers the rounding of D to float and of the cell lookup.
    band_ = std::sqrt(3.0) * h_ + 1e-6;

    const std::size_t n = static_cast<std::size_t>(nx_) * ny_ * nz_;
    constexpr double kFar = 1e20;
    std::vector<double> f(n, kFar);
    for (Eigen::Index i = 0; i < points_.cols(); ++i) {
      const auto ix = static_cast<std::size_t>((points_(0, i) - grid_origin_.x()) * inv_h_);
      const auto iy = static_cast<std::size_t>((points_(1, i) - grid_origin_.y()) * inv_h_);
      const auto iz = static_cast<std::size_t>((points_(2, i) - grid_origin_.z()) * inv_h_);
      f[ix + nx_ * (iy + ny_ * iz)] = 0.0;
    }
    const int longest = std::max({nx_, ny_, nz_});
    std::vector<double> line(longest), out(longest), z(longest + 1);
    std::vector<int> v(longest);
    auto transform_axis = [&](int len, std::size_t count, auto&& index_of) {
      for (std::size_t l = 0; l < count; ++l) {
        for (int q = 0; q < len; ++q) line[q] = f[index_of(l, q)];
        squared_edt_1d(line.data(), len, out.data(), v.data(), z.data());
        for (int q = 0; q < len; ++q) f[index_of(l, q)] = out[q];
      }
    };
    const std::size_t sx = 1, sy = nx_, sz = static_cast<std::size_t>(nx_) * ny_;
    transform_axis(nx_, static_cast<std::size_t>(ny_) * nz_, [&](std::size_t l, int q) { return l * sy + q * sx; });
    transform_axis(ny_, static_cast<std::size_t>(nx_) * nz_,
                   [&](std::size_t l, int q) { return (l % nx_) + (l / nx_) * sz + q * sy; });
    transform_axis(nz_, static_cast<std::size_t>(nx_) * ny_, [&](std::size_t l, int q) { return l + q * sz; });
    distance_.resize(n);
    for (std::size_t k = 0; k < n; ++k) distance_[k] = static_cast<float>(std::sqrt(f[k]) * h_);
  }

  /// 1D squared distance transform: d[q] = min_p (q - p)^2 + f[p] by the lower envelope of parabolas.
  static void squared_edt_1d(const double* f, int n, double* d, int* v, double* z) {
    int k = 0;
    v[0] = 0;
    z[0] = -std::numeric_limits<double>::infinity();
    z[1] = std::numeric_limits<double>::infinity();
    for (int q = 1; q < n; ++q) {
      // z[0] = -inf stops the loop at k = 0: s is always finite because f is (far cells hold 1e20, not inf).
      double s = ((f[q] + double(q) * q) - (f[v[k]] + double(v[k]) * v[k])) / (2.0 * (q - v[k]));
      while (s <= z[k]) {
        --k;
        s = ((f[q] + double(q) * q) - (f[v[k]] + double(v[k]) * v[k])) / (2.0 * (q - v[k]));
      }
      ++k;
      v[k] = q;
      z[k] = s;
      z[k + 1] = std::numeric_limits<double>::infinity();
    }
    k = 0;
    for (int q = 0; q < n; ++q) {
      while (z[k + 1] < q) ++k;
      const double dq = q - v[k];
      d[q] = dq * dq + f[v[k]];
    }
  }

  double radius_ = 0.0;
  Eigen::Matrix3Xd points_;
  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero(), hi_ = Eigen::Vector3d::Zero();
  // Distance grid.
  Eigen::Vector3d grid_origin_ = Eigen::Vector3d::Zero();
  double h_ = 0.0, inv_h_ = 0.0, band_ = 0.0;
  int nx_ = 0, ny_ = 0, nz_ = 0;
  std::vector<float> distance_;
  // Bucket grid (points sorted by bucket, structure of arrays).
  Eigen::Vector3d bucket_origin_ = Eigen::Vector3d::Zero();
  double b_ = 0.0, inv_b_ = 0.0;
  int nb_[3] = {0, 0, 0};
  std::vector<std::uint32_t> bucket_start_;
  std::vector<double> xs_, ys_, zs_;
};

}  // namespace nodtamp::collision
