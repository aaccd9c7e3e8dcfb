// Certified motion checks (SceneSettings::certify_motions): the states a checked state's clearance proves valid are
// skipped, so the verdict must be the one of checking every state, on every kind of obstacle, allowance, overlap,
// held object and self-collision pair, with fewer states checked.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <random>

#include "nodtamp/collision/scene.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/robot/planar_arm.hpp"
#include "../motion/user_arm_scene.hpp"

using namespace nodtamp;
using collision::Scene;
using collision::SceneSettings;
using robot::PandaArm;
using Q = PandaArm::Configuration;

namespace {

Eigen::Matrix3Xd block_cloud(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) p(a, i) = lo[a] + (hi[a] - lo[a]) * u(rng);
  return p;
}

// A tabletop with every kind of obstacle: a box table, two point blocks (the fingers may sink 5 mm into one and
// touch the other), a ball, a thicket of small ones; with `holding`, a tall cup in the hand that may touch the table and sink 2 cm into
// the first block and into a crate.
// A tall cup in the hand's tool frame (4 cm radius, from 12 cm behind the tool point to 8 cm beyond it).
Eigen::Matrix3Xd cup_points() {
  Eigen::Matrix3Xd cup(3, 160);
  for (int i = 0; i < 160; ++i)
    cup.col(i) = Eigen::Vector3d(0.04 * std::cos(0.7 * i), 0.04 * std::sin(0.7 * i), -0.12 + 0.2 * i / 159.0);
  return cup;
}

Scene<PandaArm> tabletop(bool certify, bool holding, SceneSettings settings = {}, double built_opening = 0.08) {
  settings.certify_motions = certify;
  Scene<PandaArm> scene{PandaArm(se3::Pose::Identity(), built_opening), settings};
  scene.set_finger_opening(PandaArm::kMaxFingerOpening);  // built at one opening, used at another
  std::mt19937_64 rng(8);
  se3::Pose world_T_table = se3::Pose::Identity();
  world_T_table.translation() = Eigen::Vector3d(0.5, 0.0, -0.03);
  scene.add_box("table", world_T_table, Eigen::Vector3d(0.35, 0.6, 0.02));
  scene.add_cloud("blocks", block_cloud({0.35, -0.3, 0.0}, {0.6, -0.05, 0.3}, 800, rng), 0.01);
  scene.add_cloud("post", block_cloud({0.3, 0.2, 0.0}, {0.36, 0.26, 0.5}, 300, rng), 0.005);
  scene.add_sphere("ball", Eigen::Vector3d(-0.3, 0.35, 0.6), 0.12);
  for (int finger : {PandaArm::kLeftFinger, PandaArm::kRightFinger}) {
    scene.set_link_overlap("blocks", finger, 0.005);
    scene.allow_contact("post", finger);
  }
  // A thicket the motions must thread: small blobs of points, balls and thin poles all over the workspace, so that
  // many motions between valid configurations are blocked somewhere inside.
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto somewhere = [&] {
    Eigen::Vector3d p;
    do p = Eigen::Vector3d(0.65 * u(rng), 0.65 * u(rng), 0.45 + 0.45 * u(rng));
    while (p.head<2>().norm() < 0.25);  // not around the base
    return p;
  };
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c = somewhere();
    scene.add_cloud("blob" + std::to_string(i), block_cloud(c.array() - 0.03, c.array() + 0.03, 60, rng), 0.005);
  }
  for (int i = 0; i < 8; ++i) scene.add_sphere("pebble" + std::to_string(i), somewhere(), 0.02 + 0.01 * (i % 3));
  for (int i = 0; i < 3; ++i) {
    se3::Pose world_T_pole = se3::Pose::Identity();
    world_T_pole.translation() = somewhere();
    world_T_pole.linear() = Eigen::AngleAxisd(1.0 + i, Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
    scene.add_box("pole" + std::to_string(i), world_T_pole, Eigen::Vector3d(0.01, 0.01, 0.2));
  }
  if (holding) {
    scene.attach("cup", cup_points(), 0.004, PandaArm::kHand, PandaArm::hand_T_tool());
    for (int link : {PandaArm::kLink7, PandaArm::kLeftFinger, PandaArm::kRightFinger}) scene.allow_contact("cup", link);
    scene.allow_held_contact("cup", "table");
    scene.set_held_overlap("cup", "blocks", 0.02);
    // A crate the cup may sink 2 cm into: more than some cover spheres' radii, which then test as points.
    se3::Pose world_T_crate = se3::Pose::Identity();
    world_T_crate.translation() = Eigen::Vector3d(-0.45, -0.3, 0.15);
    scene.add_box("crate", world_T_crate, Eigen::Vector3d(0.12, 0.12, 0.15));
    scene.set_held_overlap("cup", "crate", 0.02);
  }
  return scene;
}

struct Comparison {
  int motions = 0, disagreements = 0, invalid = 0, invalid_late = 0;
  std::uint64_t plain_states = 0, certified_states = 0;
};

// Random motions between valid configurations, short to long, checked by both scenes.
template <class Robot>
Comparison compare(const Scene<Robot>& plain, const Scene<Robot>& certified, int motions, std::uint64_t seed,
                   double resolution) {
  using Configuration = typename Robot::Configuration;
  Rng rng(seed);
  std::uniform_real_distribution<double> length_of(0.02, 1.5);
  Comparison out;
  const Robot& robot = plain.robot();
  for (int tries = 0; out.motions < motions && tries < 100 * motions; ++tries) {
    const Configuration a = robot.random_configuration(rng);
    if (!plain.valid(a)) continue;
    const Configuration toward = robot.random_configuration(rng);
    const Configuration b = a + length_of(rng) * (toward - a).normalized();
    // Both ends valid: a motion is then invalid only through a state inside it, which certificates could skip.
    if (!plain.valid(b)) continue;
    std::uint64_t plain_count = 0, certified_count = 0;
    const bool plain_verdict = plain.motion_valid(a, b, resolution, plain_count);
    const bool certified_verdict = certified.motion_valid(a, b, resolution, certified_count);
    ++out.motions;
    out.disagreements += plain_verdict != certified_verdict;
    out.invalid += !plain_verdict;
    out.invalid_late += !plain_verdict && plain_count > 4;  // found at a fine level of the bisection

    out.plain_states += plain_count;
    out.certified_states += certified_count;
  }
  return out;
}

}  // namespace

TEST(CertifiedMotion, PandaVerdictsAreThoseOfCheckingEveryState) {
  const auto plain = tabletop(false, false), certified = tabletop(true, false);
  const Comparison c = compare(plain, certified, 4000, 3, 0.05);
  ASSERT_EQ(c.motions, 4000);
  EXPECT_EQ(c.disagreements, 0);
  // Both verdicts occur, and collisions found only at fine levels, where a wrong certificate would hide them.
  EXPECT_GT(c.invalid, 250);
  EXPECT_GT(c.invalid_late, 50);
  EXPECT_LT(static_cast<double>(c.certified_states), 0.6 * static_cast<double>(c.plain_states))
      << c.certified_states << " vs " << c.plain_states;
}

TEST(CertifiedMotion, HoldingVerdictsAreThoseOfCheckingEveryState) {
  const auto plain = tabletop(false, true), certified = tabletop(true, true);
  const Comparison c = compare(plain, certified, 4000, 4, 0.05);
  ASSERT_EQ(c.motions, 4000);
  EXPECT_EQ(c.disagreements, 0);
  EXPECT_GT(c.invalid, 250);
  EXPECT_GT(c.invalid_late, 50);
  EXPECT_LT(static_cast<double>(c.certified_states), 0.7 * static_cast<double>(c.plain_states))
      << c.certified_states << " vs " << c.plain_states;
}

namespace {

// Motions the scene accepts, each then grazed at one interior state by a probe: an obstacle placed beside one robot
// sphere (or, holding, one point of the cup) across its direction of motion, 1 mm deeper than contact, so that the
// state it is placed at collides and its neighbours barely or not at all (kept where one or two states collide).
// The probe is a ball, a one-point cloud or a small box in turn. Counts the probed motions each check finds invalid.
struct ProbeCount {
  int probes = 0, plain_found = 0, certified_found = 0;
};
// With `wrist_roll`, the scenes are built with closed fingers (and used open), the motions turn the last joint only
// and the probes stand in a finger's way (kept where 1-20 states collide).
ProbeCount probe_motions(bool holding, int probes, std::uint64_t seed, bool wrist_roll = false) {
  ProbeCount out;
  Rng rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double built_opening = wrist_roll ? 0.0 : PandaArm::kMaxFingerOpening;
  auto plain = tabletop(false, holding, {}, built_opening), certified = tabletop(true, holding, {}, built_opening);
  const PandaArm& arm = plain.robot();
  const auto spheres = arm.collision_spheres();
  const double pad = plain.settings().clearance, probe_radius = 0.004, depth = 0.0002;
  const Eigen::Matrix3Xd cup = cup_points();
  std::array<se3::Pose, PandaArm::kNumLinks> at_k, at_next;
  for (int tries = 0; out.probes < probes && tries < 200 * probes; ++tries) {
    const Q a = arm.random_configuration(rng);
    Q b = a + std::uniform_real_distribution<double>(0.2, 1.2)(rng) * (arm.random_configuration(rng) - a).normalized();
    if (wrist_roll) {
      b = a;
      b[6] = std::clamp(a[6] + unit(rng), arm.lower_limits()[6], arm.upper_limits()[6]);  // less than half a turn
    }
    if (!plain.valid(a) || !plain.valid(b) || !plain.motion_valid(a, b, 0.05)) continue;
    const double step = plain.effective_resolution(a, b, 0.05);
    const auto n = static_cast<int>(std::ceil((b - a).norm() / step));
    if (n < 8) continue;
    const int k = 1 + static_cast<int>(rng() % static_cast<std::uint64_t>(n - 1));
    arm.link_poses(a + (static_cast<double>(k) / n) * (b - a), at_k);
    arm.link_poses(a + (static_cast<double>(k + 1) / n) * (b - a), at_next);
    // The probed point: a robot sphere centre, or a cup point (its own radius 4 mm) in the hand.
    Eigen::Vector3d c, c_next;
    double reach;
    if (holding && rng() % 2) {
      const Eigen::Vector3d p = PandaArm::hand_T_tool() * cup.col(static_cast<Eigen::Index>(rng() % 160));
      c = at_k[PandaArm::kHand] * p;
      c_next = at_next[PandaArm::kHand] * p;
      reach = 0.004 + pad + probe_radius - depth;
    } else {
      std::size_t pick = rng() % spheres.size();
      while (wrist_roll && spheres[pick].link != PandaArm::kLeftFinger && spheres[pick].link != PandaArm::kRightFinger)
        pick = rng() % spheres.size();
      const auto& s = spheres[pick];
      c = at_k[s.link] * s.center;
      c_next = at_next[s.link] * s.center;
      reach = s.radius + pad + probe_radius - depth;
    }
    const Eigen::Vector3d along = (c_next - c).normalized();
    const Eigen::Vector3d across = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).cross(along);
    if (!(across.norm() > 1e-3) || !along.allFinite()) continue;
    // Across the motion for a grazing contact; for the wrist roll, straight ahead of the finger, where a rate bound
    // that is too small (rather than a margin that is too large) would let a certificate reach past the contact.
    const Eigen::Vector3d probe = c + reach * (wrist_roll ? along : across.normalized());
    const int kind = out.probes % 3;
    for (auto* scene : {&plain, &certified}) {
      if (kind == 0) scene->add_sphere("probe", probe, probe_radius);
      if (kind == 1) scene->add_cloud("probe", Eigen::Matrix3Xd(probe), probe_radius);
      // A cube whose corner reaches as far as the ball would (the nearest face is closer still).
      if (kind == 2) scene->add_box("probe", se3::Pose(Eigen::Translation3d(probe)), Eigen::Vector3d::Constant(probe_radius));
    }
    // Kept only where it grazes: one or two states of the discretization collide (elsewhere the arm sweeps
    // through the probe's place over many states, and any check finds it at once).
    int colliding = 0;
    const int most = wrist_roll ? 20 : 6;
    for (int j = 0; j <= n && colliding <= most; ++j) colliding += !plain.valid(a + (static_cast<double>(j) / n) * (b - a));
    if (colliding >= 1 && colliding <= most && plain.valid(a) && plain.valid(b)) {
      ++out.probes;
      out.plain_found += !plain.motion_valid(a, b, 0.05);
      out.certified_found += !certified.motion_valid(a, b, 0.05);
    }
    plain.remove("probe");
    certified.remove("probe");
  }
  return out;
}

// A held object whose cover spheres are its points (one point per 1 cm voxel, at the voxel's centre), small enough
// that a 2 cm overlap allowed against a box makes them test as points: a box corner just reaching one of them at
// one state of an accepted motion (0.2 mm deep) is a collision there, which the certificates must not skip.
ProbeCount held_box_overlap_probes(int probes, std::uint64_t seed) {
  std::vector<Eigen::Vector3d> wall;
  for (int i = -5; i < 5; ++i)
    for (int j = -5; j < 5; ++j)
      for (int k = -10; k < 8; ++k) {
        const Eigen::Vector3d p((i + 0.5) * 0.01, (j + 0.5) * 0.01, (k + 0.5) * 0.01);
        if (p.head<2>().norm() > 0.035 && p.head<2>().norm() < 0.05) wall.push_back(p);
      }
  Eigen::Matrix3Xd cup(3, static_cast<Eigen::Index>(wall.size()));
  for (std::size_t i = 0; i < wall.size(); ++i) cup.col(static_cast<Eigen::Index>(i)) = wall[i];
  SceneSettings plain_settings;
  plain_settings.certify_motions = false;
  Scene<PandaArm> plain{PandaArm{}, plain_settings}, certified{PandaArm{}};
  for (auto* scene : {&plain, &certified}) {
    scene->attach("cup", cup, 0.004, PandaArm::kHand, PandaArm::hand_T_tool(),
                  {PandaArm::kLink7, PandaArm::kLeftFinger, PandaArm::kRightFinger});
    scene->set_held_overlap("cup", "probe", 0.02);  // kept by name for the probe to come
  }
  ProbeCount out;
  Rng rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const PandaArm& arm = plain.robot();
  std::array<se3::Pose, PandaArm::kNumLinks> at_k, at_next;
  constexpr double half = 0.005, depth = 0.0002;
  for (int tries = 0; out.probes < probes && tries < 200 * probes; ++tries) {
    const Q a = arm.random_configuration(rng);
    const Q b = a + std::uniform_real_distribution<double>(0.2, 1.2)(rng) * (arm.random_configuration(rng) - a).normalized();
    if (!plain.valid(a) || !plain.valid(b) || !plain.motion_valid(a, b, 0.05)) continue;
    const auto n = static_cast<int>(std::ceil((b - a).norm() / plain.effective_resolution(a, b, 0.05)));
    if (n < 8) continue;
    const int k = 1 + static_cast<int>(rng() % static_cast<std::uint64_t>(n - 1));
    arm.link_poses(a + (static_cast<double>(k) / n) * (b - a), at_k);
    arm.link_poses(a + (static_cast<double>(k + 1) / n) * (b - a), at_next);
    const Eigen::Vector3d p = PandaArm::hand_T_tool() * cup.col(static_cast<Eigen::Index>(rng() % cup.cols()));
    const Eigen::Vector3d c = at_k[PandaArm::kHand] * p, along = (at_next[PandaArm::kHand] * p - c).normalized();
    const Eigen::Vector3d across = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).cross(along);
    if (!(across.norm() > 1e-3) || !along.allFinite()) continue;
    // A cube with one face across the motion, the point 0.2 mm inside it.
    se3::Pose world_T_probe = se3::Pose::Identity();
    world_T_probe.linear().col(0) = across.normalized();
    world_T_probe.linear().col(1) = along;
    world_T_probe.linear().col(2) = across.normalized().cross(along);
    world_T_probe.translation() = c + (half - depth) * across.normalized();
    for (auto* scene : {&plain, &certified}) scene->add_box("probe", world_T_probe, Eigen::Vector3d::Constant(half));
    int colliding = 0;
    for (int j = 0; j <= n && colliding <= 6; ++j) colliding += !plain.valid(a + (static_cast<double>(j) / n) * (b - a));
    if (colliding >= 1 && colliding <= 6 && plain.valid(a) && plain.valid(b)) {
      ++out.probes;
      out.plain_found += !plain.motion_valid(a, b, 0.05);
      out.certified_found += !certified.motion_valid(a, b, 0.05);
    }
    for (auto* scene : {&plain, &certified}) scene->remove("probe");
  }
  return out;
}

}  // namespace

TEST(CertifiedMotion, ABoxTheHeldObjectMaySinkIntoIsFoundWhereItsPointsEnterIt) {
  const ProbeCount c = held_box_overlap_probes(60, 14);
  ASSERT_EQ(c.probes, 60);
  EXPECT_EQ(c.plain_found, c.probes);
  EXPECT_EQ(c.certified_found, c.probes);
}

TEST(CertifiedMotion, AProbeGrazingOneStateOfAnAcceptedMotionIsFound) {
  // The sharpest test of the certificates: a contact 1 mm deep at a single state, anywhere on the arm.
  const ProbeCount c = probe_motions(false, 100, 11);
  ASSERT_EQ(c.probes, 100);
  EXPECT_EQ(c.plain_found, c.probes);  // every state checked: the grazed one is found
  EXPECT_EQ(c.certified_found, c.probes);
}

TEST(CertifiedMotion, AProbeGrazingTheHeldObjectOrTheArmIsFound) {
  const ProbeCount c = probe_motions(true, 100, 12);
  ASSERT_EQ(c.probes, 100);
  EXPECT_EQ(c.plain_found, c.probes);
  EXPECT_EQ(c.certified_found, c.probes);
}

TEST(CertifiedMotion, AProbeGrazingAFingerDuringAWristRollIsFoundAtAnyOpening) {
  // The scenes were built with closed fingers and are used open. (A regression check of the finger range: leaving
  // the range out of the lever arms' samples does not make it fail; the bound rests on the convexity argument.)
  const ProbeCount c = probe_motions(false, 60, 13, true);
  ASSERT_EQ(c.probes, 60);
  EXPECT_EQ(c.plain_found, c.probes);
  EXPECT_EQ(c.certified_found, c.probes);
}

TEST(CertifiedMotion, JointResolutionOnlyAndNoClearanceAgreeToo) {
  // Without the sphere-step bound a step moves the hand several centimetres: certificates then cover fewer
  // states, and must still never cover a colliding one.
  SceneSettings settings;
  settings.max_sphere_step = 0.0;
  settings.clearance = 0.0;
  const auto plain = tabletop(false, true, settings), certified = tabletop(true, true, settings);
  const Comparison c = compare(plain, certified, 3000, 5, 1.0 / 32.0);
  ASSERT_EQ(c.motions, 3000);
  EXPECT_EQ(c.disagreements, 0);
  EXPECT_GT(c.invalid, 150);
  EXPECT_GT(c.invalid_late, 20);
}

TEST(CertifiedMotion, PlanarArmWithSelfCollisionAgrees) {
  // Another robot: a folding planar arm, whose self-collision pairs are the nearest geometry most of the time.
  SceneSettings settings;
  settings.certify_motions = false;
  Scene<robot::PlanarArm<4>> plain{robot::PlanarArm<4>({0.3, 0.25, 0.2, 0.15}), settings};
  Scene<robot::PlanarArm<4>> certified{robot::PlanarArm<4>({0.3, 0.25, 0.2, 0.15})};
  for (auto* s : {&plain, &certified}) {
    s->add_sphere("post", Eigen::Vector3d(0.5, 0.3, 0.0), 0.08);
    s->add_box("wall", se3::Pose(Eigen::Translation3d(-0.2, -0.55, 0.0)), Eigen::Vector3d(0.4, 0.05, 0.2));
  }
  const Comparison c = compare(plain, certified, 2000, 6, 0.05);
  ASSERT_EQ(c.motions, 2000);
  EXPECT_EQ(c.disagreements, 0);
  EXPECT_GT(c.invalid, 40);
  EXPECT_LT(c.certified_states, c.plain_states);
}

TEST(CertifiedMotion, ACollisionBesideTheStartIsFoundThoughTheRestOfTheMotionIsOpen) {
  // A long sweep of the base joint in open space, with one small ball where the hand is one step after the start:
  // the bisection reaches that state last, after certificates from open space have covered almost everything.
  Scene<PandaArm> scene{PandaArm{}};
  Q a = PandaArm::ready(), b = a;
  a[0] = -1.2;
  b[0] = 1.2;
  const double resolution = scene.effective_resolution(a, b, 0.05);
  const auto n = static_cast<int>(std::ceil((b - a).norm() / resolution));
  ASSERT_GT(n, 40);
  const Q first = a + (b - a) / n;
  scene.add_sphere("ball", scene.link_pose(first, PandaArm::kHand).translation(), 0.004);
  ASSERT_TRUE(scene.valid(b));
  ASSERT_FALSE(scene.valid(first));
  ASSERT_TRUE(scene.valid(a + (b - a) * 0.5));
  std::uint64_t states = 0;
  EXPECT_FALSE(scene.motion_valid(a, b, 0.05, states));
  EXPECT_LT(states, static_cast<std::uint64_t>(n) / 2);  // open space was certified, not checked state by state
  scene.remove("ball");
  states = 0;
  EXPECT_TRUE(scene.motion_valid(a, b, 0.05, states));
  EXPECT_LT(states, static_cast<std::uint64_t>(n) / 4);
}

TEST(CertifiedMotion, AWristRollSweepsAHeldObjectThoughNoSphereOfTheWristMoves) {
  // The six-axis arm's wrist_3_link and flange carry their spheres on the last joint's axis: rolling that joint moves
  // no robot sphere, but it swings a held bar offset from the axis through a box. Whether a joint moves a link is
  // read from the link's frame, not from its spheres' lever arms (which are 0 here).
  robot::UrdfArm arm = test::placed_user_arm(NODTAMP_SOURCE_DATA_DIR);
  const int wrist = arm.link_index("wrist_3_link");
  ASSERT_GE(wrist, 0);
  const int last = arm.dof() - 1;
  SceneSettings plain_settings;
  plain_settings.certify_motions = false;
  Scene<robot::UrdfArm> plain{arm, plain_settings}, certified{arm};
  robot::UrdfArm::Configuration a = robot::UrdfArm::Configuration::Zero(arm.dof());
  a[1] = -1.0;
  a[2] = 1.0;
  // The last joint's axis in the wrist frame, and a bar 12 cm off it along a perpendicular.
  std::vector<se3::Pose> at_a(static_cast<std::size_t>(arm.num_links())), turned(at_a.size());
  robot::UrdfArm::Configuration nudged = a;
  nudged[last] += 1e-3;
  arm.link_poses(a, at_a);
  arm.link_poses(nudged, turned);
  const Eigen::Vector3d axis =
      Eigen::AngleAxisd((at_a[wrist].inverse() * turned[wrist]).linear()).axis();
  const Eigen::Vector3d across = axis.unitOrthogonal();
  Eigen::Matrix3Xd bar(3, 9);
  for (int i = 0; i < 9; ++i) bar.col(i) = 0.12 * across + (0.01 * (i - 4)) * axis;
  std::vector<int> every_link(static_cast<std::size_t>(arm.num_links()));
  for (int l = 0; l < arm.num_links(); ++l) every_link[static_cast<std::size_t>(l)] = l;  // only obstacles matter here
  for (auto* s : {&plain, &certified}) s->attach("bar", bar, 0.005, wrist, se3::Pose::Identity(), every_link);
  // A box where the bar's middle is a quarter turn later.
  robot::UrdfArm::Configuration quarter = a, b = a;
  quarter[last] += 0.5 * M_PI;
  b[last] += M_PI;
  std::vector<se3::Pose> at_quarter(at_a.size());
  arm.link_poses(quarter, at_quarter);
  const Eigen::Vector3d box_center = at_quarter[wrist] * bar.col(4);
  for (auto* s : {&plain, &certified}) s->add_box("block", se3::Pose(Eigen::Translation3d(box_center)), Eigen::Vector3d::Constant(0.01));
  ASSERT_TRUE(plain.valid(a)) << plain.first_contact(a)->describe();
  ASSERT_TRUE(plain.valid(b)) << plain.first_contact(b)->describe();
  ASSERT_FALSE(plain.valid(quarter));
  EXPECT_FALSE(plain.motion_valid(a, b, 0.05));
  EXPECT_FALSE(certified.motion_valid(a, b, 0.05));
  // Without the box, both accept the roll, the certified check from few states.
  for (auto* s : {&plain, &certified}) s->remove("block");
  std::uint64_t plain_states = 0, certified_states = 0;
  EXPECT_TRUE(plain.motion_valid(a, b, 0.05, plain_states));
  EXPECT_TRUE(certified.motion_valid(a, b, 0.05, certified_states));
  EXPECT_LT(certified_states, plain_states);
}

TEST(CertifiedMotion, LeverArmsHoldAtEveryFingerOpening) {
  // lever_arms() (the sphere step's bound, sampled at the opening the scene was built with) of a scene built with
  // closed fingers still bounds how fast every sphere moves once the fingers open wide (finite differences).
  Scene<PandaArm> scene{PandaArm(se3::Pose::Identity(), 0.0)};
  const Q levers = scene.lever_arms();
  scene.set_finger_opening(PandaArm::kMaxFingerOpening);
  Rng rng(21);
  std::array<se3::Pose, PandaArm::kNumLinks> poses, moved;
  const auto spheres = scene.robot().collision_spheres();
  for (int sample = 0; sample < 200; ++sample) {
    const Q q = scene.robot().random_configuration(rng);
    scene.robot().link_poses(q, poses);
    for (int j = 0; j < PandaArm::kDof; ++j) {
      Q qj = q;
      qj[j] += 1e-5;
      scene.robot().link_poses(qj, moved);
      for (const auto& s : spheres)
        EXPECT_LE((moved[s.link] * s.center - poses[s.link] * s.center).norm() / 1e-5, levers[j]) << "joint " << j;
    }
  }
}
