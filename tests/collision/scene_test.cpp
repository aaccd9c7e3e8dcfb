// Scene: fast kinematics, self-collision table, agreement with a naive reference check, attachments, contacts.
#include <gtest/gtest.h>

#include <array>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <set>

#include "nodtamp/collision/fcl_checker.hpp"
#include "nodtamp/collision/scene.hpp"
#include "nodtamp/robot/panda.hpp"
#include "nodtamp/robot/planar_arm.hpp"

using namespace nodtamp;
using collision::Scene;
using collision::SceneSettings;
using collision::SphereCloud;
using robot::PandaArm;
using Q = PandaArm::Configuration;

namespace {

const double kCage[14][3] = {{0.55, 0, 0.25},    {0.35, 0.35, 0.25},  {0, 0.55, 0.25},   {-0.55, 0, 0.25},
                             {-0.35, -0.35, 0.25}, {0, -0.55, 0.25},  {0.35, -0.35, 0.25}, {0.35, 0.35, 0.8},
                             {0, 0.55, 0.8},     {-0.35, 0.35, 0.8},  {-0.55, 0, 0.8},   {-0.35, -0.35, 0.8},
                             {0, -0.55, 0.8},    {0.35, -0.35, 0.8}};

Q cage_goal() {
  Q q;
  q << 2.35, 1, 0, -0.8, 0, 2.5, 0.785;
  return q;
}

std::string numbered(const char* prefix, int i) {
  std::string s(prefix);
  s += std::to_string(i);
  return s;
}

Eigen::Matrix3Xd block_cloud(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) p(a, i) = lo[a] + (hi[a] - lo[a]) * u(rng);
  return p;
}

// Naive reference: every robot sphere (grown by `clearance` against obstacles) against every obstacle, every
// non-excluded sphere pair.
bool reference_valid(const PandaArm& arm, const Q& q, const std::vector<collision::Sphere>& spheres,
                     const std::vector<collision::Box>& boxes, const Eigen::Matrix3Xd& cloud, double cloud_r,
                     double clearance) {
  std::array<se3::Pose, PandaArm::kNumLinks> T;
  arm.link_poses(q, T);
  const auto rs = arm.collision_spheres();
  std::vector<Eigen::Vector3d> c(rs.size());
  for (std::size_t i = 0; i < rs.size(); ++i) c[i] = T[rs[i].link] * rs[i].center;
  for (std::size_t i = 0; i < rs.size(); ++i) {
    const double grown = rs[i].radius + clearance;
    for (const auto& s : spheres)
      if ((c[i] - s.center).norm() <= grown + s.radius) return false;
    for (const auto& b : boxes)
      if (collision::BoxQuery(b).intersects_sphere(c[i], grown)) return false;
    for (Eigen::Index k = 0; k < cloud.cols(); ++k)
      if ((c[i] - cloud.col(k)).norm() <= grown + cloud_r) return false;
    for (std::size_t j = i + 1; j < rs.size(); ++j)
      if (!arm.self_collision_excluded(rs[i].link, rs[j].link) && (c[i] - c[j]).norm() <= rs[i].radius + rs[j].radius)
        return false;
  }
  return true;
}

}  // namespace

TEST(LinkKinematics, PandaFastPathMatchesLinkPoses) {
  Rng rng(1);
  PandaArm arm(se3::random_pose(rng), 0.03);
  std::array<se3::Pose, PandaArm::kNumLinks> T;
  std::vector<collision::LinkFrame> frames(PandaArm::kNumLinks);
  std::vector<se3::Pose> scratch;
  for (int k = 0; k < 200; ++k) {
    const Q q = arm.random_configuration(rng);
    arm.link_poses(q, T);
    collision::LinkKinematics<PandaArm>::compute(arm, q, scratch, frames);
    for (int l = 0; l < PandaArm::kNumLinks; ++l) {
      ASSERT_LT((frames[l].R - T[l].linear()).cwiseAbs().maxCoeff(), 1e-12) << "link " << l;
      ASSERT_LT((frames[l].t - T[l].translation()).cwiseAbs().maxCoeff(), 1e-12) << "link " << l;
    }
  }
}

TEST(Scene, PandaReferenceConfigurationsAreSelfCollisionFree) {
  Scene<PandaArm> scene{PandaArm{}};
  for (const Q& q : {PandaArm::ready(), cage_goal()}) {
    const auto contact = scene.first_contact(q);
    EXPECT_FALSE(contact.has_value()) << contact->describe();
  }
  // The exclusion table leaves 38 link pairs to check; none of them touches at ready.
  EXPECT_EQ(scene.self_collision_pairs().size(), 38u);
}

TEST(Scene, PandaSelfCollisionExclusionsAreThePairsThatTouchByConstruction) {
  // Beyond the arm's two-joint rule, a pair may be excluded only when its spheres overlap at every configuration
  // (at some finger opening): link7 against the hand, the hand against the fingers, the fingers against each other.
  // Link5 against the hand touches in about 3% of random configurations, by up to 4 cm: it must be checked.
  for (const auto fingers : {PandaArm::FingerSpheres::kPandaMd, PandaArm::FingerSpheres::kFingerBox}) {
    std::map<std::pair<int, int>, int> touching;  // pair -> configurations (of 3 openings x 1000) where it overlaps
    Rng rng(31);
    for (const double opening : {0.0, 0.04, 0.08}) {
      const PandaArm arm(se3::Pose::Identity(), opening, fingers);
      const auto spheres = arm.collision_spheres();
      std::array<se3::Pose, PandaArm::kNumLinks> T;
      for (int k = 0; k < 1000; ++k) {
        arm.link_poses(arm.random_configuration(rng), T);
        std::set<std::pair<int, int>> seen;
        for (std::size_t i = 0; i < spheres.size(); ++i)
          for (std::size_t j = i + 1; j < spheres.size(); ++j) {
            const int a = std::min(spheres[i].link, spheres[j].link), b = std::max(spheres[i].link, spheres[j].link);
            if (a == b) continue;
            const double reach = spheres[i].radius + spheres[j].radius;
            if ((T[spheres[i].link] * spheres[i].center - T[spheres[j].link] * spheres[j].center).norm() <= reach)
              seen.insert({a, b});
          }
        for (const auto& p : seen) ++touching[p];
      }
    }
    const PandaArm arm(se3::Pose::Identity(), 0.04, fingers);
    for (int a = 0; a < PandaArm::kNumLinks; ++a)
      for (int b = a + 1; b < PandaArm::kNumLinks; ++b) {
        if (!arm.self_collision_excluded(a, b) || b <= PandaArm::kLink7) continue;  // checked, or the arm's rule
        const int count = touching.count({a, b}) ? touching.at({a, b}) : 0;
        EXPECT_GE(count, 1000) << "links " << a << " and " << b << " are excluded but overlap in only " << count
                               << " of 3000 configurations";
      }
    EXPECT_FALSE(arm.self_collision_excluded(5, PandaArm::kHand));
  }
}

TEST(Scene, CageStartAndGoalAreValidAndTheCageBlocksSomething) {
  Scene<PandaArm> scene{PandaArm{}};
  for (int i = 0; i < 14; ++i)
    scene.add_sphere(numbered("cage", i), Eigen::Vector3d(kCage[i][0], kCage[i][1], kCage[i][2]), 0.2);
  EXPECT_TRUE(scene.valid(PandaArm::ready()));
  EXPECT_TRUE(scene.valid(cage_goal()));
  Rng rng(2);
  int invalid = 0;
  for (int k = 0; k < 500; ++k) invalid += !scene.valid(scene.robot().random_configuration(rng));
  EXPECT_GT(invalid, 100);
}

TEST(Scene, AgreesWithNaiveReferenceOnRandomConfigurations) {
  std::mt19937_64 rng(5);
  const Eigen::Matrix3Xd cloud = block_cloud({0.3, -0.3, 0.0}, {0.6, 0.3, 0.5}, 3000, rng);
  std::vector<collision::Sphere> spheres = {{Eigen::Vector3d(-0.4, 0.3, 0.6), 0.15}};
  se3::Pose table_pose = se3::Pose::Identity();
  table_pose.translation() = Eigen::Vector3d(0.0, 0.0, -0.1);
  std::vector<collision::Box> boxes = {{table_pose, Eigen::Vector3d(1.0, 1.0, 0.02)}};
  for (const double clearance : {0.0, collision::SceneSettings{}.clearance, 0.02}) {
    Scene<PandaArm> scene{PandaArm{}};
    scene.set_clearance(clearance);
    scene.add_cloud("blocks", cloud, 0.01);
    scene.add_sphere("ball", spheres[0].center, spheres[0].radius);
    scene.add_box("table", boxes[0]);
    Rng qrng(9);
    int valid = 0;
    for (int k = 0; k < 3000; ++k) {
      const Q q = scene.robot().random_configuration(qrng);
      const bool expected = reference_valid(scene.robot(), q, spheres, boxes, cloud, 0.01, clearance);
      ASSERT_EQ(scene.valid(q), expected) << "clearance " << clearance << ", configuration " << q.transpose();
      valid += expected;
    }
    EXPECT_GT(valid, 100) << "clearance " << clearance;
    EXPECT_LT(valid, 2900) << "clearance " << clearance;
  }
}

TEST(Scene, ReportsWhatCollides) {
  Scene<PandaArm> scene{PandaArm{}};
  std::array<se3::Pose, PandaArm::kNumLinks> T;
  scene.robot().link_poses(PandaArm::ready(), T);
  Eigen::Matrix3Xd one(3, 1);
  one.col(0) = T[PandaArm::kHand] * Eigen::Vector3d(0.0, 0.0, 0.03);  // inside the hand's sphere row
  scene.add_cloud("mug", one, 0.01);
  auto c = scene.first_contact(PandaArm::ready());
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->kind, collision::Contact::Kind::kObstacle);
  EXPECT_EQ(c->obstacle, "mug");
  EXPECT_NE(c->describe().find("mug"), std::string::npos);
  Q out = PandaArm::ready();
  out[3] = 0.5;  // above q_max[3] = -0.0698
  ASSERT_TRUE(scene.first_contact(out).has_value());
  EXPECT_EQ(scene.first_contact(out)->kind, collision::Contact::Kind::kJointLimits);
  EXPECT_FALSE(scene.valid(out));
}

TEST(Scene, NamedCloudsAddRemoveAndAllowedContacts) {
  Scene<PandaArm> scene{PandaArm{}};
  const Q q = PandaArm::ready();
  std::array<se3::Pose, PandaArm::kNumLinks> T;
  scene.robot().link_poses(q, T);
  // A point right at the left fingertip sphere.
  Eigen::Matrix3Xd at_finger(3, 1);
  at_finger.col(0) = T[PandaArm::kLeftFinger] * Eigen::Vector3d(0, 0.015, 0.022);
  scene.add_cloud("mug", at_finger, 0.002);
  EXPECT_FALSE(scene.valid(q));
  scene.allow_contact("mug", PandaArm::kLeftFinger);
  EXPECT_TRUE(scene.valid(q));
  scene.allow_contact("mug", PandaArm::kLeftFinger, false);
  EXPECT_FALSE(scene.valid(q));
  EXPECT_TRUE(scene.contains("mug"));
  EXPECT_TRUE(scene.remove("mug"));
  EXPECT_FALSE(scene.remove("mug"));
  EXPECT_TRUE(scene.valid(q));
  scene.add_cloud("empty", Eigen::Matrix3Xd(3, 0), 0.01);  // empty = free space
  EXPECT_TRUE(scene.valid(q));
  Eigen::Matrix3Xd nan = Eigen::Matrix3Xd::Zero(3, 3);
  nan(0, 1) = std::nan("");
  EXPECT_THROW(scene.add_cloud("bad", nan, 0.01), InvalidArgument);
  EXPECT_FALSE(scene.contains("bad"));
}

TEST(Scene, ASharedCloudAnswersAsTheSameCloudBuiltInPlace) {
  // plan_task builds each observed cloud's distance grid once and shares it between the scenes of its plans.
  const Q q = PandaArm::ready();
  std::array<se3::Pose, PandaArm::kNumLinks> T;
  PandaArm{}.link_poses(q, T);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.08);
  Eigen::Matrix3Xd points(3, 400);
  for (int i = 0; i < points.cols(); ++i)
    points.col(i) = T[PandaArm::kHand].translation() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  Scene<PandaArm> built{PandaArm{}}, shared_a{PandaArm{}}, shared_b{PandaArm{}};
  built.add_cloud("cloud", points, 0.005);
  const auto cloud = std::make_shared<const SphereCloud>(points, 0.005, SceneSettings{}.cloud);
  shared_a.add_cloud("cloud", cloud);
  shared_b.add_cloud("cloud", cloud);
  EXPECT_EQ(shared_a.cloud("cloud"), shared_b.cloud("cloud"));  // one grid, not a copy
  int collisions = 0;
  std::uniform_real_distribution<double> offset(-0.6, 0.6);
  for (int trial = 0; trial < 200; ++trial) {
    Q p = q;
    for (int j = 0; j < 7; ++j) p[j] += offset(rng);
    const bool expected = built.valid(p);
    EXPECT_EQ(shared_a.valid(p), expected);
    EXPECT_EQ(shared_b.valid(p), expected);
    collisions += expected ? 0 : 1;
  }
  EXPECT_GT(collisions, 0);
  EXPECT_LT(collisions, 200);
  shared_a.remove("cloud");  // removing it from one scene leaves the other's
  EXPECT_TRUE(shared_b.contains("cloud"));
  EXPECT_THROW(shared_a.add_cloud("null", std::shared_ptr<const SphereCloud>{}), InvalidArgument);
}

TEST(Scene, HeldObjectMovesWithTheHand) {
  Scene<PandaArm> scene{PandaArm{}};
  const Q q = PandaArm::ready();
  const se3::Pose world_T_tool = scene.robot().tool_pose(q);
  // A small "mug" cloud between the fingers, in the world, attached at q.
  std::mt19937_64 rng(4);
  // 10 cm across the finger direction (hand y): through between the open finger spheres.
  Eigen::Matrix3Xd mug = block_cloud({-0.02, -0.05, -0.02}, {0.02, 0.05, 0.02}, 600, rng);
  mug = world_T_tool * mug;
  scene.add_cloud("mug", mug, 0.003);
  EXPECT_FALSE(scene.valid(q));  // the fingers' region overlaps the mug before the grasp
  const std::vector<int> hand_links = {PandaArm::kHand, PandaArm::kLeftFinger, PandaArm::kRightFinger};
  scene.attach_cloud("mug", q, PandaArm::kHand, hand_links);
  EXPECT_FALSE(scene.contains("mug"));
  EXPECT_TRUE(scene.holds("mug"));
  EXPECT_GT(scene.attached_sphere_count("mug"), 0u);
  EXPECT_TRUE(scene.valid(q));
  // A box the held object (not the arm) runs into: at ready the tool points down; the box top is 2 cm below the
  // TCP, beyond the fingertips (1.2 cm) but inside the mug (2.3 cm).
  se3::Pose shelf = se3::Pose::Identity();
  shelf.translation() = world_T_tool.translation() - Eigen::Vector3d(0, 0, 0.05);
  scene.add_box("shelf", shelf, Eigen::Vector3d(0.03, 0.03, 0.03));
  const auto c = scene.first_contact(q);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->kind, collision::Contact::Kind::kAttachedObstacle) << c->describe();
  EXPECT_EQ(c->obstacle, "shelf");
  scene.allow_held_contact("mug", "shelf");
  EXPECT_TRUE(scene.valid(q));
  scene.remove("shelf");
  // Release: the cloud goes back to the world where the hand left it.
  scene.detach_to_world("mug", q);
  EXPECT_TRUE(scene.contains("mug"));
  EXPECT_LT((scene.cloud("mug")->points() - mug).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THROW(scene.detach_to_world("mug", q), InvalidArgument);
}

TEST(Scene, HeldOverlapShiftsTheContactDistanceByItsDepth) {
  // A one-point held probe 4 cm below the TCP and a one-point obstacle below it at distance d (clear of the fingers):
  // the smallest valid d shrinks by exactly the allowed overlap, for that pair only.
  Scene<PandaArm> scene{PandaArm{}};
  const Q q = PandaArm::ready();
  const Eigen::Vector3d probe = scene.robot().tool_pose(q).translation() - Eigen::Vector3d(0, 0, 0.04);
  scene.add_cloud("probe", Eigen::Matrix3Xd(probe), 0.005);
  scene.attach_cloud("probe", q, PandaArm::kHand, {PandaArm::kHand, PandaArm::kLeftFinger, PandaArm::kRightFinger});
  auto valid_at = [&](const std::string& obstacle, double d) {
    scene.add_cloud(obstacle, Eigen::Matrix3Xd(probe - Eigen::Vector3d(0, 0, d)), 0.005);
    const bool valid = scene.valid(q);
    scene.remove(obstacle);
    return valid;
  };
  auto contact_distance = [&](const std::string& obstacle) {  // bisection: invalid below, valid above
    double lo = 0.0, hi = 0.05;
    EXPECT_FALSE(valid_at(obstacle, lo));
    EXPECT_TRUE(valid_at(obstacle, hi));
    for (int i = 0; i < 40; ++i) (valid_at(obstacle, 0.5 * (lo + hi)) ? hi : lo) = 0.5 * (lo + hi);
    return hi;
  };
  const double full = contact_distance("table");
  EXPECT_GT(full, 0.009);  // at least the two 5 mm point radii, less rounding of the cover
  scene.set_held_overlap("probe", "table", 0.004);
  EXPECT_DOUBLE_EQ(scene.held_overlap("probe", "table"), 0.004);
  EXPECT_NEAR(contact_distance("table"), full - 0.004, 1e-9);
  EXPECT_NEAR(contact_distance("shelf"), full, 1e-9);  // another obstacle: the full check
  // Deeper than both radii: no distance collides (the probe's centre on the obstacle's point is allowed).
  scene.set_held_overlap("probe", "table", full + 0.01);
  EXPECT_TRUE(valid_at("table", 0.0));
  scene.set_held_overlap("probe", "table", 0.0);
  EXPECT_DOUBLE_EQ(scene.held_overlap("probe", "table"), 0.0);
  EXPECT_NEAR(contact_distance("table"), full, 1e-9);
  EXPECT_THROW(scene.set_held_overlap("probe", "table", -0.001), InvalidArgument);
  EXPECT_THROW(scene.set_held_overlap("probe", "table", std::numeric_limits<double>::quiet_NaN()), InvalidArgument);
  EXPECT_THROW(scene.set_held_overlap("probe", "table", std::numeric_limits<double>::infinity()), InvalidArgument);
}

TEST(Scene, LinkOverlapIsASmallerPointRadius) {
  // Each link sphere's reach to a cloud point is r_sphere + r_point - overlap: with the same overlap t on every link,
  // a cloud of point radius r answers as the same cloud of radius r - t without overlap, point by point around the
  // hand (where the fingers, the hand and link 7 meet it).
  Scene<PandaArm> with_overlap{PandaArm{}}, smaller_points{PandaArm{}};
  const Q q = PandaArm::ready();
  const Eigen::Vector3d tcp = with_overlap.robot().tool_pose(q).translation();
  for (int l = 0; l < with_overlap.robot().num_links(); ++l) with_overlap.set_link_overlap("probe", l, 0.003);
  EXPECT_DOUBLE_EQ(with_overlap.link_overlap("probe", PandaArm::kLeftFinger), 0.003);
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  int agree = 0, collide = 0, differ_from_full = 0;
  Scene<PandaArm> full{PandaArm{}};
  for (int i = 0; i < 200; ++i) {
    const Eigen::Matrix3Xd point = tcp + Eigen::Vector3d(u(rng), u(rng), u(rng) + 0.06);
    with_overlap.add_cloud("probe", point, 0.005);  // kept by name: applies to a cloud added after it was set
    smaller_points.add_cloud("probe", point, 0.002);
    full.add_cloud("probe", point, 0.005);
    const bool valid = with_overlap.valid(q);
    agree += valid == smaller_points.valid(q);
    collide += !valid;
    differ_from_full += valid != full.valid(q);
  }
  EXPECT_EQ(agree, 200);
  EXPECT_GT(collide, 20) << "too few points near the robot to tell";
  EXPECT_GT(differ_from_full, 0) << "the overlap changed nothing";
  // Another cloud's name: the full check.
  for (int l = 0; l < with_overlap.robot().num_links(); ++l) with_overlap.set_link_overlap("probe", l, 0.0);
  EXPECT_DOUBLE_EQ(with_overlap.link_overlap("probe", PandaArm::kLeftFinger), 0.0);
  EXPECT_THROW(with_overlap.set_link_overlap("probe", PandaArm::kHand, -1e-3), InvalidArgument);
  EXPECT_THROW(with_overlap.set_link_overlap("probe", PandaArm::kHand, std::numeric_limits<double>::quiet_NaN()),
               InvalidArgument);
  EXPECT_THROW(with_overlap.set_link_overlap("probe", 1000, 0.001), InvalidArgument);
}

TEST(Scene, HeldObjectAgainstTheArm) {
  Scene<PandaArm> scene{PandaArm{}};
  const Q q = PandaArm::ready();
  // A rod held by the hand, reaching back along -z of the hand, through link6/link7: arm contact.
  Eigen::Matrix3Xd rod(3, 20);
  for (int i = 0; i < 20; ++i) rod.col(i) = Eigen::Vector3d(0.0, 0.0, -0.02 - 0.015 * i);
  scene.attach("rod", rod, 0.005, PandaArm::kHand, se3::Pose::Identity(),
               {PandaArm::kLeftFinger, PandaArm::kRightFinger});
  const auto c = scene.first_contact(q);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->kind, collision::Contact::Kind::kAttachedRobot) << c->describe();
  EXPECT_TRUE(scene.detach("rod"));
  EXPECT_TRUE(scene.valid(q));
}

TEST(Scene, FingerOpeningMovesTheFingers) {
  Scene<PandaArm> scene{PandaArm{}};
  const Q q = PandaArm::ready();
  std::array<se3::Pose, PandaArm::kNumLinks> T;
  scene.robot().link_poses(q, T);
  // A point just outside the open left finger's sphere; closing the hand moves the finger away.
  Eigen::Matrix3Xd p(3, 1);
  p.col(0) = T[PandaArm::kLeftFinger] * Eigen::Vector3d(0, 0.015, 0.022);
  scene.add_cloud("thing", p, 0.001);
  EXPECT_FALSE(scene.valid(q));
  scene.set_finger_opening(0.0);
  EXPECT_TRUE(scene.valid(q));
  EXPECT_THROW(scene.set_finger_opening(0.2), InvalidArgument);
}

TEST(Scene, PlanarArmIsAScene) {
  Scene<robot::PlanarArm<3>> scene{robot::PlanarArm<3>({0.3, 0.3, 0.3})};
  static_assert(collision::CountingValidityChecker<Scene<robot::PlanarArm<3>>>);
  robot::PlanarArm<3>::Configuration q = robot::PlanarArm<3>::Configuration::Zero();
  EXPECT_TRUE(scene.valid(q));  // straight arm along x
  scene.add_sphere("post", Eigen::Vector3d(0.6, 0.0, 0.0), 0.05);
  EXPECT_FALSE(scene.valid(q));
  q[0] = 1.0;
  EXPECT_TRUE(scene.valid(q));
  // Folded back onto itself: link 1 against link 3 (not adjacent) collide.
  robot::PlanarArm<3>::Configuration folded(0.0, 2.9, 2.9);
  const auto c = scene.first_contact(folded);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->kind, collision::Contact::Kind::kSelf);
}

TEST(FclChecker, AgreesWithSceneWithoutSelfCollision) {
  std::mt19937_64 rng(11);
  const Eigen::Matrix3Xd cloud = block_cloud({0.3, -0.3, 0.0}, {0.6, 0.3, 0.5}, 500, rng);
  collision::SceneSettings settings;
  settings.self_collision = false;
  settings.clearance = 0.0;  // FCL answers for the exact spheres
  Scene<PandaArm> scene(PandaArm{}, settings);
  collision::FclChecker<PandaArm> fcl_checker{PandaArm{}};
  scene.add_cloud("blocks", cloud, 0.01);
  fcl_checker.add_cloud(cloud, 0.01);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d c(kCage[i][0], kCage[i][1], kCage[i][2] + 0.3);
    scene.add_sphere(numbered("s", i), c, 0.1);
    fcl_checker.add_sphere(c, 0.1);
  }
  Rng qrng(3);
  int disagreements = 0;
  for (int k = 0; k < 1000; ++k) {
    const Q q = scene.robot().random_configuration(qrng);
    disagreements += scene.valid(q) != fcl_checker.valid(q);
  }
  // FCL's sphere-sphere test has its own tolerance; exact ties are measure-zero with random configurations.
  EXPECT_EQ(disagreements, 0);
}

// ---- strong exception guarantee: a failing call leaves the scene as it was ------------------------------------

namespace {

/// Everything a caller can observe of a scene: obstacles, held objects, allowances and the answers at probe
/// configurations (validity and the first contact's description).
std::string observe(const Scene<PandaArm>& scene, const std::vector<Q>& probes) {
  std::string out;
  for (const auto& name : scene.obstacle_names()) {
    out += "obstacle " + name;
    if (const auto* cloud = scene.cloud(name)) out += " cloud " + std::to_string(cloud->points().cols());
    for (int l = 0; l < scene.robot().num_links(); ++l)
      out += scene.contact_allowed(name, l) ? " allow" + std::to_string(l) : "";
    out += "\n";
  }
  for (const char* held : {"cup", "blocks"})
    out += std::string("held ") + held + " " + std::to_string(scene.holds(held)) + " " +
           std::to_string(scene.attached_sphere_count(held)) + "\n";
  out += "clearance " + std::to_string(scene.settings().clearance) + "\n";
  for (const Q& q : probes) {
    const auto contact = scene.first_contact(q);
    out += contact ? contact->describe() + "\n" : "valid\n";
  }
  return out;
}

}  // namespace

TEST(Scene, AFailingCallLeavesTheSceneAsItWas) {
  std::mt19937_64 rng(21);
  Scene<PandaArm> scene{PandaArm{}};
  scene.add_cloud("blocks", block_cloud({0.3, -0.3, 0.0}, {0.6, 0.3, 0.5}, 800, rng), 0.01);
  scene.add_box("table", se3::Pose::Identity(), Eigen::Vector3d(0.4, 0.4, 0.01));
  scene.add_sphere("ball", Eigen::Vector3d(-0.4, 0.3, 0.6), 0.15);
  scene.allow_contact("table", 0);
  Eigen::Matrix3Xd cup(3, 50);
  for (int i = 0; i < 50; ++i) cup.col(i) = Eigen::Vector3d(0.03 * std::cos(0.4 * i), 0.03 * std::sin(0.4 * i), 0.002 * i);
  scene.attach("cup", cup, 0.004, PandaArm::kHand, PandaArm::hand_T_tool());
  Rng qrng(4);
  std::vector<Q> probes{PandaArm::ready()};
  for (int k = 0; k < 200; ++k) probes.push_back(scene.robot().random_configuration(qrng));
  const std::string before = observe(scene, probes);

  Q nan_q = PandaArm::ready();
  nan_q[3] = std::numeric_limits<double>::quiet_NaN();
  Eigen::Matrix3Xd bad_points = cup;
  bad_points(1, 7) = std::numeric_limits<double>::infinity();
  struct Call {
    const char* what;
    std::function<void(Scene<PandaArm>&)> call;
  };
  const std::vector<Call> calls = {
      {"attach_cloud with a NaN configuration", [&](auto& s) { s.attach_cloud("blocks", nan_q, PandaArm::kHand); }},
      {"attach_cloud to link 99", [&](auto& s) { s.attach_cloud("blocks", PandaArm::ready(), 99); }},
      {"attach_cloud allowing link 99", [&](auto& s) { s.attach_cloud("blocks", PandaArm::ready(), PandaArm::kHand, {99}); }},
      {"attach_cloud of no cloud", [&](auto& s) { s.attach_cloud("nothing", PandaArm::ready(), PandaArm::kHand); }},
      {"attach with an infinite point", [&](auto& s) { s.attach("cup", bad_points, 0.004, PandaArm::kHand, se3::Pose::Identity()); }},
      {"attach with radius 0", [&](auto& s) { s.attach("cup", cup, 0.0, PandaArm::kHand, se3::Pose::Identity()); }},
      {"attach to link -1", [&](auto& s) { s.attach("cup", cup, 0.004, -1, se3::Pose::Identity()); }},
      {"detach_to_world with a NaN configuration", [&](auto& s) { s.detach_to_world("cup", nan_q); }},
      {"detach_to_world of nothing held", [&](auto& s) { s.detach_to_world("nothing", PandaArm::ready()); }},
      {"add_cloud replacing with an infinite point", [&](auto& s) { s.add_cloud("blocks", bad_points, 0.01); }},
      {"add_cloud replacing with radius -1", [&](auto& s) { s.add_cloud("blocks", cup, -1.0); }},
      {"add_cloud of a null cloud", [&](auto& s) { s.add_cloud("blocks", std::shared_ptr<const SphereCloud>()); }},
      {"add_box replacing with negative extents", [&](auto& s) { s.add_box("table", se3::Pose::Identity(), Eigen::Vector3d(-1, 1, 1)); }},
      {"add_sphere replacing with radius NaN", [&](auto& s) { s.add_sphere("ball", Eigen::Vector3d::Zero(), std::nan("")); }},
      {"allow_contact for link 99", [&](auto& s) { s.allow_contact("table", 99); }},
      {"set_link_overlap of -1", [&](auto& s) { s.set_link_overlap("blocks", 3, -1.0); }},
      {"set_held_overlap of NaN", [&](auto& s) { s.set_held_overlap("cup", "blocks", std::nan("")); }},
      {"set_clearance of -1", [&](auto& s) { s.set_clearance(-1.0); }},
      {"link_pose of link 99", [&](auto& s) { (void)s.link_pose(PandaArm::ready(), 99); }},
  };
  for (const auto& c : calls) {
    EXPECT_THROW(c.call(scene), InvalidArgument) << c.what;
    EXPECT_EQ(observe(scene, probes), before) << c.what << " changed the scene";
  }
  // And the observation sees real changes (the check can fail): a successful attach_cloud changes it.
  Scene<PandaArm> changed = scene;
  changed.attach_cloud("blocks", PandaArm::ready(), PandaArm::kHand);
  EXPECT_NE(observe(changed, probes), before);
}

TEST(Scene, HeldAllowancesHoldWhicheverOrderTheyAreSet) {
  // The allowances of a held object are kept by name and resolved to link and obstacle indices when the scene
  // changes: set before or after the obstacles and the grasp, with obstacles removed and added in between (which
  // moves the others' indices), the answers must be those of the scene set up in one order.
  std::mt19937_64 rng(8);
  const Eigen::Matrix3Xd blocks = block_cloud({0.35, -0.3, 0.0}, {0.6, 0.3, 0.4}, 600, rng);
  const Eigen::Matrix3Xd other = block_cloud({-0.6, -0.3, 0.2}, {-0.35, 0.3, 0.6}, 300, rng);
  // A tall "cup" from 15 cm behind the tool point (reaching the hand and link 7) to 5 cm beyond it.
  Eigen::Matrix3Xd cup(3, 120);
  for (int i = 0; i < 120; ++i) cup.col(i) = Eigen::Vector3d(0.04 * std::cos(0.7 * i), 0.04 * std::sin(0.7 * i), -0.15 + 0.2 * i / 119.0);
  se3::Pose world_T_table = se3::Pose::Identity();
  world_T_table.translation() = Eigen::Vector3d(0.5, 0.0, -0.03);
  auto add_obstacles = [&](Scene<PandaArm>& s) {
    s.add_cloud("blocks", blocks, 0.01);
    s.add_box("table", world_T_table, Eigen::Vector3d(0.35, 0.6, 0.02));
    s.add_sphere("ball", Eigen::Vector3d(-0.4, 0.3, 0.9), 0.15);
    s.add_cloud("other", other, 0.01);
  };
  auto grasp = [&](Scene<PandaArm>& s) { s.attach("cup", cup, 0.004, PandaArm::kHand, PandaArm::hand_T_tool()); };
  auto allow_links = [&](Scene<PandaArm>& s) {
    for (int link : {PandaArm::kLink7, PandaArm::kLeftFinger, PandaArm::kRightFinger}) s.allow_contact("cup", link);
  };
  auto allow = [&](Scene<PandaArm>& s) {
    allow_links(s);
    s.allow_held_contact("cup", "table");
    s.allow_held_contact("cup", "ball");
    s.set_held_overlap("cup", "blocks", 0.03);
  };
  // Probes where the arm alone is clear, most of them with the held object against an obstacle: there the
  // allowances decide.
  Scene<PandaArm> arm_only{PandaArm{}}, held_touches{PandaArm{}};
  add_obstacles(arm_only);
  add_obstacles(held_touches);
  grasp(held_touches);
  allow_links(held_touches);
  Rng qrng(5);
  std::vector<Q> probes;
  for (int tries = 0; probes.size() < 400 && tries < 200000; ++tries) {
    const Q q = arm_only.robot().random_configuration(qrng);
    if (!arm_only.valid(q)) continue;
    const auto contact = held_touches.first_contact(q);
    if (probes.size() < 100 || (contact && contact->kind == collision::Contact::Kind::kAttachedObstacle)) probes.push_back(q);
  }
  ASSERT_EQ(probes.size(), 400u);
  auto answers = [&](const Scene<PandaArm>& s) {
    std::vector<std::string> out;
    for (const Q& q : probes) {
      const auto contact = s.first_contact(q);
      out.push_back(contact ? contact->describe() : "valid");
    }
    return out;
  };
  auto differences = [](const std::vector<std::string>& a, const std::vector<std::string>& b) {
    int n = 0;
    for (std::size_t i = 0; i < a.size(); ++i) n += a[i] != b[i];
    return n;
  };

  Scene<PandaArm> in_order{PandaArm{}};
  add_obstacles(in_order);
  grasp(in_order);
  allow(in_order);
  const auto expected = answers(in_order);

  Scene<PandaArm> allowances_first{PandaArm{}};
  allow(allowances_first);
  add_obstacles(allowances_first);
  grasp(allowances_first);
  EXPECT_EQ(differences(answers(allowances_first), expected), 0);

  Scene<PandaArm> reshuffled{PandaArm{}};
  grasp(reshuffled);
  reshuffled.add_sphere("ghost", Eigen::Vector3d(0.0, 0.0, 2.0), 0.1);
  reshuffled.add_box("crate", se3::Pose::Identity(), Eigen::Vector3d(0.01, 0.01, 0.01));
  allow(reshuffled);
  reshuffled.add_cloud("other", other, 0.01);  // before "blocks" now: the clouds' order differs
  add_obstacles(reshuffled);                   // replaces "other", which moves it behind "blocks"
  reshuffled.allow_contact("cup", PandaArm::kLink0 + 3);
  reshuffled.allow_contact("cup", PandaArm::kLink0 + 3, false);
  reshuffled.remove("ghost");  // last: the table and the ball move to index 0 of their kinds
  reshuffled.remove("crate");
  EXPECT_EQ(differences(answers(reshuffled), expected), 0);

  // Each kind of allowance changes answers here (the comparisons above can fail).
  Scene<PandaArm> no_link_allowance = in_order;
  no_link_allowance.allow_contact("cup", PandaArm::kLink7, false);
  EXPECT_GT(differences(answers(no_link_allowance), expected), 10);
  Scene<PandaArm> no_pair_allowance = in_order;
  no_pair_allowance.allow_held_contact("cup", "table", false);
  EXPECT_GT(differences(answers(no_pair_allowance), expected), 10);
  Scene<PandaArm> no_overlap = in_order;
  no_overlap.set_held_overlap("cup", "blocks", 0.0);
  EXPECT_GT(differences(answers(no_overlap), expected), 10);
}
