#pragma once
/// @file executor.hpp
/// The kinematic executor of the reference world: runs joint paths, Cartesian pose targets (damped least squares
/// differential IK under joint velocity limits), and gripper commands on a robot::PandaArm, checking every step
/// against the true meshes with FCL. The first failure (collision, missed grasp, IK failure, goal not reached,
/// planning failure reported by the caller) ends the trial; every later command is refused.
///
/// Collision model (docs/world.md): arm and hand = the 55 link spheres of links 0..8 from panda.hpp; each finger =
/// a box (finger_width x finger_thickness x finger_length) whose inner face is at +-opening/2 along hand y; held
/// object = its true mesh. Obstacles are the other bodies eroded by kContactTolerance (1 mm), so a contact counts
/// as a collision only when the overlap is deeper than 1 mm. Between two checked states no point of the arm,
/// hand or held object moves more than max_check_displacement (2 mm): thinner than every wall after erosion plus
/// the thinnest moving part, so nothing can tunnel through a wall.
///
/// Thread safety: an Executor is a single trial; use one per thread.

#include <fcl/fcl.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/robot/panda.hpp"
#include "nodtamp/world/camera.hpp"
#include "nodtamp/world/objects.hpp"

namespace nodtamp::world {

enum class ExecutionStatus { kOk, kCollision, kMissedGrasp, kIkFailure, kGoalNotReached, kPlanningFailure };

inline const char* to_string(ExecutionStatus s) {
  switch (s) {
    case ExecutionStatus::kOk: return "ok";
    case ExecutionStatus::kCollision: return "collision";
    case ExecutionStatus::kMissedGrasp: return "missed grasp";
    case ExecutionStatus::kIkFailure: return "IK failure";
    case ExecutionStatus::kGoalNotReached: return "goal not reached";
    case ExecutionStatus::kPlanningFailure: return "planning failure";
  }
  return "unknown";
}

struct ExecutorSettings {
  double control_period = 0.01;  ///< s per differential-IK iteration
  /// Panda joint velocity limits (rad/s); |dq_i| <= velocity_limits_i * control_period per iteration.
  Eigen::Matrix<double, 7, 1> velocity_limits = (Eigen::Matrix<double, 7, 1>() << 2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61).finished();
  double damping = 0.02;                  ///< lambda of dq = J^T (J J^T + lambda^2 I)^-1 e
  double null_space_gain = 0.0;           ///< rad per iteration towards mid-range, per unit of normalised offset
  double max_check_displacement = 0.002;  ///< m: bound on any point's motion between two checked states
  double waypoint_spacing = 0.005;        ///< m between interpolated Cartesian waypoints
  double waypoint_rotation_spacing = 0.05;  ///< rad between interpolated Cartesian waypoints
  double position_tolerance = 0.001;      ///< final target of a Cartesian move
  double rotation_tolerance = 0.01;
  double via_position_tolerance = 0.004;  ///< intermediate waypoints
  double via_rotation_tolerance = 0.04;
  int max_iterations_per_waypoint = 80;
  // Finger model (hand frame): each finger is a box from finger_base to finger_base + finger_length along z.
  double finger_base = robot::PandaArm::kFingerJointOffset;  ///< 0.0584 m
  double finger_length = 0.054;     ///< tip at 0.1124 m, 9 mm beyond the TCP
  double finger_width = 0.020;      ///< along hand x
  double finger_thickness = 0.012;  ///< along hand y
  double pad_length = 0.018;        ///< the distal part of each finger that can hold an object
  double max_grasp_offset = 0.006;  ///< m: |(y_left + y_right) / 2| above this pushes the object: a miss
  bool check_self_collision = true;
};

struct TraceEvent {
  int step = 0;
  std::string what;
};

/// What closing the fingers found (see close_gripper).
struct GraspResult {
  bool held = false;
  std::string object;        ///< the body both fingers touch, when held
  double opening = 0.0;      ///< final gap between the finger faces
  double offset = 0.0;       ///< (y_left + y_right) / 2, hand frame
  std::string message;
};

class Executor {
 public:
  using Configuration = robot::PandaArm::Configuration;

  Executor(World world, const robot::PandaArm& arm, const Configuration& start, ExecutorSettings settings = {})
      : world_(std::move(world)), arm_(arm), q_(start), settings_(std::move(settings)) {
    robot::require_configuration(arm_, start, "Executor start configuration");
    opening_ = arm_.finger_opening();
    for (const auto& s : arm_.collision_spheres())
      if (s.link <= robot::PandaArm::kHand) spheres_.push_back(s);
    for (const auto& s : spheres_) sphere_geoms_.push_back(std::make_shared<fcl::Sphered>(s.radius));
    finger_geom_ = std::make_shared<fcl::Boxd>(settings_.finger_width, settings_.finger_thickness, settings_.finger_length);
    for (const auto& b : world_.bodies) {
      collision_models_.push_back(make_model(b.collision_mesh));
      true_models_.push_back(b.movable ? make_model(b.mesh) : nullptr);
    }
    update_bounds();
    if (auto hit = first_collision(q_, opening_)) fail(ExecutionStatus::kCollision, "start state in collision: " + *hit);
    else event("start");
  }

  // ---------------------------------------------------------------------------------------- state
  const World& world() const { return world_; }
  const Configuration& configuration() const { return q_; }
  double finger_opening() const { return opening_; }
  const robot::PandaArm& arm() const { return arm_; }
  se3::Pose tool_pose() const { return arm_.tool_pose(q_); }
  std::optional<std::string> held_object() const {
    if (held_ < 0) return std::nullopt;
    return world_.bodies[static_cast<std::size_t>(held_)].name;
  }
  ExecutionStatus status() const { return status_; }
  bool ok() const { return status_ == ExecutionStatus::kOk; }
  const std::string& failure_message() const { return failure_; }
  const std::vector<TraceEvent>& trace() const { return trace_; }
  int steps() const { return steps_; }            ///< control iterations and joint-path segments run
  int checked_states() const { return checks_; }  ///< collision-checked states
  const ExecutorSettings& settings() const { return settings_; }

  /// Records a planning failure from the caller (e.g. the motion planner found no path): ends the trial.
  void report_planning_failure(const std::string& why) { if (ok()) fail(ExecutionStatus::kPlanningFailure, why); }

  // ---------------------------------------------------------------------------------------- commands
  /// Moves through the joint waypoints (straight lines in joint space), every step collision-checked.
  bool follow_joint_path(const std::vector<Configuration>& path) {
    if (!ok()) return false;
    for (std::size_t i = 0; i < path.size(); ++i) {
      robot::require_configuration(arm_, path[i], "joint path waypoint", 1e-6);
      const Configuration target = path[i].cwiseMax(arm_.lower_limits()).cwiseMin(arm_.upper_limits());
      ++steps_;
      if (!move_checked(target)) return false;
    }
    return true;
  }

  /// Moves the tool to world_T_tool_target along the straight SE(3) line from the current tool pose: waypoints
  /// every waypoint_spacing / waypoint_rotation_spacing, each tracked by differential IK.
  /// `precise`: the final waypoint must meet position/rotation_tolerance; otherwise the via tolerances (for a
  /// target in the middle of a tracked trajectory).
  bool move_to_pose(const se3::Pose& target, bool precise = true) {
    if (!ok()) return false;
    se3::require_pose(target, "Executor::move_to_pose target");
    const se3::Pose start = tool_pose();
    const auto d = se3::distance(start, target);
    const int n = std::max({1, static_cast<int>(std::ceil(d.translation / settings_.waypoint_spacing)),
                            static_cast<int>(std::ceil(d.rotation / settings_.waypoint_rotation_spacing))});
    for (int k = 1; k <= n; ++k) {
      const bool last = k == n;
      const se3::Pose w = last ? target : se3::interpolate(start, target, static_cast<double>(k) / n);
      if (!reach(w, last && precise, last)) return false;
    }
    return true;
  }

  /// Tracks each target pose in turn: the via tolerances for all but the last, which must be met precisely.
  bool track(const std::vector<se3::Pose>& targets) {
    for (std::size_t i = 0; i < targets.size(); ++i)
      if (!move_to_pose(targets[i], i + 1 == targets.size())) return false;
    return true;
  }

  /// Closes the fingers: each finger moves towards the other until its inner face touches something (exact
  /// triangle clipping against the swept finger box). The grasp holds when both fingers touch the same movable
  /// body, both contacts lie on the distal pads, and the grasp centre is within max_grasp_offset of the TCP;
  /// the body is then centred between the fingers (they are coupled) and moves with the hand. Anything else is a
  /// missed grasp and ends the trial.
  bool close_gripper() {
    if (!ok()) return false;
    ++steps_;
    if (held_ >= 0) return fail(ExecutionStatus::kMissedGrasp, "close_gripper while already holding '" + *held_object() + "'");
    const GraspResult g = probe_grasp();
    if (!g.held) return fail(ExecutionStatus::kMissedGrasp, g.message);
    held_ = world_.index_of(g.object);
    Body& b = world_.bodies[static_cast<std::size_t>(held_)];
    // The Panda's fingers are coupled: closing off-centre (up to max_grasp_offset) slides the object until it sits
    // between them symmetrically. Left where it was, the symmetric finger model would stand inside it by the offset
    // once it is let go (every "opening the fingers" collision after an off-centre grasp).
    b.world_T_body.translation() -= g.offset * arm_.hand_pose(q_).linear().col(1);
    update_bounds();
    tool_T_held_ = tool_pose().inverse() * b.world_T_body;
    b.resting = RestingState::kHeld;
    b.support.clear();
    opening_ = g.opening;
    arm_.set_finger_opening(std::clamp(opening_, 0.0, robot::PandaArm::kMaxFingerOpening));
    if (auto hit = first_collision(q_, opening_)) return fail(ExecutionStatus::kCollision, "after grasp: " + *hit);
    event(g.message);
    return true;
  }

  /// Opens the fingers to a gap of `width` (fully by default); they never close while opening. A held body is let
  /// go where it is, and settles onto the support below it once the fingers have parted.
  bool open_gripper(double width = robot::PandaArm::kMaxFingerOpening) {
    if (!ok()) return false;
    if (!std::isfinite(width) || width <= 0.0 || width > robot::PandaArm::kMaxFingerOpening)
      detail::fail("open_gripper: width must be in (0, " + std::to_string(robot::PandaArm::kMaxFingerOpening) +
                   "] m, got " + std::to_string(width));
    ++steps_;
    // The fingers part first, with the body still where the hand held it; then it settles. Settling first let a
    // tapered mug dropping a few millimetres close its wall onto the outer finger before the fingers could part.
    const int released = held_;
    held_ = -1;
    const double target = std::max(width, opening_);
    const int n = std::max(1, static_cast<int>(std::ceil((target - opening_) / (2.0 * settings_.max_check_displacement))));
    const double from = opening_;
    for (int k = 1; k <= n; ++k) {
      const double o = k == n ? target : from + (target - from) * k / n;  // exactly the target at the end
      if (auto hit = first_collision(q_, o)) return fail(ExecutionStatus::kCollision, "opening the fingers: " + *hit);
      opening_ = o;
    }
    arm_.set_finger_opening(opening_);
    if (released >= 0) {
      event(settle(released));
      if (auto hit = first_collision(q_, opening_)) return fail(ExecutionStatus::kCollision, "after the release: " + *hit);
    }
    event("gripper opened");
    return true;
  }

  /// What closing the fingers now would do, without changing anything.
  GraspResult probe_grasp() const {
    const se3::Pose world_T_hand = arm_.hand_pose(q_);
    const se3::Pose hand_T_world = world_T_hand.inverse();
    const double half = 0.5 * opening_, hw = 0.5 * settings_.finger_width;
    const double z0 = settings_.finger_base, z1 = settings_.finger_base + settings_.finger_length;
    const Box sweep{{-hw, -half, z0}, {hw, half, z1}};
    const Box pad{{-hw, -half, z1 - settings_.pad_length}, {hw, half, z1}};
    double yl = -1e9, yr = 1e9, yl_pad = -1e9, yr_pad = 1e9;
    int bl = -1, br = -1;
    for (std::size_t i = 0; i < world_.bodies.size(); ++i) {
      const Body& b = world_.bodies[i];
      const se3::Pose hand_T_body = hand_T_world * b.world_T_body;
      if (!sphere_overlaps_box(hand_T_world * bounds_[i].center, bounds_[i].radius, sweep)) continue;
      std::vector<Eigen::Vector3d> v(b.mesh.vertices.size());
      for (std::size_t k = 0; k < v.size(); ++k) v[k] = hand_T_body * b.mesh.vertices[k];
      for (const auto& t : b.mesh.triangles) {
        double lo, hi;
        if (clip_y_range(v[t[0]], v[t[1]], v[t[2]], sweep, lo, hi)) {
          if (hi > yl) { yl = hi; bl = static_cast<int>(i); }
          if (lo < yr) { yr = lo; br = static_cast<int>(i); }
          if (clip_y_range(v[t[0]], v[t[1]], v[t[2]], pad, lo, hi)) {
            yl_pad = std::max(yl_pad, hi);
            yr_pad = std::min(yr_pad, lo);
          }
        }
      }
    }
    GraspResult g;
    std::ostringstream msg;
    if (bl < 0) {
      msg << "missed grasp: the fingers closed on nothing";
      g.message = msg.str();
      return g;
    }
    const std::string nl = world_.bodies[static_cast<std::size_t>(bl)].name, nr = world_.bodies[static_cast<std::size_t>(br)].name;
    g.opening = std::max(0.0, yl - yr);
    g.offset = 0.5 * (yl + yr);
    constexpr double kPadContact = 5e-4;
    if (bl != br) {
      msg << "missed grasp: left finger touches '" << nl << "', right finger '" << nr << "'";
    } else if (!world_.bodies[static_cast<std::size_t>(bl)].movable) {
      msg << "missed grasp: the fingers close on the static '" << nl << "'";
    } else if (yl_pad < yl - kPadContact || yr_pad > yr + kPadContact) {
      msg << "missed grasp: '" << nl << "' touches the " << (yl_pad < yl - kPadContact ? "left" : "right")
          << " finger above its pad (not within " << settings_.pad_length * 1000 << " mm of the tip)";
    } else if (std::abs(g.offset) > settings_.max_grasp_offset) {
      msg << "missed grasp: '" << nl << "' is gripped " << std::abs(g.offset) * 1000
          << " mm off the fingers' centre (limit " << settings_.max_grasp_offset * 1000 << " mm)";
    } else {
      g.held = true;
      g.object = nl;
      msg << "grasped '" << nl << "' at opening " << g.opening * 1000 << " mm, offset " << g.offset * 1000 << " mm";
    }
    g.message = msg.str();
    return g;
  }

  /// The first collision of the robot at (q, opening), with the held body carried along, or nullopt when free.
  std::optional<std::string> first_collision(const Configuration& q, double opening) const {
    ++checks_;
    std::array<se3::Pose, robot::PandaArm::kNumLinks> links;
    arm_.link_poses(q, links);
    const std::size_t ns = spheres_.size();
    centers_.resize(ns);
    for (std::size_t k = 0; k < ns; ++k) centers_[k] = links[static_cast<std::size_t>(spheres_[k].link)] * spheres_[k].center;
    const se3::Pose& world_T_hand = links[robot::PandaArm::kHand];
    const se3::Pose world_T_tool = world_T_hand * robot::PandaArm::hand_T_tool();
    se3::Pose fingers[2];
    for (int side = 0; side < 2; ++side) {
      const double sgn = side == 0 ? 1.0 : -1.0;
      se3::Pose hand_T_finger = se3::Pose::Identity();
      hand_T_finger.translation() = Eigen::Vector3d(0.0, sgn * (0.5 * opening + 0.5 * settings_.finger_thickness),
                                                    settings_.finger_base + 0.5 * settings_.finger_length);
      fingers[side] = world_T_hand * hand_T_finger;
    }
    const double finger_radius = 0.5 * Eigen::Vector3d(settings_.finger_width, settings_.finger_thickness, settings_.finger_length).norm();
    se3::Pose world_T_held = se3::Pose::Identity();
    Sphere held_bound;
    if (held_ >= 0) {
      world_T_held = world_T_tool * tool_T_held_;
      held_bound = {world_T_held * local_bounds_[static_cast<std::size_t>(held_)].center,
                    local_bounds_[static_cast<std::size_t>(held_)].radius};
    }
    for (std::size_t i = 0; i < world_.bodies.size(); ++i) {
      if (static_cast<int>(i) == held_) continue;
      const Body& b = world_.bodies[i];
      const Sphere& bs = bounds_[i];
      const se3::Pose body_T_world = b.world_T_body.inverse();
      for (std::size_t k = 0; k < ns; ++k) {
        const double r = spheres_[k].radius;
        if ((centers_[k] - bs.center).squaredNorm() > (r + bs.radius) * (r + bs.radius)) continue;
        bool hit = false;
        if (!b.mug) {
          const Eigen::Vector3d c = body_T_world * centers_[k];
          for (const auto& box : b.boxes)
            if (box.eroded(kContactTolerance).squared_distance(c) < r * r) { hit = true; break; }
        } else {
          hit = fcl_collide(sphere_geoms_[k], se3::make_pose(Eigen::Matrix3d::Identity(), centers_[k]), collision_models_[i], b.world_T_body);
        }
        if (hit) return link_name(spheres_[k].link) + " with '" + b.name + "'";
      }
      for (int side = 0; side < 2; ++side) {
        if ((fingers[side].translation() - bs.center).norm() > finger_radius + bs.radius) continue;
        if (fcl_collide(finger_geom_, fingers[side], collision_models_[i], b.world_T_body))
          return std::string(side == 0 ? "left finger" : "right finger") + " with '" + b.name + "'";
      }
      if (held_ >= 0 && (held_bound.center - bs.center).norm() <= held_bound.radius + bs.radius) {
        if (fcl_collide(true_models_[static_cast<std::size_t>(held_)], world_T_held, collision_models_[i], b.world_T_body))
          return "held '" + world_.bodies[static_cast<std::size_t>(held_)].name + "' with '" + b.name + "'";
      }
    }
    if (held_ >= 0) {  // the held body against the arm and the hand body (the fingers hold it)
      const Body& h = world_.bodies[static_cast<std::size_t>(held_)];
      for (std::size_t k = 0; k < ns; ++k) {
        const double r = spheres_[k].radius;
        if ((centers_[k] - held_bound.center).norm() > r + held_bound.radius) continue;
        if (fcl_collide(sphere_geoms_[k], se3::make_pose(Eigen::Matrix3d::Identity(), centers_[k]),
                        collision_models_[static_cast<std::size_t>(held_)], world_T_held))
          return "held '" + h.name + "' with " + link_name(spheres_[k].link);
      }
    }
    if (settings_.check_self_collision) {
      for (std::size_t a = 0; a < ns; ++a)
        for (std::size_t b = a + 1; b < ns; ++b) {
          if (arm_.self_collision_excluded(spheres_[a].link, spheres_[b].link)) continue;
          const double rr = spheres_[a].radius + spheres_[b].radius - kContactTolerance;
          if ((centers_[a] - centers_[b]).squaredNorm() < rr * rr)
            return "self-collision " + link_name(spheres_[a].link) + " with " + link_name(spheres_[b].link);
        }
    }
    return std::nullopt;
  }

  /// Drops body i straight down (orientation kept) onto the highest surface under it, then marks it resting
  /// (tilt <= 10 degrees and its centre over the hull of its contact points), toppled, or fallen. Returns the
  /// trace line. Public so that tests can settle constructed states.
  std::string settle(int i) {
    Body& b = world_.bodies[static_cast<std::size_t>(i)];
    const TriangleBvh others = build_scene_bvh(world_, i);
    TriangleBvh self;
    self.add(b.mesh, b.world_T_body, i);
    self.build();
    const Eigen::Vector3d down(0, 0, -1), up(0, 0, 1);
    std::vector<Eigen::Vector3d> verts;
    for (const auto& v : b.mesh.vertices) verts.push_back(b.world_T_body * v);
    const Box foot = bounds_of(verts);
    struct Contact { Eigen::Vector3d p; double d; int body; };
    std::vector<Contact> contacts;
    // Rays start kContactTolerance back, so that a body released while touching (or within the collision
    // tolerance of) a surface rests on it instead of falling through to the next surface below.
    const double back = kContactTolerance;
    for (const auto& v : verts) {
      const RayHit h = others.intersect(v + back * up, down, 10.0, -1e-9);
      if (h.hit) contacts.push_back({v, h.t - back, h.tag});
    }
    for (std::size_t j = 0; j < world_.bodies.size(); ++j) {
      if (static_cast<int>(j) == i) continue;
      for (const auto& lv : world_.bodies[j].mesh.vertices) {
        const Eigen::Vector3d v = world_.bodies[j].world_T_body * lv;
        if (v.x() < foot.lo.x() || v.x() > foot.hi.x() || v.y() < foot.lo.y() || v.y() > foot.hi.y() || v.z() > foot.hi.z()) continue;
        const RayHit h = self.intersect(v - back * up, up, 10.0, -1e-9);
        if (h.hit) contacts.push_back({v, h.t - back, static_cast<int>(j)});
      }
    }
    std::ostringstream out;
    if (contacts.empty()) {
      b.resting = RestingState::kFell;
      b.support.clear();
      out << "released '" << b.name << "': nothing below, it fell";
      update_bounds();
      return out.str();
    }
    double drop = 1e9;
    int support = -1;
    for (const auto& c : contacts)
      if (c.d < drop) { drop = c.d; support = c.body; }
    drop = std::max(drop, -back);  // a negative drop lifts a body that sinks into its support by rounding
    b.world_T_body.translation().z() -= drop;
    std::vector<Eigen::Vector2d> touching;
    for (const auto& c : contacts)
      if (c.d <= drop + 1e-3) touching.emplace_back(c.p.x(), c.p.y());
    const Eigen::Vector3d local_center = b.mug ? Eigen::Vector3d(0, 0, 0.5 * b.mug->height) : Eigen::Vector3d::Zero();
    const Eigen::Vector3d com = b.world_T_body * local_center;
    const double tilt = std::acos(std::clamp(b.world_T_body.linear()(2, 2), -1.0, 1.0));
    const bool over_hull = inside_hull(touching, {com.x(), com.y()}, 1e-3);
    b.support = world_.bodies[static_cast<std::size_t>(support)].name;
    b.resting = (tilt <= 10.0 * std::numbers::pi / 180.0 && over_hull) ? RestingState::kResting : RestingState::kToppled;
    out << "released '" << b.name << "': dropped " << drop * 1000 << " mm onto '" << b.support << "', "
        << to_string(b.resting);
    if (b.resting == RestingState::kToppled) out << (over_hull ? " (tilted)" : " (centre not over its support)");
    update_bounds();
    return out.str();
  }

 private:
  struct Sphere {
    Eigen::Vector3d center = Eigen::Vector3d::Zero();
    double radius = 0.0;
  };

  static std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> make_model(const TriangleMesh& m) {
    auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
    std::vector<fcl::Vector3d> v(m.vertices.begin(), m.vertices.end());
    std::vector<fcl::Triangle> t;
    t.reserve(m.triangles.size());
    for (const auto& tri : m.triangles) t.emplace_back(tri[0], tri[1], tri[2]);
    model->beginModel(static_cast<int>(t.size()), static_cast<int>(v.size()));
    model->addSubModel(v, t);
    model->endModel();
    return model;
  }

  static bool fcl_collide(const std::shared_ptr<fcl::CollisionGeometryd>& a, const se3::Pose& Ta,
                          const std::shared_ptr<fcl::CollisionGeometryd>& b, const se3::Pose& Tb) {
    fcl::CollisionObjectd oa(a, Ta), ob(b, Tb);
    fcl::CollisionRequestd req;
    fcl::CollisionResultd res;
    fcl::collide(&oa, &ob, req, res);
    return res.isCollision();
  }

  static bool sphere_overlaps_box(const Eigen::Vector3d& c, double r, const Box& box) { return box.squared_distance(c) <= r * r; }

  /// Clips triangle (a, b, c) to the box (Sutherland-Hodgman); the y range of what is left, when anything is.
  static bool clip_y_range(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, const Box& box,
                           double& y_lo, double& y_hi) {
    for (int k = 0; k < 3; ++k) {
      if (std::max({a[k], b[k], c[k]}) < box.lo[k] || std::min({a[k], b[k], c[k]}) > box.hi[k]) return false;
    }
    std::vector<Eigen::Vector3d> poly = {a, b, c}, next;
    for (int k = 0; k < 3 && !poly.empty(); ++k) {
      for (int side = 0; side < 2 && !poly.empty(); ++side) {
        const double bound = side == 0 ? box.lo[k] : box.hi[k];
        const double s = side == 0 ? 1.0 : -1.0;  // inside: s * (p_k - bound) >= 0
        next.clear();
        for (std::size_t i = 0; i < poly.size(); ++i) {
          const Eigen::Vector3d& p = poly[i];
          const Eigen::Vector3d& q = poly[(i + 1) % poly.size()];
          const double dp = s * (p[k] - bound), dq = s * (q[k] - bound);
          if (dp >= 0) next.push_back(p);
          if ((dp >= 0) != (dq >= 0)) next.push_back(p + (q - p) * (dp / (dp - dq)));
        }
        poly.swap(next);
      }
    }
    if (poly.empty()) return false;
    y_lo = 1e9;
    y_hi = -1e9;
    for (const auto& p : poly) {
      y_lo = std::min(y_lo, p.y());
      y_hi = std::max(y_hi, p.y());
    }
    return true;
  }

  /// Whether q lies in the convex hull of pts inflated by tol (Andrew's monotone chain).
  static bool inside_hull(std::vector<Eigen::Vector2d> pts, const Eigen::Vector2d& q, double tol) {
    if (pts.empty()) return false;
    std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
    auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
      return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
    };
    std::vector<Eigen::Vector2d> hull(2 * pts.size());
    std::size_t k = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
      hull[k++] = pts[i];
    }
    for (std::size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
      while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i - 1]) <= 0) --k;
      hull[k++] = pts[i - 1];
    }
    hull.resize(k > 1 ? k - 1 : k);
    if (hull.size() < 3) return false;  // a point or a segment cannot hold a body up
    for (std::size_t i = 0; i < hull.size(); ++i) {
      const Eigen::Vector2d e = hull[(i + 1) % hull.size()] - hull[i];
      const Eigen::Vector2d n(e.y(), -e.x());  // outward for a counter-clockwise hull
      if (n.normalized().dot(q - hull[i]) > tol) return false;
    }
    return true;
  }

  static std::string link_name(int link) {
    if (link == robot::PandaArm::kHand) return "hand";
    return "link" + std::to_string(link);
  }

  void update_bounds() {
    bounds_.resize(world_.bodies.size());
    local_bounds_.resize(world_.bodies.size());
    for (std::size_t i = 0; i < world_.bodies.size(); ++i) {
      const Body& b = world_.bodies[i];
      const Box box = bounds_of(b.mesh.vertices);
      Sphere s{0.5 * (box.lo + box.hi), 0.0};
      for (const auto& v : b.mesh.vertices) s.radius = std::max(s.radius, (v - s.center).norm());
      local_bounds_[i] = s;
      bounds_[i] = {b.world_T_body * s.center, s.radius};
    }
  }

  bool fail(ExecutionStatus s, const std::string& why) {
    status_ = s;
    failure_ = std::string(to_string(s)) + ": " + why;
    event(failure_);
    return false;
  }
  void event(const std::string& what) { trace_.push_back({steps_, what}); }

  /// Moves q_ to q1 through states no more than max_check_displacement apart (bound: sum_i |dq_i| * reach_i,
  /// reach_i = distance from joint i's axis point to the tool plus the hand and held-body radii).
  bool move_checked(const Configuration& q1) {
    std::array<se3::Pose, robot::PandaArm::kNumLinks> links;
    arm_.link_poses(q_, links);
    const Eigen::Vector3d tool = (links[robot::PandaArm::kHand] * robot::PandaArm::hand_T_tool()).translation();
    double extra = 0.15;
    if (held_ >= 0) extra += local_bounds_[static_cast<std::size_t>(held_)].radius * 2.0;
    double bound = 0.0;
    for (int i = 0; i < 7; ++i)
      bound += std::abs(q1[i] - q_[i]) * ((tool - links[static_cast<std::size_t>(i + 1)].translation()).norm() + extra);
    const int n = std::max(1, static_cast<int>(std::ceil(bound / settings_.max_check_displacement)));
    const Configuration q0 = q_;
    for (int k = 1; k <= n; ++k) {
      const Configuration q = q0 + (q1 - q0) * (static_cast<double>(k) / n);
      if (auto hit = first_collision(q, opening_)) {
        q_ = q;
        sync_held();
        return fail(ExecutionStatus::kCollision, *hit);
      }
    }
    q_ = q1;
    sync_held();
    return true;
  }

  void sync_held() {
    if (held_ < 0) return;
    Body& b = world_.bodies[static_cast<std::size_t>(held_)];
    b.world_T_body = tool_pose() * tool_T_held_;
    bounds_[static_cast<std::size_t>(held_)].center = b.world_T_body * local_bounds_[static_cast<std::size_t>(held_)].center;
  }

  /// Damped least squares towards one waypoint: dq = J^T (J J^T + lambda^2 I)^-1 [p* - p; log(R* R^T)], scaled
  /// down to the joint velocity limits and clamped to the joint limits.
  bool reach(const se3::Pose& target, bool precise, bool final_target) {
    const double ptol = precise ? settings_.position_tolerance : settings_.via_position_tolerance;
    const double rtol = precise ? settings_.rotation_tolerance : settings_.via_rotation_tolerance;
    const Eigen::Matrix<double, 6, 6> damp =
        settings_.damping * settings_.damping * Eigen::Matrix<double, 6, 6>::Identity();
    double ep = 0, er = 0;
    for (int it = 0; it <= settings_.max_iterations_per_waypoint; ++it) {
      const se3::Pose T = arm_.tool_pose(q_);
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() = target.translation() - T.translation();
      e.tail<3>() = so3::log(target.linear() * T.linear().transpose());
      ep = e.head<3>().norm();
      er = e.tail<3>().norm();
      if (ep <= ptol && er <= rtol) return true;
      if (it == settings_.max_iterations_per_waypoint) break;
      // Joints pinned at a limit that the step would push further drop out of J (an active set), so the
      // others take over the motion instead of the step being clamped away.
      Eigen::Matrix<double, 6, 7> J = arm_.tool_jacobian(q_);
      const Configuration lo = arm_.lower_limits(), hi = arm_.upper_limits();
      Configuration dq = Configuration::Zero();
      for (int pass = 0; pass < 7; ++pass) {
        dq = J.transpose() * (J * J.transpose() + damp).ldlt().solve(e);
        bool changed = false;
        for (int i = 0; i < 7; ++i) {
          if (J.col(i).isZero()) continue;
          if ((q_[i] <= lo[i] + 1e-9 && dq[i] < 0.0) || (q_[i] >= hi[i] - 1e-9 && dq[i] > 0.0)) {
            J.col(i).setZero();
            changed = true;
          }
        }
        if (!changed) break;
      }
      // A small null-space pull towards the middle of the joint range keeps the arm away from its limits.
      {
        const Eigen::Matrix<double, 7, 7> N = Eigen::Matrix<double, 7, 7>::Identity() -
            J.transpose() * (J * J.transpose() + damp).ldlt().solve(J);
        const Configuration mid = 0.5 * (lo + hi);
        dq += N * (settings_.null_space_gain * (mid - q_).cwiseQuotient(hi - lo));
      }
      double scale = 1.0;
      for (int i = 0; i < 7; ++i)
        scale = std::max(scale, std::abs(dq[i]) / (settings_.velocity_limits[i] * settings_.control_period));
      dq /= scale;
      const Configuration q1 = (q_ + dq).cwiseMax(arm_.lower_limits()).cwiseMin(arm_.upper_limits());
      ++steps_;
      if (!move_checked(q1)) return false;
    }
    std::ostringstream msg;
    msg << "tool pose error " << ep * 1000 << " mm / " << er << " rad after " << settings_.max_iterations_per_waypoint
        << " iterations";
    return fail(final_target ? ExecutionStatus::kGoalNotReached : ExecutionStatus::kIkFailure, msg.str());
  }

  World world_;
  robot::PandaArm arm_;
  Configuration q_;
  ExecutorSettings settings_;
  double opening_ = robot::PandaArm::kMaxFingerOpening;
  int held_ = -1;
  se3::Pose tool_T_held_ = se3::Pose::Identity();
  std::vector<robot::LinkSphere> spheres_;
  std::vector<std::shared_ptr<fcl::CollisionGeometryd>> sphere_geoms_;
  std::shared_ptr<fcl::CollisionGeometryd> finger_geom_;
  std::vector<std::shared_ptr<fcl::CollisionGeometryd>> collision_models_, true_models_;
  std::vector<Sphere> bounds_, local_bounds_;
  mutable std::vector<Eigen::Vector3d> centers_;
  mutable int checks_ = 0;
  ExecutionStatus status_ = ExecutionStatus::kOk;
  std::string failure_;
  std::vector<TraceEvent> trace_;
  int steps_ = 0;
};

}  // namespace nodtamp::world
