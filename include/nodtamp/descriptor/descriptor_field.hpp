#pragma once
/// @file descriptor_field.hpp
/// The descriptor-field concept: F(T | P), the features of query points X placed by a pose T, given an object
/// point cloud P (paper 3.1). Invariant to a rigid motion of both: F(R T | R P) = F(T | P).
///
/// Lifetimes and thread safety: `encode` returns a Shape that owns everything it needs (it does not refer to the
/// cloud passed in). A field and an encoded Shape are immutable; `forward` and `backward` are const and may be
/// called from several threads at once on the same field and Shape, each thread with its own Workspace.

#include <Eigen/Core>
#include <concepts>

namespace nodtamp::descriptor {

/// Point sets are 3 x N matrices of doubles, one column per point, in the world frame.
using Points = Eigen::Matrix3Xd;
/// Features are D x M matrices, one column of feature_dim() values per query point.
using Features = Eigen::MatrixXd;

template <class F>
concept DescriptorField = requires(const F& field, const Points& cloud, const typename F::Shape& shape,
                                   const Points& queries, Features& features, typename F::Workspace& workspace,
                                   const Features& upstream, Points& grad_queries) {
  // An encoded point cloud (a latent code, a spatial index...): made once per object, then read-only.
  typename F::Shape;
  // Per-call scratch memory (activations kept between forward and backward); one per thread.
  typename F::Workspace;
  // Encode a world-frame cloud (3 x N). Throws nodtamp::InvalidArgument for empty, too small or non-finite clouds.
  { field.encode(cloud) } -> std::same_as<typename F::Shape>;
  // Number of features per query point (D).
  { field.feature_dim() } -> std::convertible_to<Eigen::Index>;
  // features (D x M) = f(x_i | P) for each world-frame query x_i (columns of the 3 x M queries); keeps in
  // `workspace` what backward needs.
  { field.forward(shape, queries, features, workspace) } -> std::same_as<void>;
  // Vector-Jacobian product for the most recent forward on this workspace:
  // grad_queries(:, i) = (d f(x_i) / d x_i)^T upstream(:, i), a 3 x M matrix.
  { field.backward(shape, workspace, upstream, grad_queries) } -> std::same_as<void>;
};

}  // namespace nodtamp::descriptor
