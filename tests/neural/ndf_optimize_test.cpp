// NDF-OPTIMIZE on the neural field (small_dense weights): Levenberg-Marquardt through NdfField::jacobian,
// self-recovery of T* from random starts on P and of R T* on R P, and the L-BFGS path agreeing with it.
//
// The field: the decoder with the synthetic latent z_probe (0.5 N(0, 1), from the oracle file) placed at the
// oracle mug's centre, so the descriptors vary strongly over the query box (a random-init encoder's latent is
// ~1e-4 and would make every pose look alike). The moved object R P is the same latent rotated,
// z(R P) = z(P) R^T, centred at R c: the identity the encoder satisfies (checked in ndf_field_test).
#include "ndf_test_support.hpp"

#include <nodtamp/descriptor/query_points.hpp>
#include <nodtamp/optimize/ndf_optimize.hpp>
#include <nodtamp/se3/se3.hpp>

#include <cstdio>

namespace nodtamp {
namespace {

using descriptor::Features;
using descriptor::Points;
using descriptor::neural::NdfField;
using descriptor::neural::NdfShape;
using optimize::OptimizeSettings;
using se3::Pose;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct ProbeScene {
  NdfField field;
  Eigen::MatrixXf latent;  // z_probe, Z x 3
  Points cloud;            // the oracle mug (world frame), for its centre and rim
  NdfShape shape;
};

ProbeScene probe_scene() {
  const auto dir = test::ndf_variant_dir("small_dense");
  NdfField field = NdfField::load(dir / "weights.safetensors");
  const auto io = io::SafetensorsFile::read(dir / "io.safetensors");
  const Eigen::Vector3d center = io.matrix<double>("center", 3, -1);
  const Points cloud = test::points_tensor(io, "points").colwise() + center;
  const Eigen::MatrixXf latent = io.matrix<float>("z_probe", field.network().weights().latent_dim, 3);
  const double rms = std::sqrt((cloud.colwise() - center).colwise().squaredNorm().mean());
  NdfShape shape = field.shape_from_latent(latent, center, rms);
  return {std::move(field), latent, cloud, std::move(shape)};
}

/// The shape of the rigidly moved object: latent rows rotate with the cloud, the centre moves with it.
NdfShape moved_shape(const ProbeScene& s, const Pose& motion) {
  return s.field.shape_from_latent(s.latent * motion.linear().transpose().cast<float>(), motion * s.shape.center(),
                                   s.shape.scale());
}

/// A grasp-like target: a random orientation, the gripper origin within ~1 cm of a random cloud point.
Pose random_target(Rng& rng, const Points& cloud) {
  std::uniform_int_distribution<Eigen::Index> pick(0, cloud.cols() - 1);
  std::normal_distribution<double> n(0.0, 0.01);
  return se3::make_pose(so3::random_rotation(rng), cloud.col(pick(rng)) + Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

bool close(const Pose& a, const Pose& b, double metres, double radians) {
  const auto d = se3::distance(a, b);
  return d.translation <= metres && d.rotation <= radians;
}

TEST(NdfOptimizeNeural, SelfRecoveryOnPAndOnMovedP) {
  const ProbeScene s = probe_scene();
  // A gripper-sized query box (8 cm cube), 500 points, as in NDF.
  const Points X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), 500, 21);
  Rng rng(2);
  const int cases = 20;
  int ok = 0, ok_moved = 0, lm = 0;
  double total_time = 0;
  for (int c = 0; c < cases; ++c) {
    const Pose T_star = random_target(rng, s.cloud);
    const Features z = descriptor::features_at(s.field, s.shape, X, T_star);
    OptimizeSettings settings;
    settings.seed = static_cast<std::uint64_t>(c);
    settings.num_starts = 10;
    const auto r = optimize::optimize(s.field, s.shape, X, z, settings);
    const bool hit = close(r.world_T_local, T_star, 0.002, 2 * kDeg);
    ok += hit;
    lm += r.message.find("Levenberg-Marquardt") != std::string::npos;
    total_time += r.time_s;
    const Pose R = se3::random_pose(rng);
    const auto r2 = optimize::optimize(s.field, moved_shape(s, R), X, z, settings);
    const bool hit2 = close(r2.world_T_local, R * T_star, 0.002, 2 * kDeg);
    ok_moved += hit2;
    total_time += r2.time_s;
    if (!hit || !hit2) {
      const auto d = se3::distance(r.world_T_local, T_star), d2 = se3::distance(r2.world_T_local, R * T_star);
      std::printf("  case %d: P %.4f m %.2f deg cost %.3g | RP %.4f m %.2f deg cost %.3g\n", c, d.translation,
                  d.rotation / kDeg, r.cost, d2.translation, d2.rotation / kDeg, r2.cost);
    }
  }
  std::printf("[neural self-recovery] 10 starts: P %d/%d, R P %d/%d, mean %.1f ms per optimization\n", ok, cases,
              ok_moved, cases, 1e3 * total_time / (2 * cases));
  EXPECT_EQ(lm, cases) << "the neural field must get Levenberg-Marquardt steps";
  EXPECT_GE(ok, 19);        // >= 95 %
  EXPECT_GE(ok_moved, 19);
}


/// The same problems with L-BFGS on backward() only (Method::kLbfgs): the first-order path the neural field had
/// before it exposed Jacobians. Reported for comparison (iterations, query evaluations); it must still find T*
/// from a start near it.
TEST(NdfOptimizeNeural, LevenbergMarquardtAndLbfgsAgreeFromAWarmStart) {
  const ProbeScene s = probe_scene();
  const Points X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), 500, 22);
  Rng rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  const int cases = 5;
  long long evals_lm = 0, evals_lbfgs = 0;
  int ok_lm = 0, ok_lbfgs = 0;
  for (int c = 0; c < cases; ++c) {
    const Pose T_star = random_target(rng, s.cloud);
    const Features z = descriptor::features_at(s.field, s.shape, X, T_star);
    // A warm start 1 cm and ~6 degrees away (a previous trajectory step).
    se3::Tangent xi;
    for (int k = 0; k < 6; ++k) xi(k) = n(rng);
    xi.head<3>() *= 0.01 / xi.head<3>().norm();
    xi.tail<3>() *= 0.1 / xi.tail<3>().norm();
    const Pose warm = T_star * se3::exp(xi);
    OptimizeSettings settings;
    settings.max_iterations = 200;
    settings.method = optimize::Method::kLevenbergMarquardt;
    const auto a = optimize::optimize(s.field, s.shape, X, z, settings, warm);
    settings.method = optimize::Method::kLbfgs;
    const auto b = optimize::optimize(s.field, s.shape, X, z, settings, warm);
    ok_lm += close(a.world_T_local, T_star, 0.002, 2 * kDeg);
    ok_lbfgs += close(b.world_T_local, T_star, 0.002, 2 * kDeg);
    evals_lm += a.query_evaluations;
    evals_lbfgs += b.query_evaluations;
    EXPECT_NE(a.message.find("Levenberg-Marquardt"), std::string::npos);
    EXPECT_NE(b.message.find("L-BFGS"), std::string::npos);
  }
  std::printf("[warm start] LM %d/%d (%lld query evaluations), L-BFGS %d/%d (%lld)\n", ok_lm, cases, evals_lm,
              ok_lbfgs, cases, evals_lbfgs);
  EXPECT_EQ(ok_lm, cases);
  EXPECT_GE(ok_lbfgs, cases - 1);
}

}  // namespace
}  // namespace nodtamp
