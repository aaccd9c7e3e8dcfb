#pragma once
/// @file ndf_optimize.hpp
/// NDF-OPTIMIZE (paper 3.1): T* = argmin_T loss(z - F(T | P)), F(T | P) = (+)_i f(T x_i | P), over SE(3), generic
/// over any DescriptorField.
///
/// Steps are right perturbations T <- T exp(xi); query gradients are pulled back with d(T exp(xi) x)/dxi =
/// se3::action_jacobian(T, x). Fields that expose their per-query Jacobians (DescriptorFieldWithJacobian) get
/// Levenberg-Marquardt steps on the stacked residual (IRLS for the L1 loss), which converge in a handful of
/// iterations; other fields get L-BFGS on the gradient from `backward`.
///
/// Speed comes from the schedule, not only from the steps: every random start first runs on a small, spread-out
/// subset of the queries (a seeded random subset of X); after half the coarse iterations the worse half of the
/// starts is dropped; only the best `refine_starts` are refined on all queries. A warm start (the previous
/// trajectory step) is one more start, always refined; with num_starts_with_warm = 0 it is the only one.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/field_jacobian.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::optimize {

using descriptor::Features;
using descriptor::Points;

/// Gravity-aligned search for objects that stand upright: every pose keeps the tilt of `reference`, so
/// R = Rot(world_axis, yaw) * reference.linear() and the search runs over x, y, z and the yaw only (4 DOF).
/// For the right perturbation T exp([rho; omega]) a world yaw is omega = R^T a, and R^T a does not change as
/// the yaw does, so the allowed tangent directions are fixed per start.
struct UprightConstraint {
  Eigen::Vector3d world_axis = Eigen::Vector3d::UnitZ();  ///< the world's up direction (unit after normalising)
  Eigen::Matrix3d reference = Eigen::Matrix3d::Identity();  ///< a rotation with the tilt every solution shares
  /// Translation only (3 DOF): every pose keeps the rotation of its start (the warm start's, or `reference` for
  /// random starts). For a placement whose orientation the grasp has already fixed.
  bool fixed_yaw = false;
};

/// L2: c = 1/(2M) sum_i |f_i - z_i|^2.  L1: c = 1/M sum_i sum_d (sqrt(r_id^2 + eps^2) - eps), a smooth |r|.
enum class Loss { kL2, kL1 };
/// kAuto: Levenberg-Marquardt when the field exposes Jacobians, else L-BFGS.
enum class Method { kAuto, kLevenbergMarquardt, kLbfgs };
enum class OptimizeStatus {
  kConverged,       // the best start met a step or cost tolerance
  kIterationLimit,  // the best start used all its iterations
  kTimeLimit,       // time ran out; the result is the best pose seen so far
};

inline const char* to_string(OptimizeStatus s) {
  switch (s) {
    case OptimizeStatus::kConverged: return "converged";
    case OptimizeStatus::kIterationLimit: return "iteration limit";
    case OptimizeStatus::kTimeLimit: return "time limit";
  }
  return "?";
}

struct OptimizeSettings {
  int num_starts = 10;            // random starts when there is no warm start
  int num_starts_with_warm = 0;   // random starts besides a warm start
  Loss loss = Loss::kL2;
  double l1_epsilon = 1e-3;       // smoothing of |r| for Loss::kL1
  Method method = Method::kAuto;
  int coarse_queries = 16;        // queries per start in the coarse stage (random subset); 0 = all
  int coarse_iterations = 16;     // per start in the coarse stage; the worse half is dropped halfway
  // Each random start is the best of this many random candidate poses by their coarse cost (one features-only
  // evaluation each on the coarse subset): cheap screening that lifts the per-start success rate.
  int start_candidates = 32;
  int refine_starts = 2;          // best coarse starts refined (a warm start is always refined)
  // With refine_separation > 0 the refined starts are distinct basins: taken by coarse cost, a start whose coarse
  // pose lies within refine_separation (m) and refine_separation_rad of one already taken is skipped. Starts that
  // reach the same basin crowd out the others otherwise: on the handle grasp the coarse ranking put the true handle
  // below four copies of a wrong-side basin on 5 of 40 MugInsertion seeds.
  double refine_separation = 0.0;
  double refine_separation_rad = 0.3;
  // The fine stage runs on a seeded random subset of this many queries (all features; 0 = all queries), then
  // `polish_iterations` more iterations on all queries; the reported cost is always on all queries.
  int refine_queries = 128;
  int polish_iterations = 0;
  int max_iterations = 30;        // per start in the fine stage
  double start_translation_radius = 0.5;        // start translations uniform in a ball: radius x scale ...
  std::optional<Eigen::Vector3d> start_center;  // ... about the centre; defaults from a ShapeWithExtent
  std::optional<double> start_scale;
  bool use_center_hint = true;
  // Weights of the feature rows in the coarse stage (empty: the field's coarse_feature_weights() if it has one,
  // else all ones). Smooth, large-scale features there widen the basin of each start.
  Eigen::VectorXd coarse_feature_weights;    // with a FieldWithCenterHint, start translations follow from start rotations
  // Weights of the feature rows in the fine stage and in the reported cost (empty: all ones). Down-weighting the
  // coarse, global rows there lets local geometry (a handle, a rim) pin the pose down once the coarse stage has
  // found the basin.
  Eigen::VectorXd fine_feature_weights;
  // With fine_feature_weights empty: the field's local_feature_weights() in the fine stage, if it has one (fields
  // without it keep all ones).
  bool use_local_feature_weights = false;
  double step_tolerance = 1e-6;   // converged when |xi| (m and rad) falls below this (1 um, 1 urad)
  // The longest step one iteration may take (the whole tangent is shortened, its direction kept): where the
  // features are flat in some direction (a learned field far from the surface) one damped Gauss-Newton step once put
  // the queries 2e11 m away, and the field refused them. Far above any step of a converging run.
  double max_step_translation = 0.2;  // m
  double max_step_rotation = 1.0;     // rad
  double cost_tolerance = 1e-10;  // ... or the relative cost decrease does
  double time_limit_s = 1.0;
  std::uint64_t seed = 0;
  // Yaw-only search (see UprightConstraint): random starts are Rot(axis, uniform yaw) * reference; a warm start
  // keeps its own tilt. Unset: the full SE(3).
  std::optional<UprightConstraint> upright;
  // Caller-chosen starts (where the caller knows something the random starts do not, e.g. which part of the object
  // a demonstration touched): each is refined like a warm start, with no coarse stage (the coarse features cannot
  // see the small parts such starts are aimed at), never pruned, and not counted in num_starts or refine_starts.
  // With `upright` they keep their own tilt, as a warm start does.
  std::vector<se3::Pose> seed_starts;
};

struct StartStatistics {
  se3::Pose initial_pose = se3::Pose::Identity();
  bool warm = false;                  // the warm start
  bool seeded = false;                // one of OptimizeSettings::seed_starts
  double coarse_cost = std::numeric_limits<double>::quiet_NaN();  // cost on the coarse subset when it stopped
  bool pruned = false;                // dropped halfway through the coarse stage
  bool refined = false;               // optimized on all queries
  double final_cost = std::numeric_limits<double>::quiet_NaN();   // cost on all queries (refined starts)
  se3::Pose final_pose = se3::Pose::Identity();  // where a refined start ended (its local optimum)
  int iterations = 0;                 // both stages
  bool converged = false;
};

struct OptimizeResult {
  OptimizeStatus status = OptimizeStatus::kIterationLimit;
  se3::Pose world_T_local = se3::Pose::Identity();  // the best pose: place the local queries by it
  double cost = std::numeric_limits<double>::infinity();
  int best_start = -1;
  std::vector<StartStatistics> starts;
  long long query_evaluations = 0;  // sum over field calls of the number of queries
  int iterations = 0;               // all starts, both stages
  double time_s = 0.0;
  std::string message;
};

namespace detail_opt {

/// xi shortened as a whole to the settings' longest step: |rho| <= max_step_translation, |omega| <= max_step_rotation.
inline se3::Tangent bounded_step(const se3::Tangent& xi, const OptimizeSettings& settings) {
  const double rho = xi.head<3>().norm(), omega = xi.tail<3>().norm();
  const double shrink = std::min({1.0, settings.max_step_translation / std::max(rho, 1e-300),
                                  settings.max_step_rotation / std::max(omega, 1e-300)});
  return shrink < 1.0 ? se3::Tangent(xi * shrink) : xi;
}

/// One residual problem: the loss of target features on a fixed set of local queries.
template <class Field>
struct Problem {
  const Field* field;
  const typename Field::Shape* shape;
  Points local;
  Features target;
  Loss loss;
  double eps;
  Eigen::VectorXd feature_weight;  // per feature row; the coarse stage may ignore fine features
  typename Field::Workspace workspace;
  Points world;
  Features features, upstream;
  Points grad_world;
  long long* query_evaluations;

  struct Eval {
    double cost = 0;
    se3::Tangent gradient = se3::Tangent::Zero();
    se3::Matrix6 hessian = se3::Matrix6::Zero();  // Gauss-Newton approximation (LM only)
  };

  double residual_cost(Eigen::Index i, Eigen::VectorXd* drho, Eigen::VectorXd* weight) const {
    const Eigen::Index d = target.rows();
    double c = 0.0;
    for (Eigen::Index k = 0; k < d; ++k) {
      const double r = features(k, i) - target(k, i);
      const double fw = feature_weight(k);
      if (loss == Loss::kL2) {
        c += 0.5 * fw * r * r;
        if (drho) (*drho)(k) = fw * r;
        if (weight) (*weight)(k) = fw;
      } else {
        const double q = std::sqrt(r * r + eps * eps);
        c += fw * (q - eps);
        if (drho) (*drho)(k) = fw * r / q;
        if (weight) (*weight)(k) = fw / q;
      }
    }
    return c;
  }

  void place(const se3::Pose& T) {
    world.noalias() = T.linear() * local;
    world.colwise() += T.translation();
  }

  /// cost and (with derivatives) gradient and Gauss-Newton Hessian in the right-perturbation tangent at T.
  Eval evaluate_gn(const se3::Pose& T) requires descriptor::DescriptorFieldWithJacobian<Field> {
    place(T);
    if constexpr (descriptor::FieldWithSelectiveForward<Field>)
      field->forward_selected(*shape, world, features, workspace, feature_weight, true);  // skips unweighted rows
    else
      field->forward(*shape, world, features, workspace);
    *query_evaluations += local.cols();
    const Eigen::Index m = local.cols(), d = target.rows();
    Eigen::VectorXd drho(d), weight(d);
    Eval e;
    const double inv_m = 1.0 / static_cast<double>(m);
    Eigen::Matrix<double, 3, 6> A;
    Eigen::Vector3d g3;
    Eigen::Matrix3d M3;
    const Eigen::MatrixXd* jac = nullptr;  // read only where the field does not give the products itself
    if constexpr (!descriptor::FieldWithGaussNewtonBlocks<Field>) jac = &field->jacobian(workspace);
    for (Eigen::Index i = 0; i < m; ++i) {
      e.cost += residual_cost(i, &drho, &weight);
      // g3 = J_i^T rho'(r_i), M3 = J_i^T W_i J_i, with J_i the D x 3 block of query i.
      if constexpr (descriptor::FieldWithGaussNewtonBlocks<Field>)
        field->gauss_newton_block(workspace, i, drho, weight, g3, M3);
      else
        jacobian_block_products(*jac, i, drho, weight, g3, M3);
      A = se3::action_jacobian(T, local.col(i));
      e.gradient.noalias() += A.transpose() * g3;
      e.hessian.noalias() += A.transpose() * (M3 * A);
    }
    e.cost *= inv_m;
    e.gradient *= inv_m;
    e.hessian *= inv_m;
    return e;
  }

  /// g3 = J_i^T u, M3 = J_i^T diag(w) J_i from columns 3i..3i+2 of the D x 3M Jacobian, without temporaries.
  static void jacobian_block_products(const Eigen::MatrixXd& jac, Eigen::Index i, const Eigen::VectorXd& u,
                                      const Eigen::VectorXd& w, Eigen::Vector3d& g3, Eigen::Matrix3d& M3) {
    const Eigen::Index d = jac.rows();
    const double* c0 = jac.data() + 3 * i * d;
    const double* c1 = c0 + d;
    const double* c2 = c1 + d;
    double g0 = 0, g1 = 0, g2 = 0, m00 = 0, m01 = 0, m02 = 0, m11 = 0, m12 = 0, m22 = 0;
    for (Eigen::Index k = 0; k < d; ++k) {
      const double a0 = c0[k], a1 = c1[k], a2 = c2[k], rk = u(k), wk = w(k);
      g0 += a0 * rk, g1 += a1 * rk, g2 += a2 * rk;
      m00 += wk * a0 * a0, m01 += wk * a0 * a1, m02 += wk * a0 * a2;
      m11 += wk * a1 * a1, m12 += wk * a1 * a2, m22 += wk * a2 * a2;
    }
    g3 << g0, g1, g2;
    M3 << m00, m01, m02, m01, m11, m12, m02, m12, m22;
  }

  /// cost only (features without Jacobians when the field can skip them).
  double evaluate_cost(const se3::Pose& T) {
    place(T);
    if constexpr (descriptor::FieldWithSelectiveForward<Field>)
      field->forward_selected(*shape, world, features, workspace, feature_weight, false);
    else
      field->forward(*shape, world, features, workspace);
    *query_evaluations += local.cols();
    double c = 0.0;
    for (Eigen::Index i = 0; i < local.cols(); ++i) c += residual_cost(i, nullptr, nullptr);
    return c / static_cast<double>(local.cols());
  }

  /// cost and gradient from forward + backward (any field).
  Eval evaluate_gradient(const se3::Pose& T) {
    place(T);
    field->forward(*shape, world, features, workspace);
    *query_evaluations += local.cols();
    const Eigen::Index m = local.cols(), d = target.rows();
    Eigen::VectorXd drho(d);
    upstream.resize(d, m);
    Eval e;
    const double inv_m = 1.0 / static_cast<double>(m);
    for (Eigen::Index i = 0; i < m; ++i) {
      e.cost += residual_cost(i, &drho, nullptr);
      upstream.col(i) = drho * inv_m;
    }
    e.cost *= inv_m;
    field->backward(*shape, workspace, upstream, grad_world);
    for (Eigen::Index i = 0; i < m; ++i)
      e.gradient.noalias() += se3::action_jacobian(T, local.col(i)).transpose() * grad_world.col(i);
    return e;
  }
};

/// Resumable per-start optimizer state (LM or L-BFGS).
struct StartState {
  se3::Pose T = se3::Pose::Identity();
  double cost = std::numeric_limits<double>::infinity();
  se3::Tangent gradient = se3::Tangent::Zero();
  se3::Matrix6 hessian = se3::Matrix6::Zero();
  double lambda = 1e-3;
  std::optional<Eigen::Vector3d> yaw_axis_local;  // R^T a when the search is yaw-only (UprightConstraint)
  bool evaluated = false;
  bool converged = false;
  // L-BFGS memory
  std::vector<se3::Tangent> s_hist, y_hist;
};

}  // namespace detail_opt

/// NDF-OPTIMIZE: the pose T minimizing loss(F(T | P) - target) for the local query set X (3 x M, e.g. from
/// descriptor::box_query_points) and target features (D x M, e.g. descriptor::features_at on a demonstration).
namespace detail_opt {

/// The feature weights of the fine stage (and of every reported final cost): all ones, the field's local weights
/// (use_local_feature_weights), or the settings' own.
template <class Field>
Eigen::VectorXd fine_feature_weights(const Field& field, const OptimizeSettings& settings) {
  const Eigen::Index dim = static_cast<Eigen::Index>(field.feature_dim());
  Eigen::VectorXd w = Eigen::VectorXd::Ones(dim);
  if constexpr (requires { { field.local_feature_weights() } -> std::convertible_to<Eigen::VectorXd>; }) {
    if (settings.use_local_feature_weights) w = field.local_feature_weights();
  }
  if (settings.fine_feature_weights.size() > 0) w = settings.fine_feature_weights;
  if (w.size() != dim || !w.allFinite() || (w.array() < 0.0).any() || !(w.sum() > 0.0))
    detail::fail("optimize: fine_feature_weights must be " + std::to_string(dim) +
                 " finite non-negative values, not all zero");
  return w;
}

}  // namespace detail_opt

template <descriptor::DescriptorField Field>
OptimizeResult optimize(const Field& field, const typename Field::Shape& shape, const Points& local_points,
                        const Features& target, const OptimizeSettings& settings = {},
                        const std::optional<se3::Pose>& warm_start = std::nullopt) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  // ---- input checks
  if (local_points.cols() == 0) detail::fail("optimize: query point set is empty");
  detail::require_finite(local_points, "optimize: local_points");
  const Eigen::Index dim = static_cast<Eigen::Index>(field.feature_dim());
  if (target.rows() != dim || target.cols() != local_points.cols())
    detail::fail("optimize: target must be " + std::to_string(dim) + " x " + std::to_string(local_points.cols()) +
                 " (feature_dim x query count), got " + std::to_string(target.rows()) + " x " +
                 std::to_string(target.cols()));
  detail::require_finite(target, "optimize: target");
  if (warm_start) se3::require_pose(*warm_start, "optimize: warm_start");
  for (const auto& T : settings.seed_starts) se3::require_pose(T, "optimize: seed_starts");
  if (settings.num_starts < 0 || settings.num_starts_with_warm < 0)
    detail::fail("optimize: num_starts and num_starts_with_warm must be >= 0");
  const int num_random = warm_start ? settings.num_starts_with_warm : settings.num_starts;
  if (num_random + (warm_start ? 1 : 0) + static_cast<int>(settings.seed_starts.size()) == 0)
    detail::fail("optimize: no starts (num_starts = 0, no warm start and no seed_starts)");
  if (settings.coarse_queries < 0 || settings.coarse_iterations < 0 || settings.max_iterations < 0 ||
      settings.refine_starts < 1 || settings.start_candidates < 1 || settings.refine_queries < 0 ||
      settings.polish_iterations < 0)
    detail::fail("optimize: coarse_queries, coarse_iterations, max_iterations, refine_queries, polish_iterations "
                 "must be >= 0, refine_starts and start_candidates >= 1");
  if (!(settings.refine_separation >= 0.0) || !(settings.refine_separation_rad >= 0.0) ||
      !std::isfinite(settings.refine_separation) || !std::isfinite(settings.refine_separation_rad))
    detail::fail("optimize: refine_separation and refine_separation_rad must be finite and >= 0");
  if (settings.loss == Loss::kL1 && !(settings.l1_epsilon > 0.0)) detail::fail("optimize: l1_epsilon must be > 0");
  if (!(settings.max_step_translation > 0.0) || !(settings.max_step_rotation > 0.0))
    detail::fail("optimize: max_step_translation and max_step_rotation must be > 0");
  if (!(settings.time_limit_s > 0.0)) detail::fail("optimize: time_limit_s must be > 0");
  if (settings.upright) {
    detail::require_finite(settings.upright->world_axis, "optimize: upright.world_axis");
    detail::require_finite(settings.upright->reference, "optimize: upright.reference");
    if (!(settings.upright->world_axis.norm() > 1e-9)) detail::fail("optimize: upright.world_axis must not be zero");
    if (!(settings.upright->reference.transpose() * settings.upright->reference).isIdentity(1e-6) ||
        !(settings.upright->reference.determinant() > 0.0))
      detail::fail("optimize: upright.reference must be a rotation matrix");
  }
  const std::optional<Eigen::Vector3d> up_axis =
      settings.upright ? std::optional<Eigen::Vector3d>(settings.upright->world_axis.normalized()) : std::nullopt;
  // Gradient restricted to the allowed tangent directions (translations, and rotation about the local yaw axis).
  auto project = [](se3::Tangent g, const std::optional<Eigen::Vector3d>& u) {
    if (u) g.tail<3>() = u->dot(g.tail<3>()) * *u;
    return g;
  };

  constexpr bool kHasJacobian = descriptor::DescriptorFieldWithJacobian<Field>;
  bool use_lm = kHasJacobian;
  if (settings.method == Method::kLbfgs) use_lm = false;
  if (settings.method == Method::kLevenbergMarquardt && !kHasJacobian)
    detail::fail("optimize: Method::kLevenbergMarquardt needs a field with per-query Jacobians");

  Eigen::Vector3d center;
  double scale = 0.0;
  if constexpr (descriptor::ShapeWithExtent<typename Field::Shape>) {
    center = shape.center();
    scale = shape.scale();
  }
  if (settings.start_center) center = *settings.start_center;
  if (settings.start_scale) scale = *settings.start_scale;
  if (num_random > 0) {
    if constexpr (!descriptor::ShapeWithExtent<typename Field::Shape>) {
      if (!settings.start_center || !settings.start_scale)
        detail::fail("optimize: this field's Shape has no centre/scale; set start_center and start_scale");
    }
    detail::require_finite(center, "optimize: start_center");
    if (!(scale > 0.0) || !std::isfinite(scale)) detail::fail("optimize: start_scale must be finite and > 0");
  }

  OptimizeResult result;
  const double time_limit = settings.time_limit_s;
  auto out_of_time = [&] { return std::chrono::duration<double>(Clock::now() - t0).count() > time_limit; };
  bool timed_out = false;

  // ---- problems: all queries, and a farthest-point subset for the coarse stage
  const Eigen::Index m = local_points.cols();
  auto make_problem = [&](const std::vector<Eigen::Index>& idx, const Eigen::VectorXd& feature_weight) {
    detail_opt::Problem<Field> p{&field, &shape, Points(3, static_cast<Eigen::Index>(idx.size())),
                                 Features(dim, static_cast<Eigen::Index>(idx.size())), settings.loss,
                                 settings.l1_epsilon, feature_weight, {}, {}, {}, {}, {}, &result.query_evaluations};
    for (std::size_t k = 0; k < idx.size(); ++k) {
      p.local.col(static_cast<Eigen::Index>(k)) = local_points.col(idx[k]);
      p.target.col(static_cast<Eigen::Index>(k)) = target.col(idx[k]);
    }
    return p;
  };
  std::vector<Eigen::Index> all(static_cast<std::size_t>(m));
  std::iota(all.begin(), all.end(), Eigen::Index{0});
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(dim);
  Eigen::VectorXd coarse_weight = ones;
  if constexpr (requires { { field.coarse_feature_weights() } -> std::convertible_to<Eigen::VectorXd>; }) {
    coarse_weight = field.coarse_feature_weights();
  }
  if (settings.coarse_feature_weights.size() > 0) coarse_weight = settings.coarse_feature_weights;
  if (coarse_weight.size() != dim || !coarse_weight.allFinite() || (coarse_weight.array() < 0.0).any() ||
      !(coarse_weight.sum() > 0.0))
    detail::fail("optimize: coarse_feature_weights must be " + std::to_string(dim) +
                 " finite non-negative values, not all zero");
  const Eigen::VectorXd fine_weight = detail_opt::fine_feature_weights(field, settings);
  auto fine = make_problem(all, fine_weight);
  const bool use_coarse = settings.coarse_queries > 0 && settings.coarse_queries < m;
  const bool use_mid = settings.refine_queries > 0 && settings.refine_queries < m;
  // Seeded random subsets (the coarse one inside the refinement one): they sample the query volume like the whole
  // set (a farthest-point subset would pick the box's corners, far from the surface, where the fine features are
  // flat).
  Rng subset_rng(settings.seed ^ 0x9e3779b97f4a7c15ULL);
  std::vector<Eigen::Index> perm = all;
  std::shuffle(perm.begin(), perm.end(), subset_rng);
  auto prefix = [&](Eigen::Index count) {
    std::vector<Eigen::Index> idx(perm.begin(), perm.begin() + count);
    std::sort(idx.begin(), idx.end());
    return idx;
  };
  auto coarse = make_problem(use_coarse ? prefix(settings.coarse_queries) : all, coarse_weight);
  auto mid = make_problem(use_mid ? prefix(settings.refine_queries) : all, fine_weight);

  // ---- one iteration of the chosen method on one start; returns false when the start has stopped
  auto evaluate = [&](detail_opt::Problem<Field>& prob, detail_opt::StartState& st, const se3::Pose& T) {
    typename detail_opt::Problem<Field>::Eval e;
    if constexpr (kHasJacobian) {
      if (use_lm) e = prob.evaluate_gn(T);
      else e = prob.evaluate_gradient(T);
    } else {
      e = prob.evaluate_gradient(T);
    }
    if (st.yaw_axis_local) e.gradient = project(e.gradient, st.yaw_axis_local);
    return e;
  };
  auto begin = [&](detail_opt::Problem<Field>& prob, detail_opt::StartState& st) {
    const auto e = evaluate(prob, st, st.T);
    st.cost = e.cost;
    st.gradient = e.gradient;
    st.hessian = e.hessian;
    st.evaluated = true;
    st.converged = false;
    st.lambda = 1e-3;
    st.s_hist.clear();
    st.y_hist.clear();
  };
  auto step = [&](detail_opt::Problem<Field>& prob, detail_opt::StartState& st) -> bool {
    if (st.converged) return false;
    if (use_lm) {
      // Levenberg-Marquardt with Marquardt scaling; one field evaluation per call.
      const double diag_floor = 1e-12 * std::max(st.hessian.diagonal().maxCoeff(), 1e-300);
      se3::Matrix6 damped = st.hessian;
      for (int k = 0; k < 6; ++k) damped(k, k) += st.lambda * std::max(st.hessian(k, k), diag_floor) + diag_floor;
      se3::Tangent xi;
      if (st.yaw_axis_local) {
        // Reduced 4-DOF system in the basis B = [I 0; 0 u]: (B^T H B + damping) y = -B^T g, xi = B y.
        const Eigen::Vector3d& u = *st.yaw_axis_local;
        Eigen::Matrix<double, 6, 4> B = Eigen::Matrix<double, 6, 4>::Zero();
        B.topLeftCorner<3, 3>().setIdentity();
        B.block<3, 1>(3, 3) = u;
        Eigen::Matrix4d H4 = B.transpose() * st.hessian * B;
        const double floor4 = 1e-12 * std::max(H4.diagonal().maxCoeff(), 1e-300);
        for (int k = 0; k < 4; ++k) H4(k, k) += st.lambda * std::max(H4(k, k), floor4) + floor4;
        xi = B * H4.ldlt().solve(-(B.transpose() * st.gradient));
      } else {
        xi = damped.ldlt().solve(-st.gradient);
      }
      if (!xi.allFinite()) { st.converged = true; return false; }
      xi = detail_opt::bounded_step(xi, settings);
      const se3::Pose T_new = st.T * se3::exp(xi);
      const auto e = evaluate(prob, st, T_new);
      if (e.cost < st.cost) {
        const double decrease = st.cost - e.cost;
        st.T = T_new;
        st.cost = e.cost;
        st.gradient = e.gradient;
        st.hessian = e.hessian;
        st.lambda = std::max(st.lambda / 3.0, 1e-9);
        if (xi.norm() < settings.step_tolerance || decrease <= settings.cost_tolerance * e.cost ||
            e.cost < 1e-300)
          st.converged = true;
      } else {
        st.lambda *= 4.0;
        if (st.lambda > 1e8 || xi.norm() < settings.step_tolerance) st.converged = true;
      }
      return !st.converged;
    }
    // L-BFGS (memory 6) with Armijo backtracking; the tangent spaces of nearby iterates are identified.
    se3::Tangent q = st.gradient;
    const std::size_t h = st.s_hist.size();
    std::vector<double> alpha(h);
    for (std::size_t k = h; k-- > 0;) {
      alpha[k] = st.s_hist[k].dot(q) / st.y_hist[k].dot(st.s_hist[k]);
      q -= alpha[k] * st.y_hist[k];
    }
    if (h > 0) q *= st.s_hist.back().dot(st.y_hist.back()) / st.y_hist.back().squaredNorm();
    else q *= 0.01 * std::max(1.0, scale) / std::max(st.gradient.norm(), 1e-300);  // a first step of ~1 cm / 0.01 rad
    for (std::size_t k = 0; k < h; ++k) {
      const double beta = st.y_hist[k].dot(q) / st.y_hist[k].dot(st.s_hist[k]);
      q += (alpha[k] - beta) * st.s_hist[k];
    }
    se3::Tangent dir = detail_opt::bounded_step(-q, settings);
    double slope = dir.dot(st.gradient);
    if (!(slope < 0.0)) { dir = -st.gradient * (0.01 / std::max(st.gradient.norm(), 1e-300)); slope = dir.dot(st.gradient); st.s_hist.clear(); st.y_hist.clear(); }
    double t = 1.0;
    for (int ls = 0; ls < 20; ++ls) {
      const se3::Tangent xi = t * dir;
      const se3::Pose T_new = st.T * se3::exp(xi);
      const auto e = evaluate(prob, st, T_new);
      if (e.cost <= st.cost + 1e-4 * t * slope) {
        const double decrease = st.cost - e.cost;
        const se3::Tangent y = e.gradient - st.gradient;
        if (y.dot(xi) > 1e-16) {
          st.s_hist.push_back(xi);
          st.y_hist.push_back(y);
          if (st.s_hist.size() > 6) { st.s_hist.erase(st.s_hist.begin()); st.y_hist.erase(st.y_hist.begin()); }
        }
        st.T = T_new;
        st.cost = e.cost;
        st.gradient = e.gradient;
        if (xi.norm() < settings.step_tolerance || decrease <= settings.cost_tolerance * e.cost) st.converged = true;
        return !st.converged;
      }
      t *= 0.5;
    }
    st.converged = true;  // no decrease along a descent direction: at a minimum to rounding
    return false;
  };

  // ---- starts
  Rng rng(settings.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<detail_opt::StartState> states;
  // The allowed rotation direction of a start in its local tangent: R^T a (yaw only), or none (fixed yaw).
  auto rotation_axis_local = [&](const se3::Pose& T) -> Eigen::Vector3d {
    if (settings.upright->fixed_yaw) return Eigen::Vector3d::Zero();
    return T.linear().transpose() * *up_axis;
  };
  if (warm_start) {
    states.push_back({});
    states.back().T = *warm_start;
    if (up_axis) states.back().yaw_axis_local = rotation_axis_local(*warm_start);
    result.starts.push_back({});
    result.starts.back().initial_pose = *warm_start;
    result.starts.back().warm = true;
  }
  std::optional<Eigen::Vector3d> center_local;
  if constexpr (descriptor::FieldWithCenterHint<Field> && descriptor::ShapeWithExtent<typename Field::Shape>) {
    if (num_random > 0 && settings.use_center_hint) center_local = field.locate_center(shape, local_points, target);
  }
  auto random_start = [&] {
    const Eigen::Matrix3d R =
        up_axis ? (settings.upright->fixed_yaw
                       ? settings.upright->reference
                       : Eigen::Matrix3d(Eigen::AngleAxisd(2.0 * std::numbers::pi * unit(rng), *up_axis).toRotationMatrix() *
                                         settings.upright->reference))
                : so3::random_rotation(rng);
    Eigen::Vector3d t;
    if (center_local) {
      t = center - R * *center_local;  // T c_local = c: the start puts the queries where the target says
    } else {
      Eigen::Vector3d dir(normal(rng), normal(rng), normal(rng));
      dir.normalize();
      t = center + dir * (settings.start_translation_radius * scale * std::cbrt(unit(rng)));
    }
    return se3::make_pose(R, t);
  };
  for (int k = 0; k < num_random; ++k) {
    // Screening costs start_candidates evaluations per start: honour the clock here too (keeping one start).
    if (k > 0 && out_of_time()) { timed_out = true; break; }
    se3::Pose T = random_start();
    if (settings.start_candidates > 1 && settings.coarse_iterations > 0) {
      double best = coarse.evaluate_cost(T);
      for (int c = 1; c < settings.start_candidates; ++c) {
        const se3::Pose candidate = random_start();
        const double cost = coarse.evaluate_cost(candidate);
        if (cost < best) best = cost, T = candidate;
      }
    }
    states.push_back({});
    states.back().T = T;
    if (up_axis) states.back().yaw_axis_local = rotation_axis_local(T);
    result.starts.push_back({});
    result.starts.back().initial_pose = T;
  }
  for (const auto& T : settings.seed_starts) {
    states.push_back({});
    states.back().T = T;
    if (up_axis) states.back().yaw_axis_local = rotation_axis_local(T);
    result.starts.push_back({});
    result.starts.back().initial_pose = T;
    result.starts.back().seeded = true;
  }
  const int n_starts = static_cast<int>(states.size());
  const int n_seeded = static_cast<int>(settings.seed_starts.size());
  // The warm start and the seed starts skip pruning and are always refined.
  auto kept = [&](int s) { return result.starts[static_cast<std::size_t>(s)].warm || result.starts[static_cast<std::size_t>(s)].seeded; };

  // ---- coarse stage (lock-step, halving halfway)
  std::vector<int> alive(static_cast<std::size_t>(n_starts));
  std::iota(alive.begin(), alive.end(), 0);
  const bool run_coarse = settings.coarse_iterations > 0 && n_starts - n_seeded > (warm_start ? 1 : 0);
  if (run_coarse) {
    for (int s : alive) {
      if (result.starts[static_cast<std::size_t>(s)].seeded) continue;  // no coarse stage: see seed_starts
      begin(coarse, states[s]);
      if (out_of_time()) { timed_out = true; break; }
    }
    const int half = settings.coarse_iterations / 2;
    for (int it = 0; it < settings.coarse_iterations && !timed_out; ++it) {
      if (it == half && static_cast<int>(alive.size()) - n_seeded > settings.refine_starts) {
        std::vector<int> order;
        for (int s : alive) if (!result.starts[static_cast<std::size_t>(s)].seeded) order.push_back(s);
        std::sort(order.begin(), order.end(), [&](int a, int b) { return states[a].cost < states[b].cost; });
        const int keep = std::max<int>(settings.refine_starts, static_cast<int>(order.size() + 1) / 2);
        alive.clear();
        for (int s = n_starts - n_seeded; s < n_starts; ++s) alive.push_back(s);
        for (int k = 0; k < static_cast<int>(order.size()); ++k) {
          if (k < keep || result.starts[order[k]].warm) alive.push_back(order[k]);
          else result.starts[order[k]].pruned = true;
        }
      }
      bool any = false;
      for (int s : alive) {
        if (!states[s].evaluated) continue;
        if (step(coarse, states[s])) any = true;
        ++result.starts[s].iterations;
        if (out_of_time()) { timed_out = true; break; }
      }
      if (!any) break;
    }
    for (int s = 0; s < n_starts; ++s)
      if (states[s].evaluated) result.starts[s].coarse_cost = states[s].cost;
  }

  // ---- fine stage on all queries for the best starts
  std::vector<int> order = alive;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const bool wa = kept(a), wb = kept(b);
    if (wa != wb) return wa;  // the warm start and the seed starts first
    if (wa) return a < b;     // in the order given
    return states[a].cost < states[b].cost;
  });
  const int refine_wanted = settings.refine_starts + (warm_start && n_starts > 1 ? 1 : 0) + n_seeded;
  if (settings.refine_separation > 0.0) {
    std::vector<int> distinct;
    for (int s : order) {
      if (static_cast<int>(distinct.size()) >= refine_wanted) break;
      bool near = false;
      for (int d : distinct) {
        const auto gap = se3::distance(states[s].T, states[d].T);
        if (gap.translation < settings.refine_separation && gap.rotation < settings.refine_separation_rad) near = true;
      }
      if (!near || kept(s)) distinct.push_back(s);
    }
    order = std::move(distinct);
  }
  const int n_refine = std::min<int>(static_cast<int>(order.size()), refine_wanted);
  for (int k = 0; k < n_refine; ++k) {
    const int s = order[k];
    auto& st = states[s];
    auto& stats = result.starts[s];
    // Out of time already: only the cost on all queries is still needed (features only, no Jacobians).
    const bool late = timed_out;
    if (late) {
      st.cost = fine.evaluate_cost(st.T);
      st.converged = false;
    } else {
      begin(mid, st);
    }
    stats.refined = true;
    if (!timed_out) {
      for (int it = 0; it < settings.max_iterations; ++it) {
        const bool more = step(mid, st);
        ++stats.iterations;
        if (!more) break;
        if (out_of_time()) { timed_out = true; break; }
      }
    }
    bool converged = st.converged;
    if (use_mid && settings.polish_iterations > 0 && !timed_out) {
      begin(fine, st);
      for (int it = 0; it < settings.polish_iterations; ++it) {
        const bool more = step(fine, st);
        ++stats.iterations;
        if (!more) break;
        if (out_of_time()) { timed_out = true; break; }
      }
    } else if (use_mid && !late) {
      st.cost = fine.evaluate_cost(st.T);  // the cost on all queries, features only
    }
    stats.final_cost = st.cost;
    stats.final_pose = st.T;
    stats.converged = converged;
    if (st.cost < result.cost) {
      result.cost = st.cost;
      result.world_T_local = st.T;
      result.best_start = s;
    }
    if (timed_out) break;
  }
  for (const auto& s : result.starts) result.iterations += s.iterations;
  const auto& best = result.starts[static_cast<std::size_t>(result.best_start)];
  result.status = timed_out ? OptimizeStatus::kTimeLimit
                  : best.converged ? OptimizeStatus::kConverged
                                   : OptimizeStatus::kIterationLimit;
  result.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  result.message = std::string(to_string(result.status)) + ": cost " + std::to_string(result.cost) + " from start " +
                   std::to_string(result.best_start) + " of " + std::to_string(n_starts) + " (" +
                   (use_lm ? "Levenberg-Marquardt" : "L-BFGS") + ")";
  return result;
}

/// costs[i] = the cost optimize() reports for poses[i] (StartStatistics::final_cost): the mean loss over all queries
/// with the fine stage's feature weights. Features only, no Jacobians; for ranking candidate poses by the optimizer's
/// own measure without optimizing them.
template <descriptor::DescriptorField Field>
std::vector<double> evaluate_costs(const Field& field, const typename Field::Shape& shape, const Points& local_points,
                                   const Features& target, const OptimizeSettings& settings,
                                   const std::vector<se3::Pose>& poses) {
  if (local_points.cols() == 0) detail::fail("evaluate_costs: query point set is empty");
  detail::require_finite(local_points, "evaluate_costs: local_points");
  const Eigen::Index dim = static_cast<Eigen::Index>(field.feature_dim());
  if (target.rows() != dim || target.cols() != local_points.cols())
    detail::fail("evaluate_costs: target must be " + std::to_string(dim) + " x " + std::to_string(local_points.cols()) +
                 ", got " + std::to_string(target.rows()) + " x " + std::to_string(target.cols()));
  detail::require_finite(target, "evaluate_costs: target");
  if (settings.loss == Loss::kL1 && !(settings.l1_epsilon > 0.0)) detail::fail("evaluate_costs: l1_epsilon must be > 0");
  long long evaluations = 0;
  detail_opt::Problem<Field> problem{&field, &shape, local_points, target, settings.loss, settings.l1_epsilon,
                                     detail_opt::fine_feature_weights(field, settings), {}, {}, {}, {}, {},
                                     &evaluations};
  std::vector<double> costs;
  costs.reserve(poses.size());
  for (const auto& T : poses) {
    se3::require_pose(T, "evaluate_costs: pose");
    costs.push_back(problem.evaluate_cost(T));
  }
  return costs;
}

}  // namespace nodtamp::optimize
