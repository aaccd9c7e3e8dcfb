#pragma once
/// @file run_policy.hpp
/// NOD-TAMP in the reference world, the way a user would wire it: observe the task scene with the virtual
/// cameras, hand the policy only the segmented clouds, categories and fixture poses, plan, then execute the plan
/// on the executor (which checks every step against the true meshes) and evaluate the task's success predicate.
/// Also builds the skill library from the two recorded demonstrations (data/demos).

#include <chrono>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "nodtamp/skills/demonstration_file.hpp"
#include "nodtamp/policy/nodtamp_policy.hpp"
#include "nodtamp/skills/skill.hpp"
#include "nodtamp/world/camera.hpp"
#include "nodtamp/world/demonstrations.hpp"
#include "nodtamp/world/executor.hpp"
#include "nodtamp/world/tasks.hpp"
#include "nodtamp/world/wrist_camera.hpp"

namespace nodtamp::world {

inline const char* category_name(Category c) {
  switch (c) {
    case Category::kMug: return "mug";
    case Category::kBin: return "bin";
    case Category::kCabinet: return "cabinet";
    case Category::kTable: return "table";
  }
  return "?";
}

/// Skills of the demonstration files in `demo_dir`: each demonstration's scene is rebuilt as recorded (mug 0 at
/// its step-0 pose), observed with `observation` (and, with wrist_camera.enabled, the wrist camera's looks at the
/// mug from the arm's ready configuration, as a trial looks: the skills then describe the object as completely as
/// the trials will see it), and the demonstration segmented against those clouds.
inline std::vector<skills::Skill> skills_from_demonstrations(const std::string& demo_dir,
                                                             const ObservationSettings& observation,
                                                             const skills::SegmentationSettings& segmentation,
                                                             const WristCameraSettings& wrist_camera) {
  std::vector<skills::Skill> library;
  const std::pair<DemoKind, const char*> files[] = {{DemoKind::kRimToBin, "rim_grasp_to_bin.txt"},
                                                    {DemoKind::kHandleToCabinet, "handle_grasp_to_cabinet.txt"}};
  for (const auto& [kind, file] : files) {
    const std::string path = demo_dir + "/" + file;
    const skills::DemonstrationFile demo = skills::load_demonstration(path);
    const auto& step0 = demo.demonstration.steps.front();
    DemoLayout layout = default_demo_layout(kind);
    layout.world_T_mug = step0.world_T_frames.at("mug");
    const std::string fixture = kind == DemoKind::kRimToBin ? "bin" : "cabinet";
    layout.world_T_fixture = step0.world_T_frames.at(fixture);
    const Scene scene = make_demo_scene(kind, reference_mug(0), layout);
    std::map<std::string, descriptor::Points> clouds;
    for (const auto& c : observe(scene.world, observation))
      if (c.world_points.cols() > 0) clouds[c.name] = c.world_points;
    if (wrist_camera.enabled && !observation.full_surface) {
      policy::Observation seen;
      seen.clouds = clouds;
      for (const auto& b : scene.world.bodies) seen.categories[b.name] = category_name(b.category);
      clouds = look_with_wrist_camera(scene.world, robot::PandaArm(), robot::PandaArm::ready(), seen, observation, {"mug"},
                                      wrist_camera.camera, wrist_camera.looks)
                   .observation.clouds;
    }
    std::map<std::string, std::string> categories = demo.categories;
    for (const auto& b : scene.world.bodies) categories.emplace(b.name, category_name(b.category));
    auto skills = skills::segment(demo.demonstration, clouds, categories, segmentation);
    for (auto& s : skills) library.push_back(std::move(s));
  }
  return library;
}

/// The demonstrations observed by the fixed cameras alone.
inline std::vector<skills::Skill> skills_from_demonstrations(const std::string& demo_dir,
                                                             const ObservationSettings& observation = {},
                                                             const skills::SegmentationSettings& segmentation = {}) {
  return skills_from_demonstrations(demo_dir, observation, segmentation, WristCameraSettings{});
}

/// What the planner may know of a task scene: segmented clouds, categories, fixture poses, the table top.
inline policy::Observation policy_observation(const World& world, const std::vector<ObjectCloud>& clouds) {
  policy::Observation obs;
  for (const auto& c : clouds)
    if (c.world_points.cols() > 0) obs.clouds[c.name] = c.world_points;
  for (const auto& b : world.bodies) {
    obs.categories[b.name] = category_name(b.category);
    if (!b.movable && b.category != Category::kTable) obs.fixtures[b.name] = b.world_T_body;
    if (b.category == Category::kTable)
      for (std::size_t i = 0; i < b.boxes.size(); ++i) {
        const Box& box = b.boxes[i];
        collision::Box cb;
        cb.world_T_box = b.world_T_body;
        cb.world_T_box.translation() += b.world_T_body.linear() * (0.5 * (box.lo + box.hi));
        cb.half_extents = 0.5 * (box.hi - box.lo);
        obs.boxes.emplace_back("table_" + std::to_string(i), cb);
      }
  }
  return obs;
}

inline planning::Goal policy_goal(const Task& task) {
  planning::Goal goal;
  for (const auto& g : task.goals) goal.placements.push_back({g.object, g.relation == "in" ? g.target : ""});
  return goal;
}

/// Runs a plan on an executor (the kinematic Executor, or physics::PhysicsExecutor: anything with
/// report_planning_failure, close_gripper, open_gripper, follow_joint_path and ok); stops at the first failure
/// (the executor records why).
template <class AnyExecutor, class Configuration>
bool execute_plan(AnyExecutor& executor, const policy::PolicyPlan<Configuration>& plan) {
  using Kind = typename policy::PlanSegment<Configuration>::Kind;
  if (!plan.success) {
    executor.report_planning_failure(plan.failure);
    return false;
  }
  for (const auto& segment : plan.segments) {
    bool ok = true;
    switch (segment.kind) {
      case Kind::kCloseGripper: ok = executor.close_gripper(); break;
      case Kind::kOpenGripper:
        ok = executor.open_gripper(segment.opening > 0.0 ? segment.opening : robot::PandaArm::kMaxFingerOpening);
        break;
      case Kind::kLook: break;  // the wrist camera observed here when the plan was made; the arm stands still
      default: ok = executor.follow_joint_path(segment.path); break;
    }
    if (!ok) return false;
  }
  return executor.ok();
}

struct TrialSettings {
  ObservationSettings observation{};
  policy::PolicySettings policy{};
  TaskSettings task{};
  /// A goal object seen with fewer points than this (occluded from every camera) fails the trial before planning:
  /// no descriptor field can place a grasp on a handful of points (the analytic field refuses fewer than 8).
  int min_object_points = 32;
  /// The spheres the planner models the fingers with: panda.md's (the reference arm's data), or kFingerBox, which
  /// covers the executor's finger box exactly where panda.md's leave its inner corners out. Side by side over
  /// Table 1 (docs/policy.md) the two give the same success rates.
  robot::PandaArm::FingerSpheres planning_fingers = robot::PandaArm::FingerSpheres::kPandaMd;
  /// A camera on the hand: looks before planning at goal objects the fixed cameras do not see well enough.
  WristCameraSettings wrist_camera{};
};

template <class Configuration>
struct TrialResult {
  bool success = false;
  std::string reason;  ///< the outcome in words: "all goals hold", or what failed
  std::string failure_kind;  ///< a short class for tables: planning, collision, missed grasp, goal, ok
  policy::PolicyPlan<Configuration> plan;
  double plan_ms = 0.0;
  double observe_ms = 0.0;
  double execute_ms = 0.0;   ///< wall time of the execution (with physics: the simulation)
  double simulated_s = 0.0;  ///< simulated time of the execution (0 for the kinematic executor)
  std::vector<ObjectCloud> clouds;  ///< what the planner was given (with looks: the fused clouds)
  std::vector<policy::LookRecord> looks;  ///< the wrist camera's looks, in order (their segments lead the plan)
  double look_ms = 0.0;  ///< choosing the views, planning the motions there and observing (not in plan_ms)
  std::vector<TraceEvent> trace;
  Eigen::Vector3d final_tool_position = Eigen::Vector3d::Zero();  ///< where the executor stopped
};

/// The first half of a trial: observe the task scene and plan (TrialResult's plan, clouds and times; the
/// outcome fields stay empty until finish_trial).
template <descriptor::DescriptorField Field>
TrialResult<robot::PandaArm::Configuration> plan_trial(const Task& task, const Field& field,
                                                       const policy::FeatureLibrary<Field>& library,
                                                       const TrialSettings& settings) {
  using Clock = std::chrono::steady_clock;
  TrialResult<robot::PandaArm::Configuration> out;
  const auto t0 = Clock::now();
  out.clouds = observe(task.scene.world, settings.observation);
  out.observe_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  policy::Observation obs = policy_observation(task.scene.world, out.clouds);
  const robot::PandaArm arm(se3::Pose::Identity(), robot::PandaArm::kMaxFingerOpening, settings.planning_fingers);
  robot::PandaArm::Configuration q_start = task.scene.start;
  std::vector<policy::PlanSegment<robot::PandaArm::Configuration>> look_segments;
  std::vector<std::string> look_log;
  if (settings.wrist_camera.enabled && !settings.observation.full_surface) {
    const auto t_look = Clock::now();
    std::vector<std::string> objects;
    for (const auto& g : task.goals) objects.push_back(g.object);
    policy::LookSettings looks = settings.wrist_camera.looks;
    looks.seed = settings.policy.seed;
    looks.min_object_points = settings.min_object_points;
    auto gathered = look_with_wrist_camera(task.scene.world, arm, q_start, obs, settings.observation, objects,
                                           settings.wrist_camera.camera, looks);
    obs = std::move(gathered.observation);
    q_start = gathered.q_end;
    look_segments = std::move(gathered.segments);
    look_log = std::move(gathered.log);
    out.looks = std::move(gathered.looks);
    for (auto& c : out.clouds)  // the picture shows what the planner was given
      if (const auto it = obs.clouds.find(c.name); it != obs.clouds.end()) c.world_points = it->second;
    out.look_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_look).count();
  }
  const auto t1 = Clock::now();
  // An object no camera sees cannot be planned for: a failed trial (plan_task would reject the input).
  std::string unseen;
  for (const auto& g : task.goals) {
    const auto c = obs.clouds.find(g.object);
    const Eigen::Index n = c == obs.clouds.end() ? 0 : c->second.cols();
    if (n >= settings.min_object_points) continue;
    unseen = "'" + g.object + "' was not observed (" + std::to_string(n) + " points, fewer than " +
             std::to_string(settings.min_object_points) + "): the cameras do not see it";
    break;
  }
  if (unseen.empty()) {
    out.plan = policy::plan_task(arm, q_start, obs, policy_goal(task), field, library, settings.policy);
  } else {
    out.plan.failure = unseen;
    out.plan.log.push_back(unseen);
  }
  out.plan.log.insert(out.plan.log.begin(), look_log.begin(), look_log.end());
  if (out.plan.success) out.plan.segments.insert(out.plan.segments.begin(), look_segments.begin(), look_segments.end());
  out.plan_ms = std::chrono::duration<double, std::milli>(Clock::now() - t1).count();
  return out;
}

/// The second half: execute the planned trial on `executor` (fresh, at the task's start) and judge the outcome
/// from the state it leaves.
template <class AnyExecutor>
void finish_trial(const Task& task, AnyExecutor& executor, TrialResult<robot::PandaArm::Configuration>& out,
                  World* final_world = nullptr) {
  const auto t0 = std::chrono::steady_clock::now();
  execute_plan(executor, out.plan);
  // An executor that simulates lets the scene come to rest before its state is judged.
  if constexpr (requires { executor.settle(); executor.simulated_time(); }) {
    if (executor.ok()) executor.settle();
    out.simulated_s = executor.simulated_time();
  }
  out.execute_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const TaskOutcome outcome = evaluate(task, executor);
  out.success = outcome.success;
  out.reason = outcome.reason;
  out.trace = executor.trace();
  out.final_tool_position = executor.tool_pose().translation();
  if (outcome.success) out.failure_kind = "ok";
  else if (!out.plan.success) out.failure_kind = "planning";
  else if (executor.status() != ExecutionStatus::kOk) out.failure_kind = to_string(executor.status());
  else out.failure_kind = "goal not met";
  if (final_world) *final_world = executor.world();
}

/// One seeded trial of a task with a policy: observe, plan, execute on the kinematic executor, evaluate.
template <descriptor::DescriptorField Field>
TrialResult<robot::PandaArm::Configuration> run_trial(const Task& task, const Field& field,
                                                      const policy::FeatureLibrary<Field>& library,
                                                      const TrialSettings& settings, World* final_world = nullptr) {
  TrialResult<robot::PandaArm::Configuration> out = plan_trial(task, field, library, settings);
  Executor executor(task.scene.world, robot::PandaArm(), task.scene.start);  // its own finger model (a box)
  finish_trial(task, executor, out, final_world);
  return out;
}

}  // namespace nodtamp::world

#include "nodtamp/viz/plan_svg.hpp"

namespace nodtamp::world {

/// A picture of a trial: the observed clouds, the true meshes (faint), the hand path by kind, grasp/release
/// points, the arm at the start and at each grasp/release, and where the executor stopped if it failed.
/// Draw it with viz::render_svg (plan_svg.hpp) or viz::render_html (plan_html.hpp).
template <class Configuration>
viz::PlanPicture picture_of(const Task& task, const TrialResult<Configuration>& trial, const std::string& method) {
  using Kind = typename policy::PlanSegment<Configuration>::Kind;
  viz::PlanPicture pic;
  pic.title = std::string(to_string(task.kind)) + " (seed " + std::to_string(task.seed) + "), " + method + ": " +
              (trial.success ? "success" : "failure");
  pic.subtitle_lines.push_back(trial.reason);
  std::string skills;
  for (const auto& s : trial.plan.chosen_skills) skills += (skills.empty() ? "" : ", ") + s;
  pic.subtitle_lines.push_back("skills: " + (skills.empty() ? std::string("none") : skills) + "; planning " +
                               std::to_string(static_cast<int>(trial.plan_ms)) + " ms");
  for (const auto& c : trial.clouds)
    if (c.world_points.cols() > 0) pic.clouds[c.name] = c.world_points;
  for (const auto& b : task.scene.world.bodies) {
    if (b.category == Category::kTable) continue;
    std::vector<Eigen::Vector3d> pts;
    const std::size_t stride = std::max<std::size_t>(1, b.mesh.vertices.size() / 300);
    for (std::size_t i = 0; i < b.mesh.vertices.size(); i += stride) pts.push_back(b.world_T_body * b.mesh.vertices[i]);
    pic.outlines.push_back(std::move(pts));
  }
  const robot::PandaArm arm;
  // The arm at a key frame: a polyline through the origins of the base, link1..link7 and the hand, then the TCP.
  auto arm_polyline = [&arm](const robot::PandaArm::Configuration& q) {
    std::array<se3::Pose, robot::PandaArm::kNumLinks> world_T_links;
    arm.link_poses(q, world_T_links);
    std::vector<Eigen::Vector3d> polyline;
    for (int link = 0; link <= robot::PandaArm::kHand; ++link) polyline.push_back(world_T_links[link].translation());
    polyline.push_back(arm.tool_pose(q).translation());
    return polyline;
  };
  Configuration last_q = task.scene.start;
  pic.arm_key_frames.push_back(arm_polyline(last_q));  // the start
  Eigen::Vector3d last = arm.tool_pose(task.scene.start).translation();
  for (const auto& seg : trial.plan.segments) {
    if (seg.kind == Kind::kLook) continue;
    if (seg.kind == Kind::kCloseGripper || seg.kind == Kind::kOpenGripper) {
      pic.key_frames.push_back(last);
      pic.arm_key_frames.push_back(arm_polyline(last_q));  // grasp or release
      continue;
    }
    viz::PathPiece piece;
    piece.kind = seg.kind == Kind::kMotion ? "motion" : seg.kind == Kind::kInterpolation ? "interpolation" : "skill";
    piece.label = seg.skill;
    piece.points.push_back(last);
    for (const auto& q : seg.path) piece.points.push_back(arm.tool_pose(q).translation());
    if (!seg.path.empty()) last_q = seg.path.back();
    last = piece.points.back();
    pic.path.push_back(std::move(piece));
  }
  if (!trial.success) {
    pic.failure = trial.final_tool_position;
    pic.failure_text = trial.reason;
  }
  return pic;
}

}  // namespace nodtamp::world

// The trials and the planner for the shipped fields are compiled once, in the world library.
#include "nodtamp/world/instantiations.hpp"
