// NDF-OPTIMIZE over the analytic field: self-recovery from random starts (on P and on a rigidly moved P),
// warm starts, L1 loss, the generic L-BFGS path, category transfer between cups of different sizes, bad input.
#include <gtest/gtest.h>

#include <cstdio>

#include "../descriptor/test_shapes.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"

namespace {

using namespace nodtamp;
using descriptor::AnalyticField;
using descriptor::Features;
using descriptor::Points;
using optimize::OptimizeSettings;
using se3::Pose;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// A gripper-sized query box (8 x 8 x 8 cm), 500 points, in the gripper frame.
Points gripper_queries(int count = 500, std::uint64_t seed = 21) {
  return descriptor::box_query_points(Eigen::Vector3d::Constant(0.04), count, seed);
}

// A grasp-like pose: the gripper frame near the handle or the rim, random orientation.
Pose random_grasp(Rng& rng, const test::CupParams& cup) {
  std::uniform_int_distribution<int> which(0, 1);
  const Eigen::Vector3d site = which(rng) ? cup.handle_apex() : cup.rim_point();
  std::normal_distribution<double> n(0.0, 0.01);
  return se3::make_pose(so3::random_rotation(rng), site + Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

// One grasp problem: a 1000-point cup cloud (seed cloud_seed), 200 gripper queries, the features of a random grasp.
struct GraspProblem {
  AnalyticField::Shape shape;
  Points queries;
  Pose world_T_grasp;
  Features target;
};
GraspProblem grasp_problem(const AnalyticField& field, std::uint64_t cloud_seed, std::uint64_t grasp_seed) {
  const test::CupParams cup;
  GraspProblem p{field.encode(test::sample_cup(cup, 1000, cloud_seed, 0.0005)), gripper_queries(200), Pose::Identity(), {}};
  Rng rng(grasp_seed);
  p.world_T_grasp = random_grasp(rng, cup);
  p.target = descriptor::features_at(field, p.shape, p.queries, p.world_T_grasp);
  return p;
}

bool close(const Pose& a, const Pose& b, double metres, double radians) {
  const auto d = se3::distance(a, b);
  return d.translation <= metres && d.rotation <= radians;
}

TEST(NdfOptimize, SelfRecoveryOnPAndOnMovedP) {
  const AnalyticField field;
  const test::CupParams cup;
  const Points cloud = test::sample_cup(cup, 2000, 1, 0.0005);
  const auto shape = field.encode(cloud);
  const Points X = gripper_queries();
  Rng rng(2);
  const int cases = 20;
  int ok = 0, ok_moved = 0;
  double worst_time = 0, total_time = 0;
  for (int c = 0; c < cases; ++c) {
    const Pose T_star = random_grasp(rng, cup);
    const Features z = descriptor::features_at(field, shape, X, T_star);
    OptimizeSettings settings;
    settings.seed = static_cast<std::uint64_t>(c);
    // The default settings (10 starts, each screened from 32 candidates): the target configuration.
    const auto r = optimize::optimize(field, shape, X, z, settings);
    ok += close(r.world_T_local, T_star, 0.002, 2 * kDeg);
    total_time += r.time_s;
    worst_time = std::max(worst_time, r.time_s);
    // The same problem after a rigid motion R of the cloud: the answer is R T*.
    const Pose R = se3::random_pose(rng);
    const auto moved = field.encode(test::transform(R, cloud));
    const auto r2 = optimize::optimize(field, moved, X, z, settings);
    ok_moved += close(r2.world_T_local, R * T_star, 0.002, 2 * kDeg);
    EXPECT_EQ(r.starts.size(), 10u);
  }
  std::printf("self-recovery %d/%d, moved %d/%d, mean %.2f ms, worst %.2f ms\n", ok, cases, ok_moved, cases,
              1e3 * total_time / cases, 1e3 * worst_time);
  EXPECT_GE(ok, 19);
  EXPECT_GE(ok_moved, 19);
}

TEST(NdfOptimize, WarmStartConvergesFromANearbyPose) {
  const AnalyticField field;
  const test::CupParams cup;
  const auto shape = field.encode(test::sample_cup(cup, 2000, 3, 0.0005));
  const Points X = gripper_queries();
  Rng rng(4);
  for (int c = 0; c < 10; ++c) {
    const Pose T_star = random_grasp(rng, cup);
    const Features z = descriptor::features_at(field, shape, X, T_star);
    // One trajectory step away: ~5 mm and ~3 degrees.
    const Pose warm = se3::perturb(T_star, se3::random_tangent(rng, 0.003, 0.03));
    const auto r = optimize::optimize(field, shape, X, z, {}, warm);
    ASSERT_EQ(r.starts.size(), 1u);
    EXPECT_TRUE(r.starts[0].warm);
    EXPECT_TRUE(close(r.world_T_local, T_star, 1e-4, 0.01 * kDeg)) << "case " << c;
    EXPECT_EQ(r.status, optimize::OptimizeStatus::kConverged);
    EXPECT_LT(r.iterations, 15);
  }
}

TEST(NdfOptimize, L1LossRecovers) {
  const AnalyticField field;
  const test::CupParams cup;
  const auto shape = field.encode(test::sample_cup(cup, 2000, 5, 0.0005));
  const Points X = gripper_queries();
  Rng rng(6);
  int ok = 0;
  for (int c = 0; c < 10; ++c) {
    const Pose T_star = random_grasp(rng, cup);
    const Features z = descriptor::features_at(field, shape, X, T_star);
    OptimizeSettings settings;
    settings.loss = optimize::Loss::kL1;
    settings.num_starts = 30;
    settings.seed = static_cast<std::uint64_t>(c);
    ok += close(optimize::optimize(field, shape, X, z, settings).world_T_local, T_star, 0.002, 2 * kDeg);
  }
  EXPECT_GE(ok, 9);
}

// The analytic field without its Jacobians: exercises the generic (forward + backward, L-BFGS) path.
struct GradientOnlyField {
  AnalyticField inner;
  using Shape = AnalyticField::Shape;
  using Workspace = AnalyticField::Workspace;
  Shape encode(const Points& cloud) const { return inner.encode(cloud); }
  Eigen::Index feature_dim() const { return inner.feature_dim(); }
  void forward(const Shape& s, const Points& q, Features& f, Workspace& w) const { inner.forward(s, q, f, w); }
  void backward(const Shape& s, Workspace& w, const Features& u, Points& g) const { inner.backward(s, w, u, g); }
};
static_assert(descriptor::DescriptorField<GradientOnlyField>);
static_assert(!descriptor::DescriptorFieldWithJacobian<GradientOnlyField>);

TEST(NdfOptimize, GenericFieldUsesLbfgs) {
  const GradientOnlyField field;
  const test::CupParams cup;
  const auto shape = field.encode(test::sample_cup(cup, 2000, 7, 0.0005));
  const Points X = gripper_queries();
  Rng rng(8);
  int ok = 0, ok_warm = 0;
  for (int c = 0; c < 10; ++c) {
    const Pose T_star = random_grasp(rng, cup);
    const Features z = descriptor::features_at(field, shape, X, T_star);
    OptimizeSettings settings;
    settings.seed = static_cast<std::uint64_t>(c);
    settings.num_starts = 30;
    settings.coarse_iterations = 60;
    settings.max_iterations = 200;
    const auto r = optimize::optimize(field, shape, X, z, settings);
    EXPECT_NE(r.message.find("L-BFGS"), std::string::npos);
    ok += close(r.world_T_local, T_star, 0.002, 2 * kDeg);
    const auto rw = optimize::optimize(field, shape, X, z, settings,
                                       se3::perturb(T_star, se3::random_tangent(rng, 0.003, 0.03)));
    ok_warm += close(rw.world_T_local, T_star, 0.001, 1 * kDeg);
  }
  std::printf("L-BFGS: random starts %d/10, warm %d/10\n", ok, ok_warm);
  EXPECT_GE(ok, 5);  // first-order steps: slower than LM per start (docs/descriptor.md, known gaps)
  EXPECT_GE(ok_warm, 10);
}

TEST(NdfOptimize, CategoryTransferBetweenCupSizes) {
  // A handle grasp and a rim grasp recorded on the demonstration cup land on the handle and the rim of cups of
  // other sizes, placed anywhere. Tolerance: the gripper origin within 1 cm of the corresponding point (handle
  // apex) or of the rim circle (the rim is symmetric about the axis, so only the distance to the circle counts).
  const AnalyticField field;
  const test::CupParams demo;
  const auto demo_shape = field.encode(test::sample_cup(demo, 2000, 9, 0.0005));
  const Points X = gripper_queries();
  const Pose handle_grasp = se3::make_pose(so3::exp(Eigen::Vector3d(0, 0.5 * 3.14159265, 0)), demo.handle_apex());
  const Pose rim_grasp = se3::make_pose(so3::exp(Eigen::Vector3d(3.14159265, 0, 0)), demo.rim_point());
  const Features z_handle = descriptor::features_at(field, demo_shape, X, handle_grasp);
  const Features z_rim = descriptor::features_at(field, demo_shape, X, rim_grasp);

  std::vector<test::CupParams> others(4);
  others[0].radius = 0.033, others[0].height = 0.085, others[0].handle_major = 0.02, others[0].handle_center_z = 0.042;
  others[1].radius = 0.048, others[1].height = 0.12, others[1].handle_major = 0.03, others[1].handle_center_z = 0.06;
  others[2].radius = 0.04, others[2].height = 0.09, others[2].handle_major = 0.022, others[2].handle_center_z = 0.05;
  others[3].radius = 0.045, others[3].height = 0.11, others[3].handle_major = 0.028, others[3].handle_center_z = 0.052;
  Rng rng(10);
  int handle_ok = 0, rim_ok = 0;
  for (std::size_t k = 0; k < others.size(); ++k) {
    const auto& cup = others[k];
    const Pose world_T_cup = se3::random_pose(rng);
    const auto shape = field.encode(test::transform(world_T_cup, test::sample_cup(cup, 1500, 20 + k, 0.001)));
    OptimizeSettings settings;
    settings.num_starts = 30;
    settings.refine_starts = 4;
    const auto rh = optimize::optimize(field, shape, X, z_handle, settings);
    const Eigen::Vector3d handle_site = se3::inverse(world_T_cup) * rh.world_T_local.translation();
    const double handle_error = (handle_site - cup.handle_apex()).norm();
    const auto rr = optimize::optimize(field, shape, X, z_rim, settings);
    const Eigen::Vector3d rim_site = se3::inverse(world_T_cup) * rr.world_T_local.translation();
    const double rim_error = std::hypot(std::hypot(rim_site.x(), rim_site.y()) - cup.rim_radius(),
                                        rim_site.z() - cup.height);
    std::printf("cup %zu: handle error %.1f mm (cost %.4f), rim error %.1f mm (cost %.4f)\n", k, 1e3 * handle_error,
                rh.cost, 1e3 * rim_error, rr.cost);
    handle_ok += handle_error < 0.01;
    rim_ok += rim_error < 0.01;
  }
  EXPECT_EQ(handle_ok, 4);
  EXPECT_EQ(rim_ok, 4);
}

TEST(NdfOptimize, SeededAndReproducible) {
  const AnalyticField field;
  const auto [shape, X, T_star, z] = grasp_problem(field, 11, 12);
  OptimizeSettings settings;
  settings.seed = 99;
  const auto a = optimize::optimize(field, shape, X, z, settings);
  const auto b = optimize::optimize(field, shape, X, z, settings);
  EXPECT_TRUE(a.world_T_local.isApprox(b.world_T_local, 0.0));
  EXPECT_EQ(a.cost, b.cost);
  settings.seed = 100;
  const auto c = optimize::optimize(field, shape, X, z, settings);
  EXPECT_FALSE(a.starts[1].initial_pose.isApprox(c.starts[1].initial_pose));
}

TEST(NdfOptimize, TimeLimitStillReturnsAPose) {
  const AnalyticField field;
  const auto shape = field.encode(test::sample_cup({}, 1000, 13, 0.0005));
  const Points X = gripper_queries(200);
  const Features z = descriptor::features_at(field, shape, X, Pose::Identity());
  OptimizeSettings settings;
  settings.time_limit_s = 1e-9;
  const auto r = optimize::optimize(field, shape, X, z, settings);
  EXPECT_EQ(r.status, optimize::OptimizeStatus::kTimeLimit);
  EXPECT_TRUE(se3::is_pose(r.world_T_local));
  EXPECT_TRUE(std::isfinite(r.cost));
}

TEST(NdfOptimize, RejectsBadInput) {
  const AnalyticField field;
  const auto shape = field.encode(test::sample_cup({}, 500, 14));
  const Points X = gripper_queries(50);
  const Features z = descriptor::features_at(field, shape, X, Pose::Identity());
  const Eigen::Index d = field.feature_dim();
  EXPECT_THROW(optimize::optimize(field, shape, Points(3, 0), Features(d, 0)), InvalidArgument);
  EXPECT_THROW(optimize::optimize(field, shape, X, Features::Zero(d - 1, 50)), InvalidArgument);
  EXPECT_THROW(optimize::optimize(field, shape, X, Features::Zero(d, 49)), InvalidArgument);
  Features bad = z;
  bad(3, 7) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(optimize::optimize(field, shape, X, bad), InvalidArgument);
  Points bad_x = X;
  bad_x(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(optimize::optimize(field, shape, bad_x, z), InvalidArgument);
  Pose not_rigid = Pose::Identity();
  not_rigid.linear() *= 2.0;
  EXPECT_THROW(optimize::optimize(field, shape, X, z, {}, not_rigid), InvalidArgument);
  OptimizeSettings none;
  none.num_starts = 0;
  EXPECT_THROW(optimize::optimize(field, shape, X, z, none), InvalidArgument);
  OptimizeSettings lm_on_generic;
  lm_on_generic.method = optimize::Method::kLevenbergMarquardt;
  EXPECT_THROW(optimize::optimize(GradientOnlyField{}, shape, X, z, lm_on_generic), InvalidArgument);
}

}  // namespace

namespace {

// The yaw-only search (UprightConstraint): every result keeps the reference tilt exactly, and a pose that has that
// tilt is recovered from random yaw starts; a reference that is not a rotation is rejected.
TEST(NdfOptimize, UprightSearchKeepsTheTiltAndRecoversYawAndPosition) {
  const AnalyticField field;
  const test::CupParams cup;
  const Points cloud = test::sample_cup(cup, 2000, 3, 0.0005);
  const auto shape = field.encode(cloud);
  const Points X = gripper_queries();
  const Eigen::Matrix3d reference = (Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitX()) *
                                     Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitY())).toRotationMatrix();
  Rng rng(5);
  std::uniform_real_distribution<double> yaw(-3.1, 3.1);
  int recovered = 0;
  const int cases = 8;
  for (int c = 0; c < cases; ++c) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix() * reference;
    const Pose T_star = se3::make_pose(R, cup.rim_point());
    const Features z = descriptor::features_at(field, shape, X, T_star);
    OptimizeSettings settings;
    settings.seed = static_cast<std::uint64_t>(c);
    settings.upright = optimize::UprightConstraint{Eigen::Vector3d::UnitZ(), reference};
    const auto r = optimize::optimize(field, shape, X, z, settings);
    // R_found R_ref^-1 is a rotation about the world z axis: its z column is z.
    const Eigen::Matrix3d yaw_only = r.world_T_local.linear() * reference.transpose();
    EXPECT_NEAR(yaw_only(2, 2), 1.0, 1e-9) << "case " << c;
    recovered += close(r.world_T_local, T_star, 0.002, 2 * kDeg);
  }
  EXPECT_GE(recovered, cases - 1);
  OptimizeSettings bad;
  bad.upright = optimize::UprightConstraint{Eigen::Vector3d::UnitZ(), 2.0 * reference};
  const Features z = descriptor::features_at(field, shape, X, se3::make_pose(reference, cup.rim_point()));
  EXPECT_THROW(optimize::optimize(field, shape, X, z, bad), InvalidArgument);
  bad.upright = optimize::UprightConstraint{Eigen::Vector3d::Zero(), reference};
  EXPECT_THROW(optimize::optimize(field, shape, X, z, bad), InvalidArgument);
}

TEST(NdfOptimize, FixedYawSearchMovesOnlyTheTranslation) {
  const AnalyticField field;
  const test::CupParams cup;
  const Points cloud = test::sample_cup(cup, 2000, 3, 0.0005);
  const auto shape = field.encode(cloud);
  const Points X = gripper_queries();
  Rng rng(11);
  std::uniform_real_distribution<double> yaw(-3.1, 3.1), offset(-0.012, 0.012);
  int recovered = 0;
  const int cases = 6;
  for (int c = 0; c < cases; ++c) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Pose T_star = se3::make_pose(R, cup.rim_point());
    const Features z = descriptor::features_at(field, shape, X, T_star);
    // The start has the right rotation and a translation a centimetre off; a rotated start must keep its rotation.
    const Pose start = se3::make_pose(R, cup.rim_point() + Eigen::Vector3d(offset(rng), offset(rng), offset(rng)));
    OptimizeSettings settings;
    settings.seed = static_cast<std::uint64_t>(c);
    settings.num_starts_with_warm = 0;
    settings.upright = optimize::UprightConstraint{Eigen::Vector3d::UnitZ(), R, true};
    const auto r = optimize::optimize(field, shape, X, z, settings, start);
    EXPECT_LT((r.world_T_local.linear() - R).norm(), 1e-9) << "case " << c;
    recovered += (r.world_T_local.translation() - T_star.translation()).norm() < 0.002;
    const Pose turned = se3::make_pose(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R,
                                       start.translation());
    const auto kept = optimize::optimize(field, shape, X, z, settings, turned);
    EXPECT_LT((kept.world_T_local.linear() - turned.linear()).norm(), 1e-9) << "case " << c;
  }
  EXPECT_GE(recovered, cases - 1);
}

}  // namespace

TEST(NdfOptimize, RefinedStartsReportWhereTheyEndedAndSeparationKeepsOnePerBasin) {
  const AnalyticField field;
  const auto [shape, X, T_star, z] = grasp_problem(field, 31, 32);
  OptimizeSettings settings;
  settings.num_starts = 12;
  settings.refine_starts = 12;
  settings.refine_queries = 0;  // refine on all queries: final_cost is then the cost at final_pose
  settings.seed = 5;
  const auto all = optimize::optimize(field, shape, X, z, settings);
  int refined = 0;
  for (const auto& s : all.starts) {
    if (!s.refined) continue;
    ++refined;
    const Features f = descriptor::features_at(field, shape, X, s.final_pose);
    EXPECT_NEAR(0.5 * (f - z).squaredNorm() / static_cast<double>(X.cols()), s.final_cost, 1e-9 + 1e-6 * s.final_cost);
  }
  EXPECT_EQ(refined, 12);  // refine_starts >= the starts: no halving
  // A separation wider than the search space leaves one start per run: every coarse pose is "near" the first.
  settings.refine_separation = 10.0;
  settings.refine_separation_rad = 10.0;
  const auto one = optimize::optimize(field, shape, X, z, settings);
  int refined_one = 0;
  for (const auto& s : one.starts) refined_one += s.refined;
  EXPECT_EQ(refined_one, 1);
  settings.refine_separation = -1.0;
  EXPECT_THROW(optimize::optimize(field, shape, X, z, settings), InvalidArgument);
}

TEST(NdfOptimize, SeedStartsAreAlwaysRefinedAndFindTheirBasin) {
  const AnalyticField field;
  Rng rng(41);
  int seeded_found = 0, random_found = 0;
  for (int c = 0; c < 8; ++c) {
    const auto [shape, X, T_star, z] = grasp_problem(field, 50 + c, 60 + c);
    OptimizeSettings settings;
    settings.num_starts = 2;
    settings.start_candidates = 1;  // plain random starts: in SE(3) they rarely land in the grasp's basin
    settings.refine_starts = 1;     // the random starts are halved to 1: the seed starts must survive that
    settings.seed = 70 + c;
    const auto plain = optimize::optimize(field, shape, X, z, settings);
    // Two seed starts: one a trajectory step from the optimum, one far off (it must not crowd the first out).
    const Pose near = se3::perturb(T_star, se3::random_tangent(rng, 0.003, 0.03));
    const Pose far = se3::perturb(T_star, se3::random_tangent(rng, 0.2, 2.0));
    settings.seed_starts = {near, far};
    const auto seeded = optimize::optimize(field, shape, X, z, settings);
    ASSERT_EQ(seeded.starts.size(), plain.starts.size() + 2);
    int refined_random = 0;
    for (std::size_t i = 0; i < seeded.starts.size(); ++i) {
      const auto& st = seeded.starts[i];
      const bool is_seed = i + 2 >= seeded.starts.size();
      EXPECT_EQ(st.seeded, is_seed);
      if (is_seed) {
        EXPECT_TRUE(st.refined);
        EXPECT_FALSE(st.pruned);
        EXPECT_TRUE(std::isnan(st.coarse_cost)) << "seed starts skip the coarse stage";
      } else {
        refined_random += st.refined;
      }
    }
    EXPECT_EQ(refined_random, settings.refine_starts);  // seed starts do not count in refine_starts
    EXPECT_TRUE(seeded.starts[seeded.starts.size() - 2].initial_pose.isApprox(near));
    EXPECT_LE(seeded.cost, plain.cost + 1e-12);
    seeded_found += close(seeded.world_T_local, T_star, 1e-3, 1.0 * kDeg);
    random_found += close(plain.world_T_local, T_star, 1e-3, 1.0 * kDeg);
  }
  EXPECT_EQ(seeded_found, 8);
  EXPECT_LT(random_found, seeded_found) << "the case needs the seed start: 2 random starts in SE(3) should miss";
  // Seed starts alone are a valid run; a NaN seed start is an error.
  const auto [shape, X, T_star, z] = grasp_problem(field, 80, 81);
  OptimizeSettings only;
  only.num_starts = 0;
  only.seed_starts = {se3::perturb(T_star, se3::random_tangent(rng, 0.003, 0.03))};
  const auto r = optimize::optimize(field, shape, X, z, only);
  ASSERT_EQ(r.starts.size(), 1u);
  EXPECT_TRUE(close(r.world_T_local, T_star, 1e-3, 1.0 * kDeg));
  only.seed_starts.front().translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(optimize::optimize(field, shape, X, z, only), InvalidArgument);
  only.seed_starts.clear();
  EXPECT_THROW(optimize::optimize(field, shape, X, z, only), InvalidArgument);  // no starts at all
}

TEST(NdfOptimize, LocalFeatureWeightsFavourTheFineLevels) {
  const AnalyticField field;
  const Eigen::VectorXd w = field.local_feature_weights();
  ASSERT_EQ(w.size(), field.feature_dim());
  // Default levels h = 0.25, 0.5, 1, 2: weights min(1, 0.5 / h) = 1, 1, 0.5, 0.25 (three rows each), r as the last.
  const double expected[] = {1, 1, 1, 1, 1, 1, 0.5, 0.5, 0.5, 0.25, 0.25, 0.25, 0.25};
  for (Eigen::Index i = 0; i < w.size(); ++i) EXPECT_DOUBLE_EQ(w(i), expected[i]) << "row " << i;
  // The optimizer reports the cost under them when asked: at the true pose it stays 0, elsewhere it differs.
  const auto [shape, X, T_star, z] = grasp_problem(field, 33, 34);
  OptimizeSettings settings;
  settings.num_starts = 1;
  settings.max_iterations = 0;
  settings.coarse_iterations = 0;
  settings.refine_queries = 0;
  settings.seed = 3;
  const auto plain = optimize::optimize(field, shape, X, z, settings);
  settings.use_local_feature_weights = true;
  const auto local = optimize::optimize(field, shape, X, z, settings);
  ASSERT_TRUE(plain.world_T_local.isApprox(local.world_T_local, 0.0));  // the same start, not moved
  EXPECT_LT(local.cost, plain.cost);  // rows weighted <= 1, some < 1
  EXPECT_GT(local.cost, 0.0);
}

TEST(NdfOptimize, EvaluateCostsIsTheReportedFinalCost) {
  // evaluate_costs(T) = final_cost of a start refined to T, under the same settings (plain and local weights).
  const AnalyticField field;
  const auto [shape, X, T_star, z] = grasp_problem(field, 35, 36);
  for (const bool local : {false, true}) {
    OptimizeSettings settings;
    settings.num_starts = 6;
    settings.refine_starts = 6;
    settings.use_local_feature_weights = local;
    settings.seed = 9;
    const auto r = optimize::optimize(field, shape, X, z, settings);
    std::vector<se3::Pose> poses;
    std::vector<double> reported;
    for (const auto& s : r.starts)
      if (s.refined) poses.push_back(s.final_pose), reported.push_back(s.final_cost);
    poses.push_back(T_star);
    const auto costs = optimize::evaluate_costs(field, shape, X, z, settings, poses);
    ASSERT_EQ(costs.size(), poses.size());
    for (std::size_t i = 0; i + 1 < poses.size(); ++i)
      EXPECT_NEAR(costs[i], reported[i], 1e-12 + 1e-9 * reported[i]) << "start " << i << (local ? " (local)" : "");
    EXPECT_NEAR(costs.back(), 0.0, 1e-12);  // the true pose reproduces the target features
  }
  OptimizeSettings settings;
  se3::Pose bad = T_star;
  bad.translation().x() = std::nan("");
  EXPECT_THROW(optimize::evaluate_costs(field, shape, X, z, settings, {bad}), InvalidArgument);
  EXPECT_THROW(optimize::evaluate_costs(field, shape, X, Features(z.leftCols(3)), settings, {T_star}), InvalidArgument);
  EXPECT_TRUE(optimize::evaluate_costs(field, shape, X, z, settings, {}).empty());
}

// One iteration moves the pose by at most max_step_translation (and max_step_rotation): from 1 cm off the optimum,
// five iterations of at most 1 mm end at least 5 mm short of it, where the default bound lets them arrive; on both
// methods. (A learned field's flat directions once put the queries 2e11 m away before the bound.)
TEST(NdfOptimize, StepsAreBoundedByTheSettings) {
  const AnalyticField field;
  const test::CupParams cup;
  const auto shape = field.encode(test::sample_cup(cup, 2000, 3, 0.0005));
  const Points X = gripper_queries(200);
  Rng rng(31);
  for (const auto method : {optimize::Method::kLevenbergMarquardt, optimize::Method::kLbfgs}) {
    for (int c = 0; c < 3; ++c) {
      const Pose T_star = random_grasp(rng, cup);
      const Features z = descriptor::features_at(field, shape, X, T_star);
      const Pose warm = se3::make_pose(T_star.linear(), T_star.translation() + Eigen::Vector3d(0.01, 0.0, 0.0));
      OptimizeSettings settings;
      settings.method = method;
      settings.num_starts_with_warm = 0;
      settings.max_iterations = method == optimize::Method::kLbfgs ? 200 : 30;
      const auto free_run = optimize::optimize(field, shape, X, z, settings, warm);
      EXPECT_TRUE(close(free_run.world_T_local, T_star, 0.001, 1 * kDeg)) << "start " << c;
      settings.max_iterations = 5;
      settings.max_step_translation = 0.001;
      const auto bounded = optimize::optimize(field, shape, X, z, settings, warm);
      EXPECT_LE(se3::distance(bounded.world_T_local, warm).translation, 0.005 + 1e-9) << "start " << c;
      EXPECT_GE(se3::distance(bounded.world_T_local, T_star).translation, 0.005 - 1e-9) << "start " << c;
    }
  }
  OptimizeSettings bad;
  bad.max_step_rotation = 0.0;
  EXPECT_THROW(optimize::optimize(field, shape, X, descriptor::features_at(field, shape, X, Pose::Identity()), bad),
               InvalidArgument);
}
