#pragma once
/// @file vn_network.hpp
/// The original Neural Descriptor Field network (Simeonov et al., ndf_robot `VNNOccNet`, model_type pointnet),
/// re-implemented in float32: a Vector-Neuron PointNet encoder (VNN_ResnetPointnet, kNN graph features with the
/// cross term, k = 20) that maps a centred cloud to a latent of Z 3-vectors, and an occupancy decoder
/// (DecoderInner) whose concatenated activations are the descriptor. The layers, parameter names and equations
/// follow reference/ndf-oracle/*/MANIFEST.md exactly; widths are read from the weights.
///
/// Equivariance: encode(R P) = R encode(P) for a rotation R (VN layers commute with rotations), and the decoder
/// input a0(p) = [|p|^2, <p, z_n>, <z_n, z_dir_n>] is invariant under (p, z) -> (R p, R z).
///
/// Layout used here: a VN feature of C channels over L vectors is a C x 3L matrix whose column 3l + k is
/// coordinate k of vector l (one VNLinear is then one matrix product W * X).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nodtamp/common.hpp>
#include <nodtamp/io/safetensors.hpp>
#include <nodtamp/simd/gemm.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <filesystem>
#include <map>
#include <numeric>
#include <set>
#include <string>
#include <vector>

namespace nodtamp::descriptor::neural {

using MatrixXf = Eigen::MatrixXf;
using VectorXf = Eigen::VectorXf;

/// Negative slope of the VN leaky ReLUs and of the decoder's final leaky ReLU.
inline constexpr float kLeakySlope = 0.2f;
/// Epsilon of the VN leaky ReLU denominator (<d, d> + EPS).
inline constexpr float kVnEps = 1e-6f;
/// Neighbours per point in the encoder's graph features (the point itself included).
inline constexpr int kNeighbours = 20;
/// The network multiplies centred point clouds and queries by this before encoding and decoding.
inline constexpr float kInputScale = 10.0f;
/// Number of VN resnet blocks in the encoder and of ResnetBlockFC blocks in the decoder.
inline constexpr int kEncoderBlocks = 5;
inline constexpr int kDecoderBlocks = 5;
/// encode takes clouds whose points lie within this distance (m) of their mean: beyond about 1e10 m the encoder's
/// float32 activations overflow (a cloud that large is one not given in metres).
inline constexpr double kMaxCloudRadius = 1e6;
/// forward takes queries within this distance (m) of the shape's centre: beyond about 1e18 m the decoder's float32
/// |p|^2 overflows and every descriptor would be NaN.
inline constexpr double kMaxQueryDistance = 1e9;

/// One encoder VNResnetBlockFC(2C -> C, size_h = C): out = shortcut x + fc_1 actvn_1(fc_0 actvn_0(x)).
struct VnResnetBlockWeights {
  MatrixXf actvn_0_dir;  // [2C, 2C]
  MatrixXf fc_0;         // [C, 2C]
  MatrixXf actvn_1_dir;  // [C, C]
  MatrixXf fc_1;         // [C, C]
  MatrixXf shortcut;     // [C, 2C]
};

/// One decoder ResnetBlockFC(H): out = x + fc_1(relu(fc_0(relu(x)))).
struct DecoderBlockWeights {
  MatrixXf fc_0;  // [H, H]
  VectorXf fc_0_bias;
  MatrixXf fc_1;  // [H, H]
  VectorXf fc_1_bias;
};

/// All parameters of VNNOccNet (pointnet encoder), as stored in its PyTorch state dict.
struct NdfWeights {
  int encoder_hidden = 0;  // C (128 in the published model)
  int latent_dim = 0;      // Z (256 published)
  int decoder_hidden = 0;  // H (256 published)

  MatrixXf conv_pos_feat;  // [C, 3]
  MatrixXf conv_pos_dir;   // [C, 3]
  MatrixXf fc_pos;         // [2C, C]
  std::array<VnResnetBlockWeights, kEncoderBlocks> blocks;
  MatrixXf actvn_c_dir;  // [C, C]
  MatrixXf fc_c;         // [Z, C]

  MatrixXf z_in;       // [Z, Z]
  MatrixXf fc_in;      // [H, 1 + 2Z]
  VectorXf fc_in_bias;  // [H]
  std::array<DecoderBlockWeights, kDecoderBlocks> decoder_blocks;
  Eigen::RowVectorXf fc_out;  // [1, H]
  float fc_out_bias = 0.0f;

  /// Descriptor length D = (1 + 2Z) + 6H (acts = 'all').
  Eigen::Index descriptor_dim() const { return 1 + 2 * latent_dim + 6 * decoder_hidden; }

  /// The parameter names of the state dict, in forward order.
  static std::vector<std::string> parameter_names() {
    std::vector<std::string> names = {"encoder.conv_pos.map_to_feat.weight", "encoder.conv_pos.map_to_dir.weight",
                                      "encoder.fc_pos.map_to_feat.weight"};
    for (int b = 0; b < kEncoderBlocks; ++b) {
      const std::string p = "encoder.block_" + std::to_string(b) + ".";
      for (const char* n : {"actvn_0.map_to_dir.weight", "fc_0.map_to_feat.weight", "actvn_1.map_to_dir.weight",
                            "fc_1.map_to_feat.weight", "shortcut.map_to_feat.weight"})
        names.push_back(p + n);
    }
    for (const char* n : {"encoder.actvn_c.map_to_dir.weight", "encoder.fc_c.map_to_feat.weight",
                          "decoder.z_in.map_to_feat.weight", "decoder.fc_in.weight", "decoder.fc_in.bias"})
      names.push_back(n);
    for (int b = 0; b < kDecoderBlocks; ++b) {
      const std::string p = "decoder.block" + std::to_string(b) + ".";
      for (const char* n : {"fc_0.weight", "fc_0.bias", "fc_1.weight", "fc_1.bias"}) names.push_back(p + n);
    }
    names.push_back("decoder.fc_out.weight");
    names.push_back("decoder.fc_out.bias");
    return names;
  }

  /// Loads and checks a state dict in safetensors form. Every tensor must be present with the shape the
  /// architecture implies for the widths C, Z, H read from conv_pos, fc_c and fc_in; F32 or F64; no extra
  /// tensors. Throws nodtamp::FileError naming the tensor and the problem.
  static NdfWeights from_safetensors(const io::SafetensorsFile& file) {
    const auto names = parameter_names();
    const std::set<std::string> known(names.begin(), names.end());
    for (const auto& t : file.tensors())
      if (!known.count(t.name))
        throw FileError("nodtamp: NDF weights '" + file.source() + "': unexpected tensor '" + t.name +
                        "' (not a parameter of VNNOccNet with the pointnet encoder)");
    const auto width = [&](const char* name, std::size_t axis) -> int {
      const io::TensorInfo& t = file.info(name);
      if (t.shape.size() != 2)
        throw FileError("nodtamp: NDF weights '" + file.source() + "': tensor '" + t.name + "' has shape " +
                        io::shape_string(t.shape) + ", expected a matrix");
      if (t.shape[axis] <= 0 || t.shape[axis] > 65536)
        throw FileError("nodtamp: NDF weights '" + file.source() + "': tensor '" + t.name + "' has an implausible width");
      return static_cast<int>(t.shape[axis]);
    };
    // Every parameter present first, named in state-dict order (before any width is read from one of them).
    for (const auto& name : names)
      if (!file.contains(name))
        throw FileError("nodtamp: safetensors file '" + file.source() + "': missing tensor '" + name +
                        "' (a parameter of VNNOccNet with the pointnet encoder)");
    // The widths come from tensors whose shape cannot be read the wrong way round (conv_pos has 3 columns, z_in is
    // square, fc_in.bias is a vector), so that a transposed matrix is reported as transposed, not as a wrong width.
    NdfWeights w;
    if (file.info("encoder.conv_pos.map_to_feat.weight").shape.size() == 2 &&
        file.info("encoder.conv_pos.map_to_feat.weight").shape[1] != 3)
      throw FileError("nodtamp: NDF weights '" + file.source() + "': tensor 'encoder.conv_pos.map_to_feat.weight' has shape " +
                      io::shape_string(file.info("encoder.conv_pos.map_to_feat.weight").shape) + ", expected [C, 3]" +
                      (file.info("encoder.conv_pos.map_to_feat.weight").shape[0] == 3 ? " (it is transposed)" : ""));
    w.encoder_hidden = width("encoder.conv_pos.map_to_feat.weight", 0);
    w.latent_dim = width("decoder.z_in.map_to_feat.weight", 0);
    {
      const io::TensorInfo& bias = file.info("decoder.fc_in.bias");
      if (bias.shape.size() != 1 || bias.shape[0] <= 0 || bias.shape[0] > 65536)
        throw FileError("nodtamp: NDF weights '" + file.source() + "': tensor 'decoder.fc_in.bias' has shape " +
                        io::shape_string(bias.shape) + ", expected [H]");
      w.decoder_hidden = static_cast<int>(bias.shape[0]);
    }
    const std::int64_t c = w.encoder_hidden, z = w.latent_dim, h = w.decoder_hidden;
    const auto m = [&](const std::string& name, std::int64_t rows, std::int64_t cols) {
      const std::vector<std::int64_t>& shape = file.info(name).shape;
      if (cols >= 0 && rows != cols && shape == std::vector<std::int64_t>{cols, rows})
        throw FileError("nodtamp: NDF weights '" + file.source() + "': tensor '" + name + "' has shape " +
                        io::shape_string(shape) + ", expected [" + std::to_string(rows) + ", " + std::to_string(cols) +
                        "] (it is transposed: PyTorch's Linear stores [out, in])");
      // Non-finite weights would silently poison every descriptor; a file holding them is malformed.
      auto matrix = file.matrix<float>(name, rows, cols);
      if (!matrix.allFinite())
        throw FileError("nodtamp: NDF weights '" + file.source() + "': tensor '" + name + "' holds NaN or inf");
      return matrix;
    };
    w.conv_pos_feat = m("encoder.conv_pos.map_to_feat.weight", c, 3);
    w.conv_pos_dir = m("encoder.conv_pos.map_to_dir.weight", c, 3);
    w.fc_pos = m("encoder.fc_pos.map_to_feat.weight", 2 * c, c);
    for (int b = 0; b < kEncoderBlocks; ++b) {
      const std::string p = "encoder.block_" + std::to_string(b) + ".";
      auto& blk = w.blocks[static_cast<std::size_t>(b)];
      blk.actvn_0_dir = m(p + "actvn_0.map_to_dir.weight", 2 * c, 2 * c);
      blk.fc_0 = m(p + "fc_0.map_to_feat.weight", c, 2 * c);
      blk.actvn_1_dir = m(p + "actvn_1.map_to_dir.weight", c, c);
      blk.fc_1 = m(p + "fc_1.map_to_feat.weight", c, c);
      blk.shortcut = m(p + "shortcut.map_to_feat.weight", c, 2 * c);
    }
    w.actvn_c_dir = m("encoder.actvn_c.map_to_dir.weight", c, c);
    w.fc_c = m("encoder.fc_c.map_to_feat.weight", z, c);
    w.z_in = m("decoder.z_in.map_to_feat.weight", z, z);
    w.fc_in = m("decoder.fc_in.weight", h, 1 + 2 * z);
    w.fc_in_bias = m("decoder.fc_in.bias", h, -1);
    for (int b = 0; b < kDecoderBlocks; ++b) {
      const std::string p = "decoder.block" + std::to_string(b) + ".";
      auto& blk = w.decoder_blocks[static_cast<std::size_t>(b)];
      blk.fc_0 = m(p + "fc_0.weight", h, h);
      blk.fc_0_bias = m(p + "fc_0.bias", h, -1);
      blk.fc_1 = m(p + "fc_1.weight", h, h);
      blk.fc_1_bias = m(p + "fc_1.bias", h, -1);
    }
    w.fc_out = m("decoder.fc_out.weight", 1, h);
    w.fc_out_bias = m("decoder.fc_out.bias", 1, -1)(0, 0);
    return w;
  }

  static NdfWeights load(const std::filesystem::path& path) {
    return from_safetensors(io::SafetensorsFile::read(path));
  }

  /// Writes the state dict (F32, the original names), e.g. for a model trained by our own script.
  void save(const std::filesystem::path& path, const std::map<std::string, std::string>& metadata = {}) const {
    io::SafetensorsWriter writer;
    for (const auto& [key, value] : metadata) writer.set_metadata(key, value);
    const auto vec = [&](const std::string& name, const VectorXf& v) {
      writer.add<float>(name, {v.size()}, std::span<const float>(v.data(), static_cast<std::size_t>(v.size())));
    };
    writer.add_matrix("encoder.conv_pos.map_to_feat.weight", conv_pos_feat);
    writer.add_matrix("encoder.conv_pos.map_to_dir.weight", conv_pos_dir);
    writer.add_matrix("encoder.fc_pos.map_to_feat.weight", fc_pos);
    for (int b = 0; b < kEncoderBlocks; ++b) {
      const std::string p = "encoder.block_" + std::to_string(b) + ".";
      const auto& blk = blocks[static_cast<std::size_t>(b)];
      writer.add_matrix(p + "actvn_0.map_to_dir.weight", blk.actvn_0_dir);
      writer.add_matrix(p + "fc_0.map_to_feat.weight", blk.fc_0);
      writer.add_matrix(p + "actvn_1.map_to_dir.weight", blk.actvn_1_dir);
      writer.add_matrix(p + "fc_1.map_to_feat.weight", blk.fc_1);
      writer.add_matrix(p + "shortcut.map_to_feat.weight", blk.shortcut);
    }
    writer.add_matrix("encoder.actvn_c.map_to_dir.weight", actvn_c_dir);
    writer.add_matrix("encoder.fc_c.map_to_feat.weight", fc_c);
    writer.add_matrix("decoder.z_in.map_to_feat.weight", z_in);
    writer.add_matrix("decoder.fc_in.weight", fc_in);
    vec("decoder.fc_in.bias", fc_in_bias);
    for (int b = 0; b < kDecoderBlocks; ++b) {
      const std::string p = "decoder.block" + std::to_string(b) + ".";
      const auto& blk = decoder_blocks[static_cast<std::size_t>(b)];
      writer.add_matrix(p + "fc_0.weight", blk.fc_0);
      vec(p + "fc_0.bias", blk.fc_0_bias);
      writer.add_matrix(p + "fc_1.weight", blk.fc_1);
      vec(p + "fc_1.bias", blk.fc_1_bias);
    }
    writer.add_matrix("decoder.fc_out.weight", fc_out);
    vec("decoder.fc_out.bias", VectorXf::Constant(1, fc_out_bias));
    writer.write(path);
  }
};

/// Intermediate encoder activations, recorded on request (for parity tests against the oracle).
struct EncoderTrace {
  std::vector<std::array<int, kNeighbours>> knn;  // per point, its 20 neighbours (itself included), nearest first
  MatrixXf conv_pos_pooled;                      // [C, 3N]: conv_pos output mean-pooled over the neighbours
  MatrixXf pooled_block4;                        // [C, 3]: block_4 output mean-pooled over the points
};

namespace detail {

/// "1e+30 m": a distance for an error message.
inline std::string metres(double d) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g m", d);
  return buffer;
}

/// Throws InvalidArgument naming the farthest column of `points` (3 x N, double) when it lies farther than `limit`
/// from `center`: "<what> i lies D from <from>; ... within LIMIT (float32 arithmetic overflows beyond)<hint>".
template <class Derived>
void require_within(const Eigen::MatrixBase<Derived>& points, const Eigen::Vector3d& center, double limit,
                    const std::string& what, const std::string& from, const std::string& hint) {
  if (points.cols() == 0) return;
  Eigen::Index farthest = 0;
  const double distance = std::sqrt((points.template cast<double>().colwise() - center).colwise().squaredNorm().maxCoeff(&farthest));
  if (!(distance <= limit))
    nodtamp::detail::fail(what + " " + std::to_string(farthest) + " lies " + metres(distance) + " from " + from +
                          "; the network takes points within " + metres(limit) +
                          " (its float32 arithmetic overflows beyond)" + hint);
}

/// VNLeakyReLU with direction d (same layout as x, C x 3L):
/// out = a x + (1 - a) (m x + (1 - m)(x - <x,d>/(<d,d> + eps) d)), m = [<x,d> >= 0], per channel and vector.
/// Evaluated in the original's form (not simplified) so that float32 results match it closely.
inline MatrixXf vn_leaky_relu(const MatrixXf& x, const MatrixXf& d) {
  MatrixXf out(x.rows(), x.cols());
  const Eigen::Index vectors = x.cols() / 3;
  for (Eigen::Index l = 0; l < vectors; ++l) {
    const auto x0 = x.col(3 * l), x1 = x.col(3 * l + 1), x2 = x.col(3 * l + 2);
    const auto d0 = d.col(3 * l), d1 = d.col(3 * l + 1), d2 = d.col(3 * l + 2);
    for (Eigen::Index c = 0; c < x.rows(); ++c) {
      const float s = x0[c] * d0[c] + x1[c] * d1[c] + x2[c] * d2[c];
      const float dd = d0[c] * d0[c] + d1[c] * d1[c] + d2[c] * d2[c];
      const float mask = s >= 0.0f ? 1.0f : 0.0f;
      const float ratio = s / (dd + kVnEps);
      for (int k = 0; k < 3; ++k) {
        const float xv = x(c, 3 * l + k), dv = d(c, 3 * l + k);
        out(c, 3 * l + k) =
            kLeakySlope * xv + (1.0f - kLeakySlope) * (mask * xv + (1.0f - mask) * (xv - ratio * dv));
      }
    }
  }
  return out;
}

/// Mean over the vectors: out(c, k) = (1/L) sum_l x(c, 3l + k).
inline MatrixXf vn_mean_over_vectors(const MatrixXf& x) {
  const Eigen::Index vectors = x.cols() / 3;
  MatrixXf sum = MatrixXf::Zero(x.rows(), 3);
  for (Eigen::Index l = 0; l < vectors; ++l) sum += x.middleCols(3 * l, 3);
  return sum / static_cast<float>(vectors);
}

/// a * b on simd::gemm (the run-time dispatched kernel), into a new matrix.
inline MatrixXf product(const MatrixXf& a, const MatrixXf& b) {
  MatrixXf out(a.rows(), b.cols());
  simd::gemm(out, a, b);
  return out;
}

inline MatrixXf vn_resnet_block(const VnResnetBlockWeights& w, const MatrixXf& x) {
  const MatrixXf a = vn_leaky_relu(x, product(w.actvn_0_dir, x));
  const MatrixXf h = product(w.fc_0, a);
  const MatrixXf b = vn_leaky_relu(h, product(w.actvn_1_dir, h));
  MatrixXf out = product(w.shortcut, x);
  simd::gemm_add(out, w.fc_1, b);
  return out;
}

/// Blocks 1..4 see x = [net; pooled] with the pooled C x 3 features repeated at every point, so that
/// W x = W[:, :C] net + W[:, C:] pooled at each point: the pooled halves of actvn_0's direction map and of the shortcut
/// are products with 3 columns, not 3N (a quarter of the encoder's multiply-adds at every width).
inline MatrixXf vn_resnet_block_pooled(const VnResnetBlockWeights& w, const MatrixXf& net, const MatrixXf& pooled) {
  const Eigen::Index c = net.rows(), columns = net.cols();
  const auto add_per_point = [&](MatrixXf& m, const MatrixXf& per_point) {  // m(:, 3l..3l+2) += per_point
    for (Eigen::Index l = 0; l < columns; l += 3) m.middleCols(l, 3) += per_point;
  };
  MatrixXf x(2 * c, columns);
  x.topRows(c) = net;
  for (Eigen::Index l = 0; l < columns; l += 3) x.block(c, l, c, 3) = pooled;
  MatrixXf direction(2 * c, columns);
  simd::gemm(direction, w.actvn_0_dir.leftCols(c), net);
  add_per_point(direction, w.actvn_0_dir.rightCols(c) * pooled);
  const MatrixXf a = vn_leaky_relu(x, direction);
  const MatrixXf h = product(w.fc_0, a);
  const MatrixXf b = vn_leaky_relu(h, product(w.actvn_1_dir, h));
  MatrixXf out(c, columns);
  simd::gemm(out, w.shortcut.leftCols(c), net);
  add_per_point(out, w.shortcut.rightCols(c) * pooled);
  simd::gemm_add(out, w.fc_1, b);
  return out;
}

}  // namespace detail

/// The k nearest neighbours of each column of `points` (3 x N), the point itself included, nearest first;
/// ties broken by the lower index. Distances are computed in double, so the sets equal the exact ones.
inline std::vector<std::array<int, kNeighbours>> knn_graph(const Eigen::Matrix3Xf& points) {
  const Eigen::Index n = points.cols();
  if (n < kNeighbours)
    nodtamp::detail::fail("NDF encoder: the point cloud has " + std::to_string(n) + " points, fewer than the " +
                          std::to_string(kNeighbours) + " neighbours of its kNN graph");
  const Eigen::Matrix3Xd p = points.cast<double>();
  std::vector<std::array<int, kNeighbours>> result(static_cast<std::size_t>(n));
  std::vector<std::pair<double, int>> distances(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j)
      distances[static_cast<std::size_t>(j)] = {(p.col(j) - p.col(i)).squaredNorm(), static_cast<int>(j)};
    std::partial_sort(distances.begin(), distances.begin() + kNeighbours, distances.end());
    for (int k = 0; k < kNeighbours; ++k) result[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)] = distances[static_cast<std::size_t>(k)].second;
  }
  return result;
}

/// The NDF network: weights plus the encoder and decoder arithmetic. Immutable and thread-safe after loading.
class NdfNetwork {
 public:
  explicit NdfNetwork(NdfWeights weights) : w_(std::move(weights)) {}
  static NdfNetwork load(const std::filesystem::path& path) { return NdfNetwork(NdfWeights::load(path)); }

  const NdfWeights& weights() const { return w_; }
  int latent_dim() const { return w_.latent_dim; }
  int decoder_hidden() const { return w_.decoder_hidden; }
  Eigen::Index descriptor_dim() const { return w_.descriptor_dim(); }

  /// latent [Z, 3] (row n = the 3-vector z_n) of a cloud that is ALREADY centred (3 x N, metres, N >= 20);
  /// the x10 input scaling is applied here. Throws InvalidArgument for too few or non-finite points.
  MatrixXf encode_latent(const Eigen::Matrix3Xf& centred_points, EncoderTrace* trace = nullptr) const {
    nodtamp::detail::require_finite(centred_points, "NDF encoder: point cloud");
    const Eigen::Index n = centred_points.cols();
    detail::require_within(centred_points, Eigen::Vector3d::Zero(), kMaxCloudRadius, "NDF encoder: point",
                           "the origin of the centred cloud", ": are the points in metres?");
    const Eigen::Matrix3Xf x = centred_points * kInputScale;
    auto knn = knn_graph(x);
    const Eigen::Index c = w_.encoder_hidden;

    // conv_pos on the graph features [x_j - x_i, x_i, x_j cross x_i], then the mean over the neighbours.
    // Points are processed in chunks so that the C x (3 * 20 * chunk) activations stay in cache.
    MatrixXf conv_pooled(c, 3 * n);
    constexpr Eigen::Index kChunk = 32;
    MatrixXf graph(3, 3 * kNeighbours * kChunk);
    for (Eigen::Index start = 0; start < n; start += kChunk) {
      const Eigen::Index count = std::min(kChunk, n - start);
      const Eigen::Index columns = 3 * kNeighbours * count;
      for (Eigen::Index li = 0; li < count; ++li) {
        const Eigen::Index i = start + li;
        const Eigen::Vector3f xi = x.col(i);
        for (int k = 0; k < kNeighbours; ++k) {
          const Eigen::Vector3f xj = x.col(knn[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)]);
          const Eigen::Vector3f diff = xj - xi;
          const Eigen::Vector3f cross = xj.cross(xi);
          const Eigen::Index col = 3 * (k + kNeighbours * li);
          for (int a = 0; a < 3; ++a) {
            graph(0, col + a) = diff[a];
            graph(1, col + a) = xi[a];
            graph(2, col + a) = cross[a];
          }
        }
      }
      const auto g = graph.leftCols(columns);
      const MatrixXf feat = w_.conv_pos_feat * g;  // K = 3: Eigen's product is as fast as the kernel
      const MatrixXf dir = w_.conv_pos_dir * g;
      const MatrixXf act = detail::vn_leaky_relu(feat, dir);
      for (Eigen::Index li = 0; li < count; ++li) {
        MatrixXf sum = MatrixXf::Zero(c, 3);
        for (int k = 0; k < kNeighbours; ++k) sum += act.middleCols(3 * (k + kNeighbours * li), 3);
        conv_pooled.middleCols(3 * (start + li), 3) = sum / static_cast<float>(kNeighbours);
      }
    }

    MatrixXf net = detail::product(w_.fc_pos, conv_pooled);  // [2C, 3N]
    net = detail::vn_resnet_block(w_.blocks[0], net);
    for (int b = 1; b < kEncoderBlocks; ++b)  // input [net; mean of net over the points]
      net = detail::vn_resnet_block_pooled(w_.blocks[static_cast<std::size_t>(b)], net, detail::vn_mean_over_vectors(net));
    const MatrixXf pooled4 = detail::vn_mean_over_vectors(net);
    const MatrixXf activated = detail::vn_leaky_relu(pooled4, w_.actvn_c_dir * pooled4);
    const MatrixXf latent_channels = w_.fc_c * activated;  // [Z, 3]
    if (trace) {
      trace->knn = std::move(knn);
      trace->conv_pos_pooled = std::move(conv_pooled);
      trace->pooled_block4 = pooled4;
    }
    return latent_channels;
  }

 private:
  NdfWeights w_;
};

}  // namespace nodtamp::descriptor::neural
