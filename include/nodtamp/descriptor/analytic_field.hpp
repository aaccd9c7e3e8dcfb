#pragma once
/// @file analytic_field.hpp
/// A training-free descriptor field (the fast default): multi-scale, kernel-weighted surface statistics of the
/// cloud around each query point, in a frame normalised by the cloud's centroid and RMS radius.
///
/// With c the centroid and s the RMS radius of the (farthest-point subsampled) cloud, y = (x - c) / s, and for
/// each level k a bandwidth h_k, a point subset P_k (the first n_k farthest-point samples), oriented normals n_j
/// and surface variations a_j precomputed at scale h_k, and w_j(y) = phi(|y - p_j|^2 / h_k^2),
/// phi(u) = (1 - u)^3 for u < 1 (C2, compact support):
///   rho_k   = sum_j w_j / W_k                                  (density, ~1 on the surface for any point count)
///   delta_k = sum_j w_j n_j.(y - p_j) / ((sum_j w_j + eps W_k) h_k)   (signed distance to the local planes)
///   kappa_k = 3 sum_j w_j a_j / (sum_j w_j + eps W_k)          (curvature / edge-ness around y)
/// plus r = sqrt(|y|^2 + r0^2) (normalised distance to the centroid). Every quantity is built from distances and
/// dot products of points that move with the cloud, so f(R x + t | R P + t) = f(x | P) up to rounding.
/// See docs/descriptor.md for the reasoning and the measured cost.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/field_jacobian.hpp"

namespace nodtamp::descriptor {

/// One scale of the analytic field.
struct AnalyticLevel {
  double bandwidth = 0.25;  // kernel support radius h, in units of the cloud's RMS radius
  int max_points = 1024;    // farthest-point samples used at this level (fewer if the cloud has fewer)
};

struct AnalyticFieldSettings {
  // Fine to coarse. ~16 samples fall inside each support on a mug-like surface, whatever the input density.
  std::vector<AnalyticLevel> levels = {{0.25, 1024}, {0.5, 256}, {1.0, 128}, {2.0, 32}};
  // Levels at least this wide (and the radial feature) make up the coarse stage of NDF-OPTIMIZE: their smooth
  // landscape gives each random start a wide basin; the fine levels then pin the pose down.
  double gate = 0.1;              // eps: ratios fade smoothly to 0 where the density drops below ~eps
  double radial_softening = 0.1;  // r0 in r = sqrt(|y|^2 + r0^2), keeps r smooth at the centroid
  int min_points = 8;             // encode rejects smaller clouds
  double coarse_bandwidth = 1.0;
};

class AnalyticField {
 public:
  static constexpr int kFeaturesPerLevel = 3;

  /// One level of an encoded cloud: points sorted by grid cell (structure of arrays) and the cell index.
  struct Level {
    double h = 0, inv_h2 = 0, w_ref = 1;
    std::vector<double> px, py, pz, nx, ny, nz, a, w;  // normalised positions, oriented normals, surface variation, weight
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    double cell = 1, inv_cell = 1;
    int dims[3] = {1, 1, 1};
    std::vector<int> cell_start;  // CSR: points of cell c are [cell_start[c], cell_start[c+1])
  };

  /// The encoded cloud. Owns its data; immutable after encode.
  class Shape {
   public:
    Eigen::Vector3d center() const { return center_; }
    double scale() const { return scale_; }
    const std::vector<Level>& levels() const { return levels_; }

   private:
    friend class AnalyticField;
    Eigen::Vector3d center_ = Eigen::Vector3d::Zero();
    double scale_ = 1.0;
    std::vector<Level> levels_;
  };

  /// Per-thread scratch: the Jacobians of the last forward (D x 3M).
  struct Workspace {
    Eigen::MatrixXd jacobian;
  };

  AnalyticField() : AnalyticField(AnalyticFieldSettings{}) {}
  explicit AnalyticField(AnalyticFieldSettings settings) : settings_(std::move(settings)) {
    if (settings_.levels.empty()) detail::fail("AnalyticFieldSettings.levels is empty");
    for (const auto& level : settings_.levels) {
      if (!(level.bandwidth > 0.0) || !std::isfinite(level.bandwidth))
        detail::fail("AnalyticFieldSettings.levels: bandwidth must be finite and > 0");
      if (level.max_points < 4) detail::fail("AnalyticFieldSettings.levels: max_points must be >= 4");
    }
    if (!(settings_.gate > 0.0)) detail::fail("AnalyticFieldSettings.gate must be > 0");
    if (!(settings_.radial_softening > 0.0)) detail::fail("AnalyticFieldSettings.radial_softening must be > 0");
    if (settings_.min_points < 2) detail::fail("AnalyticFieldSettings.min_points must be >= 2");
  }

  const AnalyticFieldSettings& settings() const { return settings_; }

  Eigen::Index feature_dim() const {
    return static_cast<Eigen::Index>(settings_.levels.size()) * kFeaturesPerLevel + 1;
  }

  /// Encodes a world-frame cloud (3 x N, N >= min_points, finite, not all at one point).
  Shape encode(const Points& cloud) const {
    if (cloud.cols() < settings_.min_points)
      detail::fail("cloud has " + std::to_string(cloud.cols()) + " points; the analytic field needs at least " +
                   std::to_string(settings_.min_points));
    detail::require_finite(cloud, "cloud");
    int max_points = 0;
    for (const auto& level : settings_.levels) max_points = std::max(max_points, level.max_points);
    const FarthestPoints fps = farthest_point_order(cloud, std::min<Eigen::Index>(cloud.cols(), max_points));
    const int n0 = static_cast<int>(fps.order.size());
    // Level-0 representatives: every input point averaged into its nearest farthest-point sample, unit weight
    // each (farthest-point samples are spread evenly over the surface, whatever the input density).
    Eigen::Matrix3Xd base;
    std::vector<double> base_weight;
    cluster(cloud, std::vector<double>(static_cast<std::size_t>(cloud.cols()), 1.0), fps.nearest, n0, base,
            base_weight);
    base_weight.assign(static_cast<std::size_t>(n0), 1.0);

    Shape shape;
    const Eigen::Vector3d mean = base.rowwise().mean();
    const double rms = std::sqrt((base.colwise() - mean).colwise().squaredNorm().mean());
    if (!(rms > 1e-12 * (1.0 + mean.norm()))) detail::fail("cloud has no extent (all points coincide)");
    shape.center_ = mean;
    shape.scale_ = rms;
    const Eigen::Matrix3Xd normalized = (base.colwise() - mean) / rms;

    for (const auto& spec : settings_.levels) {
      const int n = std::min(n0, spec.max_points);
      if (n == n0) {
        shape.levels_.push_back(build_level(normalized, base_weight, spec.bandwidth));
        continue;
      }
      // Coarser: the first n samples are a farthest-point set too; each level-0 representative joins its nearest.
      std::vector<int> nearest(static_cast<std::size_t>(n0));
      for (int i = 0; i < n0; ++i) {
        double best = std::numeric_limits<double>::infinity();
        for (int k = 0; k < n; ++k) {
          const double d2 = (normalized.col(i) - normalized.col(k)).squaredNorm();
          if (d2 < best) {
            best = d2;
            nearest[static_cast<std::size_t>(i)] = k;
          }
        }
      }
      Eigen::Matrix3Xd reps;
      std::vector<double> rep_weight;
      cluster(normalized, base_weight, nearest, n, reps, rep_weight);
      shape.levels_.push_back(build_level(reps, rep_weight, spec.bandwidth));
    }
    return shape;
  }

  /// features (D x M) = f(x_i | P) for the world-frame queries; keeps the Jacobians in the workspace.
  void forward(const Shape& shape, const Points& queries, Features& features, Workspace& workspace) const {
    forward_impl<true>(shape, queries, features, workspace, all_levels());
  }

  /// forward restricted to the feature rows with row_weights(k) != 0 (whole levels: a level is computed when any
  /// of its rows is selected; the radial row always is); the rows of skipped levels are 0. With `jacobians`
  /// false, only features are computed and the workspace holds no Jacobians (backward then throws): the cheap
  /// way to get a cost. This is what the coarse stage and the cost-only evaluations of NDF-OPTIMIZE call.
  void forward_selected(const Shape& shape, const Points& queries, Features& features, Workspace& workspace,
                        const Eigen::VectorXd& row_weights, bool jacobians) const {
    if (row_weights.size() != feature_dim())
      detail::fail("forward_selected: row_weights must have " + std::to_string(feature_dim()) + " entries, got " +
                   std::to_string(row_weights.size()));
    std::vector<char> levels(settings_.levels.size(), 0);
    for (std::size_t k = 0; k < levels.size(); ++k)
      levels[k] = (row_weights.segment<kFeaturesPerLevel>(static_cast<Eigen::Index>(k) * kFeaturesPerLevel).array() !=
                   0.0).any();
    if (jacobians) forward_impl<true>(shape, queries, features, workspace, levels);
    else forward_impl<false>(shape, queries, features, workspace, levels);
  }

  /// grad_queries(:, i) = J_i^T upstream(:, i) for the most recent forward on this workspace.
  void backward(const Shape& /*shape*/, const Workspace& workspace, const Features& upstream,
                Points& grad_queries) const {
    const Eigen::Index d = feature_dim();
    if (upstream.rows() != d || 3 * upstream.cols() != workspace.jacobian.cols())
      detail::fail("upstream must be " + std::to_string(d) + " x M for the M queries of the last forward, got " +
                   std::to_string(upstream.rows()) + " x " + std::to_string(upstream.cols()));
    const Eigen::Index m = upstream.cols();
    grad_queries.resize(3, m);
    for (Eigen::Index i = 0; i < m; ++i)
      grad_queries.col(i).noalias() = workspace.jacobian.middleCols<3>(3 * i).transpose() * upstream.col(i);
  }

  /// Where the cloud's centroid sits in the frame of a query set whose target features are known: the radial
  /// feature says |T x_i - c| = s sqrt(r_i^2 - r0^2) for every query, which is linear in c_local = T^-1 c after
  /// subtracting the mean equation (trilateration). A pose optimizer uses it to tie start translations to start
  /// rotations (t = c - R c_local). Empty when the queries are (nearly) coplanar.
  std::optional<Eigen::Vector3d> locate_center(const Shape& shape, const Points& local_points,
                                               const Features& target) const {
    const Eigen::Index m = local_points.cols();
    if (m < 4 || target.cols() != m || target.rows() != feature_dim()) return std::nullopt;
    const double r0 = settings_.radial_softening, s = shape.scale_;
    Eigen::VectorXd rho2(m), x2(m);
    for (Eigen::Index i = 0; i < m; ++i) {
      const double r = target(feature_dim() - 1, i);
      rho2(i) = s * s * std::max(r * r - r0 * r0, 0.0);
      x2(i) = local_points.col(i).squaredNorm();
    }
    const Eigen::Vector3d x_mean = local_points.rowwise().mean();
    const double rho2_mean = rho2.mean(), x2_mean = x2.mean();
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (Eigen::Index i = 0; i < m; ++i) {
      const Eigen::Vector3d a = 2.0 * (local_points.col(i) - x_mean);
      const double rhs = (x2(i) - x2_mean) - (rho2(i) - rho2_mean);
      A.noalias() += a * a.transpose();
      b += rhs * a;
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
    if (!(eig.eigenvalues()(0) > 1e-9 * eig.eigenvalues()(2))) return std::nullopt;
    const Eigen::Vector3d c = A.ldlt().solve(b);
    if (!c.allFinite()) return std::nullopt;
    return c;
  }

  /// 1 for the features of levels with bandwidth >= coarse_bandwidth and for r, 0 for the finer ones.
  Eigen::VectorXd coarse_feature_weights() const {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(feature_dim());
    for (std::size_t k = 0; k < settings_.levels.size(); ++k)
      if (settings_.levels[k].bandwidth >= settings_.coarse_bandwidth)
        w.segment<kFeaturesPerLevel>(static_cast<Eigen::Index>(k) * kFeaturesPerLevel).setOnes();
    w(feature_dim() - 1) = 1.0;
    return w;
  }

  /// Weights that favour local geometry: min(1, 0.5 / h) for a level of bandwidth h (the two finest levels 1, the
  /// coarsest 0.25 by default), and the coarsest level's weight for r. For the fine stage of a grasp: with every row
  /// at 1 the global rows pulled a grasp to where the demonstration's sat relative to the whole mug, 1.4-4.3 cm off a
  /// tall mug's (mug 4's) true handle grasp (correct best optimum on 30 of 40 MugInsertion seeds against 25 with all ones).
  Eigen::VectorXd local_feature_weights() const {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(feature_dim());
    double coarsest = 1.0;
    for (std::size_t k = 0; k < settings_.levels.size(); ++k) {
      const double wk = std::min(1.0, 0.5 / settings_.levels[k].bandwidth);
      w.segment<kFeaturesPerLevel>(static_cast<Eigen::Index>(k) * kFeaturesPerLevel).setConstant(wk);
      if (k + 1 == settings_.levels.size()) coarsest = wk;
    }
    w(feature_dim() - 1) = coarsest;
    return w;
  }

  /// D x 3M Jacobians of the most recent forward: columns 3i..3i+2 are d f(x_i) / d x_i.
  const Eigen::MatrixXd& jacobian(const Workspace& workspace) const { return workspace.jacobian; }

 private:
  AnalyticFieldSettings settings_;

  static double phi(double u) { const double t = 1.0 - u; return t * t * t; }

  void check_shape(const Shape& shape) const {
    if (shape.levels_.size() != settings_.levels.size())
      detail::fail("shape was encoded by a field with " + std::to_string(shape.levels_.size()) +
                   " levels, this field has " + std::to_string(settings_.levels.size()));
  }

  /// Farthest-point order of the first `count` samples, starting at the point farthest from the mean (a choice
  /// made from distances only, so a rigidly moved cloud gives the same order, barring exact ties), and for every
  /// input point the index (into the order) of its nearest sample.
  struct FarthestPoints {
    std::vector<int> order;
    std::vector<int> nearest;
  };
  static FarthestPoints farthest_point_order(const Points& cloud, Eigen::Index count) {
    const Eigen::Index n = cloud.cols();
    const Eigen::Vector3d mean = cloud.rowwise().mean();
    FarthestPoints out;
    out.order.reserve(static_cast<std::size_t>(count));
    out.nearest.assign(static_cast<std::size_t>(n), 0);
    std::vector<double> min_d2(static_cast<std::size_t>(n), std::numeric_limits<double>::infinity());
    Eigen::Index current = 0;
    (cloud.colwise() - mean).colwise().squaredNorm().maxCoeff(&current);
    for (Eigen::Index k = 0; k < count; ++k) {
      out.order.push_back(static_cast<int>(current));
      const Eigen::Vector3d p = cloud.col(current);
      double best = -1.0;
      Eigen::Index best_i = current;
      for (Eigen::Index i = 0; i < n; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        const double d2 = (cloud.col(i) - p).squaredNorm();
        if (d2 < min_d2[ui]) {
          min_d2[ui] = d2;
          out.nearest[ui] = static_cast<int>(k);
        }
        if (min_d2[ui] > best) {
          best = min_d2[ui];
          best_i = i;
        }
      }
      current = best_i;
    }
    return out;
  }

  /// Representatives: the (weighted) centroids of the Voronoi cells of `count` seeds among `pts`, and the total
  /// weight of each cell. Averaging denoises; weights carry the area a representative stands for.
  static void cluster(const Eigen::Matrix3Xd& pts, const std::vector<double>& weights, const std::vector<int>& cell_of,
                      int count, Eigen::Matrix3Xd& centroids, std::vector<double>& cell_weights) {
    centroids = Eigen::Matrix3Xd::Zero(3, count);
    cell_weights.assign(static_cast<std::size_t>(count), 0.0);
    for (Eigen::Index i = 0; i < pts.cols(); ++i) {
      const auto c = static_cast<std::size_t>(cell_of[static_cast<std::size_t>(i)]);
      const double w = weights[static_cast<std::size_t>(i)];
      centroids.col(static_cast<Eigen::Index>(c)) += w * pts.col(i);
      cell_weights[c] += w;
    }
    for (int c = 0; c < count; ++c) centroids.col(c) /= cell_weights[static_cast<std::size_t>(c)];
  }

  /// Sorts the level's points into a grid of cells >= h and estimates normals and surface variation at scale h.
  static Level build_level(const Eigen::Matrix3Xd& pts, const std::vector<double>& weights, double h) {
    Level level;
    level.h = h;
    level.inv_h2 = 1.0 / (h * h);
    const Eigen::Vector3d lo = pts.rowwise().minCoeff(), hi = pts.rowwise().maxCoeff();
    // Cells of at least h (so the 27 neighbouring cells cover a ball of radius h), at most 128 per axis.
    double cell = h;
    const double extent = (hi - lo).maxCoeff();
    if (extent / cell > 126.0) cell = extent / 126.0;
    level.cell = cell;
    level.inv_cell = 1.0 / cell;
    level.origin = lo;
    for (int a = 0; a < 3; ++a) level.dims[a] = static_cast<int>(std::floor((hi[a] - lo[a]) * level.inv_cell)) + 1;
    const Eigen::Index n = pts.cols();
    std::vector<int> cell_of(static_cast<std::size_t>(n));
    const int total_cells = level.dims[0] * level.dims[1] * level.dims[2];
    level.cell_start.assign(static_cast<std::size_t>(total_cells) + 1, 0);
    for (Eigen::Index i = 0; i < n; ++i) {
      int idx[3];
      for (int a = 0; a < 3; ++a)
        idx[a] = std::clamp(static_cast<int>(std::floor((pts(a, i) - lo[a]) * level.inv_cell)), 0, level.dims[a] - 1);
      const int c = (idx[2] * level.dims[1] + idx[1]) * level.dims[0] + idx[0];
      cell_of[static_cast<std::size_t>(i)] = c;
      ++level.cell_start[static_cast<std::size_t>(c) + 1];
    }
    for (int c = 0; c < total_cells; ++c) level.cell_start[c + 1] += level.cell_start[c];
    std::vector<int> fill(level.cell_start.begin(), level.cell_start.end() - 1);
    std::vector<int> sorted(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) sorted[static_cast<std::size_t>(fill[cell_of[i]]++)] = static_cast<int>(i);
    const auto un = static_cast<std::size_t>(n);
    level.px.resize(un); level.py.resize(un); level.pz.resize(un);
    level.nx.resize(un); level.ny.resize(un); level.nz.resize(un); level.a.resize(un); level.w.resize(un);
    for (std::size_t j = 0; j < un; ++j) {
      level.px[j] = pts(0, sorted[j]);
      level.py[j] = pts(1, sorted[j]);
      level.pz[j] = pts(2, sorted[j]);
      level.w[j] = weights[static_cast<std::size_t>(sorted[j])];
    }
    // Normals: smallest eigenvector of the kernel-weighted covariance around each point, oriented away from the
    // centroid (the origin of the normalised frame) -- a convention, consistent across instances and motions.
    double w_sum_all = 0.0, weight_total = 0.0;
    for (std::size_t j = 0; j < un; ++j) {
      const Eigen::Vector3d p(level.px[j], level.py[j], level.pz[j]);
      double w_total = 0.0;
      Eigen::Vector3d first = Eigen::Vector3d::Zero();
      Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
      for_each_neighbor(level, p, [&](std::size_t i, const Eigen::Vector3d& d, double r2) {
        const double w = level.w[i] * phi(r2 * level.inv_h2);
        w_total += w;
        first += w * d;
        second.noalias() += w * d * d.transpose();
      });
      w_sum_all += level.w[j] * w_total;
      weight_total += level.w[j];
      const Eigen::Vector3d mean_d = first / w_total;  // w_total >= w_j > 0 (the point itself)
      const Eigen::Matrix3d cov = second / w_total - mean_d * mean_d.transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      Eigen::Vector3d normal = eig.eigenvectors().col(0);
      const double trace = std::max(eig.eigenvalues().sum(), 1e-300);
      if (normal.dot(p) < 0.0) normal = -normal;
      level.nx[j] = normal.x();
      level.ny[j] = normal.y();
      level.nz[j] = normal.z();
      level.a[j] = std::clamp(eig.eigenvalues()(0) / trace, 0.0, 1.0 / 3.0);
    }
    level.w_ref = w_sum_all / weight_total;
    return level;
  }

  /// Calls fn(begin, end) for the contiguous point ranges (rows of 3 cells along x) of the 27 cells around y,
  /// which hold every point within h (cells are >= h). A version that skips rows farther than h and clips each
  /// row to the ball's chord measured slower (more index arithmetic than it saves on ~100 candidates).
  template <class Fn>
  static void for_each_range(const Level& level, const Eigen::Vector3d& y, Fn&& fn) {
    int idx[3];
    for (int a = 0; a < 3; ++a) {
      const double g = (y[a] - level.origin[a]) * level.inv_cell;
      if (g < -1.0 || g >= level.dims[a] + 1.0) return;  // the ball cannot reach the grid
      idx[a] = static_cast<int>(std::floor(g));
    }
    const int x0 = std::max(idx[0] - 1, 0), x1 = std::min(idx[0] + 1, level.dims[0] - 1);
    if (x0 > x1) return;
    for (int z = std::max(idx[2] - 1, 0); z <= std::min(idx[2] + 1, level.dims[2] - 1); ++z) {
      for (int yy = std::max(idx[1] - 1, 0); yy <= std::min(idx[1] + 1, level.dims[1] - 1); ++yy) {
        const int row = (z * level.dims[1] + yy) * level.dims[0];
        const int begin = level.cell_start[static_cast<std::size_t>(row + x0)];
        const int end = level.cell_start[static_cast<std::size_t>(row + x1) + 1];
        if (begin < end) fn(begin, end);
      }
    }
  }

  /// Calls fn(j, y - p_j, |y - p_j|^2) for every point j of the level with |y - p_j| < h.
  template <class Fn>
  static void for_each_neighbor(const Level& level, const Eigen::Vector3d& y, Fn&& fn) {
    const double h2 = level.h * level.h;
    for_each_range(level, y, [&](int begin, int end) {
      for (int jj = begin; jj < end; ++jj) {
        const auto j = static_cast<std::size_t>(jj);
        const Eigen::Vector3d d(y.x() - level.px[j], y.y() - level.py[j], y.z() - level.pz[j]);
        const double r2 = d.squaredNorm();
        if (r2 < h2) fn(j, d, r2);
      }
    });
  }

  std::vector<char> all_levels() const { return std::vector<char>(settings_.levels.size(), 1); }

  template <bool kJacobian>
  void forward_impl(const Shape& shape, const Points& queries, Features& features, Workspace& workspace,
                    const std::vector<char>& levels) const {
    detail::require_finite(queries, "queries");
    check_shape(shape);
    const Eigen::Index m = queries.cols();
    const Eigen::Index d = feature_dim();
    features.resize(d, m);
    if constexpr (kJacobian) workspace.jacobian.resize(d, 3 * m);
    else workspace.jacobian.resize(d, 0);
    const double inv_s = 1.0 / shape.scale_;
    const double r0 = settings_.radial_softening;
    Eigen::Matrix<double, Eigen::Dynamic, 3> unused;
    for (Eigen::Index i = 0; i < m; ++i) {
      const Eigen::Vector3d y = (queries.col(i) - shape.center_) * inv_s;
      auto f = features.col(i);
      const double r = std::sqrt(y.squaredNorm() + r0 * r0);
      f(d - 1) = r;
      if constexpr (kJacobian) {
        auto jac = workspace.jacobian.middleCols<3>(3 * i);
        for (std::size_t k = 0; k < shape.levels_.size(); ++k) {
          const Eigen::Index row0 = static_cast<Eigen::Index>(k) * kFeaturesPerLevel;
          if (levels[k]) {
            evaluate_level<true>(shape.levels_[k], y, inv_s, row0, f, jac);
          } else {
            f.template segment<kFeaturesPerLevel>(row0).setZero();
            jac.template middleRows<kFeaturesPerLevel>(row0).setZero();
          }
        }
        jac.row(d - 1) = (y / r * inv_s).transpose();
      } else {
        for (std::size_t k = 0; k < shape.levels_.size(); ++k) {
          const Eigen::Index row0 = static_cast<Eigen::Index>(k) * kFeaturesPerLevel;
          if (levels[k]) evaluate_level<false>(shape.levels_[k], y, inv_s, row0, f, unused);
          else f.template segment<kFeaturesPerLevel>(row0).setZero();
        }
      }
    }
  }

  /// Kernel sums of one level at y over the points within h among the 27 grid cells around it (each row of 3
  /// cells is one contiguous range). A branch-free, vectorized version (every candidate weighted, t clamped at 0)
  /// measured 2-3x slower: only ~15-50% of the candidates lie within h.
  struct LevelSums {
    double w = 0, s = 0, a = 0;                       // sum w_j, sum w_j n_j.(y - p_j), sum w_j a_j
    double gw[3] = {0, 0, 0}, gp[3] = {0, 0, 0}, ga[3] = {0, 0, 0}, wn[3] = {0, 0, 0};
    // gw = sum dw_j/dy, gp = sum n_j.(y - p_j) dw_j/dy, ga = sum a_j dw_j/dy, wn = sum w_j n_j
  };

  template <bool kJacobian>
  static void accumulate_range(const Level& level, const double yx, const double yy, const double yz, int begin,
                               int end, LevelSums& out) {
    const double inv_h2 = level.inv_h2;
    const double* px = level.px.data();
    const double* py = level.py.data();
    const double* pz = level.pz.data();
    const double* nx = level.nx.data();
    const double* ny = level.ny.data();
    const double* nz = level.nz.data();
    const double* pa = level.a.data();
    const double* pw = level.w.data();
    const double h2 = level.h * level.h;
    constexpr int kAcc = kJacobian ? 15 : 3;
    double sum[kAcc] = {};
    for (int j = begin; j < end; ++j) {
      const double dx = yx - px[j], dy = yy - py[j], dz = yz - pz[j];
      const double r2 = dx * dx + dy * dy + dz * dz;
      if (!(r2 < h2)) continue;
      const double t = 1.0 - r2 * inv_h2;
      const double wt2 = pw[j] * t * t;
      const double w = wt2 * t;
      const double plane = nx[j] * dx + ny[j] * dy + nz[j] * dz;
      sum[0] += w;
      sum[1] += w * plane;
      sum[2] += w * pa[j];
      if constexpr (kJacobian) {
        const double g = -6.0 * inv_h2 * wt2;  // d w / dy = g (y - p_j)
        const double gx = g * dx, gy = g * dy, gz = g * dz;
        sum[3] += gx, sum[4] += gy, sum[5] += gz;
        sum[6] += plane * gx, sum[7] += plane * gy, sum[8] += plane * gz;
        sum[9] += pa[j] * gx, sum[10] += pa[j] * gy, sum[11] += pa[j] * gz;
        sum[12] += w * nx[j], sum[13] += w * ny[j], sum[14] += w * nz[j];
      }
    }
    out.w += sum[0], out.s += sum[1], out.a += sum[2];
    if constexpr (kJacobian) {
      for (int c = 0; c < 3; ++c) {
        out.gw[c] += sum[3 + c];
        out.gp[c] += sum[6 + c];
        out.ga[c] += sum[9 + c];
        out.wn[c] += sum[12 + c];
      }
    }
  }

  template <bool kJacobian>
  static LevelSums level_sums(const Level& level, const Eigen::Vector3d& y) {
    LevelSums sums;
    for_each_range(level, y, [&](int begin, int end) {
      accumulate_range<kJacobian>(level, y.x(), y.y(), y.z(), begin, end, sums);
    });
    return sums;
  }

  template <bool kJacobian, class FeatureCol, class JacBlock>
  void evaluate_level(const Level& level, const Eigen::Vector3d& y, double inv_s, Eigen::Index row0, FeatureCol& f,
                      JacBlock& jac) const {
    const LevelSums sums = level_sums<kJacobian>(level, y);
    const double inv_ref = 1.0 / level.w_ref;
    const double den = sums.w + settings_.gate * level.w_ref;
    const double inv_den = 1.0 / den;
    const double inv_h = 1.0 / level.h;
    f(row0) = sums.w * inv_ref;
    f(row0 + 1) = sums.s * inv_den * inv_h;
    f(row0 + 2) = 3.0 * sums.a * inv_den;
    if constexpr (kJacobian) {
      // delta = S / den: d delta = (dS - delta_den dW) / den with dS = gp + wn; chain rule dy/dx = I / s.
      const Eigen::Vector3d g_w(sums.gw[0], sums.gw[1], sums.gw[2]);
      const Eigen::Vector3d g_s(sums.gp[0] + sums.wn[0], sums.gp[1] + sums.wn[1], sums.gp[2] + sums.wn[2]);
      const Eigen::Vector3d g_a(sums.ga[0], sums.ga[1], sums.ga[2]);
      jac.row(row0) = (g_w * (inv_ref * inv_s)).transpose();
      jac.row(row0 + 1) = ((g_s * inv_den - (sums.s * inv_den * inv_den) * g_w) * (inv_h * inv_s)).transpose();
      jac.row(row0 + 2) = ((g_a * inv_den - (sums.a * inv_den * inv_den) * g_w) * (3.0 * inv_s)).transpose();
    }
  }
};

static_assert(DescriptorField<AnalyticField>);
static_assert(DescriptorFieldWithJacobian<AnalyticField>);
static_assert(ShapeWithExtent<AnalyticField::Shape>);
static_assert(FieldWithCenterHint<AnalyticField>);
static_assert(FieldWithSelectiveForward<AnalyticField>);

}  // namespace nodtamp::descriptor
