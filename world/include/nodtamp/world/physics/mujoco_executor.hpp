#pragma once
/// @file mujoco_executor.hpp
/// Plans executed in MuJoCo: the same commands as the kinematic executor (executor.hpp), carried out by
/// controllers on the physics model of mujoco_model.hpp, and the task's success read from the physics state once
/// objects come to rest.
/// - Joint paths: timed at speed_scale of the joint velocity limits with a smooth start and stop per path, tracked
///   by joint-space impedance with inverse-dynamics feed-forward, tau = M (kp e + kd de) + bias, under the
///   joints' torque limits.
/// - Tool poses (move_to_pose, track): an operational-space controller, F = Lambda (kp e_x - kd v) with a
///   null-space posture term, along the straight SE(3) line to each target.
/// - Gripper: the coupled fingers close with the grasp force (as the real hand's grasp command) and open by
///   position control under the force limit; a grasp holds when both finger boxes touch the same mug once they stop. Opening lets go and the scene settles (every free body slower than
///   settle_speed) before the next command.
/// A trial fails when the arm is blocked (joint tracking error above blocked_error: it is held by contact), when
/// an arm link or the hand, or a finger against a fixture, pushes with more than contact_force_limit (the real
/// arm's collision reflex), or when a grasp closes on nothing or on two bodies.
///
/// Thread safety: one PhysicsExecutor is one trial; use one per thread (the model may be shared).

#include <mujoco/mujoco.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/world/executor.hpp"
#include "nodtamp/world/physics/mujoco_model.hpp"

namespace nodtamp::world::physics {

/// The controllers' and the trial's settings (the model's physics are in PhysicsModelSettings).
struct PhysicsExecutorSettings {
  PhysicsModelSettings model{};
  double speed_scale = 0.5;           ///< joint paths are timed at this fraction of the velocity limits
  double joint_stiffness = 400.0;     ///< 1/s^2 of joint impedance (20 rad/s, critically damped with 40 1/s)
  double joint_damping = 40.0;        ///< 1/s
  /// 1/s^3 of integral action: removes the steady error of a load the model of the arm does not carry (a held mug).
  /// Stable while below stiffness x damping (16000).
  double joint_integral = 1000.0;
  double integral_limit = 0.02;       ///< rad s: anti-windup bound of each joint's error integral
  double blocked_error = 0.15;        ///< rad: a larger joint tracking error means the arm is held by contact
  double arrive_tolerance = 0.005;    ///< rad: end of a joint path, largest joint error
  double arrive_time_limit = 1.5;     ///< s after a path's timed end to meet arrive_tolerance
  double pose_stiffness = 400.0;      ///< 1/s^2 of the operational-space controller
  double pose_damping = 40.0;         ///< 1/s
  double null_space_stiffness = 10.0; ///< 1/s^2 towards the posture at the start of the move
  double tool_speed = 0.1;            ///< m/s along a move_to_pose line (and 1 rad/s in rotation)
  double pose_tolerance = 0.002;      ///< m at the end of move_to_pose (0.02 rad)
  double grip_time_limit = 1.5;       ///< s for the fingers to close or open
  double settle_speed = 0.005;        ///< m/s: every free body slower than this is at rest
  double settle_time_limit = 3.0;     ///< s after a release
  double contact_force_limit = 40.0;  ///< N: the arm's collision reflex (fingers on mugs excepted: they grasp)
};

/// Throws InvalidArgument naming the field unless the settings are usable.
inline void validate(const PhysicsExecutorSettings& s) {
  validate(s.model);
  for (double v : {s.speed_scale, s.joint_stiffness, s.joint_damping, s.blocked_error, s.arrive_tolerance,
                   s.arrive_time_limit, s.pose_stiffness, s.pose_damping, s.tool_speed, s.pose_tolerance,
                   s.grip_time_limit, s.settle_speed, s.settle_time_limit, s.contact_force_limit})
    if (!(std::isfinite(v) && v > 0.0)) detail::fail("PhysicsExecutorSettings: gains, speeds, tolerances and limits must be finite and > 0");
  if (s.speed_scale > 1.0) detail::fail("PhysicsExecutorSettings: speed_scale must lie in (0, 1]");
  if (!(std::isfinite(s.joint_integral) && s.joint_integral >= 0.0 && s.joint_integral < s.joint_stiffness * s.joint_damping))
    detail::fail("PhysicsExecutorSettings: joint_integral must lie in [0, joint_stiffness * joint_damping) (stability)");
  if (!(std::isfinite(s.integral_limit) && s.integral_limit >= 0.0)) detail::fail("PhysicsExecutorSettings: integral_limit must be >= 0");
  if (!(std::isfinite(s.null_space_stiffness) && s.null_space_stiffness >= 0.0))
    detail::fail("PhysicsExecutorSettings: null_space_stiffness must be >= 0");
}

class PhysicsExecutor {
 public:
  using Configuration = robot::PandaArm::Configuration;

  PhysicsExecutor(World world, const robot::PandaArm& arm, const Configuration& start, PhysicsExecutorSettings settings = {})
      : world_(std::move(world)), arm_(arm), settings_(std::move(settings)) {
    validate(settings_);
    robot::require_configuration(arm_, start, "PhysicsExecutor start configuration");
    model_ = build_mujoco_model(world_, arm_, settings_.model);
    m_ = model_.model.get();
    data_.reset(mj_makeData(m_));
    set_arm(start);
    const double half = 0.5 * arm_.finger_opening();
    data_->qpos[model_.left_finger_qpos] = half;
    data_->qpos[model_.right_finger_qpos] = half;
    finger_target_ = half;
    q_target_ = start;
    mj_forward(m_, data_.get());
    event("start");
  }

  // ---------------------------------------------------------------------------------------- state
  /// The world as physics leaves it: mug poses, and for each mug held / resting on a support / toppled / fell.
  const World& world() const {
    const int held = touched_by_both_fingers();
    for (std::size_t i = 0; i < world_.bodies.size(); ++i) {
      Body& b = world_.bodies[i];
      if (!b.movable) continue;
      b.world_T_body = body_pose(static_cast<int>(i));
      const double tilt = std::acos(std::clamp(b.world_T_body.linear()(2, 2), -1.0, 1.0));
      const int support = support_of(static_cast<int>(i));
      b.support.clear();
      if (held == static_cast<int>(i)) b.resting = RestingState::kHeld;
      else if (support < 0) b.resting = RestingState::kFell;
      else if (tilt > 10.0 * std::numbers::pi / 180.0) b.resting = RestingState::kToppled;
      else b.resting = RestingState::kResting;
      if (support >= 0 && b.resting != RestingState::kHeld) b.support = world_.bodies[static_cast<std::size_t>(support)].name;
    }
    return world_;
  }
  Configuration configuration() const {
    Configuration q;
    for (int i = 0; i < 7; ++i) q[i] = data_->qpos[model_.arm_qpos[static_cast<std::size_t>(i)]];
    return q;
  }
  double finger_opening() const { return data_->qpos[model_.left_finger_qpos] + data_->qpos[model_.right_finger_qpos]; }
  se3::Pose tool_pose() const { return arm_.tool_pose(configuration()); }
  /// The mug both finger boxes touch, if any.
  std::optional<std::string> held_object() const {
    const int b = touched_by_both_fingers();
    if (b < 0) return std::nullopt;
    return world_.bodies[static_cast<std::size_t>(b)].name;
  }
  ExecutionStatus status() const { return status_; }
  bool ok() const { return status_ == ExecutionStatus::kOk; }
  const std::string& failure_message() const { return failure_; }
  const std::vector<TraceEvent>& trace() const { return trace_; }
  double simulated_time() const { return data_->time; }  ///< s
  long physics_steps() const { return steps_; }
  const MujocoModel& model() const { return model_; }
  const mjData& data() const { return *data_; }
  const PhysicsExecutorSettings& settings() const { return settings_; }

  void report_planning_failure(const std::string& why) { if (ok()) fail(ExecutionStatus::kPlanningFailure, why); }

  // ---------------------------------------------------------------------------------------- commands
  /// Tracks the joint waypoints (straight lines in joint space, timed as in the file comment), then waits for
  /// the arm to arrive at the last one.
  bool follow_joint_path(const std::vector<Configuration>& path) {
    if (!ok()) return false;
    std::vector<Configuration> points = {q_target_};
    for (const auto& q : path) {
      robot::require_configuration(arm_, q, "joint path waypoint", 1e-6);
      points.push_back(q.cwiseMax(arm_.lower_limits()).cwiseMin(arm_.upper_limits()));
    }
    // Arc length in time units: each piece takes as long as its slowest joint at speed_scale of its limit.
    std::vector<double> s = {0.0};
    for (std::size_t i = 1; i < points.size(); ++i) {
      double t = 0.0;
      for (int j = 0; j < 7; ++j)
        t = std::max(t, std::abs(points[i][j] - points[i - 1][j]) / (settings_.speed_scale * kVelocityLimits[j]));  // the kinematic executor's limits
      s.push_back(s.back() + t);
    }
    const double total = s.back();
    const double duration = 1.5 * total;  // smoothstep: peak speed 1.5 times the mean
    const double t0 = data_->time;
    while (total > 0.0 && data_->time - t0 < duration) {
      const double tau = std::clamp((data_->time - t0) / duration, 0.0, 1.0);
      const double sigma = tau * tau * (3.0 - 2.0 * tau), dsigma = 6.0 * tau * (1.0 - tau) / duration;
      const double arc = sigma * total;
      const std::size_t k = std::min<std::size_t>(
          static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), arc) - s.begin()), s.size() - 1);
      const double piece = s[k] - s[k - 1];
      const double u = piece > 0.0 ? (arc - s[k - 1]) / piece : 1.0;
      const Configuration q = points[k - 1] + u * (points[k] - points[k - 1]);
      const Configuration dq = piece > 0.0 ? Configuration((points[k] - points[k - 1]) * (total * dsigma / piece)) : Configuration::Zero();
      if (!joint_step(q, dq)) return false;
    }
    q_target_ = points.back();
    return arrive();
  }

  /// Moves the tool to world_T_tool_target along the straight SE(3) line (operational-space control).
  bool move_to_pose(const se3::Pose& target, bool precise = true) {
    if (!ok()) return false;
    se3::require_pose(target, "PhysicsExecutor::move_to_pose target");
    const se3::Pose start = tool_pose();
    const auto d = se3::distance(start, target);
    const double duration = 1.5 * std::max({d.translation / settings_.tool_speed, d.rotation / 1.0, 0.05});
    const Configuration posture = configuration();
    const double t0 = data_->time;
    for (;;) {
      const double tau = std::clamp((data_->time - t0) / duration, 0.0, 1.0);
      const double sigma = tau * tau * (3.0 - 2.0 * tau);
      const se3::Pose goal = se3::interpolate(start, target, sigma);
      if (!pose_step(goal, posture)) return false;
      if (tau >= 1.0) break;
    }
    const double tol = precise ? settings_.pose_tolerance : 2.0 * settings_.pose_tolerance;
    const double t1 = data_->time;
    while (data_->time - t1 < settings_.arrive_time_limit) {
      const auto e = se3::distance(tool_pose(), target);
      if (e.translation <= tol && e.rotation <= 10.0 * tol) {
        q_target_ = configuration();
        return true;
      }
      if (!pose_step(target, posture)) return false;
    }
    const auto e = se3::distance(tool_pose(), target);
    std::ostringstream msg;
    msg << "operational-space control stopped " << e.translation * 1000 << " mm / " << e.rotation << " rad from the target";
    return fail(ExecutionStatus::kGoalNotReached, msg.str());
  }

  /// Tracks each target pose in turn.
  bool track(const std::vector<se3::Pose>& targets) {
    for (std::size_t i = 0; i < targets.size(); ++i)
      if (!move_to_pose(targets[i], i + 1 == targets.size())) return false;
    return true;
  }

  /// Closes the fingers under the force limit; holds when both touch the same mug once they have stopped.
  bool close_gripper() {
    if (!ok()) return false;
    closing_ = true;
    if (!run_fingers()) return false;
    const int both = touched_by_both_fingers();
    if (both < 0) {
      const int l = touched_by(GeomRole::kLeftFinger), r = touched_by(GeomRole::kRightFinger);
      auto name = [&](int b) { return b < 0 ? std::string("nothing") : "'" + world_.bodies[static_cast<std::size_t>(b)].name + "'"; };
      return fail(ExecutionStatus::kMissedGrasp, "the fingers closed to " + std::to_string(finger_opening() * 1000) +
                                                     " mm: left finger on " + name(l) + ", right finger on " + name(r));
    }
    std::ostringstream msg;
    msg << "grasped '" << world_.bodies[static_cast<std::size_t>(both)].name << "' at opening " << finger_opening() * 1000 << " mm";
    event(msg.str());
    tool_T_grasped_ = tool_pose().inverse() * body_pose(both);
    grasped_ = both;
    return true;
  }

  /// Opens the fingers to `width` and lets the scene settle.
  bool open_gripper(double width = robot::PandaArm::kMaxFingerOpening) {
    if (!ok()) return false;
    if (!std::isfinite(width) || width <= 0.0 || width > robot::PandaArm::kMaxFingerOpening)
      detail::fail("open_gripper: width must be in (0, " + std::to_string(robot::PandaArm::kMaxFingerOpening) +
                   "] m, got " + std::to_string(width));
    const auto released = held_object();
    if (released) {  // how far the mug moved in the hand since the grasp (slip, or a twist under its weight)
      const se3::Pose slip = tool_T_grasped_.inverse() * (tool_pose().inverse() * body_pose(world_.index_of(*released)));
      std::ostringstream msg;
      msg << "'" << *released << "' moved " << slip.translation().norm() * 1000 << " mm and "
          << Eigen::AngleAxisd(slip.linear()).angle() * 180.0 / std::numbers::pi << " degrees in the hand since the grasp";
      event(msg.str());
    }
    closing_ = false;
    grasped_ = -1;
    finger_target_ = 0.5 * width;
    if (!run_fingers()) return false;
    if (!settle()) return false;
    if (released) {
      const World& w = world();
      const Body& b = w.body(*released);
      event("released '" + b.name + "': " + to_string(b.resting) + (b.support.empty() ? "" : " on '" + b.support + "'"));
    }
    event("gripper opened");
    return true;
  }

  /// Holds the arm at its last target for `seconds` of simulated time.
  bool hold(double seconds) {
    if (!ok()) return false;
    if (!(std::isfinite(seconds) && seconds >= 0.0)) detail::fail("PhysicsExecutor::hold: seconds must be finite and >= 0");
    const double t0 = data_->time;
    while (data_->time - t0 < seconds)
      if (!joint_step(q_target_, Configuration::Zero())) return false;
    return true;
  }

  /// Holds the arm still until every free body is slower than settle_speed (at most settle_time_limit).
  bool settle() {
    const double t0 = data_->time;
    while (data_->time - t0 < settings_.settle_time_limit) {
      if (!joint_step(q_target_, Configuration::Zero())) return false;
      if (data_->time - t0 > 0.1 && max_free_speed() < settings_.settle_speed) return true;
    }
    event("still moving after " + std::to_string(settings_.settle_time_limit) + " s of settling");
    return true;
  }

 private:
  inline static const Configuration kVelocityLimits = ExecutorSettings{}.velocity_limits;  // Panda, rad/s

  void set_arm(const Configuration& q) {
    for (int i = 0; i < 7; ++i) data_->qpos[model_.arm_qpos[static_cast<std::size_t>(i)]] = q[i];
  }
  Configuration arm_velocity() const {
    Configuration v;
    for (int i = 0; i < 7; ++i) v[i] = data_->qvel[model_.arm_dof[static_cast<std::size_t>(i)]];
    return v;
  }
  Eigen::Matrix<double, 7, 7> arm_inertia() const {
    std::vector<mjtNum>& full = full_inertia_;  // nv x nv scratch, sized once: this runs every physics step
    full.resize(static_cast<std::size_t>(m_->nv * m_->nv));
    mj_fullM(m_, full.data(), data_->qM);
    Eigen::Matrix<double, 7, 7> M;
    for (int i = 0; i < 7; ++i)
      for (int j = 0; j < 7; ++j)
        M(i, j) = full[static_cast<std::size_t>(model_.arm_dof[static_cast<std::size_t>(i)] * m_->nv +
                                                model_.arm_dof[static_cast<std::size_t>(j)])];
    return M;
  }
  Configuration arm_bias() const {
    Configuration b;
    for (int i = 0; i < 7; ++i) b[i] = data_->qfrc_bias[model_.arm_dof[static_cast<std::size_t>(i)]];
    return b;
  }
  /// The fingers: grasp_force while closing, else position control to finger_target_ (both within the limit).
  void apply_finger_force() {
    const PhysicsModelSettings& s = settings_.model;
    const double q = data_->qpos[model_.left_finger_qpos], v = data_->qvel[model_.left_finger_dof];
    const double f = closing_ ? -s.grasp_force : s.finger_stiffness * (finger_target_ - q) - 2.0 * std::sqrt(s.finger_stiffness * s.finger_mass) * v;
    data_->ctrl[model_.finger_actuator] = std::clamp(f, -s.grip_force_limit, s.grip_force_limit);
  }
  void apply_torque(const Configuration& tau) {
    apply_finger_force();
    for (int i = 0; i < 7; ++i) {
      const double limit = detail_mujoco::kPandaTorqueLimits[static_cast<std::size_t>(i)];
      data_->ctrl[model_.arm_actuator[static_cast<std::size_t>(i)]] = std::clamp(tau[i], -limit, limit);
    }
  }

  /// One physics step under joint impedance towards (q, dq); checks contact forces and the tracking error.
  bool joint_step(const Configuration& q, const Configuration& dq) {
    mj_step1(m_, data_.get());
    const Configuration e = q - configuration(), de = dq - arm_velocity();
    const double bound = settings_.integral_limit;
    error_integral_ = (error_integral_ + e * m_->opt.timestep).cwiseMax(-bound).cwiseMin(bound);
    apply_torque(arm_inertia() * (settings_.joint_stiffness * e + settings_.joint_damping * de +
                                  settings_.joint_integral * error_integral_) + arm_bias());
    mj_step2(m_, data_.get());
    ++steps_;
    if (!check_contacts()) return false;
    watch_grasp();
    const double err = e.cwiseAbs().maxCoeff();
    if (err > settings_.blocked_error) {
      std::ostringstream msg;
      msg << "the arm is blocked: joint tracking error " << err << " rad";
      return fail(ExecutionStatus::kCollision, msg.str());
    }
    return true;
  }

  /// One physics step of operational-space control towards the tool pose `goal`, with a null-space pull towards
  /// `posture`: tau = J^T Lambda (kp e - kd v) + N^T M kn (posture - q) + bias, Lambda = (J M^-1 J^T)^-1.
  bool pose_step(const se3::Pose& goal, const Configuration& posture) {
    mj_step1(m_, data_.get());
    const Configuration q = configuration(), v = arm_velocity();
    const se3::Pose T = arm_.tool_pose(q);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = goal.translation() - T.translation();
    e.tail<3>() = so3::log(goal.linear() * T.linear().transpose());
    const Eigen::Matrix<double, 6, 7> J = arm_.tool_jacobian(q);
    const Eigen::Matrix<double, 7, 7> M = arm_inertia();
    const Eigen::Matrix<double, 7, 7> Minv = M.inverse();
    const Eigen::Matrix<double, 6, 6> Lambda =
        (J * Minv * J.transpose() + 1e-6 * Eigen::Matrix<double, 6, 6>::Identity()).inverse();
    const Eigen::Matrix<double, 6, 1> force = Lambda * (settings_.pose_stiffness * e - settings_.pose_damping * (J * v));
    const Eigen::Matrix<double, 7, 6> Jbar = Minv * J.transpose() * Lambda;  // dynamically consistent inverse
    const Eigen::Matrix<double, 7, 7> N = Eigen::Matrix<double, 7, 7>::Identity() - J.transpose() * Jbar.transpose();
    const Configuration posture_torque =
        M * (settings_.null_space_stiffness * (posture - q) - 2.0 * std::sqrt(settings_.null_space_stiffness) * v);
    apply_torque(J.transpose() * force + N * posture_torque + arm_bias());
    mj_step2(m_, data_.get());
    ++steps_;
    watch_grasp();
    return check_contacts();
  }

  /// Holds the arm at the path's end until it arrives (arrive_tolerance) or arrive_time_limit passes.
  bool arrive() {
    const double t0 = data_->time;
    while (data_->time - t0 < settings_.arrive_time_limit) {
      if ((q_target_ - configuration()).cwiseAbs().maxCoeff() <= settings_.arrive_tolerance) return true;
      if (!joint_step(q_target_, Configuration::Zero())) return false;
    }
    std::ostringstream msg;
    msg << "the arm stopped " << (q_target_ - configuration()).cwiseAbs().maxCoeff() << " rad from the path's end";
    return fail(ExecutionStatus::kGoalNotReached, msg.str());
  }

  /// Holds the arm while the fingers move, until they stop (or grip_time_limit).
  bool run_fingers() {
    const double t0 = data_->time;
    while (data_->time - t0 < settings_.grip_time_limit) {
      if (!joint_step(q_target_, Configuration::Zero())) return false;
      if (data_->time - t0 > 0.05 && std::abs(data_->qvel[model_.left_finger_dof]) < 1e-3) break;
    }
    return true;
  }

  /// The World body touched by every geom of one finger, or -1 (the first found).
  int touched_by(GeomRole::Kind finger) const {
    for (int c = 0; c < data_->ncon; ++c) {
      const mjContact& con = data_->contact[c];
      const GeomRole& a = model_.geom_roles[static_cast<std::size_t>(con.geom1)];
      const GeomRole& b = model_.geom_roles[static_cast<std::size_t>(con.geom2)];
      if (a.kind == finger && b.kind == GeomRole::kBody) return b.body;
      if (b.kind == finger && a.kind == GeomRole::kBody) return a.body;
    }
    return -1;
  }
  int touched_by_both_fingers() const {
    std::vector<int> left, right;
    for (int c = 0; c < data_->ncon; ++c) {
      const mjContact& con = data_->contact[c];
      const GeomRole& a = model_.geom_roles[static_cast<std::size_t>(con.geom1)];
      const GeomRole& b = model_.geom_roles[static_cast<std::size_t>(con.geom2)];
      for (const auto& [f, o] : {std::pair{a, b}, std::pair{b, a}}) {
        if (o.kind != GeomRole::kBody || !world_.bodies[static_cast<std::size_t>(o.body)].movable) continue;
        if (f.kind == GeomRole::kLeftFinger) left.push_back(o.body);
        if (f.kind == GeomRole::kRightFinger) right.push_back(o.body);
      }
    }
    for (int l : left)
      if (std::find(right.begin(), right.end(), l) != right.end()) return l;
    return -1;
  }

  /// The body that carries body i (the largest upward contact force on it), or -1 when nothing does.
  int support_of(int i) const {
    int best = -1;
    double best_force = 0.0;
    std::vector<double> force_of(world_.bodies.size(), 0.0);
    for (int c = 0; c < data_->ncon; ++c) {
      const mjContact& con = data_->contact[c];
      const GeomRole& a = model_.geom_roles[static_cast<std::size_t>(con.geom1)];
      const GeomRole& b = model_.geom_roles[static_cast<std::size_t>(con.geom2)];
      const bool a_is = a.kind == GeomRole::kBody && a.body == i, b_is = b.kind == GeomRole::kBody && b.body == i;
      if (a_is == b_is) continue;
      const GeomRole& other = a_is ? b : a;
      if (other.kind != GeomRole::kBody) continue;
      mjtNum f6[6];
      mj_contactForce(m_, data_.get(), c, f6);
      // The contact frame's first axis is the normal, pointing from geom1 to geom2; the force on body i upward:
      const double up = con.frame[2] * f6[0] * (a_is ? -1.0 : 1.0);
      force_of[static_cast<std::size_t>(other.body)] += up;
    }
    for (std::size_t j = 0; j < force_of.size(); ++j)
      if (force_of[j] > best_force) { best_force = force_of[j]; best = static_cast<int>(j); }
    return best;
  }

  /// Notes in the trace when the grasped mug leaves the hand before it is released (checked every 10 steps).
  void watch_grasp() {
    if (grasped_ < 0 || steps_ % 10 != 0 || touched_by_both_fingers() == grasped_) return;
    const se3::Pose slip = tool_T_grasped_.inverse() * (tool_pose().inverse() * body_pose(grasped_));
    std::ostringstream msg;
    msg << "'" << world_.bodies[static_cast<std::size_t>(grasped_)].name << "' left the hand at t = " << data_->time
        << " s, after moving " << slip.translation().norm() * 1000 << " mm and "
        << Eigen::AngleAxisd(slip.linear()).angle() * 180.0 / std::numbers::pi << " degrees in it";
    event(msg.str());
    grasped_ = -1;
  }

  se3::Pose body_pose(int i) const {
    const int adr = model_.free_qpos[static_cast<std::size_t>(i)];
    const Eigen::Quaterniond q(data_->qpos[adr + 3], data_->qpos[adr + 4], data_->qpos[adr + 5], data_->qpos[adr + 6]);
    return se3::make_pose(q.normalized().toRotationMatrix(), Eigen::Map<const Eigen::Vector3d>(data_->qpos + adr));
  }

  double max_free_speed() const {
    double v = 0.0;
    for (std::size_t i = 0; i < world_.bodies.size(); ++i) {
      if (!world_.bodies[i].movable) continue;
      const int dof = m_->jnt_dofadr[m_->body_jntadr[model_.body_of_world[i]]];
      v = std::max(v, Eigen::Map<const Eigen::Vector3d>(data_->qvel + dof).norm());
    }
    return v;
  }

  /// The collision reflex: an arm link or the hand pushing anything, or a finger pushing a fixture, harder than
  /// contact_force_limit.
  bool check_contacts() {
    for (int c = 0; c < data_->ncon; ++c) {
      const mjContact& con = data_->contact[c];
      const GeomRole& a = model_.geom_roles[static_cast<std::size_t>(con.geom1)];
      const GeomRole& b = model_.geom_roles[static_cast<std::size_t>(con.geom2)];
      const GeomRole& robot = a.kind != GeomRole::kBody ? a : b;
      const GeomRole& other = a.kind != GeomRole::kBody ? b : a;
      if (robot.kind == GeomRole::kBody || other.kind != GeomRole::kBody) continue;
      const bool finger = robot.kind != GeomRole::kArm;
      const bool movable = world_.bodies[static_cast<std::size_t>(other.body)].movable;
      if (finger && movable) continue;
      // The palm bears on the mug it holds: a part of the grasp, not a collision.
      if (movable && robot.link == robot::PandaArm::kHand && other.body == touched_by_both_fingers()) continue;
      mjtNum f6[6];
      mj_contactForce(m_, data_.get(), c, f6);
      if (f6[0] <= settings_.contact_force_limit) continue;
      std::ostringstream msg;
      msg << (robot.kind == GeomRole::kArm ? (robot.link == robot::PandaArm::kHand ? std::string("hand") : "link" + std::to_string(robot.link))
                                           : std::string(robot.kind == GeomRole::kLeftFinger ? "left finger" : "right finger"))
          << " pushes '" << world_.bodies[static_cast<std::size_t>(other.body)].name << "' with " << f6[0] << " N";
      return fail(ExecutionStatus::kCollision, msg.str());
    }
    return true;
  }

  bool fail(ExecutionStatus s, const std::string& why) {
    status_ = s;
    failure_ = std::string(to_string(s)) + ": " + why;
    event(failure_);
    return false;
  }
  void event(const std::string& what) { trace_.push_back({static_cast<int>(steps_), what}); }

  mutable World world_;  // poses and resting states refreshed from the physics state by world()
  robot::PandaArm arm_;
  PhysicsExecutorSettings settings_;
  MujocoModel model_;
  const mjModel* m_ = nullptr;
  std::unique_ptr<mjData, MjDataDeleter> data_;
  mutable std::vector<mjtNum> full_inertia_;
  Configuration q_target_ = Configuration::Zero();
  Configuration error_integral_ = Configuration::Zero();
  bool closing_ = false;
  int grasped_ = -1;  ///< the body the last grasp closed on, until it is released or leaves the hand
  se3::Pose tool_T_grasped_ = se3::Pose::Identity();
  double finger_target_ = 0.5 * robot::PandaArm::kMaxFingerOpening;
  ExecutionStatus status_ = ExecutionStatus::kOk;
  std::string failure_;
  std::vector<TraceEvent> trace_;
  long steps_ = 0;
};

}  // namespace nodtamp::world::physics
