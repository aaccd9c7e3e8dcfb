#pragma once
/// @file field_jacobian.hpp
/// Optional refinements of DescriptorField that a pose optimizer can use when a field offers them:
/// - DescriptorFieldWithJacobian: the full per-query Jacobian d f(x_i) / d x_i (D x 3) after a forward, which lets
///   NDF-OPTIMIZE take Gauss-Newton / Levenberg-Marquardt steps (a handful of iterations) instead of first-order
///   steps. Cheap for small D (the analytic field), pointless for a 2000-wide neural descriptor.
/// - ShapeWithExtent: an encoded shape that knows the centre and size of its cloud, so the optimizer can draw
///   start translations "around the cloud" without being told where it is.
/// - FieldWithCenterHint: the field can say where the cloud's centre lies relative to the queries.
/// - FieldWithSelectiveForward: the field can compute only some feature rows, and features without Jacobians
///   (the coarse stage and the cost-only evaluations of NDF-OPTIMIZE).
/// - FieldWithGaussNewtonBlocks: the field gives the per-query Gauss-Newton products J_i^T u and J_i^T W J_i
///   without writing out the D x 3M Jacobian (for a wide descriptor, forming J in double costs more than using it).

#include <Eigen/Core>
#include <concepts>
#include <optional>

#include "nodtamp/descriptor/descriptor_field.hpp"

namespace nodtamp::descriptor {

template <class F>
concept DescriptorFieldWithJacobian =
    DescriptorField<F> && requires(const F& field, const typename F::Workspace& workspace) {
      // D x 3M matrix for the most recent forward on this workspace: columns 3i..3i+2 are d f(x_i) / d x_i.
      { field.jacobian(workspace) } -> std::convertible_to<const Eigen::MatrixXd&>;
    };

template <class S>
concept ShapeWithExtent = requires(const S& shape) {
  // A world-frame centre of the cloud (e.g. its mean).
  { shape.center() } -> std::convertible_to<Eigen::Vector3d>;
  // A length that says how large the cloud is (e.g. its RMS radius about center()), > 0.
  { shape.scale() } -> std::convertible_to<double>;
};

template <class F>
concept FieldWithCenterHint = DescriptorField<F> && requires(const F& field, const typename F::Shape& shape,
                                                             const Points& local_points, const Features& target) {
  // The cloud's reference centre (ShapeWithExtent::center) in the local frame of a query set, as implied by the
  // target features, if the field can tell: then start translations follow from start rotations.
  { field.locate_center(shape, local_points, target) } -> std::convertible_to<std::optional<Eigen::Vector3d>>;
};

template <class F>
concept FieldWithSelectiveForward =
    DescriptorFieldWithJacobian<F> &&
    requires(const F& field, const typename F::Shape& shape, const Points& queries, Features& features,
             typename F::Workspace& workspace, const Eigen::VectorXd& row_weights, bool jacobians) {
      // forward for the feature rows with row_weights(k) != 0 (a field may compute more rows; rows it skips are 0);
      // with jacobians = true, jacobian(workspace) is valid afterwards (0 in skipped rows), else it need not be.
      { field.forward_selected(shape, queries, features, workspace, row_weights, jacobians) } -> std::same_as<void>;
    };

template <class F>
concept FieldWithGaussNewtonBlocks =
    DescriptorFieldWithJacobian<F> &&
    requires(const F& field, const typename F::Workspace& workspace, Eigen::Index query, const Eigen::VectorXd& upstream,
             const Eigen::VectorXd& weight, Eigen::Vector3d& gradient, Eigen::Matrix3d& hessian) {
      // For query `query` of the most recent forward on this workspace, with J_i = d f(x_i) / d x_i (D x 3) and
      // upstream, weight of length D: gradient = J_i^T upstream, hessian = J_i^T diag(weight) J_i. Equal to the
      // products with jacobian(workspace)'s block up to the field's arithmetic precision.
      { field.gauss_newton_block(workspace, query, upstream, weight, gradient, hessian) } -> std::same_as<void>;
    };

}  // namespace nodtamp::descriptor
