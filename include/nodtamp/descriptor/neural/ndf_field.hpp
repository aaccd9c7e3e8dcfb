#pragma once
/// @file ndf_field.hpp
/// The neural descriptor field F(x | P) of Simeonov et al. as a descriptor::DescriptorField: encode a world-frame
/// cloud once (centre at its mean, x10, VN-PointNet -> latent), then descriptors of world-frame queries and their
/// vector-Jacobian product by hand-written backpropagation through the decoder, batched over queries.
///
/// Identity: forward(encode(P), X) = normalize(concat[a0 .. a6](10 (X - mean(P)))), and
/// backward gives grad_x sum_i <upstream_i, F(x_i | P)> with the x10 scaling and the centring included.
///
/// The decoder input a0 = [|p|^2, <p, z_n>, <z_n, z_dir_n>] is affine in (p, |p|^2) up to its constant last Z
/// entries, so fc_in(a0) = w_sq |p|^2 + (W_p z) p + const is folded at encode time: per query the decoder costs
/// 10 H x H products forward and 10 backward (no 1+2Z wide product). Those products run on simd::gemm: an AVX2+FMA
/// kernel chosen at run time where the CPU has it, so the default build (plain x86-64 flags) is not the slow one.

#include <Eigen/Core>
#include <nodtamp/common.hpp>
#include <nodtamp/descriptor/descriptor_field.hpp>
#include <nodtamp/descriptor/field_jacobian.hpp>
#include <nodtamp/descriptor/neural/vn_network.hpp>
#include <nodtamp/simd/gemm.hpp>

#include <array>
#include <cmath>
#include <filesystem>

namespace nodtamp::descriptor::neural {

/// F.normalize's epsilon: descriptor = raw / max(||raw||, 1e-12).
inline constexpr float kNormalizeEps = 1e-12f;

/// An encoded object: the latent code and the world-frame centre, plus decoder constants folded from them.
/// Models descriptor::ShapeWithExtent (center(), scale()), so NDF-OPTIMIZE draws its starts around the cloud.
struct NdfShape {
  Eigen::Vector3d world_center = Eigen::Vector3d::Zero();  // cloud mean (world frame), subtracted from queries
  double rms_radius = 0.1;  // RMS distance of the cloud's points from world_center (m); the start-spread scale
  MatrixXf latent;          // [Z, 3], row n = z_n (scaled-centred frame)
  VectorXf latent_self;     // [Z]: <z_n, z_dir_n>, z_dir = z_in(z): the constant tail of a0
  MatrixXf fc_in_position;  // [H, 3] = fc_in[:, 1:1+Z] * latent
  VectorXf fc_in_square;    // [H]    = fc_in[:, 0]
  VectorXf fc_in_constant;  // [H]    = fc_in[:, 1+Z:] * latent_self + bias

  Eigen::Vector3d center() const { return world_center; }
  double scale() const { return rms_radius; }
};

/// Decoder activations of the most recent forward (read by backward) and scratch; one per thread.
struct NdfWorkspace {
  Eigen::Matrix3Xf scaled;              // p = 10 (x - center), 3 x M
  MatrixXf raw;                         // [D, M] = concat[a0 .. a6]
  std::array<MatrixXf, kDecoderBlocks> hidden;  // h_b = fc_0(relu(x_b)) per block, [H, M]
  VectorXf norm;                        // max(||raw_i||, eps)
  bool normalized = true;               // whether the last forward returned normalized descriptors
  Eigen::Index queries = -1;            // query count of the last forward, -1 before any
  MatrixXf relu, grad, grad_x, grad_t, grad_s;  // scratch
  // NdfField::jacobian's cache: computed on first request after a forward (mutable: the concept reads the
  // Jacobian from a const Workspace, and a plain forward should not pay for it).
  mutable bool tangent_valid = false, jacobian_valid = false;
  mutable Eigen::MatrixXd jacobian;     // [D, 3M], columns 3i..3i+2 = d f(x_i) / d x_i
  mutable MatrixXf tangent;             // [D, 3M] raw-descriptor tangents, direction-major (column k M + i)
  mutable MatrixXf block_jacobian, weighted_block;  // [D, 3] scratch of query_jacobian and gauss_newton_block
  mutable VectorXf block_upstream, block_weight;    // [D]
  mutable MatrixXf tangent_relu, tangent_hidden;  // [H, 3M] scratch
  mutable MatrixXf tangent_mask;                  // [H, M] scratch
  MatrixXf latent_cache, fc_in_position_cache;  // the last forward's Shape::latent and fc_in_position
};

/// The NDF descriptor field (float32 inside, double at the interface).
class NdfField {
 public:
  using Shape = NdfShape;
  using Workspace = NdfWorkspace;

  explicit NdfField(NdfNetwork network) : net_(std::move(network)) {
    // Backward multiplies by W^T; explicit column-major copies of the transposes make those plain products.
    for (int b = 0; b < kDecoderBlocks; ++b) {
      const auto& blk = net_.weights().decoder_blocks[static_cast<std::size_t>(b)];
      fc_0_transposed_[static_cast<std::size_t>(b)] = blk.fc_0.transpose();
      fc_1_transposed_[static_cast<std::size_t>(b)] = blk.fc_1.transpose();
    }
  }
  /// Loads weights (a converted original checkpoint or our own); throws FileError for bad files.
  static NdfField load(const std::filesystem::path& weights) { return NdfField(NdfNetwork::load(weights)); }

  const NdfNetwork& network() const { return net_; }
  /// D = (1 + 2Z) + 6H.
  Eigen::Index feature_dim() const { return net_.descriptor_dim(); }

  /// Encodes a world-frame cloud (3 x N, N >= 20 for the kNN graph): centres it at its mean, latent = encoder(10 (P - mean)).
  /// The centring is the original's too (its pipeline subtracts the cloud mean before the network), so the latent of
  /// P equals the original network's latent of P - mean(P), and a query x is decoded as x - mean(P): to reproduce a
  /// result of the original, give the same world-frame cloud and queries, or an already centred cloud (mean zero,
  /// for which the centring changes nothing). The original's tensors are [N, 3]; the library's clouds are 3 x N:
  /// `Points cloud = points_n_by_3.transpose();` (the same for queries).
  /// Throws InvalidArgument for fewer than 20 points, non-finite coordinates, or a point more than
  /// kMaxCloudRadius from the mean.
  Shape encode(const Points& cloud) const {
    if (cloud.cols() == 0) nodtamp::detail::fail("NDF field: the point cloud is empty");
    nodtamp::detail::require_finite(cloud, "NDF field: point cloud");
    if (cloud.cols() < kNeighbours)
      nodtamp::detail::fail("NDF field: the point cloud has " + std::to_string(cloud.cols()) +
                            " points; the encoder's kNN graph needs at least " + std::to_string(kNeighbours));
    const Eigen::Vector3d center = cloud.rowwise().mean();
    detail::require_within(cloud, center, kMaxCloudRadius, "NDF field: point", "the cloud's mean",
                           ": are the points in metres?");
    const Points centred_d = cloud.colwise() - center;
    const double rms = std::sqrt(centred_d.colwise().squaredNorm().mean());
    const Eigen::Matrix3Xf centred = centred_d.cast<float>();
    // A degenerate cloud (all points equal) still encodes; its start-spread scale falls back to 1 mm.
    return shape_from_latent(net_.encode_latent(centred), center, rms > 1e-3 ? rms : 1e-3);
  }

  /// A Shape from a given latent [Z, 3] and centre (decoder-only use: probes, a latent computed elsewhere);
  /// `scale` is the object's size (m) reported by Shape::scale() (encode uses the cloud's RMS radius).
  Shape shape_from_latent(const MatrixXf& latent, const Eigen::Vector3d& center, double scale = 0.1) const {
    const auto& w = net_.weights();
    const Eigen::Index z = w.latent_dim;
    if (latent.rows() != z || latent.cols() != 3)
      nodtamp::detail::fail("NDF field: latent must be " + std::to_string(z) + " x 3");
    nodtamp::detail::require_finite(latent, "NDF field: latent");
    nodtamp::detail::require_finite(center, "NDF field: center");
    Shape s;
    if (!(scale > 0.0) || !std::isfinite(scale)) nodtamp::detail::fail("NDF field: scale must be finite and > 0");
    s.world_center = center;
    s.rms_radius = scale;
    s.latent = latent;
    // Folded in double: these constants are reused by every query, so they are worth the extra precision.
    const Eigen::MatrixXd zd = latent.cast<double>();
    const Eigen::MatrixXd zdir = w.z_in.cast<double>() * zd;
    const Eigen::VectorXd self = (zd.array() * zdir.array()).rowwise().sum();
    const Eigen::MatrixXd fc_in = w.fc_in.cast<double>();
    s.latent_self = self.cast<float>();
    s.fc_in_square = w.fc_in.col(0);
    s.fc_in_position = (fc_in.middleCols(1, z) * zd).cast<float>();
    s.fc_in_constant = (fc_in.middleCols(1 + z, z) * self + w.fc_in_bias.cast<double>()).cast<float>();
    return s;
  }

  /// features (D x M) = normalized descriptors of the world-frame queries (3 x M; M = 0 gives D x 0). Throws
  /// InvalidArgument for non-finite queries and for a query more than kMaxQueryDistance from the shape's centre.
  void forward(const Shape& shape, const Points& queries, Features& features, Workspace& ws) const {
    decode(shape, queries, ws);
    ws.normalized = true;
    const Eigen::Index m = queries.cols();
    features.resize(feature_dim(), m);
    for (Eigen::Index i = 0; i < m; ++i) features.col(i) = (ws.raw.col(i) / ws.norm[i]).cast<double>();
  }

  /// The raw descriptor concat[a0 .. a6] (before the L2 normalization); backward then differentiates it.
  void forward_raw(const Shape& shape, const Points& queries, Features& features, Workspace& ws) const {
    decode(shape, queries, ws);
    ws.normalized = false;
    features = ws.raw.cast<double>();
  }

  /// grad_queries(:, i) = (dF(x_i)/dx_i)^T upstream(:, i) for the last forward/forward_raw on `ws`,
  /// in world coordinates (3 x M).
  void backward(const Shape& shape, Workspace& ws, const Features& upstream, Points& grad_queries) const {
    const auto& w = net_.weights();
    const Eigen::Index m = ws.queries, h = w.decoder_hidden, z = w.latent_dim;
    if (m < 0) nodtamp::detail::fail("NDF field: backward called before forward on this workspace");
    if (upstream.rows() != feature_dim() || upstream.cols() != m)
      nodtamp::detail::fail("NDF field: upstream must be " + std::to_string(feature_dim()) + " x " +
                            std::to_string(m) + " (the last forward's queries)");
    nodtamp::detail::require_finite(upstream, "NDF field: backward's upstream");
    ws.grad = upstream.cast<float>();
    if (ws.normalized) {
      // d(r/n)/dr^T g = (g - r <r, g>/n^2)/n when n > eps, g/eps when the norm is clamped.
      for (Eigen::Index i = 0; i < m; ++i) {
        const float n = ws.norm[i];
        auto g = ws.grad.col(i);
        if (n > kNormalizeEps) {
          const float dot = ws.raw.col(i).dot(g);
          g = (g - ws.raw.col(i) * (dot / (n * n))) / n;
        } else {
          g /= kNormalizeEps;
        }
      }
    }
    ws.grad_x = ws.grad.middleRows(offset(6), h);
    ws.grad_t.resize(h, m);
    ws.grad_s.resize(h, m);
    for (int b = kDecoderBlocks - 1; b >= 0; --b) {
      simd::gemm(ws.grad_t, fc_1_transposed_[static_cast<std::size_t>(b)], ws.grad_x);
      ws.grad_t.array() *= (ws.hidden[static_cast<std::size_t>(b)].array() > 0.0f).cast<float>();
      simd::gemm(ws.grad_s, fc_0_transposed_[static_cast<std::size_t>(b)], ws.grad_t);
      const auto x_b = ws.raw.middleRows(offset(b + 1), h);
      ws.grad_s.array() *= (x_b.array() > 0.0f).cast<float>();
      ws.grad_x += ws.grad_s + ws.grad.middleRows(offset(b + 1), h);
    }
    // a1 = w_sq |p|^2 + A p + c and a0 = [|p|^2, z p, const]:
    // dL/dp = 2 p (g_a0[0] + w_sq . g_a1) + z^T g_a0[1:1+Z] + A^T g_a1.
    const Eigen::RowVectorXf square_grad = ws.grad.row(0) + shape.fc_in_square.transpose() * ws.grad_x;
    Eigen::Matrix3Xf dp = shape.latent.transpose() * ws.grad.middleRows(1, z);
    dp.noalias() += shape.fc_in_position.transpose() * ws.grad_x;
    dp += 2.0f * ws.scaled * square_grad.asDiagonal();
    grad_queries = (dp * kInputScale).cast<double>();
  }

  /// J (D x 3M) for the last forward/forward_raw on `ws`: J(:, 3i+k) = d f(x_i) / d x_{i,k} (world frame), so
  /// J_i^T u_i = backward(u)_i: query_jacobian's blocks in double. Costs about three forwards; computed on the first
  /// call after a forward and cached in the workspace.
  const Eigen::MatrixXd& jacobian(const Workspace& ws) const {
    if (ws.queries < 0) nodtamp::detail::fail("NDF field: jacobian called before forward on this workspace");
    if (ws.jacobian_valid) return ws.jacobian;
    const Eigen::Index m = ws.queries;
    ws.jacobian.resize(feature_dim(), 3 * m);
    for (Eigen::Index i = 0; i < m; ++i) {
      query_jacobian(ws, i, ws.block_jacobian);
      ws.jacobian.middleCols<3>(3 * i) = ws.block_jacobian.cast<double>();
    }
    ws.jacobian_valid = true;
    return ws.jacobian;
  }

  /// gradient = J_i^T upstream and hessian = J_i^T diag(weight) J_i for query i of the last forward on `ws`,
  /// J_i = jacobian(ws)'s columns 3i..3i+2, computed in float from the raw tangents without forming J: the same
  /// normalization, applied to query i's three tangents only, then six and three dot products (vectorised by
  /// Eigen). Agrees with the products of jacobian(ws) to float rounding (~1e-6 relative).
  void gauss_newton_block(const Workspace& ws, Eigen::Index i, const Eigen::VectorXd& upstream,
                          const Eigen::VectorXd& weight, Eigen::Vector3d& gradient, Eigen::Matrix3d& hessian) const {
    if (ws.queries < 0) nodtamp::detail::fail("NDF field: gauss_newton_block called before forward on this workspace");
    const Eigen::Index m = ws.queries, d = feature_dim();
    if (i < 0 || i >= m)
      nodtamp::detail::fail("NDF field: gauss_newton_block query " + std::to_string(i) + " outside the last forward's " +
                            std::to_string(m) + " queries");
    if (upstream.size() != d || weight.size() != d)
      nodtamp::detail::fail("NDF field: gauss_newton_block needs upstream and weight of length " + std::to_string(d));
    MatrixXf& jb = ws.block_jacobian;
    query_jacobian(ws, i, jb);
    ws.block_upstream = upstream.cast<float>();
    ws.block_weight = weight.cast<float>();
    ws.weighted_block = ws.block_weight.asDiagonal() * jb;
    for (int a = 0; a < 3; ++a) {
      gradient(a) = static_cast<double>(jb.col(a).dot(ws.block_upstream));
      for (int b = a; b < 3; ++b) hessian(a, b) = hessian(b, a) = static_cast<double>(jb.col(a).dot(ws.weighted_block.col(b)));
    }
  }

  /// jb (D x 3, float) = d f(x_i) / d x_i for query i of the last forward on `ws`: its three raw tangents through
  /// the normalization df = (da - f <f, da>)/n (da/eps when the norm is clamped; da itself for forward_raw), times
  /// dp/dx = 10.
  void query_jacobian(const Workspace& ws, Eigen::Index i, MatrixXf& jb) const {
    const MatrixXf& t = raw_tangents(ws);
    const Eigen::Index m = ws.queries;
    jb.resize(feature_dim(), 3);
    const float n = ws.norm[i];
    for (int k = 0; k < 3; ++k) {
      auto dr = t.col(k * m + i);
      if (!ws.normalized) {
        jb.col(k) = dr * kInputScale;
      } else if (n > kNormalizeEps) {
        const float dot = ws.raw.col(i).dot(dr) / (n * n);
        jb.col(k) = (dr - ws.raw.col(i) * dot) * (kInputScale / n);
      } else {
        jb.col(k) = dr * (kInputScale / kNormalizeEps);
      }
    }
  }

  /// The raw descriptor's tangents (D x 3M, column k M + i: d raw(p_i) / d p_{i,k}, p the scaled query) of the last
  /// forward on `ws`. Forward-mode through the decoder, batched over the 3M (query, axis) tangents:
  /// da0 = [2 p_k, z e_k, 0], da1 = 2 p_k w_sq + A e_k, per block dx' = dx + W1 ([h > 0] . W0 ([x > 0] . dx)).
  /// Cached in the workspace until the next forward.
  const MatrixXf& raw_tangents(const Workspace& ws) const {
    if (ws.queries < 0) nodtamp::detail::fail("NDF field: raw_tangents called before forward on this workspace");
    if (ws.tangent_valid) return ws.tangent;
    const auto& w = net_.weights();
    const Eigen::Index m = ws.queries, h = w.decoder_hidden, z = w.latent_dim, d = feature_dim();
    MatrixXf& t = ws.tangent;  // column k m + i: tangent of the raw descriptor of query i along axis k (scaled p)
    t.resize(d, 3 * m);
    for (int k = 0; k < 3; ++k) {
      auto block = t.middleCols(k * m, m);
      block.row(0) = 2.0f * ws.scaled.row(k);
      block.middleRows(1, z) = ws.latent_cache.col(k).replicate(1, m);
      block.middleRows(1 + z, z).setZero();
      auto a1 = block.middleRows(offset(1), h);
      a1 = w.fc_in.col(0) * block.row(0);  // fc_in_square = fc_in[:, 0]
      a1.colwise() += ws.fc_in_position_cache.col(k);
    }
    auto& relu = ws.tangent_relu;
    auto& hidden = ws.tangent_hidden;
    relu.resize(h, 3 * m);
    hidden.resize(h, 3 * m);
    for (int b = 0; b < kDecoderBlocks; ++b) {
      const auto& blk = w.decoder_blocks[static_cast<std::size_t>(b)];
      const auto x = ws.raw.middleRows(offset(b + 1), h);
      const auto& hb = ws.hidden[static_cast<std::size_t>(b)];
      // The ReLU masks as 0/1 floats, made once per block and applied to the three axes' tangents.
      ws.tangent_mask = (x.array() > 0.0f).cast<float>();
      for (int k = 0; k < 3; ++k)
        relu.middleCols(k * m, m) = t.middleRows(offset(b + 1), h).middleCols(k * m, m).cwiseProduct(ws.tangent_mask);
      simd::gemm(hidden, blk.fc_0, relu);
      ws.tangent_mask = (hb.array() > 0.0f).cast<float>();
      for (int k = 0; k < 3; ++k) hidden.middleCols(k * m, m).array() *= ws.tangent_mask.array();
      auto next = t.middleRows(offset(b + 2), h);
      next = t.middleRows(offset(b + 1), h);
      simd::gemm_add(next, blk.fc_1, hidden);
    }
    ws.tangent_valid = true;
    return t;
  }

  /// Occupancy probabilities sigmoid(fc_out(leaky_relu(a6, 0.2))) of world-frame queries; `logits` if given.
  Eigen::VectorXd occupancy(const Shape& shape, const Points& queries, Eigen::VectorXd* logits = nullptr) const {
    Workspace ws;
    decode(shape, queries, ws);
    const auto& w = net_.weights();
    const auto a6 = ws.raw.middleRows(offset(6), w.decoder_hidden);
    const Eigen::RowVectorXf logit =
        (w.fc_out * a6.unaryExpr([](float v) { return v > 0.0f ? v : kLeakySlope * v; })).array() + w.fc_out_bias;
    if (logits) *logits = logit.transpose().cast<double>();
    return logit.unaryExpr([](float v) { return 1.0f / (1.0f + std::exp(-v)); }).transpose().cast<double>();
  }

 private:
  /// Row of activation a_k in the raw descriptor: a0 at 0 (1 + 2Z rows), a_k at 1 + 2Z + (k - 1) H.
  Eigen::Index offset(int k) const {
    const auto& w = net_.weights();
    return k == 0 ? 0 : 1 + 2 * Eigen::Index{w.latent_dim} + (k - 1) * Eigen::Index{w.decoder_hidden};
  }

  void decode(const Shape& shape, const Points& queries, Workspace& ws) const {
    const auto& w = net_.weights();
    const Eigen::Index m = queries.cols(), h = w.decoder_hidden, z = w.latent_dim;
    if (shape.latent.rows() != z || shape.fc_in_position.rows() != h)
      nodtamp::detail::fail("NDF field: the Shape was not encoded by a network of this width");
    nodtamp::detail::require_finite(queries, "NDF field: queries");
    detail::require_within(queries, shape.world_center, kMaxQueryDistance, "NDF field: query", "the shape's centre", "");
    ws.queries = -1;
    ws.scaled = ((queries.colwise() - shape.world_center) * double{kInputScale}).cast<float>();
    ws.raw.resize(feature_dim(), m);
    const Eigen::RowVectorXf square = ws.scaled.colwise().squaredNorm();
    ws.raw.row(0) = square;
    ws.raw.middleRows(1, z).noalias() = shape.latent * ws.scaled;
    ws.raw.middleRows(1 + z, z) = shape.latent_self.replicate(1, m);
    auto a1 = ws.raw.middleRows(offset(1), h);
    a1.noalias() = shape.fc_in_position * ws.scaled;
    a1 += shape.fc_in_square * square;
    a1.colwise() += shape.fc_in_constant;
    ws.relu.resize(h, m);
    for (int b = 0; b < kDecoderBlocks; ++b) {
      const auto& blk = w.decoder_blocks[static_cast<std::size_t>(b)];
      auto& hidden = ws.hidden[static_cast<std::size_t>(b)];
      const auto x = ws.raw.middleRows(offset(b + 1), h);
      auto next = ws.raw.middleRows(offset(b + 2), h);
      ws.relu = x.cwiseMax(0.0f);
      hidden.resize(h, m);
      simd::gemm(hidden, blk.fc_0, ws.relu);
      hidden.colwise() += blk.fc_0_bias;
      ws.relu = hidden.cwiseMax(0.0f);
      simd::gemm(next, blk.fc_1, ws.relu);
      next.colwise() += blk.fc_1_bias;  // out = x + (W1 relu(h) + b1), as the original sums it
      next += x;
    }
    ws.norm = ws.raw.colwise().norm().transpose().cwiseMax(kNormalizeEps);
    ws.latent_cache = shape.latent;
    ws.fc_in_position_cache = shape.fc_in_position;
    ws.tangent_valid = ws.jacobian_valid = false;
    ws.queries = m;
  }

  NdfNetwork net_;
  std::array<MatrixXf, kDecoderBlocks> fc_0_transposed_, fc_1_transposed_;
};

static_assert(DescriptorField<NdfField>, "NdfField must model descriptor::DescriptorField");
static_assert(DescriptorFieldWithJacobian<NdfField>, "NdfField exposes per-query Jacobians (Levenberg-Marquardt)");
static_assert(FieldWithGaussNewtonBlocks<NdfField>, "NdfField gives Levenberg-Marquardt its products without forming J");
static_assert(ShapeWithExtent<NdfShape>, "NdfShape gives NDF-OPTIMIZE a centre and scale for its starts");

}  // namespace nodtamp::descriptor::neural
