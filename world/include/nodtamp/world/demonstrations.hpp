#pragma once
/// @file demonstrations.hpp
/// The two scripted demonstrations on mug 0 (the stand-in for teleoperation), recorded through the executor:
/// - kRimToBin: a top grasp on the rim (opposite the handle), lift, carry, lower upright into a bin, release;
/// - kHandleToCabinet: a side grasp on the handle, lift, carry to the cabinet's opening, insert, release.
/// And their open-loop replay, unchanged or re-posed rigidly per segment (MimicGen's transform).

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "nodtamp/skills/demonstration_file.hpp"
#include "nodtamp/world/executor.hpp"
#include "nodtamp/world/objects.hpp"

namespace nodtamp::world {

enum class DemoKind { kRimToBin, kHandleToCabinet };

inline const char* to_string(DemoKind k) { return k == DemoKind::kRimToBin ? "rim_grasp_to_bin" : "handle_grasp_to_cabinet"; }

/// A start for side grasps, with the wrist turned over (q5 ~ 2.8): the Panda reaches low, forward-pointing tool
/// poses only in this branch, and differential IK cannot flip the wrist on its way from ready() (it runs into
/// the limits of joints 4, 6 and 7).
inline robot::PandaArm::Configuration side_start_configuration() {
  robot::PandaArm::Configuration q;
  q << 0.0, 0.3, -0.3, -2.2, 2.77, 2.2, -2.09;
  return q;
}

/// A scene to run in: the bodies and the robot's start configuration.
struct Scene {
  World world;
  robot::PandaArm::Configuration start = robot::PandaArm::ready();
};

/// Poses that define a demonstration scene (the defaults are the recorded demonstrations).
struct DemoLayout {
  se3::Pose world_T_mug;
  se3::Pose world_T_fixture;  ///< the bin or the cabinet
};

inline DemoLayout default_demo_layout(DemoKind kind) {
  if (kind == DemoKind::kRimToBin) return {upright_pose(0.50, -0.18, 0.0, 0.0), upright_pose(0.47, 0.22, 0.0, 0.0)};
  return {upright_pose(0.50, -0.15, 0.0, std::numbers::pi), upright_pose(0.72, -0.20, 0.0, 0.0)};
}

/// The demonstration scene for `kind` with the given mug (the cabinet is sized for that mug).
inline Scene make_demo_scene(DemoKind kind, const MugParameters& mug, const DemoLayout& l) {
  Scene s;
  s.world.add(make_table());
  Body& m = s.world.add(make_mug("mug", mug, l.world_T_mug));
  m.support = "table";
  if (kind == DemoKind::kRimToBin) s.world.add(make_bin("bin", {}, l.world_T_fixture));
  else s.world.add(make_cabinet("cabinet", cabinet_for_mug(mug), l.world_T_fixture));
  s.start = kind == DemoKind::kRimToBin ? robot::PandaArm::ready() : side_start_configuration();
  return s;
}
inline Scene make_demo_scene(DemoKind kind, const MugParameters& mug = reference_mug(0)) {
  return make_demo_scene(kind, mug, default_demo_layout(kind));
}

/// Tool pose in the mug frame for a top grasp on the rim opposite the handle: TCP at the wall's centre line,
/// rim_depth below the rim, tool z pointing down, fingers closing radially.
inline se3::Pose rim_grasp_mug_T_tool(const MugParameters& m, double rim_depth = 0.012) {
  const double z = m.height - rim_depth;
  const double r = mug_outer_radius(m, z) - 0.5 * m.wall_thickness;
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d::UnitY();
  R.col(1) = Eigen::Vector3d::UnitX();
  R.col(2) = -Eigen::Vector3d::UnitZ();
  return se3::make_pose(R, Eigen::Vector3d(-r, 0.0, z));
}

/// Tool pose in the mug frame for a side grasp on the handle: TCP at the outermost point of the handle arc,
/// approaching along -x pitched down by `pitch`, fingers closing along the mug's y (across the tube).
inline se3::Pose handle_grasp_mug_T_tool(const MugParameters& m, double pitch = 0.35) {
  const Eigen::Vector3d approach(-std::cos(pitch), 0.0, -std::sin(pitch));
  Eigen::Matrix3d R;
  R.col(1) = Eigen::Vector3d::UnitY();
  R.col(2) = approach;
  R.col(0) = R.col(1).cross(R.col(2));
  return se3::make_pose(R, mug_handle_outer_point(m));
}

/// Records a demonstration while the executor runs it: one step per commanded target, at rate_hz.
class DemoRecorder {
 public:
  DemoRecorder(Executor& ex, std::string name, double rate_hz) : ex_(ex) {
    file_.demonstration.name = std::move(name);
    file_.demonstration.rate_hz = rate_hz;
    file_.frames.push_back(skills::kEndEffector);
    for (const auto& b : ex.world().bodies) {
      file_.frames.push_back(b.name);
      file_.categories[b.name] = to_string(b.category);
    }
    const auto q = ex.configuration();
    file_.start_configuration.assign(q.data(), q.data() + q.size());
  }
  /// Moves to each target (straight Cartesian lines) and records a step after each.
  bool move(const std::vector<se3::Pose>& targets, const std::string& l, const std::string& o, const std::string& f) {
    for (std::size_t i = 0; i < targets.size(); ++i) {
      if (!ex_.move_to_pose(targets[i], i + 1 == targets.size())) return false;
      record(targets[i], l, o, f);
    }
    return true;
  }
  bool gripper(bool close, const std::string& l, const std::string& o, const std::string& f) {
    gripper_ = close ? 0.0 : 1.0;
    if (!(close ? ex_.close_gripper() : ex_.open_gripper())) return false;
    record(last_target_, l, o, f);
    return true;
  }
  skills::DemonstrationFile& file() { return file_; }

 private:
  void record(const se3::Pose& target, const std::string& l, const std::string& o, const std::string& f) {
    last_target_ = target;
    skills::DemoStep s;
    s.label = l;
    s.object = o;
    s.frame = f;
    s.gripper = gripper_;
    s.world_T_ee_target = target;
    s.world_T_frames[skills::kEndEffector] = ex_.tool_pose();
    for (const auto& b : ex_.world().bodies) s.world_T_frames[b.name] = b.world_T_body;
    file_.demonstration.steps.push_back(std::move(s));
  }
  Executor& ex_;
  skills::DemonstrationFile file_;
  double gripper_ = 1.0;
  se3::Pose last_target_ = se3::Pose::Identity();
};

/// Poses from a to b, one every `step` metres / `rot_step` radians (the fixed-rate sampling of a scripted
/// motion at speed step * rate), b included, a excluded.
inline std::vector<se3::Pose> line(const se3::Pose& a, const se3::Pose& b, double step = 0.005, double rot_step = 0.025) {
  const auto d = se3::distance(a, b);
  const int n = std::max({1, static_cast<int>(std::ceil(d.translation / step)), static_cast<int>(std::ceil(d.rotation / rot_step))});
  std::vector<se3::Pose> out;
  for (int k = 1; k <= n; ++k) out.push_back(k == n ? b : se3::interpolate(a, b, static_cast<double>(k) / n));
  return out;
}

inline se3::Pose translated(const se3::Pose& T, const Eigen::Vector3d& world_offset) {
  se3::Pose out = T;
  out.translation() += world_offset;
  return out;
}

/// Runs the script for `kind` on `scene` and returns the recording; `ok` tells whether the executor succeeded.
struct ScriptedDemo {
  skills::DemonstrationFile file;
  bool ok = false;
  std::string failure;
  World final_world;
  robot::PandaArm::Configuration final_configuration;
};

/// The rim demonstration lets go of the mug this far above the bin's floor: a small drop, and a margin for the
/// height error of an adapted placement (a mug held by its rim ends lower in the hand the taller it is).
inline constexpr double kBinReleaseHeight = 0.02;
/// m: the cabinet demonstration carries and releases the mug this far above the shelf.
inline constexpr double kCabinetReleaseHeight = 0.018;

/// The cabinet demonstration's mug poses for mug m in `cabinet`: in front of the opening, and inside at the release.
/// Mug frame x = -cabinet x: the handle points out of the opening, the body goes in first. The mug ends with its front
/// 15 mm behind the opening (the hand stays outside) and is carried kCabinetReleaseHeight above the shelf, halfway
/// between shelf and top when the cabinet is cabinet_for_mug's.
struct CabinetInsertion {
  se3::Pose world_T_mug_front, world_T_mug_inside;
};
inline CabinetInsertion cabinet_insertion(const MugParameters& m, const Body& cabinet) {
  const double shelf = cabinet.interior.lo.z();
  const double r = std::max(m.bottom_radius, m.top_radius);
  return {cabinet.world_T_body * upright_pose(-(r + 0.05), 0.0, shelf + kCabinetReleaseHeight, std::numbers::pi),
          cabinet.world_T_body * upright_pose(r + 0.015, 0.0, shelf + kCabinetReleaseHeight, std::numbers::pi)};
}

inline ScriptedDemo script_demonstration(DemoKind kind, const Scene& scene, double rate_hz = 20.0) {
  Executor ex(scene.world, robot::PandaArm(), scene.start);
  DemoRecorder rec(ex, to_string(kind), rate_hz);
  const Body& mug = ex.world().body("mug");
  const MugParameters& m = *mug.mug;
  const se3::Pose world_T_mug = mug.world_T_body;
  bool ok = ex.ok();
  if (kind == DemoKind::kRimToBin) {
    const Body& bin = ex.world().body("bin");
    const se3::Pose grasp = world_T_mug * rim_grasp_mug_T_tool(m);
    const se3::Pose pregrasp = translated(grasp, {0, 0, 0.10});
    ok = ok && rec.move(line(ex.tool_pose(), pregrasp), "transit", "mug", "ee");
    ok = ok && rec.move(line(pregrasp, grasp), "grasp", "mug", "ee");
    ok = ok && rec.gripper(true, "grasp", "mug", "ee");
    if (ok) {
      const se3::Pose mug_T_tool = ex.world().body("mug").world_T_body.inverse() * ex.tool_pose();
      const double floor = bin.interior.lo.z();
      const se3::Pose place_mug = bin.world_T_body * upright_pose(0.0, 0.0, floor + kBinReleaseHeight, 0.0);
      const se3::Pose place = place_mug * mug_T_tool;
      const se3::Pose lift = translated(grasp, {0, 0, 0.15});
      const se3::Pose above = translated(place, {0, 0, 0.12});
      ok = ok && rec.move(line(grasp, lift), "transfer", "mug", "bin");
      ok = ok && rec.move(line(lift, above), "transfer", "mug", "bin");
      ok = ok && rec.move(line(above, place), "place", "mug", "bin");
      ok = ok && rec.gripper(false, "place", "mug", "bin");
      ok = ok && rec.move(line(place, translated(place, {0, 0, 0.10})), "retreat", "mug", "bin");
    }
  } else {
    const Body& cab = ex.world().body("cabinet");
    const se3::Pose grasp = world_T_mug * handle_grasp_mug_T_tool(m);
    const Eigen::Vector3d approach = grasp.linear().col(2);
    const se3::Pose pregrasp = translated(grasp, -0.08 * approach);
    ok = ok && rec.move(line(ex.tool_pose(), pregrasp), "transit", "mug", "ee");
    ok = ok && rec.move(line(pregrasp, grasp), "grasp", "mug", "ee");
    ok = ok && rec.gripper(true, "grasp", "mug", "ee");
    if (ok) {
      const se3::Pose mug_T_tool = ex.world().body("mug").world_T_body.inverse() * ex.tool_pose();
      const CabinetInsertion poses = cabinet_insertion(m, cab);
      const se3::Pose insert = poses.world_T_mug_inside * mug_T_tool;
      const se3::Pose front = poses.world_T_mug_front * mug_T_tool;
      const se3::Pose lift = translated(grasp, {0, 0, 0.10});
      const se3::Pose above_front = translated(front, {0, 0, 0.03});
      ok = ok && rec.move(line(grasp, lift), "transfer", "mug", "cabinet");
      ok = ok && rec.move(line(lift, above_front), "transfer", "mug", "cabinet");
      ok = ok && rec.move(line(above_front, front), "transfer", "mug", "cabinet");
      ok = ok && rec.move(line(front, insert), "place", "mug", "cabinet");
      ok = ok && rec.gripper(false, "place", "mug", "cabinet");
      const Eigen::Vector3d out_dir = -insert.linear().col(2);
      const se3::Pose back = translated(insert, 0.10 * Eigen::Vector3d(out_dir.x(), out_dir.y(), 0.0).normalized());
      ok = ok && rec.move(line(insert, back), "retreat", "mug", "cabinet");
    }
  }
  ScriptedDemo out;
  out.file = rec.file();
  out.ok = ok && ex.ok();
  out.failure = ex.failure_message();
  out.final_world = ex.world();
  out.final_configuration = ex.configuration();
  return out;
}

/// How to replay: unchanged, or with every segment's targets mapped by T_now * T_src^-1 of the segment's
/// reference frame (f, or o when f is "ee") at the segment's start (MimicGen). Transit steps are skipped: the
/// robot moves in a straight Cartesian line to the first target of the next segment instead.
enum class ReplayMode { kUnchanged, kReposed };

/// Replays the demonstration open loop on `ex`; returns ex.ok() at the end. Scene frames are matched by name.
inline bool replay(const skills::Demonstration& demo, Executor& ex, ReplayMode mode) {
  const auto& steps = demo.steps;
  double gripper = 1.0;
  se3::Pose T = se3::Pose::Identity();
  for (std::size_t i = 0; i < steps.size() && ex.ok(); ++i) {
    const auto& s = steps[i];
    const bool segment_start = i == 0 || s.label != steps[i - 1].label || s.object != steps[i - 1].object || s.frame != steps[i - 1].frame;
    if (segment_start) {
      T = se3::Pose::Identity();
      if (mode == ReplayMode::kReposed) {
        const std::string ref = s.frame == skills::kEndEffector ? s.object : s.frame;
        const auto it = s.world_T_frames.find(ref);
        if (it == s.world_T_frames.end()) detail::fail("replay: step " + std::to_string(i) + " has no pose for '" + ref + "'");
        T = ex.world().body(ref).world_T_body * it->second.inverse();
      }
    }
    if (s.label == "transit" && mode == ReplayMode::kReposed) continue;
    const bool boundary = i + 1 == steps.size() || steps[i + 1].label != s.label || steps[i + 1].object != s.object ||
                          steps[i + 1].frame != s.frame || std::abs(steps[i + 1].gripper - s.gripper) > 0.5;
    if (!ex.move_to_pose(T * s.world_T_ee_target, boundary)) break;
    if (std::abs(s.gripper - gripper) > 0.5) {
      gripper = s.gripper;
      if (!(gripper < 0.5 ? ex.close_gripper() : ex.open_gripper())) break;
    }
  }
  return ex.ok();
}

}  // namespace nodtamp::world
