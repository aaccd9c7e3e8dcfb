#pragma once
/// @file tasks.hpp
/// The four tasks of paper 5.1, seeded: MugPicking, MugInsertion, TableClear, TableClearHard, with randomized
/// test mugs (1..9) and poses (yaw included), and their success predicates (docs/world.md):
/// - lifted(mug):       the trial did not fail, the mug is held, and its lowest point is >= lift_height above the table;
/// - in(mug, bin):      the mug is released, resting (stable, tilt <= 10 deg) on that bin's floor, its bottom circle
///                      inside the bin's inner walls;
/// - in(mug, cabinet):  the mug is released, resting on the cabinet's shelf, its bottom and rim circles inside the
///                      interior box (the handle may stick out of the opening).

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/robot/ik.hpp"
#include "nodtamp/world/demonstrations.hpp"
#include "nodtamp/world/executor.hpp"
#include "nodtamp/world/objects.hpp"

namespace nodtamp::world {

enum class TaskKind { kMugPicking, kMugInsertion, kTableClear, kTableClearHard };

inline const char* to_string(TaskKind k) {
  switch (k) {
    case TaskKind::kMugPicking: return "MugPicking";
    case TaskKind::kMugInsertion: return "MugInsertion";
    case TaskKind::kTableClear: return "TableClear";
    case TaskKind::kTableClearHard: return "TableClearHard";
  }
  return "unknown";
}

/// One goal: relation is "lifted" (target empty) or "in" (target = a bin or the cabinet).
struct Goal {
  std::string object;
  std::string relation;
  std::string target;
};

struct TaskSettings {
  double lift_height = 0.10;       ///< m above the table for "lifted"
  double max_tilt = 10.0 * std::numbers::pi / 180.0;
  double clearance = 0.03;         ///< m between footprint circles of sampled objects
  /// Mugs that go into the cabinet have their handle within this angle of the direction towards the robot, so
  /// that a side grasp on the handle is reachable; every other mug gets a uniform yaw.
  double cabinet_mug_handle_spread = 0.5 * std::numbers::pi;
  /// Fixture centres stay within this distance of the robot base (x-y): the demonstrated placements approach from
  /// above (bins) or from the front (cabinet) with the hand's yaw set by the grasp, and beyond ~0.7 m such poses
  /// leave the Panda's workspace for many yaws (measured: IK fails at 0.78 m, 0.2 m above the table).
  double max_fixture_reach = 0.70;
  /// The cabinet and the mug that goes into it are placed only where the Panda can grasp that mug by its true handle
  /// grasp and insert it as the cabinet demonstration does (cabinet_insertion_reachable): no method can solve the
  /// others. Drawn without it, grasp and insertion were out of reach on 22 of MugInsertion seeds 1000-1049 and 15 of
  /// TableClearHard's (IK for the insertion alone on 17 and 12): the hand points into the cabinet pitched down 0.35 rad,
  /// 10-17 cm above the table, and where that direction runs nearly straight away from the base no configuration
  /// reaches it for any hand roll (3 million random configurations came no closer than 13 mm on MugInsertion seed
  /// 1002).
  bool require_reachable_insertion = true;
  /// Which nine test mugs the tasks draw from: set 0 is the reference test mugs 1..9; set s > 0 is mugs
  /// 9 s + 1 .. 9 s + 9 of the same family (reference_mug(i) draws sample_mug_parameters(i)), never seen in testing.
  std::uint64_t mug_set = 0;
  /// 1: the family's ranges. Otherwise the tasks' mugs are sample_mug_parameters(index, mug_spread): each shape
  /// parameter's range widened about its middle by this factor (at most 1.5), a wider shape range than mugs 1 to 9.
  double mug_spread = 1.0;
};

/// The mug of reference index `index` in tasks drawn with `settings` (reference_mug, or the widened family).
inline MugParameters task_mug(const TaskSettings& settings, int index) {
  return settings.mug_spread == 1.0 ? reference_mug(index)
                                    : sample_mug_parameters(static_cast<std::uint64_t>(index), settings.mug_spread);
}

struct Task {
  TaskKind kind = TaskKind::kMugPicking;
  std::uint64_t seed = 0;
  Scene scene;
  std::vector<Goal> goals;
  std::vector<int> mug_indices;  ///< which reference mugs were drawn (1..9 for mug set 0), in goal order
  TaskSettings settings;
};

/// Whether the Panda (base at the world origin) can do what the cabinet demonstration does with `mug` (a body with
/// mug parameters) and `cabinet` on `table`, transferred with ground truth: approach and close on the true handle
/// grasp (handle_grasp_mug_T_tool; script_demonstration's pregrasp -> grasp, fingers open), then insert the mug from
/// the front of the opening to its release pose (cabinet_insertion, fingers on the handle), IK tracked in 1 cm
/// steps from a solved start, with the hand as demonstrated or turned half a turn about its approach axis (the same
/// turn for both: the hand holds the mug the way it grasped it). Every configuration is checked by the executor's
/// collision model against the table, the cabinet and the mug (the arm, hand and fingers; the arm against itself);
/// the held mug against the cabinet is the demonstration's own clearance. `other_fixtures` (the bins) are in the
/// check too: no plan can move them, and on TableClearHard seed 1048 a bin stood in the way of the handle grasp's
/// approach. Other mugs are left out: a plan can move them first. A check of the world, for task generation; the
/// planner never uses it.
inline bool cabinet_insertion_reachable(const Body& mug, const Body& cabinet, const Body& table,
                                        const std::vector<const Body*>& other_fixtures = {}) {
  if (!mug.mug) detail::fail("cabinet_insertion_reachable: body '" + mug.name + "' is not a mug");
  const MugParameters& m = *mug.mug;
  const robot::PandaArm arm;
  World with_mug, without_mug;
  without_mug.add(table);
  without_mug.add(cabinet);
  for (const Body* fixture : other_fixtures) {
    if (fixture == nullptr) detail::fail("cabinet_insertion_reachable: a null fixture");
    without_mug.add(*fixture);
  }
  with_mug = without_mug;
  with_mug.add(mug);
  const Executor grasping(with_mug, arm, robot::PandaArm::ready());
  const Executor inserting(without_mug, arm, robot::PandaArm::ready());
  const se3::Pose mug_T_tool = handle_grasp_mug_T_tool(m);
  const se3::Pose grasp = mug.world_T_body * mug_T_tool;
  const se3::Pose pregrasp = translated(grasp, -0.08 * grasp.linear().col(2));
  const CabinetInsertion insertion = cabinet_insertion(m, cabinet);
  const se3::Pose front = insertion.world_T_mug_front * mug_T_tool;
  const se3::Pose inside = insertion.world_T_mug_inside * mug_T_tool;
  const se3::Pose half_turn =
      se3::make_pose(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d::Zero());
  auto trackable = [&](const se3::Pose& from, const se3::Pose& to, const se3::Pose& roll, const Executor& checker,
                       double opening) {
    robot::IkSettings first;
    first.max_restarts = 60;
    first.time_limit_s = 0.5;
    first.seed = 11;
    auto q = robot::solve_ik(arm, from * roll, first, std::nullopt,
                             [&](const robot::PandaArm::Configuration& c) { return !checker.first_collision(c, opening); });
    if (!q.solved()) return false;
    robot::IkSettings next = first;
    next.max_restarts = 1;
    for (const se3::Pose& T : line(from, to, 0.01, 0.1)) {
      const auto step = robot::solve_ik(arm, T * roll, next, q.q);
      if (!step.solved() || (step.q - q.q).cwiseAbs().maxCoeff() > 0.35 || checker.first_collision(step.q, opening))
        return false;
      q = step;
    }
    return true;
  };
  const double open = robot::PandaArm::kMaxFingerOpening, on_handle = 2.0 * m.handle_thickness;
  for (const se3::Pose& roll : {se3::Pose::Identity(), half_turn})
    if (trackable(pregrasp, grasp, roll, grasping, open) && trackable(front, inside, roll, inserting, on_handle)) return true;
  return false;
}

namespace detail_task {

struct Footprint {
  Eigen::Vector2d c;
  double r;
};
struct Retry {};

}  // namespace detail_task

/// A seeded task instance; the same (kind, seed) gives the same world.
inline Task make_task(TaskKind kind, std::uint64_t seed, const TaskSettings& settings = {}) {
  if (!(settings.mug_spread > 0.0 && settings.mug_spread <= 1.5))
    detail::fail("make_task: TaskSettings::mug_spread must lie in (0, 1.5]");
  constexpr SeedStream kTaskLayoutSeeds{0xD1B54A32D192ED03ULL, 17, 1};  // make_task (index: the task kind)
  Rng rng(derive_seed(seed, kTaskLayoutSeeds, static_cast<std::uint64_t>(kind)));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto U = [&](double lo, double hi) { return lo + (hi - lo) * u(rng); };
  Task t;
  for (int layout_attempt = 0;; ++layout_attempt) {
    if (layout_attempt == 200) detail::fail(std::string("make_task: could not place all objects for ") + to_string(kind));
    try {
      t = Task{};
      t.kind = kind;
      t.seed = seed;
      t.settings = settings;
      t.scene.world.add(make_table());
      std::vector<detail_task::Footprint> taken;
      auto free_at = [&](const Eigen::Vector2d& c, double r) {
        for (const auto& f : taken)
          if ((f.c - c).norm() < f.r + r + settings.clearance) return false;
        return true;
      };
      auto place = [&](double r, double x0, double x1, double y0, double y1, double max_reach = 1e9) {
        for (int attempt = 0; attempt < 2000; ++attempt) {
          const Eigen::Vector2d c(U(x0, x1), U(y0, y1));
          if (c.norm() <= max_reach && free_at(c, r)) {
            taken.push_back({c, r});
            return c;
          }
        }
        throw detail_task::Retry{};
      };
      const int n_mugs = kind == TaskKind::kMugPicking || kind == TaskKind::kMugInsertion ? 1 : 2;
      const int n_bins = kind == TaskKind::kTableClear ? 2 : (kind == TaskKind::kTableClearHard ? 1 : 0);
      const bool cabinet = kind == TaskKind::kMugInsertion || kind == TaskKind::kTableClearHard;
      for (int i = 0; i < n_mugs; ++i) {
        int idx;
        do idx = 9 * static_cast<int>(settings.mug_set) + 1 + static_cast<int>(u(rng) * 9.0) % 9;
        while (std::find(t.mug_indices.begin(), t.mug_indices.end(), idx) != t.mug_indices.end());
        t.mug_indices.push_back(idx);
      }
      const std::vector<std::string> mug_names = n_mugs == 1 ? std::vector<std::string>{"mug"} : std::vector<std::string>{"mug_a", "mug_b"};
      // Fixtures first (they are larger), in the far part of the table.
      if (cabinet) {
        const MugParameters& m = task_mug(settings, t.mug_indices[0]);
        const CabinetParameters cp = cabinet_for_mug(m);
        const double yaw = U(-0.35, 0.35);
        const Eigen::Vector2d c = place(0.5 * std::hypot(cp.depth + 2 * cp.wall_thickness, cp.opening_width + 2 * cp.wall_thickness), 0.64, 0.76, -0.30, 0.30,
                                   settings.max_fixture_reach + 0.05);
        // c is the footprint centre; the cabinet frame sits at the front face, half a depth towards the robot.
        const Eigen::Vector2d dir(std::cos(yaw), std::sin(yaw));
        const Eigen::Vector2d front = c - 0.5 * (cp.depth + cp.wall_thickness) * dir;
        t.scene.world.add(make_cabinet("cabinet", cp, upright_pose(front.x(), front.y(), 0.0, yaw)));
      }
      const BinParameters bp;
      for (int i = 0; i < n_bins; ++i) {
        const std::string name = n_bins == 1 ? "bin" : (i == 0 ? "bin_a" : "bin_b");
        const double r = 0.5 * std::hypot(bp.inner_length + 2 * bp.wall_thickness, bp.inner_width + 2 * bp.wall_thickness);
        const double reach = settings.max_fixture_reach;
        const Eigen::Vector2d c = n_bins == 1 ? place(r, 0.45, 0.75, -0.42, 0.42, reach)
                                              : (i == 0 ? place(r, 0.40, 0.75, 0.18, 0.45, reach)
                                                        : place(r, 0.40, 0.75, -0.45, -0.18, reach));
        t.scene.world.add(make_bin(name, bp, upright_pose(c.x(), c.y(), 0.0, U(-std::numbers::pi, std::numbers::pi))));
      }
      for (int i = 0; i < n_mugs; ++i) {
        const MugParameters& m = task_mug(settings, t.mug_indices[static_cast<std::size_t>(i)]);
        // footprint circle about the body axis, big enough for the handle whatever the yaw
        const double reach = mug_handle_outer_point(m).x() + m.handle_thickness;
        const Eigen::Vector2d c = place(reach, 0.40, 0.62, -0.35, 0.35);
        const bool to_cabinet = cabinet && i == 0;
        double yaw;
        if (to_cabinet) yaw = std::atan2(-c.y(), -c.x()) + U(-settings.cabinet_mug_handle_spread, settings.cabinet_mug_handle_spread);
        else yaw = U(-std::numbers::pi, std::numbers::pi);
        Body& b = t.scene.world.add(make_mug(mug_names[static_cast<std::size_t>(i)], m, upright_pose(c.x(), c.y(), 0.0, yaw)));
        b.support = "table";
      }
      if (cabinet && settings.require_reachable_insertion &&
          !cabinet_insertion_reachable(t.scene.world.body(mug_names[0]), t.scene.world.body("cabinet"),
                                       t.scene.world.body("table"), t.scene.world.bodies_of(Category::kBin)))
        throw detail_task::Retry{};

      break;
    } catch (const detail_task::Retry&) {
      continue;  // draw the whole layout again
    }
  }
  switch (kind) {
    case TaskKind::kMugPicking: t.goals = {{"mug", "lifted", ""}}; break;
    case TaskKind::kMugInsertion: t.goals = {{"mug", "in", "cabinet"}}; break;
    case TaskKind::kTableClear: t.goals = {{"mug_a", "in", "bin_a"}, {"mug_b", "in", "bin_b"}}; break;
    case TaskKind::kTableClearHard: t.goals = {{"mug_a", "in", "cabinet"}, {"mug_b", "in", "bin"}}; break;
  }
  return t;
}

/// Points of the mug's bottom circle (z = 0, radius r_bottom) and rim circle (z = h, radius r_top), mug frame.
inline std::vector<Eigen::Vector3d> mug_outline(const MugParameters& m, int n = 16) {
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * std::numbers::pi * k / n;
    out.emplace_back(m.bottom_radius * std::cos(a), m.bottom_radius * std::sin(a), 0.0);
    out.emplace_back(m.top_radius * std::cos(a), m.top_radius * std::sin(a), m.height);
  }
  return out;
}

/// lifted(mug): held, lowest mesh point >= lift_height. `why` gets the reason when false.
inline bool mug_lifted(const World& w, const std::string& mug, const std::optional<std::string>& held, double lift_height,
                       std::string* why = nullptr) {
  const Body& b = w.body(mug);
  double low = 1e9;
  for (const auto& v : b.mesh.vertices) low = std::min(low, (b.world_T_body * v).z());
  if (!held || *held != mug) { if (why) *why = "'" + mug + "' is not held"; return false; }
  if (low < lift_height) {
    if (why) *why = "'" + mug + "' is only " + std::to_string(low) + " m above the table";
    return false;
  }
  return true;
}

/// in(mug, fixture) for a bin or the cabinet; see the file comment.
inline bool mug_in(const World& w, const std::string& mug, const std::string& fixture, double max_tilt, std::string* why = nullptr) {
  const Body& b = w.body(mug);
  const Body& f = w.body(fixture);
  auto no = [&](const std::string& s) { if (why) *why = "'" + mug + "' " + s; return false; };
  if (!b.mug) return no("is not a mug");
  if (b.resting != RestingState::kResting) return no(std::string("is ") + to_string(b.resting));
  if (b.support != fixture) return no("rests on '" + b.support + "', not on '" + fixture + "'");
  const double tilt = std::acos(std::clamp(b.world_T_body.linear()(2, 2), -1.0, 1.0));
  if (tilt > max_tilt) return no("is tilted by " + std::to_string(tilt) + " rad");
  const se3::Pose fixture_T_mug = f.world_T_body.inverse() * b.world_T_body;
  const double floor = f.interior.lo.z();
  if (std::abs(fixture_T_mug.translation().z() - floor) > 0.003) return no("is not standing on the floor of '" + fixture + "'");
  // A bin needs the bottom circle inside its walls (the rim may stand above them); the cabinet the whole body.
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : mug_outline(*b.mug))
    if (f.category != Category::kBin || p.z() == 0.0) pts.push_back(p);
  for (const auto& p : pts) {
    const Eigen::Vector3d q = fixture_T_mug * p;
    if (q.x() < f.interior.lo.x() || q.x() > f.interior.hi.x() || q.y() < f.interior.lo.y() || q.y() > f.interior.hi.y() ||
        q.z() > f.interior.hi.z() + 1e-6)
      return no("sticks out of '" + fixture + "'");
  }
  return true;
}

struct TaskOutcome {
  bool success = false;
  std::string reason;  ///< the executor's failure, or the first goal that does not hold
};

/// Success of a finished trial: the executor did not fail and every goal holds. Any executor with ok(),
/// failure_message(), world() and held_object() (the kinematic Executor, physics::PhysicsExecutor).
template <class AnyExecutor>
TaskOutcome evaluate(const Task& t, const AnyExecutor& ex) {
  if (!ex.ok()) return {false, ex.failure_message()};
  for (const auto& g : t.goals) {
    std::string why;
    const bool ok = g.relation == "lifted" ? mug_lifted(ex.world(), g.object, ex.held_object(), t.settings.lift_height, &why)
                                           : mug_in(ex.world(), g.object, g.target, t.settings.max_tilt, &why);
    if (!ok) return {false, "goal " + g.relation + "(" + g.object + (g.target.empty() ? "" : ", " + g.target) + "): " + why};
  }
  return {true, "all goals hold"};
}

}  // namespace nodtamp::world
