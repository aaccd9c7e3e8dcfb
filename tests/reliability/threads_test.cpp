// Several std::threads on shared const objects: pose optimizations (analytic field and the NDF network), NDF
// encoding, RRT-Connect on one const collision::Scene over point clouds, and IK on one const arm. Every result
// must equal the single-threaded result for the same seed bit for bit, whatever the thread count (determinism
// across thread counts), and under ThreadSanitizer (scripts/tsan) the run must be free of data races.
//
// Time limits are set far out of reach so that only seeds and iteration limits decide the results: a sanitizer
// build runs 5-20x slower, and a clock-stopped search would legitimately differ.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <functional>
#include <thread>
#include <vector>

#include "../descriptor/test_shapes.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/neural/ndf_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/motion/rrt_connect.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"
#include "nodtamp/robot/ik.hpp"
#include "nodtamp/robot/panda.hpp"

namespace {

using namespace nodtamp;
using descriptor::Features;
using descriptor::Points;
using robot::PandaArm;

constexpr double kNoTimeLimit = 1e6;  // seconds: never reached, results depend on seeds only
const int kThreadCounts[] = {2, 4};

/// Runs job(j) for j in [0, jobs) on `threads` threads (job j on thread j % threads), collecting the results.
template <class Result>
std::vector<Result> run_jobs(int threads, int jobs, const std::function<Result(int)>& job) {
  std::vector<Result> out(static_cast<std::size_t>(jobs));
  if (threads <= 1) {
    for (int j = 0; j < jobs; ++j) out[static_cast<std::size_t>(j)] = job(j);
    return out;
  }
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] {
      for (int j = t; j < jobs; j += threads) out[static_cast<std::size_t>(j)] = job(j);
    });
  for (auto& th : pool) th.join();
  return out;
}

/// Bit-for-bit equality of two dense Eigen objects (== on doubles would also call -0.0 and 0.0 equal).
template <class A, class B>
bool same_bits(const Eigen::DenseBase<A>& a, const Eigen::DenseBase<B>& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  const auto ea = a.eval();
  const auto eb = b.eval();
  return std::memcmp(ea.data(), eb.data(), sizeof(typename A::Scalar) * static_cast<std::size_t>(ea.size())) == 0;
}

// ---- pose optimization -----------------------------------------------------------------------------------------

struct OptimizeOutcome {
  optimize::OptimizeStatus status{};
  Eigen::Matrix4d pose = Eigen::Matrix4d::Zero();
  double cost = 0.0;
  int iterations = 0;
  long long query_evaluations = 0;
};

bool operator==(const OptimizeOutcome& a, const OptimizeOutcome& b) {
  return a.status == b.status && same_bits(a.pose, b.pose) && std::memcmp(&a.cost, &b.cost, sizeof(double)) == 0 &&
         a.iterations == b.iterations && a.query_evaluations == b.query_evaluations;
}

template <class Field>
OptimizeOutcome run_optimize(const Field& field, const typename Field::Shape& shape, const Points& X,
                             const Features& z, optimize::OptimizeSettings settings, int seed) {
  settings.seed = static_cast<std::uint64_t>(seed);
  settings.time_limit_s = kNoTimeLimit;
  const auto r = optimize::optimize(field, shape, X, z, settings);
  return {r.status, r.world_T_local.matrix(), r.cost, r.iterations, r.query_evaluations};
}

TEST(Threads, AnalyticOptimizationsMatchTheSingleThreadedResults) {
  const descriptor::AnalyticField field;
  const auto shape = field.encode(test::sample_cup({}, 1500, 1, 0.0005));
  const Points X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), 200, 21);
  const test::CupParams cup;
  const se3::Pose T_star = se3::make_pose(Eigen::Matrix3d::Identity(), cup.rim_point());
  const Features z = descriptor::features_at(field, shape, X, T_star);
  const optimize::OptimizeSettings settings;  // the defaults: 10 screened starts, LM
  const int jobs = 8;
  const auto job = [&](int j) { return run_optimize(field, shape, X, z, settings, j); };
  const auto reference = run_jobs<OptimizeOutcome>(1, jobs, job);
  EXPECT_NE(reference[0].pose, reference[1].pose) << "different seeds should start differently";
  for (int threads : kThreadCounts) {
    const auto parallel = run_jobs<OptimizeOutcome>(threads, jobs, job);
    for (int j = 0; j < jobs; ++j)
      EXPECT_TRUE(parallel[static_cast<std::size_t>(j)] == reference[static_cast<std::size_t>(j)])
          << "seed " << j << " differs on " << threads << " threads";
  }
}

class NeuralThreads : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto weights = std::filesystem::path(NODTAMP_SOURCE_DATA_DIR) / "models" / "ndf_mug_small.safetensors";
    if (std::filesystem::exists(weights))
      field_ = std::make_unique<descriptor::neural::NdfField>(descriptor::neural::NdfField::load(weights));
  }
  static void TearDownTestSuite() { field_.reset(); }
  static std::unique_ptr<descriptor::neural::NdfField> field_;
};
std::unique_ptr<descriptor::neural::NdfField> NeuralThreads::field_;

TEST_F(NeuralThreads, EncodingAndOptimizationMatchTheSingleThreadedResults) {
  if (!field_) GTEST_SKIP() << "data/models/ndf_mug_small.safetensors is missing";
  const auto& field = *field_;
  // Encoding: each job encodes its own cloud on the shared network.
  // Kept small: under TSan the network runs ~20x slower than in Release.
  const int clouds = 2;
  const auto encode_job = [&](int j) -> Eigen::MatrixXf {
    return field.encode(test::sample_cup({}, 100, static_cast<std::uint64_t>(10 + j), 0.0005)).latent;
  };
  const auto latents = run_jobs<Eigen::MatrixXf>(1, clouds, encode_job);
  for (int threads : kThreadCounts) {
    const auto parallel = run_jobs<Eigen::MatrixXf>(threads, clouds, encode_job);
    for (int j = 0; j < clouds; ++j)
      EXPECT_TRUE(same_bits(parallel[static_cast<std::size_t>(j)], latents[static_cast<std::size_t>(j)]))
          << "latent of cloud " << j << " differs on " << threads << " threads";
  }
  // Optimization: a small budget (the network is the expensive part), shared shape and targets.
  const auto shape = field.encode(test::sample_cup({}, 100, 10, 0.0005));
  const Points X = descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), 16, 21);
  const test::CupParams cup;
  const Features z = descriptor::features_at(field, shape, X, se3::make_pose(Eigen::Matrix3d::Identity(), cup.handle_apex()));
  optimize::OptimizeSettings settings;
  settings.num_starts = 2;
  settings.start_candidates = 2;
  settings.coarse_queries = 8;
  settings.coarse_iterations = 2;
  settings.refine_starts = 1;
  settings.refine_queries = 0;
  settings.max_iterations = 3;
  const int jobs = 2;
  const auto job = [&](int j) { return run_optimize(field, shape, X, z, settings, j); };
  const auto reference = run_jobs<OptimizeOutcome>(1, jobs, job);
  for (int threads : kThreadCounts) {
    const auto parallel = run_jobs<OptimizeOutcome>(threads, jobs, job);
    for (int j = 0; j < jobs; ++j)
      EXPECT_TRUE(parallel[static_cast<std::size_t>(j)] == reference[static_cast<std::size_t>(j)])
          << "seed " << j << " differs on " << threads << " threads";
  }
}

// ---- RRT-Connect on one const scene ----------------------------------------------------------------------------

/// The tabletop of tests/motion/rrt_connect_test.cpp: a table box and three objects given only as point clouds.
collision::Scene<PandaArm> tabletop() {
  collision::Scene<PandaArm> scene{PandaArm{}};
  se3::Pose table = se3::Pose::Identity();
  table.translation() = Eigen::Vector3d(0.5, 0.0, -0.02);
  scene.add_box("table", table, Eigen::Vector3d(0.4, 0.6, 0.015));
  Rng rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d centers[3] = {{0.5, 0.0, 0.12}, {0.45, 0.42, 0.1}, {0.45, -0.42, 0.1}};
  for (int o = 0; o < 3; ++o) {
    Eigen::Matrix3Xd cloud(3, 1000);
    for (int i = 0; i < 1000; ++i) {
      const double a = 2.0 * 3.14159265358979323846 * u(rng), h = (o == 0 ? 0.24 : 0.2) * (u(rng) - 0.5);
      cloud.col(i) = centers[o] + Eigen::Vector3d(0.05 * std::cos(a), 0.05 * std::sin(a), h);
    }
    scene.add_cloud("object" + std::to_string(o), cloud, 0.005);
  }
  return scene;
}

struct PlanOutcome {
  motion::PlanStatus status{};
  std::vector<PandaArm::Configuration> path;
  std::uint64_t state_checks = 0;
  int iterations = 0;
};

bool operator==(const PlanOutcome& a, const PlanOutcome& b) {
  if (a.status != b.status || a.path.size() != b.path.size() || a.state_checks != b.state_checks ||
      a.iterations != b.iterations)
    return false;
  for (std::size_t i = 0; i < a.path.size(); ++i)
    if (!same_bits(a.path[i], b.path[i])) return false;
  return true;
}

TEST(Threads, RrtConnectOnOneConstSceneMatchesTheSingleThreadedResults) {
  const auto scene = tabletop();
  PandaArm::Configuration start, goal;
  start << -0.4, 0.5, 0.0, -2.2, 0.0, 2.5, 0.785;
  goal << 0.4, 0.5, 0.0, -2.2, 0.0, 2.5, 0.785;
  ASSERT_TRUE(scene.valid(start));
  ASSERT_TRUE(scene.valid(goal));
  ASSERT_FALSE(scene.motion_valid(start, goal, 0.03)) << "the straight motion should be blocked";
  const int jobs = 6;
  const auto job = [&](int j) {
    motion::RrtConnectSettings settings;
    settings.seed = static_cast<std::uint64_t>(200 + j);
    settings.time_limit_s = kNoTimeLimit;
    settings.max_iterations = 20000;
    const auto r = motion::rrt_connect(scene.robot(), scene, start, goal, settings);
    return PlanOutcome{r.status, r.path, r.stats.state_checks, r.stats.iterations};
  };
  const auto reference = run_jobs<PlanOutcome>(1, jobs, job);
  int solved = 0;
  for (const auto& r : reference) solved += r.status == motion::PlanStatus::kSolved;
  EXPECT_GE(solved, jobs - 1) << "the tabletop should be solvable";
  for (int threads : kThreadCounts) {
    const auto parallel = run_jobs<PlanOutcome>(threads, jobs, job);
    for (int j = 0; j < jobs; ++j)
      EXPECT_TRUE(parallel[static_cast<std::size_t>(j)] == reference[static_cast<std::size_t>(j)])
          << "seed " << 200 + j << " differs on " << threads << " threads";
  }
}

// ---- IK on one const arm ---------------------------------------------------------------------------------------

struct IkOutcome {
  robot::IkStatus status{};
  PandaArm::Configuration q = PandaArm::Configuration::Zero();
  int attempts = 0;
  int iterations = 0;
};

bool operator==(const IkOutcome& a, const IkOutcome& b) {
  return a.status == b.status && same_bits(a.q, b.q) && a.attempts == b.attempts && a.iterations == b.iterations;
}

TEST(Threads, IkMatchesTheSingleThreadedResults) {
  const PandaArm arm;
  // Reachable targets (tool poses of random configurations) and, as job 0, one far out of reach.
  Rng rng(5);
  std::vector<se3::Pose> targets;
  for (int i = 0; i < 15; ++i) targets.push_back(arm.tool_pose(arm.random_configuration(rng)));
  targets[0].translation() = Eigen::Vector3d(3.0, 0.0, 0.5);
  const auto job = [&](int j) {
    robot::IkSettings settings;
    settings.seed = static_cast<std::uint64_t>(j);
    settings.time_limit_s = kNoTimeLimit;
    const auto r = robot::solve_ik(arm, targets[static_cast<std::size_t>(j)], settings);
    return IkOutcome{r.status, r.q, r.attempts, r.iterations};
  };
  const int jobs = static_cast<int>(targets.size());
  const auto reference = run_jobs<IkOutcome>(1, jobs, job);
  int solved = 0;
  for (const auto& r : reference) solved += r.status == robot::IkStatus::kSolved;
  EXPECT_GE(solved, jobs - 2);
  EXPECT_NE(reference[0].status, robot::IkStatus::kSolved);
  for (int threads : kThreadCounts) {
    const auto parallel = run_jobs<IkOutcome>(threads, jobs, job);
    for (int j = 0; j < jobs; ++j)
      EXPECT_TRUE(parallel[static_cast<std::size_t>(j)] == reference[static_cast<std::size_t>(j)])
          << "target " << j << " differs on " << threads << " threads";
  }
}

}  // namespace
