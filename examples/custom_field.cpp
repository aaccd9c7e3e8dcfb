// Your own descriptor field in nodtamp: a small kernel-density field written here, checked against the
// DescriptorField concept at compile time, then used by NDF-OPTIMIZE (optimize/ndf_optimize.hpp) to transfer a
// grasp-like pose from one object to a larger, moved copy of the same shape. Prints the transfer error.
//
//   custom_field [--seed S]
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"

namespace {
using nodtamp::descriptor::Features;
using nodtamp::descriptor::Points;

/// f(x | P) = [rho_h(y) for h in H; |y|], y = (x - c) / s with c the centroid and s the RMS radius of P, and
/// rho_h(y) = mean_j exp(-|y - p_j|^2 / h^2) over the normalised points p_j. Distances only: invariant to a rigid
/// motion of x and P together, and to a uniform scaling of both (what lets a pose transfer across sizes).
class DensityField {
 public:
  static constexpr int kBands = 4;
  static constexpr double kBandwidth[kBands] = {0.25, 0.5, 1.0, 2.0};
  struct Shape {
    Eigen::Vector3d c;
    double s = 1.0;
    Points normalised;  // (P - c) / s
    // Optional (descriptor::ShapeWithExtent): lets NDF-OPTIMIZE draw its starts around the cloud.
    Eigen::Vector3d center() const { return c; }
    double scale() const { return s; }
  };
  struct Workspace {
    Points queries;  // the last forward's queries, for backward
  };

  Shape encode(const Points& cloud) const {
    if (cloud.cols() < 8) nodtamp::detail::fail("DensityField: the cloud needs at least 8 points");
    nodtamp::detail::require_finite(cloud, "DensityField cloud");
    Shape s;
    s.c = cloud.rowwise().mean();
    s.s = std::sqrt((cloud.colwise() - s.c).colwise().squaredNorm().mean());
    if (!(s.s > 0.0)) nodtamp::detail::fail("DensityField: the cloud has no extent");
    s.normalised = (cloud.colwise() - s.c) / s.s;
    return s;
  }
  Eigen::Index feature_dim() const { return kBands + 1; }

  void forward(const Shape& shape, const Points& queries, Features& features, Workspace& ws) const {
    ws.queries = queries;
    features.resize(feature_dim(), queries.cols());
    for (Eigen::Index i = 0; i < queries.cols(); ++i) {
      const Eigen::Vector3d y = (queries.col(i) - shape.c) / shape.s;
      const Eigen::ArrayXd d2 = (shape.normalised.colwise() - y).colwise().squaredNorm().transpose().array();
      for (int b = 0; b < kBands; ++b) features(b, i) = (-d2 / (kBandwidth[b] * kBandwidth[b])).exp().mean();
      features(kBands, i) = y.norm();
    }
  }
  /// grad_i = sum_k upstream(k, i) d f_k / d x_i, with d rho_h / dy = mean_j -2 (y - p_j) / h^2 exp(...), dy/dx = 1/s.
  void backward(const Shape& shape, Workspace& ws, const Features& upstream, Points& grad) const {
    grad.resize(3, ws.queries.cols());
    for (Eigen::Index i = 0; i < ws.queries.cols(); ++i) {
      const Eigen::Vector3d y = (ws.queries.col(i) - shape.c) / shape.s;
      const Points diff = (-shape.normalised).colwise() + y;  // y - p_j
      const Eigen::ArrayXd d2 = diff.colwise().squaredNorm().transpose().array();
      Eigen::Vector3d g = Eigen::Vector3d::Zero();
      for (int b = 0; b < kBands; ++b) {
        const double h2 = kBandwidth[b] * kBandwidth[b];
        const Eigen::VectorXd w = (-d2 / h2).exp().matrix();
        g += upstream(b, i) * (-2.0 / h2) * (diff * w) / static_cast<double>(d2.size());
      }
      const double r = y.norm();
      if (r > 1e-12) g += upstream(kBands, i) * y / r;
      grad.col(i) = g / shape.s;
    }
  }
};
static_assert(nodtamp::descriptor::DescriptorField<DensityField>);
static_assert(nodtamp::descriptor::ShapeWithExtent<DensityField::Shape>);

/// A box with a handle-like bar on one side (asymmetric, so the pose is determined), surface samples.
Points bar_box(double scale, int n, nodtamp::Rng& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Points p(3, n);
  for (int i = 0; i < n; ++i) {
    const bool bar = i % 4 == 0;
    const Eigen::Vector3d half = bar ? Eigen::Vector3d(0.01, 0.05, 0.01) : Eigen::Vector3d(0.04, 0.06, 0.05);
    const Eigen::Vector3d offset = bar ? Eigen::Vector3d(0.07, 0.02, 0.02) : Eigen::Vector3d::Zero();
    Eigen::Vector3d x(u(rng), u(rng), u(rng));
    const int face = static_cast<int>(std::abs(u(rng)) * 2.999);  // push one coordinate to a face
    x[face] = x[face] < 0 ? -1.0 : 1.0;
    p.col(i) = scale * (offset + x.cwiseProduct(half));
  }
  return p;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace nodtamp;
  std::uint64_t seed = 0;
  if (argc == 3 && !std::strcmp(argv[1], "--seed")) seed = std::stoull(argv[2]);
  else if (argc != 1) return std::fprintf(stderr, "usage: custom_field [--seed S]\n"), 2;
  try {
    const DensityField field;
    Rng rng(seed);
    // The source object in its own frame, and a target: the same shape 1.25x larger, turned and moved.
    const double target_scale = 1.25;
    const Points source = bar_box(1.0, 600, rng);
    const se3::Pose world_T_target = se3::make_pose(
        Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()).toRotationMatrix(), Eigen::Vector3d(0.5, -0.2, 0.1));
    const Points target = descriptor::place_points(world_T_target, bar_box(target_scale, 600, rng));
    // A pose next to the bar (the "grasp"), with 200 gripper-sized query points around it.
    const se3::Pose source_T_grasp = se3::make_pose(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                                                    Eigen::Vector3d(0.09, 0.02, 0.04));
    const Points queries = descriptor::box_query_points(Eigen::Vector3d(0.02, 0.04, 0.03), 200, seed + 1);
    const auto source_shape = field.encode(source);
    const Features z = descriptor::features_at(field, source_shape, queries, source_T_grasp);
    std::printf("DensityField: %d features per query; %d queries; source %d points, target %d points\n",
                int(field.feature_dim()), int(queries.cols()), int(source.cols()), int(target.cols()));
    optimize::OptimizeSettings settings;  // no Jacobian from this field: NDF-OPTIMIZE takes L-BFGS steps
    settings.seed = seed;
    settings.num_starts = 24;
    settings.refine_starts = 4;
    settings.coarse_iterations = 30;
    settings.max_iterations = 100;
    settings.start_translation_radius = 2.0;  // starts within 2 RMS radii of the cloud's centre
    settings.time_limit_s = 10.0;
    const auto r = optimize::optimize(field, field.encode(target), queries, z, settings);
    // Where the grasp should be: the same place on the scaled shape (the query set itself is not scaled).
    const se3::Pose expected = world_T_target * se3::make_pose(source_T_grasp.linear(), target_scale * source_T_grasp.translation());
    const auto err = se3::distance(r.world_T_local, expected);
    const auto self = optimize::optimize(field, source_shape, queries, z, settings);
    const auto self_err = se3::distance(self.world_T_local, source_T_grasp);
    std::printf("Self-recovery on the source: cost %.2e, error %.1f mm, %.1f deg\n", self.cost, 1e3 * self_err.translation,
                self_err.rotation * 180.0 / M_PI);
    std::printf("Transfer to the 1.25x target: %s after %d iterations in %.0f ms, cost %.2e\n",
                optimize::to_string(r.status), r.iterations, 1e3 * r.time_s, r.cost);
    std::printf("  found    (%.3f, %.3f, %.3f)\n  expected (%.3f, %.3f, %.3f)\n  error %.1f mm, %.1f deg\n",
                r.world_T_local.translation().x(), r.world_T_local.translation().y(), r.world_T_local.translation().z(),
                expected.translation().x(), expected.translation().y(), expected.translation().z(), 1e3 * err.translation,
                err.rotation * 180.0 / M_PI);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "custom_field: %s\n", e.what());
    return 1;
  }
}
