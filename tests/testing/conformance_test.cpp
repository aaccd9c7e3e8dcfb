// The conformance suites of nodtamp/testing/ on every robot, checker and field the project ships (and on the example
// arm of examples/custom_robot), and on deliberately broken types, each of which must be reported by the check it
// breaks. The suites themselves know nothing of GoogleTest: a report is a struct, read here with EXPECT_*.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <iostream>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "custom_robot_arm.hpp"  // examples/: the user's arm of examples/custom_robot.cpp
#include "nodtamp/collision/fcl_checker.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/collision/validity_checker.hpp"
#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/neural/ndf_field.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/robot/planar_arm.hpp"
#include "nodtamp/robot/urdf_arm.hpp"
#include "nodtamp/testing/descriptor_field_conformance.hpp"
#include "nodtamp/testing/robot_conformance.hpp"
#include "nodtamp/testing/validity_checker_conformance.hpp"

#include "../descriptor/test_shapes.hpp"
#include "../neural/ndf_test_support.hpp"

namespace nodtamp {
namespace {

using descriptor::Features;
using descriptor::Points;
using robot::PandaArm;
using robot::PlanarArm;
using robot::UrdfArm;
using testing::ConformanceReport;

// ---- helpers ------------------------------------------------------------------------------------------------

void expect_conforms(const ConformanceReport& report, int min_checks) {
  EXPECT_TRUE(report.passed()) << report.summary();
  EXPECT_GE(report.checks, min_checks) << report.summary();  // the suite did run its checks
  if (report.passed()) std::cout << "[conformance] " << report.summary() << "\n";  // the counts and notes
}

/// The report failed `check`, and one of its messages names that check and contains `detail`.
void expect_fails(const ConformanceReport& report, const std::string& check, const std::string& detail = "") {
  EXPECT_FALSE(report.passed());
  EXPECT_TRUE(report.failed(check)) << "expected a failure of " << check << "; got\n" << report.summary();
  bool named = false;
  for (const auto& f : report.failures) named |= f.rfind(check + ": ", 0) == 0 && f.find(detail) != std::string::npos;
  EXPECT_TRUE(named) << "no message \"" << check << ": ..." << detail << "...\" in\n" << report.summary();
}

/// Only the checks in `allowed` failed (a broken type breaks what it breaks, not everything).
void expect_only(const ConformanceReport& report, std::initializer_list<std::string> allowed) {
  for (const auto& [name, count] : report.failed_by_check)
    EXPECT_NE(std::find(allowed.begin(), allowed.end(), name), allowed.end())
        << name << " failed " << count << " times unexpectedly:\n" << report.summary();
}

ConformanceReport robot_and_spheres(const auto& robot) {
  ConformanceReport report = testing::check_robot(robot);
  report.merge(testing::check_sphere_robot(robot));
  return report;
}

const std::string kUrdf = std::string(NODTAMP_SOURCE_DATA_DIR) + "/robots/panda.urdf";
const std::string kSpheres = std::string(NODTAMP_SOURCE_DATA_DIR) + "/robots/panda_spheres.txt";

UrdfArm urdf_panda(const std::string& tip = "panda_hand_tcp", const se3::Pose& tip_T_tool = se3::Pose::Identity()) {
  UrdfArm arm = UrdfArm::from_file(kUrdf, "panda_link0", tip, tip_T_tool);
  std::ifstream in(kSpheres);
  if (!in) throw std::runtime_error("cannot open " + kSpheres);
  arm.load_collision_spheres(in, kSpheres);
  return arm;
}

// ---- the shipped robots -------------------------------------------------------------------------------------

TEST(RobotConformance, PandaArmWithPandaMdFingers) {
  const PandaArm arm;
  static_assert(robot::RobotWithLinkFrames<PandaArm> && robot::RobotWithHand<PandaArm>);
  expect_conforms(robot_and_spheres(arm), 500);
}

TEST(RobotConformance, PandaArmWithFingerBoxSpheresHalfOpen) {
  const PandaArm arm(se3::Pose::Identity(), 0.03, PandaArm::FingerSpheres::kFingerBox);
  expect_conforms(robot_and_spheres(arm), 500);
}

TEST(RobotConformance, PandaArmOnAMovedBase) {
  Rng rng(12);
  const PandaArm arm(se3::random_pose(rng), 0.05);
  expect_conforms(robot_and_spheres(arm), 500);
}

TEST(RobotConformance, PlanarArms) {
  expect_conforms(robot_and_spheres(PlanarArm<2>({0.5, 0.3})), 100);
  expect_conforms(robot_and_spheres(PlanarArm<3>({0.4, 0.3, 0.2}, 1.5, 2, 0.02)), 100);
  expect_conforms(robot_and_spheres(PlanarArm<6>({0.3, 0.3, 0.2, 0.2, 0.1, 0.1})), 100);
}

TEST(RobotConformance, UrdfArmFromTheShippedPandaUrdf) {
  expect_conforms(robot_and_spheres(urdf_panda()), 500);
  // The same chain ending at the hand, the TCP given as tip_T_tool.
  expect_conforms(robot_and_spheres(urdf_panda("panda_hand", PandaArm::hand_T_tool())), 500);
}

TEST(RobotConformance, TheExampleArmOfCustomRobot) {
  expect_conforms(robot_and_spheres(custom_robot::FourDofArm{}), 100);
}

// ---- the shipped validity checkers ------------------------------------------------------------------------------

/// 400 points on the surface of a 0.16 m cube in front of the arm, and a shelf: obstacles that random straight
/// motions of the Panda cross.
Points block_cloud() {
  Points cloud(3, 400);
  Rng rng(5);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  std::uniform_int_distribution<int> face(0, 5);
  for (Eigen::Index i = 0; i < cloud.cols(); ++i) {
    Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const int f = face(rng);
    p[f / 2] = f % 2 ? 0.08 : -0.08;
    cloud.col(i) = Eigen::Vector3d(0.45, -0.3, 0.45) + p;
  }
  return cloud;
}
const collision::Box kShelf{se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.5, 0.25, 0.3)),
                            Eigen::Vector3d(0.15, 0.2, 0.02)};

TEST(ValidityCheckerConformance, JointLimitsChecker) {
  const PandaArm panda;
  const collision::JointLimitsChecker<PandaArm::Configuration> checker{panda.lower_limits(), panda.upper_limits()};
  testing::ValidityCheckerConformanceSettings settings;
  settings.check_reverse_motion = true;  // free space in a box: both directions are valid or not together
  settings.limit_margin = 0.2;
  const auto report = testing::check_validity_checker(checker, panda, settings);
  expect_conforms(report, 300);
  EXPECT_FALSE(report.failed("checker.limits"));
  // A dynamic-size configuration through the sampler overload.
  const PlanarArm<3> arm({0.4, 0.3, 0.2});
  const collision::JointLimitsChecker<Eigen::VectorXd> dynamic{Eigen::VectorXd(arm.lower_limits()),
                                                              Eigen::VectorXd(arm.upper_limits())};
  std::uniform_real_distribution<double> u(-3.2, 3.2);
  expect_conforms(testing::check_validity_checker(dynamic, [&](Rng& rng) {
    return Eigen::VectorXd(Eigen::Vector3d(u(rng), u(rng), u(rng)));
  }), 300);
}

TEST(ValidityCheckerConformance, SceneOfPandaWithACloudAndABox) {
  collision::Scene<PandaArm> scene{PandaArm{}};
  scene.add_cloud("block", block_cloud(), 0.01);
  scene.add_box("shelf", kShelf);
  testing::ValidityCheckerConformanceSettings settings;
  settings.check_reverse_motion = true;  // holds here too (the scene's motion grid is symmetric in a and b)
  settings.motions = 40;  // about 1 in 4 motions joins valid states; some of those cross an obstacle
  const auto report = testing::check_validity_checker(scene, scene.robot(), settings);
  expect_conforms(report, 500);
}

TEST(ValidityCheckerConformance, SceneOfTheExampleArm) {
  // The scene of examples/custom_robot.cpp.
  collision::Scene<custom_robot::FourDofArm> scene{custom_robot::FourDofArm{}};
  scene.add_box("table", se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.4, 0, -0.02)), {0.6, 0.6, 0.02});
  scene.add_sphere("post", Eigen::Vector3d(0.45, 0.0, 0.12), 0.08);
  scene.add_box("crate", se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0, -0.5, 0.1)), {0.1, 0.1, 0.1});
  expect_conforms(testing::check_validity_checker(scene, scene.robot()), 300);
}

TEST(ValidityCheckerConformance, FclCheckerSingleThreaded) {
  // FclChecker documents that one object must not be queried from two threads: threads = 1.
  collision::FclChecker<PandaArm> checker{PandaArm{}};
  checker.add_cloud(block_cloud(), 0.01);
  checker.add_box(kShelf);
  testing::ValidityCheckerConformanceSettings settings;
  settings.threads = 1;
  settings.samples = 24;
  settings.motions = 8;
  settings.resolution = 0.1;
  expect_conforms(testing::check_validity_checker(checker, checker.robot(), settings), 100);
}

// ---- the shipped descriptor fields ------------------------------------------------------------------------------

/// Query points near a cloud: points of it pushed off by up to 2 cm.
Points queries_near(const Points& cloud, int count, std::uint64_t seed) {
  Rng rng(seed);
  std::uniform_int_distribution<Eigen::Index> pick(0, cloud.cols() - 1);
  std::normal_distribution<double> n(0.0, 0.01);
  Points q(3, count);
  for (int i = 0; i < count; ++i) q.col(i) = cloud.col(pick(rng)) + Eigen::Vector3d(n(rng), n(rng), n(rng));
  return q;
}

/// A cup cloud dense enough for the analytic field's finest level (every point has neighbours within its
/// bandwidth; see AnalyticFieldOnASparseCloud below for what happens otherwise), placed at a random pose.
Points dense_cup(std::uint64_t seed) {
  Rng rng(seed);
  return se3::random_pose(rng) * test::sample_cup(test::CupParams{}, 2000, seed, 0.0005);
}

TEST(DescriptorFieldConformance, AnalyticField) {
  const descriptor::AnalyticField field;
  const Points cloud = dense_cup(3);
  const auto report = testing::check_descriptor_field(field, cloud, queries_near(cloud, 60, 2));
  expect_conforms(report, 10);
  EXPECT_FALSE(report.failed("field.jacobian"));
}

/// The float32 network needs float32 tolerances: invariance 1e-4 (tests/neural/ndf_field_test.cpp's bound), h = 1e-5 m
/// (larger steps cross ReLU kinks of the trained decoder: err 0.15 at h = 1e-4 on one query of the shipped model;
/// smaller ones drown in float32 rounding: 3e-3 at h = 3e-6), and a gradient bound of 3e-3 (1.2e-3 measured).
testing::DescriptorFieldConformanceSettings ndf_settings() {
  testing::DescriptorFieldConformanceSettings s;
  s.invariance_tolerance = 1e-4;
  s.step = 1e-5;
  s.gradient_tolerance = 3e-3;
  s.gradient_queries = 16;
  s.motions = 2;
  return s;
}

TEST(DescriptorFieldConformance, NdfFieldWithTheSmallTestWeights) {
  const auto dir = test::ndf_variant_dir("small_dense");
  ASSERT_FALSE(dir.empty()) << "tests/data/ndf/small_dense is missing";
  // As in ndf_field_test.cpp: fc_c scaled so that the latent (~1e-4 at random init) is O(1), else the
  // descriptors barely depend on the cloud and invariance would be checked on a nearly constant function.
  descriptor::neural::NdfWeights w = descriptor::neural::NdfWeights::load(dir / "weights.safetensors");
  w.fc_c *= 3000.0f;
  const descriptor::neural::NdfField field{descriptor::neural::NdfNetwork(std::move(w))};
  const auto io = io::SafetensorsFile::read(dir / "io.safetensors");
  const Eigen::Vector3d center = io.matrix<double>("center", 3, -1);
  // 150 of the (shuffled) 1000 points: the encoder is most of this test's time, under the sanitizers too.
  const Points cloud = test::points_tensor(io, "points").leftCols(150).colwise() + center;
  const Points queries = test::points_tensor(io, "queries").leftCols(60).colwise() + center;
  expect_conforms(testing::check_descriptor_field(field, cloud, queries, ndf_settings()), 10);
}

TEST(DescriptorFieldConformance, NdfFieldWithTheShippedMugModel) {
  const auto field = descriptor::neural::NdfField::load(std::string(NODTAMP_SOURCE_DATA_DIR) + "/models/ndf_mug_small.safetensors");
  Rng rng(4);
  const Points cloud = se3::random_pose(rng) * test::sample_cup(test::CupParams{}, 150, 2, 0.001);
  // Invariance err measured 1e-5 to 3.5e-5 over 8 motions on this cloud (up to 1.6e-4 on a 300-point cup, spread over
  // all queries: float32 rounding amplified by the trained network, not a jump).
  expect_conforms(testing::check_descriptor_field(field, cloud, queries_near(cloud, 60, 5), ndf_settings()), 10);
}

// ---- each suite can fail: broken robots ------------------------------------------------------------------------

/// A correct planar arm with one thing broken, chosen by `Fault`.
enum class Fault { kJacobianSign, kSwappedLimits, kLastLinkUnwritten, kStatefulRandom, kBadSpheres };
template <Fault kFault>
class BrokenArm {
 public:
  using Configuration = PlanarArm<3>::Configuration;
  int dof() const { return 3; }
  int num_links() const { return arm_.num_links(); }
  Configuration lower_limits() const { return kFault == Fault::kSwappedLimits ? arm_.upper_limits() : arm_.lower_limits(); }
  Configuration upper_limits() const { return kFault == Fault::kSwappedLimits ? arm_.lower_limits() : arm_.upper_limits(); }
  void link_poses(const Configuration& q, std::span<se3::Pose> world_T_links) const {
    if (kFault != Fault::kLastLinkUnwritten) return arm_.link_poses(q, world_T_links);
    std::array<se3::Pose, 4> all;
    arm_.link_poses(q, all);
    for (std::size_t i = 0; i + 1 < all.size(); ++i) world_T_links[i] = all[i];
  }
  se3::Pose tool_pose(const Configuration& q) const { return arm_.tool_pose(q); }
  Eigen::Matrix<double, 6, 3> tool_jacobian(const Configuration& q) const {
    Eigen::Matrix<double, 6, 3> J = arm_.tool_jacobian(q);
    if (kFault == Fault::kJacobianSign) J.col(1) = -J.col(1);
    return J;
  }
  Configuration random_configuration(Rng& rng) const {
    if (kFault != Fault::kStatefulRandom) return arm_.random_configuration(rng);
    Rng own(++draws_);  // ignores the caller's engine: not reproducible from its seed
    return arm_.random_configuration(own);
  }
  std::span<const robot::LinkSphere> collision_spheres() const {
    return kFault == Fault::kBadSpheres ? std::span<const robot::LinkSphere>(bad_spheres_) : arm_.collision_spheres();
  }
  bool self_collision_excluded(int a, int b) const {
    if (kFault == Fault::kBadSpheres) return a < b || (a == 2 && b == 2 ? false : a == b);  // asymmetric, (2, 2) not
    return arm_.self_collision_excluded(a, b);
  }

 private:
  PlanarArm<3> arm_{{0.4, 0.3, 0.2}};
  std::vector<robot::LinkSphere> bad_spheres_{{1, Eigen::Vector3d::Zero(), 0.02},
                                              {7, Eigen::Vector3d::Zero(), 0.02},
                                              {2, Eigen::Vector3d::Zero(), -0.01},
                                              {3, Eigen::Vector3d(0, std::nan(""), 0), 0.02}};
  mutable std::atomic<std::uint64_t> draws_{0};
};

TEST(RobotConformanceCanFail, JacobianWithOneColumnsSignFlipped) {
  const auto report = testing::check_robot(BrokenArm<Fault::kJacobianSign>{});
  expect_fails(report, "robot.jacobian", "column 1 (joint 1)");
  expect_only(report, {"robot.jacobian"});
  // Every configuration sampled shows it: 20 random and 10 near the limits.
  EXPECT_EQ(report.failed_by_check.at("robot.jacobian"), 30);
}

TEST(RobotConformanceCanFail, SwappedLimits) {
  const auto report = testing::check_robot(BrokenArm<Fault::kSwappedLimits>{});
  expect_fails(report, "robot.limits", "lower limit");
}

TEST(RobotConformanceCanFail, LinkPosesLeavesALinkUnwritten) {
  const auto report = testing::check_robot(BrokenArm<Fault::kLastLinkUnwritten>{});
  expect_fails(report, "robot.link_poses", "link 3");
  expect_fails(report, "robot.link_poses", "not written");
  expect_only(report, {"robot.link_poses"});
}

TEST(RobotConformanceCanFail, RandomConfigurationIgnoresTheEngine) {
  const auto report = testing::check_robot(BrokenArm<Fault::kStatefulRandom>{});
  expect_fails(report, "robot.random_reproducible", "same seed");
  expect_only(report, {"robot.random_reproducible"});
}

TEST(RobotConformanceCanFail, BadSpheresAndExclusions) {
  const BrokenArm<Fault::kBadSpheres> arm;
  EXPECT_TRUE(testing::check_robot(arm).passed());
  const auto report = testing::check_sphere_robot(arm);
  expect_fails(report, "sphere_robot.link", "sphere 1 is on link 7");
  expect_fails(report, "sphere_robot.radius", "sphere 2");
  expect_fails(report, "sphere_robot.center", "sphere 3");
  expect_fails(report, "sphere_robot.exclusion_reflexive", "self_collision_excluded(2, 2)");
  expect_fails(report, "sphere_robot.exclusion_symmetric", "self_collision_excluded(0, 1) = true");
}

/// The Panda with link_frames off by 1 mm on link 4 and a hand link that does not exist.
class PandaWithBadFramesAndHand : public PandaArm {
 public:
  PandaWithBadFramesAndHand() : PandaArm() {}
  void link_frames(const Configuration& q, std::span<robot::LinkFrame> frames) const {
    PandaArm::link_frames(q, frames);
    frames[4].t.x() += 1e-3;
  }
  static constexpr int hand_link() { return 11; }
  static std::vector<int> finger_links() { return {9, -1}; }
};

TEST(RobotConformanceCanFail, LinkFramesThatDisagreeAndAHandOutOfRange) {
  const auto report = testing::check_robot(PandaWithBadFramesAndHand());
  expect_fails(report, "robot.link_frames", "link 4");
  expect_fails(report, "robot.hand", "hand_link() = 11");
  expect_fails(report, "robot.hand", "finger_links() holds -1");
  expect_only(report, {"robot.link_frames", "robot.hand"});
}

// ---- each suite can fail: broken checkers ------------------------------------------------------------------------

/// Joint-space obstacles for a 3-joint configuration in [-2, 2]^3: a wall |q0| < 0.3 (thick: 0.6, many
/// resolutions), and the box limits. `Broken` changes one thing.
enum class CheckerFault { kNone, kEndpointsOnly, kStartOnly, kFlipsEverySeventh, kOtherThreads, kIgnoresLimits };
template <CheckerFault kFault>
struct WallChecker {
  using Configuration = Eigen::Vector3d;
  std::thread::id owner = std::this_thread::get_id();
  mutable std::atomic<long> calls{0};

  bool free(const Configuration& q) const {
    const bool in_limits = (q.array().abs() <= 2.0).all();
    return q.allFinite() && (in_limits || kFault == CheckerFault::kIgnoresLimits) && std::abs(q[0]) >= 0.3;
  }
  bool valid(const Configuration& q) const {
    bool ok = free(q);
    if (kFault == CheckerFault::kFlipsEverySeventh && ++calls % 7 == 0) ok = !ok;
    if (kFault == CheckerFault::kOtherThreads && std::this_thread::get_id() != owner) ok = false;
    return ok;
  }
  bool motion_valid(const Configuration& a, const Configuration& b, double resolution) const {
    if (kFault == CheckerFault::kEndpointsOnly) return valid(a) && valid(b);  // ignores the middle of the edge
    if (kFault == CheckerFault::kStartOnly) return valid(a);                  // ignores where the motion ends
    std::uint64_t states = 0;
    return collision::motion_valid_by_bisection(a, b, resolution, [&](const Configuration& q) { return valid(q); }, states);
  }
};

const robot::PlanarArm<3> kWallArm({0.4, 0.3, 0.2}, 2.0);  // limits [-2, 2]^3, as the wall checker's

TEST(ValidityCheckerConformanceCanFail, TheCorrectWallCheckerPasses) {
  // The control for the broken ones below: the same obstacles with a conforming motion check.
  testing::ValidityCheckerConformanceSettings settings;
  settings.check_reverse_motion = true;
  const auto report = testing::check_validity_checker(WallChecker<CheckerFault::kNone>{}, kWallArm, settings);
  expect_conforms(report, 300);
}

TEST(ValidityCheckerConformanceCanFail, MotionThatIgnoresTheMiddleOfTheEdge) {
  const auto report = testing::check_validity_checker(WallChecker<CheckerFault::kEndpointsOnly>{}, kWallArm);
  expect_fails(report, "checker.motion_dense", "are invalid");
  expect_only(report, {"checker.motion_dense"});
}

TEST(ValidityCheckerConformanceCanFail, MotionThatIgnoresItsEnd) {
  const auto report = testing::check_validity_checker(WallChecker<CheckerFault::kStartOnly>{}, kWallArm);
  expect_fails(report, "checker.motion_end", "valid(b) is false");
  expect_fails(report, "checker.motion_dense");
}

TEST(ValidityCheckerConformanceCanFail, NonDeterministicValid) {
  testing::ValidityCheckerConformanceSettings settings;
  settings.threads = 1;
  const auto report = testing::check_validity_checker(WallChecker<CheckerFault::kFlipsEverySeventh>{}, kWallArm, settings);
  expect_fails(report, "checker.valid_deterministic", "then");
}

TEST(ValidityCheckerConformanceCanFail, AnswersThatDependOnTheThread) {
  const auto report = testing::check_validity_checker(WallChecker<CheckerFault::kOtherThreads>{}, kWallArm);
  expect_fails(report, "checker.threads", "on thread");
  expect_only(report, {"checker.threads"});
}

TEST(ValidityCheckerConformanceCanFail, ValidOutsideTheLimits) {
  const auto report = testing::check_validity_checker(WallChecker<CheckerFault::kIgnoresLimits>{}, kWallArm);
  expect_fails(report, "checker.limits", "outside the limits");
  expect_only(report, {"checker.limits"});
}

// ---- each suite can fail: broken fields ------------------------------------------------------------------------

/// f(x | P) = [x - c; |x - c|], c the centroid of P: translation- but not rotation-invariant; its backward is right.
struct CentroidOffsetField {
  struct Shape {
    Eigen::Vector3d c;
  };
  struct Workspace {
    Points queries;
  };
  bool check_input = true;
  Shape encode(const Points& cloud) const {
    if (cloud.cols() == 0) {
      if (check_input) detail::fail("CentroidOffsetField: empty cloud");
      return {Eigen::Vector3d::Zero()};
    }
    if (check_input) detail::require_finite(cloud, "CentroidOffsetField cloud");
    return {cloud.rowwise().mean()};
  }
  Eigen::Index feature_dim() const { return 4; }
  void forward(const Shape& s, const Points& x, Features& f, Workspace& ws) const {
    ws.queries = x;
    f.resize(4, x.cols());
    f.topRows<3>() = x.colwise() - s.c;
    f.row(3) = f.topRows<3>().colwise().norm();
  }
  void backward(const Shape& s, Workspace& ws, const Features& up, Points& grad) const {
    grad.resize(3, ws.queries.cols());
    for (Eigen::Index i = 0; i < grad.cols(); ++i) {
      const Eigen::Vector3d d = ws.queries.col(i) - s.c;
      grad.col(i) = up.col(i).head<3>() + up(3, i) * d / d.norm();
    }
  }
};
static_assert(descriptor::DescriptorField<CentroidOffsetField>);

/// The analytic field with backward off by a factor of 2 (and no jacobian member).
struct DoubledBackwardField {
  descriptor::AnalyticField inner;
  using Shape = descriptor::AnalyticField::Shape;
  using Workspace = descriptor::AnalyticField::Workspace;
  Shape encode(const Points& cloud) const { return inner.encode(cloud); }
  Eigen::Index feature_dim() const { return inner.feature_dim(); }
  void forward(const Shape& s, const Points& x, Features& f, Workspace& ws) const { inner.forward(s, x, f, ws); }
  void backward(const Shape& s, Workspace& ws, const Features& up, Points& grad) const {
    inner.backward(s, ws, up, grad);
    grad *= 2.0;
  }
};
static_assert(descriptor::DescriptorField<DoubledBackwardField>);

Points cup_cloud() { return dense_cup(9); }

TEST(DescriptorFieldConformanceCanFail, NotRotationInvariant) {
  const Points cloud = cup_cloud();
  const auto report = testing::check_descriptor_field(CentroidOffsetField{}, cloud, queries_near(cloud, 30, 1));
  expect_fails(report, "field.invariance", "err(F(M X | M P), F(X | P))");
  expect_only(report, {"field.invariance"});
}

TEST(DescriptorFieldConformanceCanFail, BackwardOffByAFactor) {
  const Points cloud = cup_cloud();
  const auto report = testing::check_descriptor_field(DoubledBackwardField{}, cloud, queries_near(cloud, 30, 1));
  expect_fails(report, "field.backward", "central differences");
  expect_only(report, {"field.backward"});
}

TEST(DescriptorFieldConformanceCanFail, EncodeThatAcceptsNonFiniteClouds) {
  const Points cloud = cup_cloud();
  CentroidOffsetField field;
  field.check_input = false;
  testing::DescriptorFieldConformanceSettings settings;
  settings.motions = 1;
  const auto report = testing::check_descriptor_field(field, cloud, queries_near(cloud, 10, 1), settings);
  expect_fails(report, "field.encode_nan", "returned normally");
  expect_fails(report, "field.encode_inf", "returned normally");
  expect_fails(report, "field.encode_empty", "returned normally");
}

// ---- the suites' own contract --------------------------------------------------------------------------------

TEST(ConformanceSuites, BadSettingsAndInputsThrowInvalidArgument) {
  const PlanarArm<2> arm({0.5, 0.3});
  testing::RobotConformanceSettings robot_settings;
  robot_settings.step = 0.0;
  EXPECT_THROW(testing::check_robot(arm, robot_settings), InvalidArgument);
  testing::ValidityCheckerConformanceSettings checker_settings;
  checker_settings.resolution = -1.0;
  const collision::JointLimitsChecker<PlanarArm<2>::Configuration> checker{arm.lower_limits(), arm.upper_limits()};
  EXPECT_THROW(testing::check_validity_checker(checker, arm, checker_settings), InvalidArgument);
  checker_settings = {};
  checker_settings.threads = 0;
  EXPECT_THROW(testing::check_validity_checker(checker, arm, checker_settings), InvalidArgument);
  testing::DescriptorFieldConformanceSettings field_settings;
  field_settings.gradient_queries = 0;
  const Points cloud = cup_cloud();
  EXPECT_THROW(testing::check_descriptor_field(CentroidOffsetField{}, cloud, cloud, field_settings), InvalidArgument);
  EXPECT_THROW(testing::check_descriptor_field(CentroidOffsetField{}, Points(3, 0), cloud), InvalidArgument);
  Points nan_queries = cloud;
  nan_queries(0, 0) = std::nan("");
  EXPECT_THROW(testing::check_descriptor_field(CentroidOffsetField{}, cloud, nan_queries), InvalidArgument);
}

TEST(ConformanceSuites, ReportsAreReproducibleAndMerge) {
  const BrokenArm<Fault::kJacobianSign> arm;
  const auto a = testing::check_robot(arm), b = testing::check_robot(arm);
  EXPECT_EQ(a.failures, b.failures);
  EXPECT_EQ(a.checks, b.checks);
  EXPECT_LE(a.failures.size(), static_cast<std::size_t>(ConformanceReport::kMessagesPerCheck));
  EXPECT_NE(a.summary().find("more failures not listed"), std::string::npos) << a.summary();
  ConformanceReport merged = a;
  merged.merge(testing::check_sphere_robot(arm));
  EXPECT_GT(merged.checks, a.checks);
  EXPECT_EQ(merged.failed_checks, a.failed_checks);
  EXPECT_EQ(merged.subject, "Robot + SphereRobot");
  EXPECT_TRUE(merged.failed("robot.jacobian"));
  EXPECT_FALSE(merged.failed("sphere_robot.radius"));
}

}  // namespace
}  // namespace nodtamp
