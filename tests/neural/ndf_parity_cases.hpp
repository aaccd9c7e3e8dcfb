#pragma once
// Parity with the original NDF implementation (reference/ndf-oracle): every recorded tensor within 1e-4 relative.
// Included by ndf_parity_test.cpp (small variants) and ndf_parity_full_test.cpp (full size, its own executable
// so that each stays within the per-executable time budget under the sanitizers).
#include "ndf_test_support.hpp"

#include <nodtamp/simd/cpu.hpp>

#include <algorithm>
#include <iostream>
#include <set>
#include <tuple>

namespace nodtamp {

/// "small_dense_portable", "full_avx2": the instance names.
inline std::string parity_case_name(const ::testing::TestParamInfo<std::tuple<std::string, simd::Isa>>& info) {
  return std::get<0>(info.param) + (std::get<1>(info.param) == simd::Isa::kPortable ? "_portable" : "_dispatched");
}

using descriptor::Features;
using descriptor::Points;
using descriptor::neural::EncoderTrace;
using descriptor::neural::MatrixXf;
using descriptor::neural::NdfField;
using descriptor::neural::NdfNetwork;

constexpr double kTolerance = 1e-4;  // relative, float32 (the oracle's f32-vs-f64 errors are <= 5e-6)

/// (oracle variant, kernels): every case runs on the portable products and on the run-time dispatched ones
/// (simd::gemm's AVX2+FMA kernel where the CPU has it; the portable path again where it does not).
class NdfParity : public ::testing::TestWithParam<std::tuple<std::string, simd::Isa>> {
 protected:
  void SetUp() override {
    simd::set_isa_override(std::get<1>(GetParam()));
    dir_ = test::ndf_variant_dir(variant());
    if (dir_.empty()) GTEST_SKIP() << "oracle variant '" << variant() << "' not present (set NODTAMP_NDF_FULL_DIR)";
  }
  void TearDown() override { simd::clear_isa_override(); }
  const std::string& variant() const { return std::get<0>(GetParam()); }
  std::string label() const { return variant() + ", " + simd::to_string(simd::active_isa()); }
  void report(const std::string& what, double error) {
    std::cout << "[parity " << label() << "] " << what << " relative error " << error << "\n";
    RecordProperty(what, std::to_string(error));
    EXPECT_LT(error, kTolerance) << what;
  }
  std::filesystem::path dir_;
};

TEST_P(NdfParity, EncoderDecoderAndGradientsMatchTheOriginal) {
  const auto io = io::SafetensorsFile::read(dir_ / "io.safetensors");
  const NdfField field = NdfField::load(dir_ / "weights.safetensors");
  const auto& w = field.network().weights();
  const Eigen::Index z = w.latent_dim, c = w.encoder_hidden, d = field.feature_dim();
  ASSERT_EQ(d, io.info("descriptor").shape.at(1));

  const Points points = test::points_tensor(io, "points");
  const Points queries = test::points_tensor(io, "queries");
  const Eigen::Index n = points.cols(), m = queries.cols();

  // Encoder, on the already-centred points exactly as the oracle fed them.
  EncoderTrace trace;
  const MatrixXf latent = field.network().encode_latent(points.cast<float>(), &trace);

  // kNN sets: equal to torch's, except where a float32 distance tie could swap a neighbour.
  const auto knn = io.values<std::int64_t>("knn_idx");
  const Eigen::Matrix3Xd scaled = points * 10.0;
  int swapped = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    std::set<std::int64_t> expected(knn.begin() + i * 20, knn.begin() + (i + 1) * 20);
    const auto& mine = trace.knn[static_cast<std::size_t>(i)];
    EXPECT_EQ(mine[0], i) << "a point is its own nearest neighbour";
    for (int k = 0; k < 20; ++k) {
      if (expected.count(mine[static_cast<std::size_t>(k)])) continue;
      ++swapped;  // a swap is acceptable only at the 20th distance (a tie)
      const double dk = (scaled.col(mine[19]) - scaled.col(i)).squaredNorm();
      const double dj = (scaled.col(mine[static_cast<std::size_t>(k)]) - scaled.col(i)).squaredNorm();
      EXPECT_NEAR(dj, dk, 1e-5) << "point " << i << " has a neighbour torch did not choose";
    }
  }
  std::cout << "[parity " << label() << "] knn sets differing from torch: " << swapped << "\n";

  // enc_conv_pos_pooled is [C, 3, N]; ours is C x 3N with column 3i + k.
  const auto conv = io.values<float>("enc_conv_pos_pooled");
  MatrixXf conv_expected(c, 3 * n);
  for (Eigen::Index ch = 0; ch < c; ++ch)
    for (Eigen::Index k = 0; k < 3; ++k)
      for (Eigen::Index i = 0; i < n; ++i)
        conv_expected(ch, 3 * i + k) = conv[static_cast<std::size_t>((ch * 3 + k) * n + i)];
  report("enc_conv_pos_pooled", test::relative_error(trace.conv_pos_pooled, conv_expected));
  report("enc_pooled_block4", test::relative_error(trace.pooled_block4, io.matrix<float>("enc_pooled_block4", c, 3)));
  report("latent", test::relative_error(latent, io.matrix<float>("latent", z, 3)));

  // Decoder on our latent, centre 0: the queries are the oracle's (already centred) model inputs.
  const auto shape = field.shape_from_latent(latent, Eigen::Vector3d::Zero());
  Eigen::VectorXd logits;
  const Eigen::VectorXd occupancy = field.occupancy(shape, queries, &logits);
  report("occupancy", test::relative_error(occupancy, io.matrix<double>("occupancy", m, -1)));
  report("occupancy_logit", test::relative_error(logits, io.matrix<double>("occupancy_logit", m, -1)));

  const Eigen::VectorXd v = io.matrix<double>("grad_v", d, -1);
  const Features upstream = v.replicate(1, m);
  NdfField::Workspace ws;
  Features features;
  Points grad;
  field.forward(shape, queries, features, ws);
  report("descriptor", test::relative_error(features, io.matrix<double>("descriptor", m, d).transpose()));
  field.backward(shape, ws, upstream, grad);
  report("grad_queries", test::relative_error(grad, test::points_tensor(io, "grad_queries")));

  field.forward_raw(shape, queries, features, ws);
  report("descriptor_raw", test::relative_error(features, io.matrix<double>("descriptor_raw", m, d).transpose()));
  field.backward(shape, ws, upstream, grad);
  report("grad_queries_raw", test::relative_error(grad, test::points_tensor(io, "grad_queries_raw")));

  // Decoder-only checks on the synthetic latent z_probe (a random encoder gives a latent of only ~1e-4).
  const auto probe = field.shape_from_latent(io.matrix<float>("z_probe", z, 3), Eigen::Vector3d::Zero());
  report("occupancy_zprobe",
         test::relative_error(field.occupancy(probe, queries), io.matrix<double>("occupancy_zprobe", m, -1)));
  field.forward(probe, queries, features, ws);
  if (io.contains("descriptor_zprobe"))
    report("descriptor_zprobe", test::relative_error(features, io.matrix<double>("descriptor_zprobe", m, d).transpose()));
  field.backward(probe, ws, upstream, grad);
  report("grad_queries_zprobe", test::relative_error(grad, test::points_tensor(io, "grad_queries_zprobe")));
}

TEST_P(NdfParity, WorldFrameEncodeCentresAtTheMean) {
  // The oracle's points are centred; shifting them into the world by `center` must give the same descriptors
  // through the public encode/forward path (the field subtracts the cloud mean from cloud and queries).
  // The centring path does not depend on the widths: one variant suffices.
  if (variant() != "small_dense") GTEST_SKIP() << "world-frame path checked on small_dense";
  const auto io = io::SafetensorsFile::read(dir_ / "io.safetensors");
  const NdfField field = NdfField::load(dir_ / "weights.safetensors");
  const Eigen::Vector3d center = io.matrix<double>("center", 3, -1);
  const Points points = test::points_tensor(io, "points").colwise() + center;
  const Points queries = test::points_tensor(io, "queries").colwise() + center;
  const auto shape = field.encode(points);
  EXPECT_LT((shape.world_center - center).norm(), 1e-6);
  NdfField::Workspace ws;
  Features features;
  field.forward(shape, queries, features, ws);
  const Eigen::Index d = field.feature_dim(), m = queries.cols();
  report("descriptor (world frame)", test::relative_error(features, io.matrix<double>("descriptor", m, d).transpose()));
  Points grad;
  field.backward(shape, ws, io.matrix<double>("grad_v", d, -1).replicate(1, m), grad);
  report("grad_queries (world frame)", test::relative_error(grad, test::points_tensor(io, "grad_queries")));
}

}  // namespace nodtamp
