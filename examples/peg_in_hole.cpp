// Peg in hole (paper Fig. 2): a hand-written demonstration grasps a 10 mm x 80 mm peg and inserts it 30 mm deep
// into a hole with 1.5 mm clearance. Its two skills (grasp, insert) are adapted with Algorithm 1
// (policy::adapt_skill) and the analytic descriptor field to pegs of other sizes at other poses, each with its own
// hole, and the example measures where the adapted insertion leaves the peg in the hole. Kinematic only: the hand
// path is not collision-checked here (see the mug examples for the full pipeline). The tilt is 0 by construction
// while AdaptSettings::upright_objects holds (the search keeps the demonstrated tilt and finds yaw and position).
//
//   peg_in_hole [--out DIR]      writes DIR/peg_in_hole.html (the larger peg's adapted plan)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstring>
#include <fstream>
#include <string>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/policy/adapt.hpp"
#include "nodtamp/policy/nodtamp_policy.hpp"
#include "nodtamp/viz/plan_html.hpp"

namespace {
using namespace nodtamp;
using se3::Pose;

Pose at(double x, double y, double yaw) { return Pose(Eigen::Translation3d(x, y, 0) * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())); }

struct PegAndHole {
  double peg_radius, peg_length, clearance, hole_depth, block_height;
  Pose world_T_peg, world_T_block;  // bottom centres, z up; the hole frame is the hole's top centre
  Pose world_T_hole() const { return world_T_block * Eigen::Translation3d(0, 0, block_height); }
};

// Surface samples with 0.5 mm noise, world frame: the peg (a cylinder) and the block around the hole.
descriptor::Points peg_cloud(const PegAndHole& s, int n, Rng& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.0005);
  descriptor::Points p(3, n);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * u(rng), r = i % 5 < 3 ? s.peg_radius : s.peg_radius * std::sqrt(u(rng));
    const double z = i % 5 < 3 ? s.peg_length * u(rng) : i % 5 == 3 ? s.peg_length : 0.0;
    p.col(i) = s.world_T_peg * Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
  return p;
}
descriptor::Points block_cloud(const PegAndHole& s, int n, Rng& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double w = 0.04, h = s.block_height, hr = s.peg_radius + s.clearance;
  descriptor::Points p(3, n);
  for (int i = 0; i < n; ++i) {
    const double a = M_PI * u(rng), v = std::abs(u(rng));
    Eigen::Vector3d x(w * u(rng), w * u(rng), h);
    if (i % 4 == 1) x[(i / 8) % 2] = i % 8 < 4 ? w : -w, x.z() = h * v;                  // side walls
    else if (i % 4 == 2) x << hr * std::cos(a), hr * std::sin(a), h - s.hole_depth * v;    // hole wall
    else if (i % 4 == 3) x << hr * v * std::cos(a), hr * v * std::sin(a), h - s.hole_depth;  // hole bottom
    else while (x.head<2>().norm() < hr) x.head<2>() = Eigen::Vector2d(w * u(rng), w * u(rng));  // top face
    p.col(i) = s.world_T_block * x;
  }
  return p;
}

// The demonstration, written by hand: approach and grasp (closing on the last step), transfer (a motion label:
// motion planning replaces it), insert (opening on the last step), retreat.
skills::Demonstration demonstrate(const PegAndHole& s, double insert_depth) {
  skills::Demonstration demo{"peg_demo", 20.0, {}};
  const Eigen::Matrix3d down = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Pose peg_T_grasp = se3::make_pose(down, Eigen::Vector3d(0, 0, s.peg_length - 0.015));
  const Pose grasp = s.world_T_peg * peg_T_grasp;
  const Pose inserted = s.world_T_hole() * Eigen::Translation3d(0, 0, -insert_depth) * peg_T_grasp;  // peg tip deep
  Pose world_T_peg = s.world_T_peg;
  auto move = [&](const Pose& from, const Pose& to, const char* label, const char* frame, bool carry, double gripper) {
    const int n = std::max(1, static_cast<int>(std::ceil((to.translation() - from.translation()).norm() / 0.005)));
    for (int k = 1; k <= n; ++k) {
      const Pose ee = se3::interpolate(from, to, static_cast<double>(k) / n);
      if (carry) world_T_peg = ee * se3::inverse(peg_T_grasp);
      demo.steps.push_back({label, "peg", frame, {{"ee", ee}, {"peg", world_T_peg}, {"hole", s.world_T_hole()}}, ee,
                            k == n && gripper >= 0 ? gripper : (carry ? 0.0 : 1.0)});
    }
  };
  const Eigen::Translation3d up(0, 0, 0.08);
  move(up * grasp, grasp, "grasp", "ee", false, 0.0);
  move(grasp, up * inserted, "transfer", "hole", true, -1);
  move(up * inserted, inserted, "insert", "hole", true, 1.0);
  move(inserted, Eigen::Translation3d(0, 0, 0.05) * inserted, "retreat", "hole", false, 1.0);
  return demo;
}
}  // namespace

int main(int argc, char** argv) {
  std::string out_dir = ".";
  if (argc == 3 && !std::strcmp(argv[1], "--out")) out_dir = argv[2];
  else if (argc != 1) return std::fprintf(stderr, "usage: peg_in_hole [--out DIR]\n"), 2;
  try {
    const descriptor::AnalyticField field;
    Rng rng(5);
    const PegAndHole demo_scene{0.010, 0.08, 0.0015, 0.04, 0.05, at(0.45, -0.15, 0.0), at(0.55, 0.15, 0.0)};
    const double demo_depth = 0.03;
    const skills::Demonstration demo = demonstrate(demo_scene, demo_depth);
    const auto library = policy::make_feature_library(
        field, skills::segment(demo, {{"peg", peg_cloud(demo_scene, 1500, rng)}}, {{"peg", "peg"}, {"hole", "hole"}}));
    std::printf("Demonstration: %zu steps; skills:", demo.steps.size());
    for (const auto& s : library.skills)
      std::printf(" %s (%s, %zu steps)%s", s.name.c_str(), s.label.c_str(), s.size(), &s == &library.skills.back() ? "\n" : "");
    const Pose moved = at(0.38, 0.05, 0.9), block = at(0.62, -0.20, 0.4);  // the new peg's and block's poses
    const PegAndHole tests[] = {{0.010, 0.08, 0.0015, 0.04, 0.05, moved, block},   // same size, new poses
                                {0.013, 0.10, 0.0015, 0.05, 0.06, moved, block},   // larger peg, deeper hole
                                {0.008, 0.065, 0.0015, 0.04, 0.05, moved, block}}; // smaller peg
    for (const PegAndHole& t : tests) {
      const descriptor::Points cloud = peg_cloud(t, 1500, rng);
      const auto shape = field.encode(cloud);
      const auto grasp = policy::adapt_skill(field, shape, library.skills[0], library.trajectories[0], library.queries.per_skill[0],
                                             std::nullopt, std::nullopt);
      const Pose world_T_grasp = grasp.world_T_ee[policy::contact_index(library.skills[0])];
      const auto insert = policy::adapt_skill(field, shape, library.skills[1], library.trajectories[1], library.queries.per_skill[1],
                                              policy::Attachment{world_T_grasp}, t.world_T_hole());
      // The peg moves with the hand: where the release step leaves it, in the hole frame.
      const Pose released = insert.world_T_ee[policy::contact_index(library.skills[1])];
      const Pose hole_T_peg = se3::inverse(t.world_T_hole()) * released * se3::inverse(world_T_grasp) * t.world_T_peg;
      const Eigen::Vector3d tip = hole_T_peg.translation(), axis = hole_T_peg.linear().col(2);
      const Eigen::Vector3d entry = tip + axis * (-tip.z() / axis.z());  // where the peg axis crosses the hole's top
      const Eigen::Vector3d peg_T_tcp = se3::inverse(t.world_T_peg) * world_T_grasp.translation();
      const double tilt = std::acos(std::clamp(axis.z(), -1.0, 1.0)) * 180.0 / M_PI;
      const bool fits = tip.head<2>().norm() <= t.clearance && entry.head<2>().norm() <= t.clearance && -tip.z() <= t.hole_depth;
      std::printf("\nPeg r %.1f mm, length %.0f mm (hole r %.1f mm, %.0f mm deep): grasp %.1f mm below the top, %.1f mm off the axis\n",
                  1e3 * t.peg_radius, 1e3 * t.peg_length, 1e3 * (t.peg_radius + t.clearance), 1e3 * t.hole_depth,
                  1e3 * (t.peg_length - peg_T_tcp.z()), 1e3 * peg_T_tcp.head<2>().norm());
      std::printf("  inserted %.1f mm deep (demonstration: %.0f mm); axis off the hole axis by %.2f mm at the tip, %.2f mm at "
                  "the entry (clearance %.1f mm); tilt %.3f deg -> %s\n", -1e3 * tip.z(), 1e3 * demo_depth, 1e3 * tip.head<2>().norm(),
                  1e3 * entry.head<2>().norm(), 1e3 * t.clearance, tilt, fits ? "fits" : "does NOT fit");
      std::printf("  adaptation: %d + %d optimizations, %.0f ms\n", grasp.optimizations, insert.optimizations, 1e3 * (grasp.time_s + insert.time_s));
      if (&t == &tests[1]) {  // a picture of the larger peg's plan
        viz::PlanPicture pic;
        pic.title = "peg in hole: adapted to a 13 mm x 100 mm peg";
        pic.clouds = {{"peg", cloud}, {"block", block_cloud(t, 3000, rng)}};
        pic.path.push_back({"skill", "grasp", {}});
        for (const auto& T : grasp.world_T_ee) pic.path.back().points.push_back(T.translation());
        pic.path.push_back({"interpolation", "transfer", {world_T_grasp.translation(), insert.world_T_ee.front().translation()}});
        pic.path.push_back({"skill", "insert", {}});
        for (const auto& T : insert.world_T_ee) pic.path.back().points.push_back(T.translation());
        pic.key_frames = {world_T_grasp.translation(), released.translation()};
        std::filesystem::create_directories(out_dir);  // --out may name a folder not made yet
        viz::save_page(out_dir + "/peg_in_hole.html", viz::render_html(pic));
      }
    }
    std::printf("\nPicture: %s/peg_in_hole.html\n", out_dir.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "peg_in_hole: %s\n", e.what());
    return 1;
  }
}
