#pragma once
/// @file descriptor_field_conformance.hpp
/// Conformance suite for descriptor::DescriptorField (descriptor/descriptor_field.hpp), run on a user's field in one
/// line, from any test framework:
///   const auto report = nodtamp::testing::check_descriptor_field(field, cloud, queries);
///   EXPECT_TRUE(report.passed()) << report.summary();
///
/// With F(X | P) = forward(encode(P), X) (D x M, column i = f(x_i | P)) and err(A, B) = max|A - B| / max|B| the
/// relative error, what the suite tests (check names in brackets):
/// - [field.encode], [field.forward]: encode(cloud) and forward(shape, X) do not throw (the other checks need them).
/// - [field.feature_dim]: forward writes feature_dim() x M features; [field.features_finite]: all finite.
/// - [field.invariance]: err(F(M X | M P), F(X | P)) <= invariance_tolerance for `motions` random rigid motions M
///   (uniform rotation, translation uniform in [-motion_translation, motion_translation]^3).
///   [field.query_sensitivity] (with require_query_sensitivity): err(F(M X | P), F(X | P)) > 10 invariance_tolerance
///   for those motions, i.e. the features do depend on where the queries are, so that the invariance check can fail
///   for these inputs (a failure here is about the inputs or a constant field).
/// - [field.backward_size]: backward writes 3 x M; [field.backward]: for a random upstream U (D x M, N(0, 1)),
///     backward(U)(k, i) = sum_d U(d, i) (f_d(x_i + h e_k) - f_d(x_i - h e_k)) / 2h   (= (df(x_i)/dx_i)^T u_i)
///   on the first gradient_queries queries, within gradient_tolerance in err.
/// - [field.encode_empty], [field.encode_nan], [field.encode_inf]: encode throws nodtamp::InvalidArgument for a
///   3 x 0 cloud and for the given cloud with one coordinate NaN, or +infinity.
/// - [field.threads]: forward and backward on settings.threads threads at once, one Workspace each, on the same
///   const field and Shape, equal the single-threaded results within thread_tolerance (err; 0 = bit for bit).
/// - [field.jacobian], only for descriptor::DescriptorFieldWithJacobian: jacobian(ws) is D x 3M and
///   J_i^T u_i = backward(U)_i within gradient_tolerance.
/// - [field.extent], only when the Shape models descriptor::ShapeWithExtent: scale() is finite and > 0, center()
///   finite, and they move with the cloud: center(M P) = M center(P), scale(M P) = scale(P) (relative tolerance
///   invariance_tolerance).
///
/// What the user passes: the field, a world-frame cloud the field accepts (3 x N, finite, enough points) and query
/// points (3 x M, finite) where the features vary (near the cloud). What the suite needs of the field: the concept
/// only. Tolerances: the defaults suit a double-precision field; a float32 network needs looser ones (e.g.
/// invariance 1e-4, step 1e-4 m, gradient 2e-2).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/field_jacobian.hpp"
#include "nodtamp/se3/se3.hpp"
#include "nodtamp/testing/conformance_report.hpp"
#include "nodtamp/testing/robot_conformance.hpp"

namespace nodtamp::testing {

struct DescriptorFieldConformanceSettings {
  std::uint64_t seed = 0;               ///< seeds the rigid motions and the upstream gradients
  int motions = 3;                      ///< random rigid motions for the invariance check
  double motion_translation = 0.5;      ///< translations uniform in [-t, t]^3 (metres)
  double invariance_tolerance = 1e-6;   ///< err(F(M X | M P), F(X | P)) bound
  bool require_query_sensitivity = true;  ///< fail when moving only the queries leaves the features unchanged
  double step = 1e-5;                   ///< central-difference step h (metres)
  double gradient_tolerance = 1e-4;     ///< err(backward, finite differences) bound
  int gradient_queries = 20;            ///< how many of the queries (the first ones) the gradient checks use
  int threads = 3;                      ///< threads of the concurrency check; 1 skips it
  double thread_tolerance = 0.0;        ///< err bound between threaded and single-threaded results
};

/// Throws InvalidArgument naming the field unless the settings are usable.
inline void validate(const DescriptorFieldConformanceSettings& s) {
  if (s.motions < 1) detail::fail("DescriptorFieldConformanceSettings.motions must be >= 1");
  if (!(s.motion_translation >= 0.0) || !std::isfinite(s.motion_translation))
    detail::fail("DescriptorFieldConformanceSettings.motion_translation must be finite and >= 0");
  if (!(s.invariance_tolerance > 0.0)) detail::fail("DescriptorFieldConformanceSettings.invariance_tolerance must be > 0");
  if (!(s.step > 0.0) || !std::isfinite(s.step)) detail::fail("DescriptorFieldConformanceSettings.step must be finite and > 0");
  if (!(s.gradient_tolerance > 0.0)) detail::fail("DescriptorFieldConformanceSettings.gradient_tolerance must be > 0");
  if (s.gradient_queries < 1) detail::fail("DescriptorFieldConformanceSettings.gradient_queries must be >= 1");
  if (s.threads < 1 || s.threads > 64) detail::fail("DescriptorFieldConformanceSettings.threads must lie in [1, 64]");
  if (!(s.thread_tolerance >= 0.0)) detail::fail("DescriptorFieldConformanceSettings.thread_tolerance must be >= 0");
}

namespace conformance_detail {

/// err(a, b) = max|a - b| / max|b| (max|a - b| when b is 0); infinity for different shapes or non-finite values.
inline double relative_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return std::numeric_limits<double>::infinity();
  if (a.size() == 0) return 0.0;
  const double diff = (a - b).cwiseAbs().maxCoeff();
  const double scale = b.cwiseAbs().maxCoeff();
  if (!std::isfinite(diff) || !std::isfinite(scale)) return std::numeric_limits<double>::infinity();
  return scale > 0.0 ? diff / scale : diff;
}

}  // namespace conformance_detail

/// Runs the DescriptorField checks (see the file comment) on `field` with the world-frame `cloud` and `queries`.
/// Throws InvalidArgument for bad settings or for an empty or non-finite cloud or query set (the caller's
/// mistake); a field that does not conform, or throws where it must not, is reported.
template <descriptor::DescriptorField F>
ConformanceReport check_descriptor_field(const F& field, const descriptor::Points& cloud,
                                         const descriptor::Points& queries,
                                         const DescriptorFieldConformanceSettings& settings = {}) {
  using descriptor::Features;
  using descriptor::Points;
  using Shape = typename F::Shape;
  using Workspace = typename F::Workspace;
  namespace cd = conformance_detail;
  validate(settings);
  if (cloud.cols() == 0) detail::fail("check_descriptor_field: the cloud is empty");
  detail::require_finite(cloud, "check_descriptor_field cloud");
  if (queries.cols() == 0) detail::fail("check_descriptor_field: there are no queries");
  detail::require_finite(queries, "check_descriptor_field queries");

  ConformanceReport report;
  report.subject = "DescriptorField";
  const Eigen::Index m = queries.cols();
  Eigen::Index dim = 0;
  std::optional<Shape> encoded;  // Shape need not be default-constructible
  Features reference;
  // ---- encode and forward --------------------------------------------------------------------------------
  cd::guarded(report, "field.encode", [&] {
    dim = static_cast<Eigen::Index>(field.feature_dim());
    encoded.emplace(field.encode(cloud));
  });
  if (!encoded) {
    report.note("encode(cloud) failed: the other checks did not run");
    return report;
  }
  const Shape& shape = *encoded;
  cd::guarded(report, "field.forward", [&] {
    Workspace ws;
    field.forward(shape, queries, reference, ws);
  });
  const bool sized = report.expect(reference.rows() == dim && reference.cols() == m, "field.feature_dim", [&] {
    return "forward wrote " + std::to_string(reference.rows()) + " x " + std::to_string(reference.cols()) +
           " features for " + std::to_string(m) + " queries; feature_dim() = " + std::to_string(dim);
  });
  if (!sized) {
    report.note("forward's features have the wrong size: the other checks did not run");
    return report;
  }
  report.expect(reference.allFinite(), "field.features_finite", [&] {
    Eigen::Index bad = 0;
    while (bad < m && reference.col(bad).allFinite()) ++bad;
    return "features of query " + std::to_string(bad) + " at " + cd::format(queries.col(bad)) + " are not finite";
  });

  // ---- invariance under rigid motions of cloud and queries ----------------------------------------------------
  Rng rng(settings.seed);
  const Eigen::Vector3d t = Eigen::Vector3d::Constant(settings.motion_translation);
  std::optional<Shape> first_moved;  // the first motion's shape, reused by field.extent (encode can be costly)
  se3::Pose first_motion = se3::Pose::Identity();
  for (int k = 0; k < settings.motions; ++k) {
    const se3::Pose motion = se3::random_pose(rng, Eigen::Vector3d(-t), t);
    cd::guarded(report, "field.invariance", [&] {
      const Points moved_cloud = motion * cloud, moved_queries = motion * queries;
      const Shape moved = field.encode(moved_cloud);
      if (k == 0) {
        first_moved.emplace(moved);
        first_motion = motion;
      }
      Workspace ws;
      Features features;
      field.forward(moved, moved_queries, features, ws);
      const double error = cd::relative_error(features, reference);
      report.expect(error <= settings.invariance_tolerance, "field.invariance", [&] {
        return "motion " + std::to_string(k) + " (rotation angle " +
               cd::format(Eigen::AngleAxisd(motion.linear()).angle()) + " rad, translation " +
               cd::format(motion.translation()) + "): err(F(M X | M P), F(X | P)) = " + cd::format(error) + " > " +
               cd::format(settings.invariance_tolerance);
      });
      if (settings.require_query_sensitivity) {
        Features queries_only;
        field.forward(shape, moved_queries, queries_only, ws);
        const double change = cd::relative_error(queries_only, reference);
        report.expect(change > 10.0 * settings.invariance_tolerance, "field.query_sensitivity", [&] {
          return "motion " + std::to_string(k) + ": moving only the queries changes the features by err " +
                 cd::format(change) + ", not more than 10 x invariance_tolerance: the invariance check cannot fail " +
                 "for these inputs (use queries near the cloud), or the field ignores its queries";
        });
      }
    });
  }

  // ---- backward against central differences ------------------------------------------------------------------
  const Eigen::Index g = std::min<Eigen::Index>(m, settings.gradient_queries);
  const Points grad_queries = queries.leftCols(g);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Features upstream = Features::NullaryExpr(dim, g, [&] { return normal(rng); });
  Points gradient;
  cd::guarded(report, "field.backward", [&] {
    Workspace ws;
    Features features;
    field.forward(shape, grad_queries, features, ws);
    field.backward(shape, ws, upstream, gradient);
    const bool grad_sized = report.expect(gradient.rows() == 3 && gradient.cols() == g, "field.backward_size", [&] {
      return "backward wrote " + std::to_string(gradient.rows()) + " x " + std::to_string(gradient.cols()) +
             " for " + std::to_string(g) + " queries; expected 3 x " + std::to_string(g);
    });
    if (!grad_sized) return;
    Points numeric(3, g);
    Workspace fd;
    for (int k = 0; k < 3; ++k) {
      Points plus = grad_queries, minus = grad_queries;
      plus.row(k).array() += settings.step;
      minus.row(k).array() -= settings.step;
      Features fp, fm;
      field.forward(shape, plus, fp, fd);
      field.forward(shape, minus, fm, fd);
      numeric.row(k) = (fp - fm).cwiseProduct(upstream).colwise().sum() / (2.0 * settings.step);
    }
    const double error = cd::relative_error(gradient, numeric);
    report.expect(error <= settings.gradient_tolerance, "field.backward", [&] {
      Eigen::Index worst = 0;
      (gradient - numeric).colwise().norm().maxCoeff(&worst);
      return "err(backward(U), central differences of U . forward) = " + cd::format(error) + " > " +
             cd::format(settings.gradient_tolerance) + " (h = " + cd::format(settings.step) + "); worst query " +
             std::to_string(worst) + ": backward " + cd::format(gradient.col(worst)) + ", finite differences " +
             cd::format(numeric.col(worst));
    });
    // ---- optional: the per-query Jacobian ------------------------------------------------------------------
    if constexpr (descriptor::DescriptorFieldWithJacobian<F>) {
      const Eigen::MatrixXd& jacobian = field.jacobian(ws);
      const bool jac_sized = report.expect(jacobian.rows() == dim && jacobian.cols() == 3 * g, "field.jacobian", [&] {
        return "jacobian(ws) is " + std::to_string(jacobian.rows()) + " x " + std::to_string(jacobian.cols()) +
               ", expected " + std::to_string(dim) + " x " + std::to_string(3 * g);
      });
      if (jac_sized) {
        Points jt_u(3, g);
        for (Eigen::Index i = 0; i < g; ++i) jt_u.col(i) = jacobian.middleCols(3 * i, 3).transpose() * upstream.col(i);
        const double jac_error = cd::relative_error(jt_u, gradient);
        report.expect(jac_error <= settings.gradient_tolerance, "field.jacobian", [&] {
          return "err(J_i^T u_i, backward(U)_i) = " + cd::format(jac_error) + " > " + cd::format(settings.gradient_tolerance);
        });
      }
    }
  });
  if constexpr (!descriptor::DescriptorFieldWithJacobian<F>)
    report.note("not a descriptor::DescriptorFieldWithJacobian: field.jacobian not checked");

  // ---- optional: the shape's extent ------------------------------------------------------------------------
  if constexpr (descriptor::ShapeWithExtent<Shape>) {
    cd::guarded(report, "field.extent", [&] {
      const Eigen::Vector3d center = shape.center();
      const double scale = shape.scale();
      report.expect(center.allFinite() && std::isfinite(scale) && scale > 0.0, "field.extent", [&] {
        return "center() = " + cd::format(center) + ", scale() = " + cd::format(scale) + ": need finite, scale > 0";
      });
      if (!first_moved) return;  // encoding the moved cloud failed: field.invariance said so
      const se3::Pose& motion = first_motion;
      const Shape& moved = *first_moved;
      const double length = std::max(1.0, scale);
      const double center_error = (Eigen::Vector3d(moved.center()) - motion * center).norm() / length;
      const double scale_error = std::abs(moved.scale() - scale) / std::max(scale, 1e-300);
      report.expect(center_error <= settings.invariance_tolerance && scale_error <= settings.invariance_tolerance,
                    "field.extent", [&] {
                      return "after a rigid motion M of the cloud, center() is " + cd::format(Eigen::Vector3d(moved.center())) +
                             " (M center = " + cd::format(Eigen::Vector3d(motion * center)) + ") and scale() " +
                             cd::format(moved.scale()) + " (was " + cd::format(scale) + ")";
                    });
    });
  } else {
    report.note("the Shape is not a descriptor::ShapeWithExtent: field.extent not checked");
  }

  // ---- bad clouds must throw InvalidArgument ---------------------------------------------------------------
  const auto expect_invalid = [&](const Points& bad, const char* check, const char* what) {
    std::string outcome;
    try {
      (void)field.encode(bad);
      outcome = "returned normally";
    } catch (const InvalidArgument&) {
      outcome.clear();
    } catch (...) {
      outcome = "threw something other than nodtamp::InvalidArgument: " + cd::describe(std::current_exception());
    }
    report.expect(outcome.empty(), check, [&] { return std::string("encode(") + what + ") " + outcome; });
  };
  expect_invalid(Points(3, 0), "field.encode_empty", "an empty 3 x 0 cloud");
  Points nan_cloud = cloud;
  nan_cloud(1, nan_cloud.cols() / 2) = std::numeric_limits<double>::quiet_NaN();
  expect_invalid(nan_cloud, "field.encode_nan", "the cloud with one coordinate NaN");
  Points inf_cloud = cloud;
  inf_cloud(2, inf_cloud.cols() / 3) = std::numeric_limits<double>::infinity();
  expect_invalid(inf_cloud, "field.encode_inf", "the cloud with one coordinate +infinity");

  // ---- several threads, one Workspace each -------------------------------------------------------------------
  if (settings.threads > 1 && gradient.rows() == 3 && gradient.cols() == g) {
    cd::guarded(report, "field.threads", [&] {
      const auto threads = static_cast<std::size_t>(settings.threads);
      std::vector<Features> features(threads);
      std::vector<Points> gradients(threads);
      const auto errors = cd::run_concurrently(settings.threads, [&](int thread) {
        Workspace ws;
        Features scratch;
        const auto ti = static_cast<std::size_t>(thread);
        // Alternate the order so that forwards of one thread overlap backwards of another.
        if (thread % 2 == 0) {
          field.forward(shape, queries, features[ti], ws);
          field.forward(shape, grad_queries, scratch, ws);
          field.backward(shape, ws, upstream, gradients[ti]);
        } else {
          field.forward(shape, grad_queries, scratch, ws);
          field.backward(shape, ws, upstream, gradients[ti]);
          field.forward(shape, queries, features[ti], ws);
        }
      });
      for (std::size_t ti = 0; ti < threads; ++ti) {
        if (!report.expect(errors[ti].empty(), "field.threads", [&] { return "thread " + std::to_string(ti) + " " + errors[ti]; }))
          continue;
        const double f_error = cd::relative_error(features[ti], reference);
        const double g_error = cd::relative_error(gradients[ti], gradient);
        report.expect(f_error <= settings.thread_tolerance && g_error <= settings.thread_tolerance, "field.threads", [&] {
          return "on thread " + std::to_string(ti) + " of " + std::to_string(threads) + " forward differs by err " +
                 cd::format(f_error) + " and backward by " + cd::format(g_error) + " from one thread (tolerance " +
                 cd::format(settings.thread_tolerance) + ")";
        });
      }
    });
  }
  return report;
}

}  // namespace nodtamp::testing
