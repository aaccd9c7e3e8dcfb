// Neural descriptor field benchmarks, for the small (Z = H = 32), the shipped model's (data/models/ndf_mug_e2e,
// Z = H = 64, on its own latent of the oracle's mug) and the full-size (Z = H = 256) widths: encode
// (1000 points), descriptors (+ gradient, + Jacobian) for 500 queries, and NDF-OPTIMIZE with the neural field:
// one warm-started Levenberg-Marquardt iteration, a warm start run to convergence, and a cold optimization
// (500 queries, 10 random starts; LM, and L-BFGS for comparison on the small width).
// The full size runs when its oracle files are present: $NODTAMP_NDF_FULL_DIR, else
// $NODTAMP_SHARED_REFERENCE_DIR/ndf-oracle/full, else ../shared/reference/ndf-oracle/full next to the source tree.
// (A path argument is not possible: benchmark_main rejects unknown arguments.)
//
// The optimization benchmarks decode the oracle's synthetic latent z_probe (0.5 N(0, 1)) at the mug's centre: the
// random-init encoder's latent is ~1e-4, which would make the cost flat and the iteration counts meaningless.
#include <benchmark/benchmark.h>
#include <nodtamp/descriptor/neural/ndf_field.hpp>
#include <nodtamp/descriptor/query_points.hpp>
#include <nodtamp/optimize/ndf_optimize.hpp>
#include <nodtamp/se3/se3.hpp>
#include <nodtamp/simd/cpu.hpp>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace {

namespace fs = std::filesystem;
using nodtamp::descriptor::Features;
using nodtamp::descriptor::Points;
using nodtamp::descriptor::neural::NdfField;

const fs::path kSourceDir = fs::path(__FILE__).parent_path().parent_path();
/// The model table1 --field neural plans with (C = Z = H = 64), on the oracle's mug cloud.
const fs::path kShippedModel = fs::path(NODTAMP_SOURCE_DATA_DIR) / "models" / "ndf_mug_e2e.safetensors";

fs::path variant_dir(const std::string& variant) {
  if (variant == "shipped") return kSourceDir / "tests" / "data" / "ndf" / "small_dense";  // its cloud and queries
  if (variant == "full") {
    if (const char* env = std::getenv("NODTAMP_NDF_FULL_DIR"); env && *env) return env;
    if (const char* env = std::getenv("NODTAMP_SHARED_REFERENCE_DIR"); env && *env)
      return fs::path(env) / "ndf-oracle" / "full";
    return kSourceDir / ".." / "shared" / "reference" / "ndf-oracle" / "full";
  }
  return kSourceDir / "tests" / "data" / "ndf" / variant;
}

fs::path weights_path(const std::string& variant) {
  return variant == "shipped" ? kShippedModel : variant_dir(variant) / "weights.safetensors";
}

struct Fixture {
  std::unique_ptr<NdfField> field;
  Points cloud, queries;
  Eigen::MatrixXf z_probe;
  Eigen::Vector3d center;
};

Fixture load(const std::string& variant) {
  const fs::path dir = variant_dir(variant);
  const auto io = nodtamp::io::SafetensorsFile::read(dir / "io.safetensors");
  Fixture f;
  const bool shipped = variant == "shipped";
  f.field = std::make_unique<NdfField>(NdfField::load(weights_path(variant)));
  f.cloud = io.matrix<double>("points", 1000, 3).transpose();
  f.queries = io.matrix<double>("queries", 500, 3).transpose();
  f.center = f.cloud.rowwise().mean();
  // The shipped model's encoder is trained: its own latent of the oracle's mug is the meaningful one.
  f.z_probe = shipped ? f.field->encode(f.cloud).latent
                      : io.matrix<float>("z_probe", f.field->network().weights().latent_dim, 3);
  return f;
}

void encode(benchmark::State& state, const std::string& variant) {
  const Fixture f = load(variant);
  for (auto _ : state) benchmark::DoNotOptimize(f.field->encode(f.cloud));
  state.counters["points"] = static_cast<double>(f.cloud.cols());
}

void descriptors(benchmark::State& state, const std::string& variant, bool with_gradient) {
  const Fixture f = load(variant);
  const auto shape = f.field->encode(f.cloud);
  NdfField::Workspace ws;
  Features features;
  Points grad;
  const Features upstream = Features::Ones(f.field->feature_dim(), f.queries.cols());
  for (auto _ : state) {
    f.field->forward(shape, f.queries, features, ws);
    if (with_gradient) f.field->backward(shape, ws, upstream, grad);
    benchmark::DoNotOptimize(features.data());
    benchmark::DoNotOptimize(grad.data());
  }
  state.counters["queries"] = static_cast<double>(f.queries.cols());
  state.counters["D"] = static_cast<double>(f.field->feature_dim());
}

void jacobian(benchmark::State& state, const std::string& variant) {
  const Fixture f = load(variant);
  const auto shape = f.field->shape_from_latent(f.z_probe, f.center);
  NdfField::Workspace ws;
  Features features;
  for (auto _ : state) {
    f.field->forward(shape, f.queries, features, ws);
    benchmark::DoNotOptimize(f.field->jacobian(ws).data());
  }
  state.counters["queries"] = static_cast<double>(f.queries.cols());
}

/// NdfField without gauss_newton_block: Levenberg-Marquardt then forms the D x 3M Jacobian in double and reads its
/// blocks (the path before the fused products), measured beside the fused one in the same run.
struct FormedJacobianField {
  const NdfField* field;
  using Shape = NdfField::Shape;
  using Workspace = NdfField::Workspace;
  Shape encode(const Points& cloud) const { return field->encode(cloud); }
  Eigen::Index feature_dim() const { return field->feature_dim(); }
  void forward(const Shape& shape, const Points& queries, Features& features, Workspace& ws) const {
    field->forward(shape, queries, features, ws);
  }
  void backward(const Shape& shape, Workspace& ws, const Features& upstream, Points& grad) const {
    field->backward(shape, ws, upstream, grad);
  }
  const Eigen::MatrixXd& jacobian(const Workspace& ws) const { return field->jacobian(ws); }
};
static_assert(nodtamp::descriptor::DescriptorFieldWithJacobian<FormedJacobianField>);
static_assert(!nodtamp::descriptor::FieldWithGaussNewtonBlocks<FormedJacobianField>);

/// kind: 0 = one warm-started LM iteration, 1 = warm start to convergence, 2 = cold (10 starts), 3 = cold L-BFGS.
/// fused: NdfField's gauss_newton_block (the default), else FormedJacobianField.
void optimization(benchmark::State& state, const std::string& variant, int kind, bool fused) {
  const Fixture f = load(variant);
  const FormedJacobianField formed{f.field.get()};
  const double rms = std::sqrt((f.cloud.colwise() - f.center).colwise().squaredNorm().mean());
  const auto shape = f.field->shape_from_latent(f.z_probe, f.center, rms);
  const Points X = nodtamp::descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), 500, 21);
  nodtamp::Rng rng(1);
  // T*: a random orientation with the gripper origin at a cloud point; the warm start 1 cm / ~6 deg away.
  const nodtamp::se3::Pose T_star = nodtamp::se3::make_pose(nodtamp::so3::random_rotation(rng), f.cloud.col(17));
  nodtamp::se3::Tangent xi;
  xi << 0.006, -0.006, 0.005, 0.06, 0.05, -0.06;
  const nodtamp::se3::Pose warm = T_star * nodtamp::se3::exp(xi);
  const Features z = nodtamp::descriptor::features_at(*f.field, shape, X, T_star);
  nodtamp::optimize::OptimizeSettings settings;
  settings.time_limit_s = 60.0;  // measure the work, not the default 1 s budget
  if (kind == 0) settings.max_iterations = 1;
  if (kind == 3) settings.method = nodtamp::optimize::Method::kLbfgs;
  nodtamp::optimize::OptimizeResult r;
  std::uint64_t seed = 0;
  for (auto _ : state) {
    settings.seed = seed++;
    const std::optional<nodtamp::se3::Pose> start = kind <= 1 ? std::optional(warm) : std::nullopt;
    r = fused ? nodtamp::optimize::optimize(*f.field, shape, X, z, settings, start)
              : nodtamp::optimize::optimize(formed, shape, X, z, settings, start);
    benchmark::DoNotOptimize(r.world_T_local.data());
  }
  const auto d = nodtamp::se3::distance(r.world_T_local, T_star);
  state.counters["iterations"] = r.iterations;
  state.counters["query_evals"] = static_cast<double>(r.query_evaluations);
  state.counters["err_mm"] = 1e3 * d.translation;
  state.counters["err_deg"] = d.rotation * 180.0 / 3.14159265358979323846;
}

/// Registers `name/portable` (Eigen with the build's own flags) and `name/dispatched` (simd::gemm's run-time choice:
/// the AVX2+FMA kernel where the CPU has it and the build is not already compiled for it), side by side in one run.
template <class Function, class... Args>
void register_both_kernels(const std::string& name, Function function, Args... args) {
  for (const bool portable : {true, false}) {
    const std::string full_name = name + (portable ? "/portable" : "/dispatched");
    benchmark::RegisterBenchmark(full_name.c_str(), [=](benchmark::State& state) {
      if (portable) nodtamp::simd::set_isa_override(nodtamp::simd::Isa::kPortable);
      function(state, args...);
      nodtamp::simd::clear_isa_override();
      state.SetLabel(portable ? "portable" : nodtamp::simd::to_string(nodtamp::simd::active_isa()));
    })->Unit(benchmark::kMillisecond);
  }
}

const bool registered = [] {
  for (const std::string variant : {"small", "shipped", "full"}) {
    if (!fs::exists(weights_path(variant))) continue;
    register_both_kernels("BM_NdfEncode1000/" + variant, encode, variant);
    register_both_kernels("BM_NdfDescriptors500/" + variant, descriptors, variant, false);
    register_both_kernels("BM_NdfDescriptorsAndGradient500/" + variant, descriptors, variant, true);
    register_both_kernels("BM_NdfDescriptorsAndJacobian500/" + variant, jacobian, variant);
    for (const bool fused : {false, true}) {
      const std::string lm = fused ? "/fused" : "/formed_jacobian";
      benchmark::RegisterBenchmark(("BM_NdfOptimizeWarmOneIteration500/" + variant + lm).c_str(), optimization,
                                   variant, 0, fused)
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("BM_NdfOptimizeWarmToConvergence500/" + variant + lm).c_str(), optimization,
                                   variant, 1, fused)
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("BM_NdfOptimizeCold500x10/" + variant + lm).c_str(), optimization, variant, 2,
                                   fused)
          ->Unit(benchmark::kMillisecond);
    }
    if (variant == "small")
      benchmark::RegisterBenchmark(("BM_NdfOptimizeColdLbfgs500x10/" + variant).c_str(), optimization, variant, 3, true)
          ->Unit(benchmark::kMillisecond);
  }
  return true;
}();

}  // namespace
