// The NDF field as a DescriptorField: rigid-motion invariance, gradients against finite differences, weights-file
// validation and bad input.
#include "ndf_test_support.hpp"

#include <nodtamp/se3/se3.hpp>

#include <cstring>
#include <iostream>
#include <functional>
#include <limits>
#include <random>

namespace nodtamp {
namespace {

using descriptor::Features;
using descriptor::Points;
using descriptor::neural::NdfField;
using descriptor::neural::NdfNetwork;
using descriptor::neural::NdfWeights;

std::filesystem::path small_dense() { return test::ndf_variant_dir("small_dense"); }

/// small_dense with fc_c scaled so that the latent is O(1): a random-init encoder gives a latent of ~1e-4, which
/// would make the descriptors nearly independent of the cloud and an invariance test toothless.
NdfField boosted_field() {
  NdfWeights w = NdfWeights::load(small_dense() / "weights.safetensors");
  w.fc_c *= 3000.0f;
  return NdfField(NdfNetwork(std::move(w)));
}

struct Scene {
  Points cloud, queries;
};

Scene oracle_scene() {
  const auto io = io::SafetensorsFile::read(small_dense() / "io.safetensors");
  const Eigen::Vector3d center = io.matrix<double>("center", 3, -1);
  // 300 of the (shuffled) 1000 points and 200 queries keep these tests quick under the sanitizers.
  const Points cloud = test::points_tensor(io, "points").leftCols(300).colwise() + center;
  const Points queries = test::points_tensor(io, "queries").leftCols(200).colwise() + center;
  return {cloud, queries};
}

Features descriptors(const NdfField& field, const Points& cloud, const Points& queries) {
  NdfField::Workspace ws;
  Features f;
  field.forward(field.encode(cloud), queries, f, ws);
  return f;
}

TEST(NdfField, LatentIsLargeEnoughForMeaningfulInvarianceTests) {
  const NdfField field = boosted_field();
  const auto shape = field.encode(oracle_scene().cloud);
  EXPECT_GT(shape.latent.cwiseAbs().maxCoeff(), 0.05f);
}

TEST(NdfField, DescriptorsAreInvariantUnderRigidMotionOfCloudAndQueries) {
  const NdfField field = boosted_field();
  const Scene scene = oracle_scene();
  const Features reference = descriptors(field, scene.cloud, scene.queries);
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Isometry3d motion = se3::random_pose(rng, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5));
    const Features moved = descriptors(field, motion * scene.cloud, motion * scene.queries);
    const double error = test::relative_error(moved, reference);
    std::cout << "[invariance] trial " << trial << " relative error " << error << "\n";
    EXPECT_LT(error, 1e-4) << "trial " << trial;
    // Control: moving only the queries must change the descriptors by far more than that tolerance.
    const Features queries_only = descriptors(field, scene.cloud, motion * scene.queries);
    EXPECT_GT(test::relative_error(queries_only, reference), 100 * error + 1e-3);
  }
}

TEST(NdfField, LatentIsRotationEquivariant) {
  const NdfField field = boosted_field();
  const Scene scene = oracle_scene();
  std::mt19937_64 rng(11);
  const Eigen::Isometry3d motion = se3::random_pose(rng);
  const auto a = field.encode(scene.cloud);
  const auto b = field.encode(motion * scene.cloud);
  // Latent rows are 3-vectors in the centred frame: z(R P + t) = z(P) R^T.
  const Eigen::MatrixXf expected = a.latent * motion.linear().transpose().cast<float>();
  EXPECT_LT(test::relative_error(b.latent, expected), 1e-4);
  EXPECT_LT((b.world_center - motion * a.world_center).norm(), 1e-9);
}

TEST(NdfField, BackwardMatchesFiniteDifferencesInWorldCoordinates) {
  const NdfField field = boosted_field();
  const Scene scene = oracle_scene();
  const auto shape = field.encode(scene.cloud);
  const Points queries = scene.queries.leftCols(40);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  const Features upstream = Features::NullaryExpr(field.feature_dim(), queries.cols(), [&] { return normal(rng); });
  for (const bool normalized : {true, false}) {
    NdfField::Workspace ws;
    Features f;
    Points grad;
    if (normalized) field.forward(shape, queries, f, ws);
    else field.forward_raw(shape, queries, f, ws);
    field.backward(shape, ws, upstream, grad);
    Points numeric(3, queries.cols());
    const double h = 1e-4;  // metres; 1e-3 in the scaled frame
    for (int k = 0; k < 3; ++k) {
      Points plus = queries, minus = queries;
      plus.row(k).array() += h;
      minus.row(k).array() -= h;
      Features fp, fm;
      if (normalized) {
        field.forward(shape, plus, fp, ws);
        field.forward(shape, minus, fm, ws);
      } else {
        field.forward_raw(shape, plus, fp, ws);
        field.forward_raw(shape, minus, fm, ws);
      }
      numeric.row(k) = ((fp - fm).cwiseProduct(upstream).colwise().sum()) / (2 * h);
    }
    EXPECT_LT(test::relative_error(grad, numeric), 2e-2) << (normalized ? "normalized" : "raw");
  }
}

/// The Jacobian's blocks against backward: J_i^T u_i == backward(u)_i for random u, raw and normalized, on the
/// encoded (boosted) field and on the z_probe latent.
TEST(NdfField, JacobianTransposeTimesUpstreamEqualsBackward) {
  const NdfField field = boosted_field();
  const Scene scene = oracle_scene();
  const auto io = io::SafetensorsFile::read(small_dense() / "io.safetensors");
  const auto probe = field.shape_from_latent(io.matrix<float>("z_probe", field.network().weights().latent_dim, 3),
                                             scene.cloud.rowwise().mean());
  const auto encoded = field.encode(scene.cloud);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  const Points queries = scene.queries.leftCols(60);
  const Features upstream = Features::NullaryExpr(field.feature_dim(), queries.cols(), [&] { return normal(rng); });
  for (const auto* shape : {&encoded, &probe}) {
    for (const bool normalized : {true, false}) {
      NdfField::Workspace ws;
      Features f;
      Points grad;
      if (normalized) field.forward(*shape, queries, f, ws);
      else field.forward_raw(*shape, queries, f, ws);
      const Eigen::MatrixXd& jac = field.jacobian(ws);
      ASSERT_EQ(jac.rows(), field.feature_dim());
      ASSERT_EQ(jac.cols(), 3 * queries.cols());
      field.backward(*shape, ws, upstream, grad);
      Points jt_u(3, queries.cols());
      for (Eigen::Index i = 0; i < queries.cols(); ++i)
        jt_u.col(i) = jac.middleCols<3>(3 * i).transpose() * upstream.col(i);
      const double error = test::relative_error(jt_u, grad);
      std::cout << "[jacobian] J^T u vs backward (" << (normalized ? "normalized" : "raw") << ") " << error << "\n";
      EXPECT_LT(error, 1e-4) << (normalized ? "normalized" : "raw");
      // The cache is per forward: a second call returns the same matrix; a new forward recomputes it.
      EXPECT_EQ(&field.jacobian(ws), &jac);
    }
  }
}

/// The fused Gauss-Newton products against the explicit Jacobian's block: gradient = J_i^T u and
/// hessian = J_i^T diag(w) J_i, for random u and positive w, raw and normalized, and bad calls rejected.
TEST(NdfField, GaussNewtonBlocksEqualTheProductsOfTheJacobian) {
  const NdfField field = boosted_field();
  const Scene scene = oracle_scene();
  const auto shape = field.encode(scene.cloud);
  const Points queries = scene.queries.leftCols(40);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> positive(0.1, 2.0);
  for (const bool normalized : {true, false}) {
    NdfField::Workspace ws;
    Features f;
    if (normalized) field.forward(shape, queries, f, ws);
    else field.forward_raw(shape, queries, f, ws);
    double gradient_error = 0.0, hessian_error = 0.0;
    for (Eigen::Index i = 0; i < queries.cols(); ++i) {
      const Eigen::VectorXd u = Eigen::VectorXd::NullaryExpr(field.feature_dim(), [&] { return normal(rng); });
      const Eigen::VectorXd w = Eigen::VectorXd::NullaryExpr(field.feature_dim(), [&] { return positive(rng); });
      Eigen::Vector3d g;
      Eigen::Matrix3d M;
      field.gauss_newton_block(ws, i, u, w, g, M);  // before jacobian(ws): the block does not need it
      const Eigen::MatrixXd J = field.jacobian(ws).middleCols<3>(3 * i);
      const Eigen::Vector3d g_expected = J.transpose() * u;
      const Eigen::Matrix3d M_expected = J.transpose() * w.asDiagonal() * J;
      gradient_error = std::max(gradient_error, (g - g_expected).norm() / g_expected.norm());
      hessian_error = std::max(hessian_error, (M - M_expected).norm() / M_expected.norm());
      EXPECT_EQ(M, M.transpose());
    }
    std::cout << "[gauss-newton] " << (normalized ? "normalized" : "raw") << ": gradient " << gradient_error
              << ", hessian " << hessian_error << "\n";
    EXPECT_LT(gradient_error, 1e-4) << (normalized ? "normalized" : "raw");
    EXPECT_LT(hessian_error, 1e-4) << (normalized ? "normalized" : "raw");
    Eigen::Vector3d g;
    Eigen::Matrix3d M;
    const Eigen::VectorXd ones = Eigen::VectorXd::Ones(field.feature_dim());
    EXPECT_THROW(field.gauss_newton_block(ws, queries.cols(), ones, ones, g, M), InvalidArgument);
    EXPECT_THROW(field.gauss_newton_block(ws, 0, ones.head(3), ones, g, M), InvalidArgument);
  }
  NdfField::Workspace fresh;
  Eigen::Vector3d g;
  Eigen::Matrix3d M;
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(field.feature_dim());
  EXPECT_THROW(field.gauss_newton_block(fresh, 0, ones, ones, g, M), InvalidArgument);
}

TEST(NdfField, JacobianMatchesFiniteDifferences) {
  const NdfField field = boosted_field();
  const Scene scene = oracle_scene();
  const auto io = io::SafetensorsFile::read(small_dense() / "io.safetensors");
  const auto probe = field.shape_from_latent(io.matrix<float>("z_probe", field.network().weights().latent_dim, 3),
                                             scene.cloud.rowwise().mean());
  const Points queries = scene.queries.leftCols(30);
  NdfField::Workspace ws;
  Features f;
  field.forward(probe, queries, f, ws);
  const Eigen::MatrixXd jac = field.jacobian(ws);
  Eigen::MatrixXd numeric(jac.rows(), jac.cols());
  const double h = 1e-4;  // metres (1e-3 in the scaled frame): float32 forward, central differences
  for (int k = 0; k < 3; ++k) {
    Points plus = queries, minus = queries;
    plus.row(k).array() += h;
    minus.row(k).array() -= h;
    Features fp, fm;
    field.forward(probe, plus, fp, ws);
    field.forward(probe, minus, fm, ws);
    for (Eigen::Index i = 0; i < queries.cols(); ++i) numeric.col(3 * i + k) = (fp.col(i) - fm.col(i)) / (2 * h);
  }
  const double error = test::relative_error(jac, numeric);
  std::cout << "[jacobian] vs central differences " << error << "\n";
  EXPECT_LT(error, 2e-2);
  // The forward on `ws` above invalidated the cache: a fresh Jacobian is for the last (minus) queries.
  Features f_minus;
  Points minus = queries;
  minus.row(2).array() -= h;
  field.forward(probe, minus, f_minus, ws);
  EXPECT_GT((field.jacobian(ws) - jac).cwiseAbs().maxCoeff(), 0.0);
}

TEST(NdfField, OccupancyIsAProbability) {
  const NdfField field = NdfField::load(small_dense() / "weights.safetensors");
  const Scene scene = oracle_scene();
  const Eigen::VectorXd occ = field.occupancy(field.encode(scene.cloud), scene.queries);
  EXPECT_EQ(occ.size(), scene.queries.cols());
  EXPECT_TRUE(((occ.array() > 0) && (occ.array() < 1)).all());
}

TEST(NdfField, BadInputIsRejected) {
  const NdfField field = NdfField::load(small_dense() / "weights.safetensors");
  Scene scene = oracle_scene();
  EXPECT_THROW(field.encode(Points(3, 0)), InvalidArgument);
  // Fewer than 20 points: the kNN graph (k = 20, self included) is undefined, so encode refuses.
  EXPECT_THROW(field.encode(scene.cloud.leftCols(19)), InvalidArgument);
  EXPECT_NO_THROW(field.encode(scene.cloud.leftCols(20)));
  Points nan_cloud = scene.cloud;
  nan_cloud(1, 5) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(field.encode(nan_cloud), InvalidArgument);

  const auto shape = field.encode(scene.cloud);
  NdfField::Workspace ws;
  Features f;
  Points grad;
  EXPECT_THROW(field.backward(shape, ws, Features(field.feature_dim(), 1), grad), InvalidArgument);
  EXPECT_THROW((void)field.jacobian(ws), InvalidArgument);
  EXPECT_THROW(field.shape_from_latent(shape.latent, Eigen::Vector3d::Zero(), 0.0), InvalidArgument);
  Points nan_queries = scene.queries.leftCols(3);
  nan_queries(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(field.forward(shape, nan_queries, f, ws), InvalidArgument);
  // Zero queries are valid: D x 0 features and a 3 x 0 gradient.
  field.forward(shape, Points(3, 0), f, ws);
  EXPECT_EQ(f.rows(), field.feature_dim());
  EXPECT_EQ(f.cols(), 0);
  field.backward(shape, ws, Features(field.feature_dim(), 0), grad);
  EXPECT_EQ(grad.cols(), 0);
  field.forward(shape, scene.queries.leftCols(4), f, ws);
  EXPECT_THROW(field.backward(shape, ws, Features(field.feature_dim(), 5), grad), InvalidArgument);
  EXPECT_THROW(field.backward(shape, ws, Features(field.feature_dim() - 1, 4), grad), InvalidArgument);
  EXPECT_THROW(field.shape_from_latent(Eigen::MatrixXf::Zero(5, 3), Eigen::Vector3d::Zero()), InvalidArgument);
}

/// The weights file with one tensor replaced (or removed when `replacement` is empty), re-serialized.
io::SafetensorsFile edited_weights(const std::string& name, const std::function<void(io::SafetensorsWriter&)>& replacement,
                                   bool drop = true) {
  const auto file = io::SafetensorsFile::read(small_dense() / "weights.safetensors");
  io::SafetensorsWriter writer;
  for (const auto& t : file.tensors()) {
    if (t.name == name && drop) continue;
    writer.add_raw(t.name, t.dtype, t.shape, file.raw(t.name));
  }
  if (replacement) replacement(writer);
  return io::SafetensorsFile::parse(writer.serialize(), "edited.safetensors");
}

void expect_weights_error(const io::SafetensorsFile& file, const std::string& needle) {
  try {
    (void)NdfWeights::from_safetensors(file);
    ADD_FAILURE() << "accepted bad weights; expected: " << needle;
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(NdfWeightsFile, StructuralProblemsNameTheTensor) {
  expect_weights_error(edited_weights("decoder.block3.fc_1.weight", {}), "missing tensor 'decoder.block3.fc_1.weight'");
  const std::vector<float> wrong(32 * 31, 0.5f);
  expect_weights_error(edited_weights("decoder.block3.fc_1.weight",
                                      [&](io::SafetensorsWriter& w) {
                                        w.add<float>("decoder.block3.fc_1.weight", {32, 31}, wrong);
                                      }),
                       "'decoder.block3.fc_1.weight' has shape [32, 31], expected [32, 32]");
  const std::vector<std::int64_t> ints(32, 1);
  expect_weights_error(edited_weights("decoder.fc_in.bias",
                                      [&](io::SafetensorsWriter& w) { w.add<std::int64_t>("decoder.fc_in.bias", {32}, ints); }),
                       "'decoder.fc_in.bias' has dtype I64");
  const std::vector<float> extra(3, 0.0f);
  expect_weights_error(edited_weights("", [&](io::SafetensorsWriter& w) { w.add<float>("encoder.fc_p.weight", {3}, extra); }),
                       "unexpected tensor 'encoder.fc_p.weight'");
  std::vector<float> nan_bias(32, 0.0f);
  nan_bias[4] = std::numeric_limits<float>::quiet_NaN();
  expect_weights_error(edited_weights("decoder.block0.fc_0.bias",
                                      [&](io::SafetensorsWriter& w) { w.add<float>("decoder.block0.fc_0.bias", {32}, nan_bias); }),
                       "NaN");
}

TEST(NdfWeightsFile, NonFiniteAndTransposedTensorsAreNamedByTheirStateDictNames) {
  const auto original = io::SafetensorsFile::read(small_dense() / "weights.safetensors");
  // A NaN in every kind of tensor is reported under the name the file gives it.
  for (const std::string name : {"encoder.block_1.actvn_1.map_to_dir.weight", "encoder.block_4.shortcut.map_to_feat.weight",
                                 "encoder.conv_pos.map_to_dir.weight", "decoder.block2.fc_1.bias", "decoder.block4.fc_0.weight"}) {
    const auto shape = original.info(name).shape;
    std::vector<float> values = original.values<float>(name);
    values[values.size() / 2] = std::numeric_limits<float>::quiet_NaN();
    expect_weights_error(edited_weights(name, [&](io::SafetensorsWriter& w) { w.add<float>(name, shape, values); }),
                         "tensor '" + name + "' holds NaN or inf");
  }
  // A transposed matrix is reported as transposed, with the expected shape [out, in], not as a wrong width.
  for (const std::string name : {"decoder.fc_in.weight", "encoder.fc_c.map_to_feat.weight", "encoder.fc_pos.map_to_feat.weight",
                                 "encoder.conv_pos.map_to_feat.weight"}) {
    const auto shape = original.info(name).shape;
    ASSERT_EQ(shape.size(), 2u);
    const std::vector<float> values = original.values<float>(name);
    const std::vector<std::int64_t> transposed = {shape[1], shape[0]};
    expect_weights_error(edited_weights(name, [&](io::SafetensorsWriter& w) { w.add<float>(name, transposed, values); }),
                         "tensor '" + name + "' has shape " + io::shape_string(transposed));
    expect_weights_error(edited_weights(name, [&](io::SafetensorsWriter& w) { w.add<float>(name, transposed, values); }),
                         "transposed");
  }
  expect_weights_error(edited_weights("decoder.fc_in.weight",
                                      [&](io::SafetensorsWriter& w) {
                                        const auto shape = original.info("decoder.fc_in.weight").shape;
                                        w.add<float>("decoder.fc_in.weight", {shape[1], shape[0]},
                                                     original.values<float>("decoder.fc_in.weight"));
                                      }),
                       "expected " + io::shape_string(original.info("decoder.fc_in.weight").shape));
}

TEST(NdfField, ErrorsNameTheInputThatIsWrong) {
  const auto expect_error = [](const auto& call, const std::string& needle, const std::string& not_this = "") {
    try {
      call();
      ADD_FAILURE() << "accepted; expected an error saying: " << needle;
    } catch (const std::exception& e) {
      EXPECT_TRUE(dynamic_cast<const InvalidArgument*>(&e) || dynamic_cast<const FileError*>(&e)) << e.what();
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      if (!not_this.empty()) {
        EXPECT_EQ(std::string(e.what()).find(not_this), std::string::npos) << e.what();
      }
    }
  };
  // A directory as the weights path (it opens as a stream and reports a size near 2^63).
  expect_error([] { (void)NdfField::load(std::filesystem::temp_directory_path()); }, "is a directory");
  expect_error([] { (void)NdfField::load(small_dense()); }, "is a directory");
  const NdfField field = NdfField::load(small_dense() / "weights.safetensors");
  const Scene scene = oracle_scene();
  const Eigen::Vector3d mean = scene.cloud.rowwise().mean();
  // A cloud given in the wrong unit: blamed on the cloud, not on the latent it would overflow.
  const Points huge = ((scene.cloud.colwise() - mean) * 1e30).colwise() + mean;
  expect_error([&] { (void)field.encode(huge); }, "from the cloud's mean", "latent");
  // Just inside the limit the arithmetic is still finite (the limit is below the overflow, not at it).
  const double radius = std::sqrt((scene.cloud.colwise() - mean).colwise().squaredNorm().maxCoeff());
  const Points large = ((scene.cloud.colwise() - mean) * (0.99 * descriptor::neural::kMaxCloudRadius / radius)).colwise() + mean;
  EXPECT_TRUE(field.encode(large).latent.allFinite());
  const auto shape = field.encode(scene.cloud);
  NdfField::Workspace ws;
  Features f;
  Points grad;
  Points far = scene.queries.leftCols(3);
  far.col(2) = shape.world_center + Eigen::Vector3d(1e18, 0, 0);
  expect_error([&] { field.forward(shape, far, f, ws); }, "query 2 lies 1e+18 m from the shape's centre");
  far.col(2) = shape.world_center + Eigen::Vector3d(0, 0, 0.99 * descriptor::neural::kMaxQueryDistance);
  field.forward(shape, far, f, ws);
  EXPECT_TRUE(f.allFinite());
  // A NaN upstream would give a silent NaN gradient.
  field.forward(shape, scene.queries.leftCols(4), f, ws);
  Features upstream = Features::Ones(field.feature_dim(), 4);
  upstream(7, 2) = std::numeric_limits<double>::quiet_NaN();
  expect_error([&] { field.backward(shape, ws, upstream, grad); }, "backward's upstream contains NaN");
}

TEST(NdfWeightsFile, SaveLoadRoundTripIsExact) {
  const NdfWeights w = NdfWeights::load(small_dense() / "weights.safetensors");
  const auto path = std::filesystem::temp_directory_path() / "nodtamp_ndf_roundtrip.safetensors";
  w.save(path, {{"variant", "roundtrip"}});
  const auto original = io::SafetensorsFile::read(small_dense() / "weights.safetensors");
  const auto saved = io::SafetensorsFile::read(path);
  EXPECT_EQ(saved.metadata().at("variant"), "roundtrip");
  ASSERT_EQ(saved.tensors().size(), original.tensors().size());
  for (const auto& t : original.tensors()) {
    const auto a = original.raw(t.name), b = saved.raw(t.name);
    ASSERT_EQ(a.size(), b.size()) << t.name;
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size()), 0) << t.name;
    EXPECT_EQ(saved.info(t.name).shape, t.shape) << t.name;
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace nodtamp
