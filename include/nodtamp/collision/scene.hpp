#pragma once
/// @file scene.hpp
/// A planning scene over any sphere robot: named obstacles (point clouds as spheres, boxes, spheres), objects held
/// by (attached to) a robot link, allowed contacts, and self-collision. It models collision::ValidityChecker:
///   valid(q) <=> q within limits and no robot sphere, attached-object sphere or obstacle overlaps another, except
///   pairs excluded by robot.self_collision_excluded and contacts allowed by allow_contact / attach.
///
/// Speed: every check starts from one sphere per link that encloses the link's spheres (its bound); a link whose
/// bound clears an obstacle skips its spheres. Point clouds answer with one distance-grid read in most queries
/// (sphere_cloud.hpp). The order is: obstacles per link, attached objects, then self-collision, with early exit.
///
/// Thread safety: the const queries (valid, motion_valid, first_contact) may run from several threads at once;
/// the modifiers (add, remove, attach, detach, robot()) may not run concurrently with anything.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "nodtamp/collision/link_kinematics.hpp"
#include "nodtamp/collision/primitives.hpp"
#include "nodtamp/collision/sphere_cloud.hpp"
#include "nodtamp/collision/validity_checker.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/se3/se3.hpp"

namespace nodtamp::collision {

struct SceneSettings {
  SphereCloudSettings cloud;         ///< distance-grid settings of every obstacle cloud
  double attached_voxel_size = 0.01;  ///< held clouds are covered by one sphere per voxel of this edge (m)
  bool self_collision = true;        ///< check robot links against each other
  /// Motion checks also bound how far any robot sphere moves between two checked states: at most this many metres
  /// (by the per-joint lever arms estimated at construction). A joint-space resolution alone lets the hand move
  /// several centimetres per step at full reach, enough for a 1.2 cm finger sphere to jump over a thin object.
  /// 0 turns the bound off (the motion is then sampled at the joint-space resolution only, like OMPL and VAMP).
  double max_sphere_step = 0.01;
  /// Robot spheres and held objects' cover spheres are tested against obstacles with their radius grown by this
  /// much (m), so that accepted configurations, and motions checked at max_sphere_step, keep this clearance from
  /// every obstacle they may not touch; paths planned over the scene keep it too. Self-collision, allowed contacts
  /// and the overlaps of set_link_overlap / set_held_overlap are measured from the grown radius. 0: exact geometry.
  double clearance = 0.003;
  /// Motion checks skip the states a checked state's clearance proves valid (conservative advancement): when
  /// everything a robot sphere or held cover sphere may not touch is at least m away at a checked state, no state
  /// within m of it by the lever-arm bound can collide. The verdict equals checking every state of the
  /// discretization; false checks them all. Assumes that each joint moves the links it moves rigidly together (serial
  /// chains and trees); turn it off for a robot with coupled or mimic joints.
  bool certify_motions = true;
};

/// Throws InvalidArgument naming the first SceneSettings field that is out of range.
inline void validate(const SceneSettings& s) {
  if (!(s.attached_voxel_size > 0.0) || !std::isfinite(s.attached_voxel_size))
    detail::fail("SceneSettings.attached_voxel_size must be positive and finite");
  if (!(s.max_sphere_step >= 0.0) || !std::isfinite(s.max_sphere_step))
    detail::fail("SceneSettings.max_sphere_step must be >= 0 and finite");
  if (!(s.clearance >= 0.0) || !std::isfinite(s.clearance)) detail::fail("SceneSettings.clearance must be >= 0 and finite");
}

/// Why a configuration is invalid: which robot link (or attached object) met what.
struct Contact {
  enum class Kind { kJointLimits, kObstacle, kSelf, kAttachedObstacle, kAttachedRobot };
  Kind kind = Kind::kObstacle;
  int link = -1;          ///< robot link of the first body (for attached kinds: the link the object is held by)
  int sphere = -1;        ///< index into robot.collision_spheres() (or the attached object's cover sphere)
  int other_link = -1;    ///< kSelf / kAttachedRobot: the other robot link
  std::string attached;   ///< kAttached*: the held object's name
  std::string obstacle;   ///< kObstacle / kAttachedObstacle: the obstacle's name
  std::string describe() const {
    switch (kind) {
      case Kind::kJointLimits: return "configuration outside the joint limits (or not finite)";
      case Kind::kObstacle:
        return "link " + std::to_string(link) + " (sphere " + std::to_string(sphere) + ") collides with '" + obstacle + "'";
      case Kind::kSelf:
        return "self-collision between link " + std::to_string(link) + " (sphere " + std::to_string(sphere) +
               ") and link " + std::to_string(other_link);
      case Kind::kAttachedObstacle: return "held object '" + attached + "' collides with '" + obstacle + "'";
      case Kind::kAttachedRobot:
        return "held object '" + attached + "' collides with link " + std::to_string(other_link);
    }
    return "unknown contact";
  }
};

template <robot::SphereRobot R>
class Scene {
 public:
  using Configuration = typename R::Configuration;
  using Robot = R;

  explicit Scene(R robot, SceneSettings settings = {}) : robot_(std::move(robot)), settings_(settings) {
    validate(settings_);
    refresh_robot();
  }
  const SceneSettings& settings() const { return settings_; }
  /// Sets SceneSettings::clearance (m, >= 0 and finite; throws InvalidArgument otherwise, changing nothing).
  void set_clearance(double clearance) {
    SceneSettings next = settings_;
    next.clearance = clearance;
    validate(next);
    settings_ = next;
  }

  // ---- the robot -------------------------------------------------------------------------------------------
  const R& robot() const { return robot_; }
  /// Mutable access (base pose, finger opening...). Call refresh_robot() if collision_spheres() or the
  /// self-collision exclusions change; poses may change freely.
  R& robot() { return robot_; }
  /// Throws InvalidArgument (and changes nothing) for a sphere on no link or with a bad radius or centre.
  void refresh_robot() {
    const int num_links = robot_.num_links();
    const auto spheres = robot_.collision_spheres();
    for (std::size_t i = 0; i < spheres.size(); ++i) {
      const auto& s = spheres[i];
      if (s.link < 0 || s.link >= num_links)
        detail::fail("robot collision sphere " + std::to_string(i) + " is on link " + std::to_string(s.link) +
                     ", outside [0, " + std::to_string(num_links) + ")");
      if (!(s.radius > 0.0) || !std::isfinite(s.radius) || !s.center.allFinite())
        detail::fail("robot collision sphere " + std::to_string(i) + " has a radius that is not positive and finite or a centre that is not finite");
    }
    num_links_ = num_links;
    link_begin_.assign(num_links_ + 1, 0);
    for (const auto& s : spheres) ++link_begin_[s.link + 1];
    for (int l = 0; l < num_links_; ++l) link_begin_[l + 1] += link_begin_[l];
    // Spheres sorted by link (stable), remembering their index in collision_spheres() for reports.
    local_center_.assign(spheres.size(), Eigen::Vector3d::Zero());
    radius_.assign(spheres.size(), 0.0);
    original_index_.assign(spheres.size(), 0);
    std::vector<int> fill(link_begin_.begin(), link_begin_.end() - 1);
    for (std::size_t i = 0; i < spheres.size(); ++i) {
      const int slot = fill[spheres[i].link]++;
      local_center_[slot] = spheres[i].center;
      radius_[slot] = spheres[i].radius;
      original_index_[slot] = static_cast<int>(i);
    }
    // Link bounds: the centroid of the sphere centres, radius reaching the farthest sphere surface.
    bound_local_center_.assign(num_links_, Eigen::Vector3d::Zero());
    bound_radius_.assign(num_links_, 0.0);
    links_with_spheres_.clear();
    for (int l = 0; l < num_links_; ++l) {
      const int b = link_begin_[l], e = link_begin_[l + 1];
      if (b == e) continue;
      links_with_spheres_.push_back(l);
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (int i = b; i < e; ++i) centroid += local_center_[i];
      centroid /= (e - b);
      double r = 0.0;
      for (int i = b; i < e; ++i) r = std::max(r, (local_center_[i] - centroid).norm() + radius_[i]);
      bound_local_center_[l] = centroid;
      bound_radius_[l] = r;
    }
    self_pairs_.clear();
    for (std::size_t i = 0; i < links_with_spheres_.size(); ++i)
      for (std::size_t j = i + 1; j < links_with_spheres_.size(); ++j)
        if (!robot_.self_collision_excluded(links_with_spheres_[i], links_with_spheres_[j]))
          self_pairs_.emplace_back(links_with_spheres_[i], links_with_spheres_[j]);
    for (auto& entry : clouds_) entry.allowed.resize(num_links_, 0);
    for (auto& entry : clouds_) entry.overlap.resize(num_links_, 0.0);
    for (auto& entry : boxes_) entry.allowed.resize(num_links_, 0);
    for (auto& entry : spheres_) entry.allowed.resize(num_links_, 0);
    for (auto& a : attached_) a.allowed.resize(num_links_, 0);
    estimate_lever_arms();
    resolve_held_allowances();
  }
  /// Sets the gap between the fingers, for robots that have one (robot::PandaArm).
  void set_finger_opening(double opening)
    requires requires(R& r) { r.set_finger_opening(opening); }
  {
    robot_.set_finger_opening(opening);
  }
  /// The link pairs checked for self-collision (a < b), after the robot's exclusions.
  const std::vector<std::pair<int, int>>& self_collision_pairs() const { return self_pairs_; }

  // ---- obstacles (names are unique across kinds; adding a name that exists replaces it) ---------------------
  /// A point cloud (3 x N, world frame), each point a sphere of the given radius. Empty clouds are free space.
  void add_cloud(const std::string& name, const Eigen::Matrix3Xd& world_points, double radius) {
    add_cloud(name, std::make_shared<const SphereCloud>(world_points, radius, settings_.cloud, "point cloud '" + name + "'"));
  }
  /// A cloud built before (world frame), shared rather than copied: scenes rebuilt for many plans over the same
  /// observation (plan_task) build each distance grid once. The cloud is immutable, so sharing it is thread-safe.
  void add_cloud(const std::string& name, std::shared_ptr<const SphereCloud> cloud) {
    if (!cloud) detail::fail("add_cloud: the cloud for '" + name + "' is null");
    erase_obstacle(name);
    clouds_.push_back({name, std::move(cloud), allowed_mask(name), overlap_mask(name)});
    resolve_held_allowances();
  }
  void add_box(const std::string& name, const Box& box) {
    require_box(box, "box '" + name + "'");
    erase_obstacle(name);
    boxes_.push_back({name, box, BoxQuery(box), allowed_mask(name)});
    resolve_held_allowances();
  }
  void add_box(const std::string& name, const se3::Pose& world_T_box, const Eigen::Vector3d& half_extents) {
    add_box(name, Box{world_T_box, half_extents});
  }
  void add_sphere(const std::string& name, const Eigen::Vector3d& center, double radius) {
    require_sphere(Sphere{center, radius}, "sphere '" + name + "'");
    erase_obstacle(name);
    spheres_.push_back({name, Sphere{center, radius}, allowed_mask(name)});
    rebuild_sphere_arrays();
    resolve_held_allowances();
  }
  /// Removes the obstacle of that name, of any kind; false when there was none.
  bool remove(const std::string& name) {
    if (!erase_obstacle(name)) return false;
    resolve_held_allowances();
    return true;
  }
  bool contains(const std::string& name) const {
    return find_named(clouds_, name) || find_named(boxes_, name) || find_named(spheres_, name);
  }
  std::vector<std::string> obstacle_names() const {
    std::vector<std::string> names;
    for (const auto& e : clouds_) names.push_back(e.name);
    for (const auto& e : boxes_) names.push_back(e.name);
    for (const auto& e : spheres_) names.push_back(e.name);
    return names;
  }
  /// The obstacle cloud of that name, or nullptr.
  const SphereCloud* cloud(const std::string& name) const {
    const auto* e = find_named(clouds_, name);
    return e ? e->cloud.get() : nullptr;
  }

  /// Lets robot `link` touch the obstacle `name` (e.g. the fingers and the object being grasped). Kept by name:
  /// it applies to an obstacle added later under that name, and to held objects of that name.
  void allow_contact(const std::string& name, int link, bool allowed = true) {
    require_link(link, "allow_contact link");
    if (allowed) allowed_[name].insert(link);
    else if (auto it = allowed_.find(name); it != allowed_.end()) it->second.erase(link);
    auto apply = [&](auto& entries) {
      for (auto& e : entries)
        if (e.name == name) e.allowed[link] = allowed ? 1 : 0;
    };
    apply(clouds_);
    apply(boxes_);
    apply(spheres_);
    rebuild_sphere_arrays();
    resolve_held_allowances();
  }
  /// Lets robot `link` overlap the obstacle cloud `name` by up to `depth` metres before it counts as a contact: the
  /// link's spheres are tested against that cloud with their radius less depth (what is left below zero comes off
  /// the cloud's point radius). For sensor noise (SkillSimulationSettings::noise_overlap_sigmas); kept by name like
  /// allow_contact; boxes and spheres, which carry no noise, are checked in full. depth 0 restores the full check.
  /// Throws InvalidArgument for a negative or non-finite depth or an unknown link.
  void set_link_overlap(const std::string& name, int link, double depth) {
    require_link(link, "set_link_overlap link");
    if (!std::isfinite(depth) || !(depth >= 0.0))
      detail::fail("set_link_overlap: depth for link " + std::to_string(link) + " against '" + name +
                   "' must be >= 0 and finite");
    if (depth > 0.0) link_overlap_[name][link] = depth;
    else if (auto it = link_overlap_.find(name); it != link_overlap_.end()) {
      it->second.erase(link);
      if (it->second.empty()) link_overlap_.erase(it);
    }
    for (auto& e : clouds_)
      if (e.name == name) e.overlap[static_cast<std::size_t>(link)] = depth;
  }
  /// The overlap set_link_overlap allows between robot `link` and the cloud `name` (0 when none was set).
  double link_overlap(const std::string& name, int link) const {
    const auto it = link_overlap_.find(name);
    if (it == link_overlap_.end()) return 0.0;
    const auto l = it->second.find(link);
    return l == it->second.end() ? 0.0 : l->second;
  }
  bool contact_allowed(const std::string& name, int link) const {
    const auto it = allowed_.find(name);
    return it != allowed_.end() && it->second.count(link) > 0;
  }

  // ---- held objects ---------------------------------------------------------------------------------------
  /// Attaches a held object: its points (3 x N in the object frame, each a sphere of `radius`) move rigidly with
  /// `link` at link_T_object. It is checked against every obstacle and every robot link except `link`, the links in
  /// allowed_links (e.g. the fingers) and the links allowed by allow_contact(name, link). Replaces a held object of
  /// the same name.
  void attach(const std::string& name, const Eigen::Matrix3Xd& object_points, double radius, int link,
              const se3::Pose& link_T_object, const std::vector<int>& allowed_links = {}) {
    Attachment a = make_attachment(name, object_points, radius, link, link_T_object, allowed_links);
    detach(name);
    attached_.push_back(std::move(a));
    resolve_held_allowances();
  }
  /// The grasp step: removes the obstacle cloud `name` from the world and attaches it to `link`, where the robot
  /// is at configuration q (the cloud keeps its points and radius; the object frame is the link frame).
  /// Throws InvalidArgument, leaving the scene as it was, for an unknown cloud or link or a bad configuration.
  void attach_cloud(const std::string& name, const Configuration& q, int link, const std::vector<int>& allowed_links = {}) {
    const auto* e = find_named(clouds_, name);
    if (!e) detail::fail("attach_cloud: no obstacle cloud named '" + name + "'");
    require_link(link, "attach_cloud link");
    require_configuration(q, "attach_cloud configuration");
    const se3::Pose link_T_world = se3::inverse(link_pose(q, link));
    Attachment a = make_attachment(name, link_T_world * e->cloud->points(), e->cloud->radius(), link,
                                   se3::Pose::Identity(), allowed_links);
    erase_obstacle(name);  // nothing below throws (but for memory)
    detach(name);
    attached_.push_back(std::move(a));
    resolve_held_allowances();
  }
  /// Drops a held object (it leaves the scene); false when nothing of that name was held.
  bool detach(const std::string& name) { return erase_named(attached_, name); }
  /// The release step: detaches `name` and adds it back as an obstacle cloud where it is at configuration q.
  /// Throws InvalidArgument, leaving the scene as it was, when nothing of that name is held or q is bad.
  void detach_to_world(const std::string& name, const Configuration& q) {
    const auto it = std::find_if(attached_.begin(), attached_.end(), [&](const auto& a) { return a.name == name; });
    if (it == attached_.end()) detail::fail("detach_to_world: nothing named '" + name + "' is held");
    require_configuration(q, "detach_to_world configuration");
    const Eigen::Matrix3Xd world_points = (link_pose(q, it->link) * it->link_T_object) * it->object_points;
    auto cloud = std::make_shared<const SphereCloud>(world_points, it->radius, settings_.cloud, "point cloud '" + name + "'");
    attached_.erase(it);
    add_cloud(name, std::move(cloud));
  }
  bool holds(const std::string& name) const { return find_named(attached_, name) != nullptr; }
  /// Number of spheres covering the held object (its per-check cost).
  std::size_t attached_sphere_count(const std::string& name) const {
    const auto* a = find_named(attached_, name);
    return a ? a->cover_radius.size() : 0;
  }

  // ---- queries (collision::ValidityChecker) -----------------------------------------------------------------
  bool valid(const Configuration& q) const { return !check<false>(q, nullptr); }

  bool motion_valid(const Configuration& a, const Configuration& b, double resolution) const {
    std::uint64_t states = 0;
    return motion_valid(a, b, resolution, states);
  }
  bool motion_valid(const Configuration& a, const Configuration& b, double resolution, std::uint64_t& states) const {
    require_size(a, "motion_valid start");
    require_size(b, "motion_valid end");
    if (!(resolution > 0.0)) detail::fail("motion_valid resolution must be positive");
    const double step = sphere_step_resolution(a, b, resolution);
    if (settings_.certify_motions) return certified_motion_valid(a, b, step, states);
    return motion_valid_by_bisection(a, b, step, [this](const Configuration& q) { return valid(q); }, states);
  }

  /// The joint-space step used for the motion a -> b: the given resolution, made finer where needed so that
  /// sum_i |b_i - a_i| lever_i / n <= max_sphere_step (lever_i bounds how fast joint i moves any sphere, m/rad).
  double effective_resolution(const Configuration& a, const Configuration& b, double resolution) const {
    require_size(a, "effective_resolution start");
    require_size(b, "effective_resolution end");
    return sphere_step_resolution(a, b, resolution);
  }
  /// Per-joint bound on sphere speed, metres per radian (estimated at construction; see refresh_robot).
  const Configuration& lever_arms() const { return lever_; }

 private:
  /// effective_resolution for configurations whose sizes were checked.
  double sphere_step_resolution(const Configuration& a, const Configuration& b, double resolution) const {
    if (!(settings_.max_sphere_step > 0.0)) return resolution;
    const Configuration delta = b - a;
    const double sweep = delta.cwiseAbs().dot(lever_);
    const double length = delta.norm();
    if (!(sweep > 0.0) || !(length > 0.0)) return resolution;
    return std::min(resolution, length * settings_.max_sphere_step / sweep);
  }

 public:
  /// The first contact found at q (the reason q is invalid), or nothing when q is valid.
  std::optional<Contact> first_contact(const Configuration& q) const {
    Contact c;
    if (check<true>(q, &c)) return c;
    return std::nullopt;
  }

  /// world_T_link at q (forward kinematics of one link).
  se3::Pose link_pose(const Configuration& q, int link) const {
    require_size(q, "link_pose configuration");
    require_link(link, "link_pose link");
    auto& ws = workspace();
    ws.link_poses.resize(num_links_);
    robot_.link_poses(q, ws.link_poses);
    return ws.link_poses[link];
  }

 private:
  struct CloudEntry {
    std::string name;
    std::shared_ptr<const SphereCloud> cloud;  ///< shared between copies of the scene: never changed once built
    std::vector<char> allowed;  ///< per robot link: contact allowed
    std::vector<double> overlap;  ///< per robot link: the overlap set_link_overlap allows (m)
  };
  struct BoxEntry {
    std::string name;
    Box box;
    BoxQuery query;
    std::vector<char> allowed;
  };
  struct SphereEntry {
    std::string name;
    Sphere sphere;
    std::vector<char> allowed;
  };
  struct Attachment {
    std::string name;
    int link = 0;
    se3::Pose link_T_object = se3::Pose::Identity();
    Eigen::Matrix3Xd object_points;
    double radius = 0.0;
    std::vector<char> allowed;                  ///< robot links it may touch (its own, attach's allowed_links)
    std::vector<Eigen::Vector3d> cover_center;  ///< link frame
    std::vector<double> cover_radius;
    Eigen::Vector3d bound_center = Eigen::Vector3d::Zero();  ///< link frame
    double bound_radius = 0.0;
    // The allowances by name resolved to indices (resolve_held_allowances, after every change of the scene), so
    // that a check reads no map: per robot link, allowed by `allowed` or allow_contact; per obstacle of each kind
    // (in the order of spheres_, boxes_, clouds_), the overlap set_held_overlap allows (m), or < 0 where
    // allow_held_contact lets it touch.
    std::vector<char> link_allowed;
    std::vector<double> sphere_overlap, box_overlap, cloud_overlap;
    /// How much faster than the robot's spheres its cover spheres (and bound centre) can move, metres per radian
    /// of any joint: the farthest of them from the nearest sphere centre of its link (+inf for a link without
    /// spheres: its motion checks are then not certified).
    double lever_extension = 0.0;
  };
  struct Workspace {
    std::vector<se3::Pose> link_poses;
    std::vector<LinkFrame> frames;
    std::vector<Eigen::Vector3d> centers;         ///< robot sphere centres, world frame (valid where ready)
    std::vector<char> centers_ready;              ///< per link: centres computed for this configuration
    std::vector<Eigen::Vector3d> bound_centers;   ///< link bound centres, world frame
    std::vector<Eigen::Vector3d> attached_centers;  ///< cover sphere centres of the held object checked, world frame
    std::vector<char> certified;                  ///< certified_motion_valid: per state, known valid
    std::vector<double> link_step, pair_step, held_step, held_link_step;  ///< edge_steps of the motion certified
  };
  /// A held object, validated (throws InvalidArgument naming what is wrong) and covered, not yet in the scene.
  Attachment make_attachment(const std::string& name, const Eigen::Matrix3Xd& object_points, double radius, int link,
                             const se3::Pose& link_T_object, const std::vector<int>& allowed_links) const {
    require_link(link, "attach link");
    se3::require_pose(link_T_object, "attach link_T_object");
    if (!std::isfinite(radius) || !(radius > 0.0)) detail::fail("held object '" + name + "': radius must be positive");
    for (Eigen::Index i = 0; i < object_points.cols(); ++i)
      if (!object_points.col(i).allFinite())
        detail::fail("held object '" + name + "': point " + std::to_string(i) + " contains NaN or infinite values");
    for (int l : allowed_links) require_link(l, "attach allowed link");
    Attachment a;
    a.name = name;
    a.link = link;
    a.link_T_object = link_T_object;
    a.object_points = object_points;
    a.radius = radius;
    a.allowed.assign(num_links_, 0);
    a.allowed[link] = 1;
    for (int l : allowed_links) a.allowed[l] = 1;
    cover_with_spheres(a);
    return a;
  }

  static Workspace& workspace() {
    thread_local Workspace ws;
    return ws;
  }

  template <class Entry>
  static const Entry* find_named(const std::vector<Entry>& v, const std::string& name) {
    for (const auto& e : v)
      if (e.name == name) return &e;
    return nullptr;
  }
  template <class Entry>
  static bool erase_named(std::vector<Entry>& v, const std::string& name) {
    const auto it = std::find_if(v.begin(), v.end(), [&](const Entry& e) { return e.name == name; });
    if (it == v.end()) return false;
    v.erase(it);
    return true;
  }
  /// remove() without resolve_held_allowances(), for the modifiers that resolve once when they are done.
  bool erase_obstacle(const std::string& name) {
    if (erase_named(clouds_, name) || erase_named(boxes_, name)) return true;
    if (!erase_named(spheres_, name)) return false;
    rebuild_sphere_arrays();
    return true;
  }
  std::vector<double> overlap_mask(const std::string& name) const {
    std::vector<double> mask(num_links_, 0.0);
    if (const auto it = link_overlap_.find(name); it != link_overlap_.end())
      for (const auto& [l, depth] : it->second)
        if (l < num_links_) mask[l] = depth;
    return mask;
  }
  std::vector<char> allowed_mask(const std::string& name) const {
    std::vector<char> mask(num_links_, 0);
    if (const auto it = allowed_.find(name); it != allowed_.end())
      for (int l : it->second)
        if (l < num_links_) mask[l] = 1;
    return mask;
  }
  void require_size(const Configuration& q, const char* what) const {
    if (q.size() != robot_.dof())
      detail::fail(std::string(what) + " has " + std::to_string(q.size()) + " joints, the robot has " +
                   std::to_string(robot_.dof()));
  }
  /// The right size and finite (limits are not required: a held object may be released anywhere the arm is).
  void require_configuration(const Configuration& q, const char* what) const {
    require_size(q, what);
    if (!q.allFinite()) detail::fail(std::string(what) + " contains NaN or infinite values");
  }
  void require_link(int link, const char* what) const {
    if (link < 0 || link >= num_links_)
      detail::fail(std::string(what) + " = " + std::to_string(link) + " is not a link of the robot (0.." +
                   std::to_string(num_links_ - 1) + ")");
  }

  /// lever_i = 1.5 * max over 256 seeded random configurations of max_s |d c_s / d q_i| (finite differences),
  /// the most any sphere centre moves per radian of joint i. Robot-agnostic; the factor covers unsampled poses.
  /// The same per link (link_lever_, its own spheres), and whether joint i moves the link's frame at all
  /// (link_moves_: a joint can turn a link whose sphere centres all lie on its axis). For the per-link rows a robot
  /// with a finger opening is also sampled at both ends of its range (128 samples each): a finger's distance to any
  /// joint axis is convex in the opening, so they hold whatever opening is set later. lever_, which sets the sphere
  /// step, stays the current opening's (so that the discretization of every motion is unchanged).
  void estimate_lever_arms() {
    const int dof = robot_.dof();
    lever_ = Configuration::Zero(dof);
    link_lever_.assign(static_cast<std::size_t>(num_links_) * dof, 0.0);
    link_moves_.assign(static_cast<std::size_t>(num_links_) * dof, 0);
    Rng rng(0x5eed);
    sample_lever_arms(robot_, 256, rng, true);
    if constexpr (requires(R& r) { r.set_finger_opening(R::kMaxFingerOpening); }) {
      for (const double opening : {0.0, R::kMaxFingerOpening}) {
        R probe = robot_;
        probe.set_finger_opening(opening);
        sample_lever_arms(probe, 128, rng, false);
      }
    }
    lever_ *= 1.5;
    for (double& v : link_lever_) v *= 1.5;
  }

  /// estimate_lever_arms' maxima over `samples` random configurations of `robot` (of lever_ too with `global`).
  void sample_lever_arms(const R& robot, int samples, Rng& rng, bool global) {
    const int dof = robot.dof();
    std::vector<se3::Pose> poses(num_links_), moved(num_links_);
    constexpr double kStep = 1e-4;
    for (int sample = 0; sample < samples; ++sample) {
      const Configuration q = robot.random_configuration(rng);
      robot.link_poses(q, poses);
      for (int j = 0; j < dof; ++j) {
        Configuration qj = q;
        qj[j] += (qj[j] + kStep <= robot.upper_limits()[j]) ? kStep : -kStep;
        robot.link_poses(qj, moved);
        for (int l : links_with_spheres_) {
          const std::size_t row = static_cast<std::size_t>(l) * dof + j;
          double& speed = link_lever_[row];
          for (int i = link_begin_[l]; i < link_begin_[l + 1]; ++i)
            speed = std::max(speed, (moved[l] * local_center_[i] - poses[l] * local_center_[i]).norm() / kStep);
          if (global) lever_[j] = std::max(lever_[j], speed);
          if ((moved[l].matrix() - poses[l].matrix()).cwiseAbs().maxCoeff() > 0.0) link_moves_[row] = 1;
        }
      }
    }
  }

  /// Conservative cover of a held cloud: one sphere per occupied voxel, centred at the mean of its points, with a
  /// radius reaching its farthest point sphere. Every point sphere lies inside a cover sphere.
  void cover_with_spheres(Attachment& a) const {
    const double v = settings_.attached_voxel_size;
    std::map<std::tuple<long, long, long>, std::vector<Eigen::Index>> voxels;
    for (Eigen::Index i = 0; i < a.object_points.cols(); ++i) {
      const Eigen::Vector3d& p = a.object_points.col(i);
      voxels[{static_cast<long>(std::floor(p.x() / v)), static_cast<long>(std::floor(p.y() / v)),
              static_cast<long>(std::floor(p.z() / v))}]
          .push_back(i);
    }
    a.cover_center.clear();
    a.cover_radius.clear();
    for (const auto& [key, members] : voxels) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (auto i : members) mean += a.object_points.col(i);
      mean /= static_cast<double>(members.size());
      double r = 0.0;
      for (auto i : members) r = std::max(r, (a.object_points.col(i) - mean).norm());
      a.cover_center.push_back(a.link_T_object * mean);
      a.cover_radius.push_back(r + a.radius);
    }
    if (a.cover_center.empty()) return;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& c : a.cover_center) centroid += c;
    centroid /= static_cast<double>(a.cover_center.size());
    double r = 0.0;
    for (std::size_t i = 0; i < a.cover_center.size(); ++i)
      r = std::max(r, (a.cover_center[i] - centroid).norm() + a.cover_radius[i]);
    a.bound_center = centroid;
    a.bound_radius = r;
  }

  /// The robot sphere (c, r) of `link` against one obstacle cloud, less the overlap allowed for that link.
  static bool cloud_hit(const CloudEntry& e, const Eigen::Vector3d& c, double r, int link) {
    const double query_radius = r - e.overlap[static_cast<std::size_t>(link)];
    return query_radius + e.cloud->radius() > 0.0 && e.cloud->collides(c, query_radius);
  }
  /// Does robot sphere (c, r) on `link` meet an obstacle not allowed for that link? With kReport, names it.
  template <bool kReport>
  bool sphere_hits_obstacles(const Eigen::Vector3d& c, double r, int link, std::string* obstacle) const {
    if (const int k = first_sphere_hit(c, r, link); k >= 0) {
      if constexpr (kReport) *obstacle = spheres_[k].name;
      return true;
    }
    for (const auto& e : boxes_) {
      if (e.allowed[link]) continue;
      if (e.query.intersects_sphere(c, r)) {
        if constexpr (kReport) *obstacle = e.name;
        return true;
      }
    }
    for (const auto& e : clouds_) {
      if (e.allowed[link]) continue;
      if (cloud_hit(e, c, r, link)) {
        if constexpr (kReport) *obstacle = e.name;
        return true;
      }
    }
    return false;
  }

  /// Obstacle spheres as padded structure-of-arrays, so that one robot sphere is tested against four at a time.
  void rebuild_sphere_arrays() {
    const std::size_t n = spheres_.size(), padded = (n + 3) / 4 * 4;
    osx_.assign(padded, 1e30);  // padding: far away, radius 0, never hit
    osy_.assign(padded, 1e30);
    osz_.assign(padded, 1e30);
    osr_.assign(padded, 0.0);
    spheres_allowed_ = false;
    for (std::size_t i = 0; i < n; ++i) {
      osx_[i] = spheres_[i].sphere.center.x();
      osy_[i] = spheres_[i].sphere.center.y();
      osz_[i] = spheres_[i].sphere.center.z();
      osr_[i] = spheres_[i].sphere.radius;
      for (char a : spheres_[i].allowed) spheres_allowed_ = spheres_allowed_ || a;
    }
  }
  /// Writes the indices of the obstacle spheres meeting (c, r) that `link` may not touch; returns their number.
  int gather_sphere_candidates(const Eigen::Vector3d& c, double r, int link, int* out) const {
    int count = 0;
    const std::size_t n = osr_.size();
    for (std::size_t i = 0; i < n; i += 4) {
      unsigned hit = 0;
      for (std::size_t j = 0; j < 4; ++j) {
        const double dx = osx_[i + j] - c.x(), dy = osy_[i + j] - c.y(), dz = osz_[i + j] - c.z();
        const double reach = r + osr_[i + j];
        hit |= static_cast<unsigned>(dx * dx + dy * dy + dz * dz <= reach * reach) << j;
      }
      for (std::size_t j = 0; hit && j < 4; ++j)
        if ((hit >> j) & 1u) {
          const std::size_t k = i + j;
          if (!spheres_allowed_ || !spheres_[k].allowed[link]) out[count++] = static_cast<int>(k);
        }
    }
    return count;
  }

  /// Index of an obstacle sphere meeting (c, r) that `link` may not touch (link < 0: none allowed), or -1.
  int first_sphere_hit(const Eigen::Vector3d& c, double r, int link) const {
    const std::size_t n = osr_.size();
    const double* xs = osx_.data();
    const double* ys = osy_.data();
    const double* zs = osz_.data();
    const double* rs = osr_.data();
    for (std::size_t i = 0; i < n; i += 4) {
      unsigned hit = 0;
      for (std::size_t j = 0; j < 4; ++j) {
        const double dx = xs[i + j] - c.x(), dy = ys[i + j] - c.y(), dz = zs[i + j] - c.z();
        const double reach = r + rs[i + j];
        hit |= static_cast<unsigned>(dx * dx + dy * dy + dz * dz <= reach * reach) << j;
      }
      if (!hit) continue;
      for (std::size_t j = 0; j < 4; ++j)
        if ((hit >> j) & 1u) {
          const std::size_t k = i + j;
          if (!spheres_allowed_ || link < 0 || !spheres_[k].allowed[link]) return static_cast<int>(k);
        }
    }
    return -1;
  }

  /// Link-level prefilter: true when the link's bound sphere surely clears every obstacle not allowed for it.
  bool bound_clear(const Eigen::Vector3d& c, double r, int link) const {
    if (first_sphere_hit(c, r, link) >= 0) return false;
    for (const auto& e : boxes_) {
      if (e.allowed[link]) continue;
      if (e.query.intersects_sphere(c, r)) return false;
    }
    for (const auto& e : clouds_) {
      if (e.allowed[link]) continue;
      if (!e.cloud->surely_free(c, r)) return false;
    }
    return true;
  }

  /// motion_valid_by_bisection's states in its order, skipping those within a checked state's certified radius
  /// (certified_radius): the same verdict from fewer checks where the motion passes through open space.
  bool certified_motion_valid(const Configuration& a, const Configuration& b, double resolution,
                              std::uint64_t& states) const {
    const auto plain = [this](const Configuration& q) { return valid(q); };
    const Configuration delta = b - a;
    const double steps = std::ceil(delta.norm() / resolution);
    // A long discretization (or a NaN one) keeps no per-state record, and a start outside the joint limits
    // would put certified states outside them too (the limits are convex: from a start inside, no state leaves
    // them that b does not): the plain check decides.
    constexpr double kMaxCertifiedSteps = 1 << 20;
    const bool start_inside = (a.array() >= robot_.lower_limits().array()).all() &&
                              (a.array() <= robot_.upper_limits().array()).all();
    if (!(steps <= kMaxCertifiedSteps) || steps <= 1.0 || !start_inside)
      return motion_valid_by_bisection(a, b, resolution, plain, states);
    const auto n = static_cast<std::uint64_t>(steps);
    auto& ws = workspace();
    if (!edge_steps(delta / static_cast<double>(n), ws)) return motion_valid_by_bisection(a, b, resolution, plain, states);
    ws.certified.assign(n + 1, 0);
    // After a valid check of state k (the workspace holds its frames), marks the states its radius covers; a
    // radius beyond `stride` steps would reach no state left unvisited. At strides 1 and 2 there is too little
    // left to cover to pay for computing it (at stride 1, nothing; measured on the motion suite and the cage).
    constexpr std::uint64_t kMinCertifiedStride = 2;
    const auto certify = [&](std::uint64_t k, std::uint64_t stride) {
      const double radius = std::floor(certified_radius(ws, static_cast<double>(stride)) * (1.0 - 1e-9));
      if (!(radius >= 1.0)) return;
      const auto r = static_cast<std::uint64_t>(std::min(radius, static_cast<double>(n)));
      const std::uint64_t first = k > r ? k - r : 0, last = std::min(n, k + r);
      std::fill(ws.certified.begin() + static_cast<std::ptrdiff_t>(first),
                ws.certified.begin() + static_cast<std::ptrdiff_t>(last) + 1, char{1});
    };
    ++states;
    if (check<false>(b, nullptr)) return false;
    certify(n, n);
    std::uint64_t stride = 1;
    while (stride * 2 < n) stride *= 2;
    Configuration q = a;
    for (; stride >= 1; stride /= 2) {
      for (std::uint64_t k = stride; k < n; k += 2 * stride) {
        if (ws.certified[k]) continue;
        q = a + (static_cast<double>(k) / static_cast<double>(n)) * delta;
        ++states;
        if (check<false>(q, nullptr)) return false;
        if (stride > kMinCertifiedStride) certify(k, stride);
      }
    }
    return true;
  }

  /// How much each robot link's spheres, each self pair's distances and each held object's cover spheres
  /// (against obstacles, and against each link) can move over one step `step` of a motion, by the link lever arms
  /// (Workspace::link_step, pair_step, held_step, held_link_step). A distance between points on two links changes
  /// with joint i not at all when i moves both (it moves them rigidly), else at most as fast as i moves the one it
  /// moves. False when a held object's link has no spheres (no bound: the motion is not certified).
  bool edge_steps(const Configuration& step, Workspace& ws) const {
    const int dof = robot_.dof();
    const Configuration magnitude = step.cwiseAbs();
    const auto lever = [&](int link, int joint) { return link_lever_[static_cast<std::size_t>(link) * dof + joint]; };
    const auto moves = [&](int link, int joint) { return link_moves_[static_cast<std::size_t>(link) * dof + joint] != 0; };
    const auto relative_step = [&](int a, int b, double b_extension) {
      double sum = 0.0;
      for (int j = 0; j < dof; ++j) {
        const bool moves_a = moves(a, j), moves_b = moves(b, j);
        if (moves_a == moves_b) continue;  // both rigidly, or neither
        sum += magnitude[j] * (moves_b ? lever(b, j) + b_extension : lever(a, j));
      }
      return sum;
    };
    ws.link_step.assign(num_links_, 0.0);
    for (int l : links_with_spheres_)
      ws.link_step[l] = magnitude.dot(Eigen::Map<const Configuration>(&link_lever_[static_cast<std::size_t>(l) * dof], dof));
    ws.pair_step.resize(self_pairs_.size());
    for (std::size_t p = 0; p < self_pairs_.size(); ++p)
      ws.pair_step[p] = relative_step(self_pairs_[p].first, self_pairs_[p].second, 0.0);
    ws.held_step.resize(attached_.size());
    ws.held_link_step.assign(attached_.size() * static_cast<std::size_t>(num_links_), 0.0);
    for (std::size_t h = 0; h < attached_.size(); ++h) {
      const Attachment& held = attached_[h];
      if (!std::isfinite(held.lever_extension)) return false;
      double moving = 0.0;  // the joints that move the held link
      for (int j = 0; j < dof; ++j) moving += moves(held.link, j) ? magnitude[j] : 0.0;
      ws.held_step[h] = ws.link_step[held.link] + held.lever_extension * moving;
      for (int l : links_with_spheres_)
        ws.held_link_step[h * static_cast<std::size_t>(num_links_) + l] = relative_step(l, held.link, held.lever_extension);
    }
    return true;
  }

  /// At the configuration whose valid check just filled the workspace: a number of steps m (each as edge_steps
  /// measured it) such that no state fewer than m steps away along the motion can fail the check. Each margin
  /// (a lower bound on a distance less the radii, link bounds first and spheres only where a bound is not
  /// enough) is divided by how fast it can shrink per step. Stops at `enough` steps, and at 0 as soon as a margin
  /// allows less than one step.
  double certified_radius(Workspace& ws, double enough) const {
    const double pad = settings_.clearance;
    double best = enough;
    NearObstacles near;
    for (auto it = links_with_spheres_.rbegin(); it != links_with_spheres_.rend(); ++it) {
      const int l = *it;
      const double step = ws.link_step[l];
      if (!(step > 0.0)) continue;  // the link does not move along this motion
      if (!bound_near(ws.bound_centers[l], bound_radius_[l] + pad, l, nullptr, best * step, near)) continue;
      ensure_link_centers(ws, l);
      for (int i = link_begin_[l]; i < link_begin_[l + 1]; ++i) {
        best = std::min(best, near_margin(ws.centers[i], radius_[i] + pad, l, nullptr, best * step, near) / step);
        if (best < 1.0) return 0.0;
      }
    }
    if (settings_.self_collision) {
      for (std::size_t p = 0; p < self_pairs_.size(); ++p) {
        const double step = ws.pair_step[p];
        if (!(step > 0.0)) continue;
        const auto [la, lb] = self_pairs_[p];
        const double apart = best * step + bound_radius_[la] + bound_radius_[lb];
        if ((ws.bound_centers[la] - ws.bound_centers[lb]).squaredNorm() >= apart * apart) continue;
        ensure_link_centers(ws, la);
        for (int i = link_begin_[la]; i < link_begin_[la + 1]; ++i)
          best = steps_to_link(ws, ws.centers[i], radius_[i], lb, step, best);
        if (best < 1.0) return 0.0;
      }
    }
    for (std::size_t h = 0; h < attached_.size(); ++h) {
      best = std::min(best, held_radius(ws, h, best));
      if (best < 1.0) return 0.0;
    }
    return best;
  }

  /// certified_radius's share of one held object (moving `held_step` per step): its cover spheres against
  /// obstacles (bound first), its bound against the robot spheres it may not touch (link bounds first).
  double held_radius(Workspace& ws, std::size_t h, double enough) const {
    const Attachment& held = attached_[h];
    const double held_step = ws.held_step[h];
    const double pad = settings_.clearance;
    const Eigen::Matrix3d& Rl = ws.frames[held.link].R;
    const Eigen::Vector3d& tl = ws.frames[held.link].t;
    const Eigen::Vector3d bound_c = Rl * held.bound_center + tl;
    double best = enough;
    NearObstacles near;
    if (held_step > 0.0 &&
        bound_near(bound_c, held.bound_radius + pad, held.link, &held, best * held_step, near))
      for (std::size_t k = 0; k < held.cover_center.size(); ++k) {
        best = std::min(best, near_margin(Rl * held.cover_center[k] + tl, held.cover_radius[k] + pad, held.link, &held,
                                          best * held_step, near) / held_step);
        if (best < 1.0) return 0.0;
      }
    for (int l : links_with_spheres_) {
      const double step = ws.held_link_step[h * static_cast<std::size_t>(num_links_) + l];
      if (held.link_allowed[l] || !(step > 0.0)) continue;
      const double apart = best * step + held.bound_radius + bound_radius_[l];
      if ((bound_c - ws.bound_centers[l]).squaredNorm() >= apart * apart) continue;
      best = steps_to_link(ws, bound_c, held.bound_radius, l, step, best);
    }
    return best;
  }

  /// min(best, min over the spheres s of `link` of (|c - c_s| - r - r_s) / step): how many steps of `step` the
  /// sphere (c, r) stays clear of the link's spheres. Only spheres closer than `best` steps take a square root.
  double steps_to_link(Workspace& ws, const Eigen::Vector3d& c, double r, int link, double step, double best) const {
    ensure_link_centers(ws, link);
    for (int i = link_begin_[link]; i < link_begin_[link + 1]; ++i) {
      const double apart = best * step + r + radius_[i];  // closer than this lowers best
      const double d2 = (c - ws.centers[i]).squaredNorm();
      if (d2 < apart * apart) best = (std::sqrt(d2) - r - radius_[i]) / step;
    }
    return best;
  }

  /// The obstacles a bound came within `enough` of (certified_radius refines only against these), each with the
  /// overlap allowed against it.
  struct NearObstacles {
    enum class Kind : char { kSphere, kBox, kCloud };
    struct Entry {
      Kind kind;
      int index;
      double overlap;
    };
    static constexpr int kCapacity = 32;
    Entry entries[kCapacity];
    int count = 0;
    bool overflow = false;  ///< more than kCapacity: refine against every obstacle
  };

  /// The overlap the robot link (held == nullptr) or the held object may have with obstacle `index` of a kind,
  /// or < 0 where contact is allowed.
  double allowance(typename NearObstacles::Kind kind, std::size_t index, int link, const Attachment* held) const {
    using Kind = typename NearObstacles::Kind;
    if (held)
      return kind == Kind::kSphere ? held->sphere_overlap[index]
             : kind == Kind::kBox  ? held->box_overlap[index]
                                   : held->cloud_overlap[index];
    if (kind == Kind::kSphere) return spheres_allowed_ && spheres_[index].allowed[link] ? -1.0 : 0.0;
    if (kind == Kind::kBox) return boxes_[index].allowed[link] ? -1.0 : 0.0;
    return clouds_[index].allowed[link] ? -1.0 : clouds_[index].overlap[static_cast<std::size_t>(link)];
  }

  /// A lower bound on the distance from c to obstacle `index`, less r (less the overlap): the sphere (c, r)
  /// misses it while it moves less than this (as the check tests it: sphere_hits_obstacles,
  /// attached_hits_obstacles). Margins of at least `enough` are not refined (no grid read).
  double margin_to(typename NearObstacles::Kind kind, std::size_t index, const Eigen::Vector3d& c, double r,
                   double overlap, double enough) const {
    using Kind = typename NearObstacles::Kind;
    const double inf = std::numeric_limits<double>::infinity();
    const double shrunk = r - overlap;
    if (kind == Kind::kSphere) {
      const double reach = shrunk + spheres_[index].sphere.radius;
      return reach > 0.0 ? (c - spheres_[index].sphere.center).norm() - reach : inf;
    }
    if (kind == Kind::kBox) return boxes_[index].query.distance(c) - std::max(shrunk, 0.0);
    const double reach = shrunk + clouds_[index].cloud->radius();
    return reach > 0.0 ? clouds_[index].cloud->distance_lower_bound(c, reach + enough) - reach : inf;
  }

  /// margin_to(...) < enough, decided without a square root where it can be (most obstacles are far from most
  /// bounds).
  bool within(typename NearObstacles::Kind kind, std::size_t index, const Eigen::Vector3d& c, double r, double overlap,
              double enough) const {
    using Kind = typename NearObstacles::Kind;
    const double shrunk = r - overlap;
    if (kind == Kind::kSphere) {
      const double reach = shrunk + spheres_[index].sphere.radius;
      const double limit = reach + enough;
      return reach > 0.0 && (c - spheres_[index].sphere.center).squaredNorm() < limit * limit;
    }
    if (kind == Kind::kBox) return boxes_[index].query.intersects_sphere(c, std::max(shrunk, 0.0) + enough);
    const double reach = shrunk + clouds_[index].cloud->radius();
    return reach > 0.0 && clouds_[index].cloud->distance_lower_bound(c, reach + enough) < reach + enough;
  }

  /// Writes to `near` every obstacle the link (or held object) may not touch that is within `enough` of the
  /// sphere (c, r) by margin_to; true when there is one.
  bool bound_near(const Eigen::Vector3d& c, double r, int link, const Attachment* held, double enough,
                  NearObstacles& near) const {
    using Kind = typename NearObstacles::Kind;
    near.count = 0;
    near.overflow = false;
    const auto visit = [&](Kind kind, std::size_t count) {
      for (std::size_t k = 0; k < count; ++k) {
        const double overlap = allowance(kind, k, link, held);
        if (overlap < 0.0) continue;
        // A box's overlap is not taken at the bound: a sphere inside it whose radius the overlap exceeds is
        // tested as a point (radius clamped at 0), so the bound's shrunk radius would not cover it.
        if (!within(kind, k, c, r, kind == Kind::kBox ? 0.0 : overlap, enough)) continue;
        if (near.count == NearObstacles::kCapacity) near.overflow = true;
        else near.entries[near.count++] = {kind, static_cast<int>(k), overlap};
      }
    };
    visit(Kind::kSphere, spheres_.size());
    visit(Kind::kBox, boxes_.size());
    visit(Kind::kCloud, clouds_.size());
    return near.count > 0 || near.overflow;
  }

  /// min of margin_to over the obstacles in `near` (every obstacle when it overflowed), for a sphere (c, r)
  /// inside the bound that filled it.
  double near_margin(const Eigen::Vector3d& c, double r, int link, const Attachment* held, double enough,
                     const NearObstacles& near) const {
    double best = std::numeric_limits<double>::infinity();
    if (near.overflow) {
      using Kind = typename NearObstacles::Kind;
      const auto visit = [&](Kind kind, std::size_t count) {
        for (std::size_t k = 0; k < count; ++k)
          if (const double overlap = allowance(kind, k, link, held); overlap >= 0.0)
            best = std::min(best, margin_to(kind, k, c, r, overlap, enough));
      };
      visit(Kind::kSphere, spheres_.size());
      visit(Kind::kBox, boxes_.size());
      visit(Kind::kCloud, clouds_.size());
      return best;
    }
    for (int e = 0; e < near.count; ++e) {
      const auto& entry = near.entries[e];
      best = std::min(best, margin_to(entry.kind, static_cast<std::size_t>(entry.index), c, r, entry.overlap, enough));
    }
    return best;
  }

  /// Sphere centres are computed per link on first use: most links of a valid configuration never need them.
  void ensure_link_centers(Workspace& ws, int l) const {
    if (ws.centers_ready[l]) return;
    ws.centers_ready[l] = 1;
    const Eigen::Matrix3d& Rl = ws.frames[l].R;
    const Eigen::Vector3d& tl = ws.frames[l].t;
    for (int i = link_begin_[l]; i < link_begin_[l + 1]; ++i) ws.centers[i] = Rl * local_center_[i] + tl;
  }

  /// The whole check; returns true on the first contact found (written to *out when kReport).
  template <bool kReport>
  bool check(const Configuration& q, Contact* out) const {
    require_size(q, "configuration");
    const Configuration lo = robot_.lower_limits(), hi = robot_.upper_limits();
    if (!q.allFinite() || (q.array() < lo.array()).any() || (q.array() > hi.array()).any()) {
      if constexpr (kReport) out->kind = Contact::Kind::kJointLimits;
      return true;
    }
    auto& ws = workspace();
    ws.frames.resize(num_links_);
    ws.centers.resize(radius_.size());
    ws.bound_centers.resize(num_links_);
    LinkKinematics<R>::compute(robot_, q, ws.link_poses, ws.frames);
    ws.centers_ready.assign(num_links_, 0);
    for (int l : links_with_spheres_) ws.bound_centers[l] = ws.frames[l].R * bound_local_center_[l] + ws.frames[l].t;
    auto ensure_centers = [&](int l) { ensure_link_centers(ws, l); };
    const bool any_obstacle = !spheres_.empty() || !boxes_.empty() || !clouds_.empty();
    const double pad = settings_.clearance;  // grows every sphere tested against obstacles

    // Robot spheres against obstacles, distal links first (they meet obstacles most). Each link's bound picks
    // the obstacles worth testing (a few of the spheres, the boxes it touches, the clouds the grid cannot clear);
    // only those are tested against the link's spheres.
    if (any_obstacle) {
      constexpr std::size_t kMaxCandidates = 64;
      int sphere_candidates[kMaxCandidates];
      int box_candidates[kMaxCandidates];
      int cloud_candidates[kMaxCandidates];
      const bool gather = spheres_.size() <= kMaxCandidates && boxes_.size() <= kMaxCandidates &&
                          clouds_.size() <= kMaxCandidates;
      for (auto it = links_with_spheres_.rbegin(); it != links_with_spheres_.rend(); ++it) {
        const int l = *it;
        const Eigen::Vector3d& bc = ws.bound_centers[l];
        const double br = bound_radius_[l] + pad;
        if (!gather) {  // many obstacles: the plain path
          if (bound_clear(bc, br, l)) continue;
          ensure_centers(l);
          for (int i = link_begin_[l]; i < link_begin_[l + 1]; ++i) {
            std::string* name = nullptr;
            if constexpr (kReport) name = &out->obstacle;
            if (sphere_hits_obstacles<kReport>(ws.centers[i], radius_[i] + pad, l, name)) {
              if constexpr (kReport) {
                out->kind = Contact::Kind::kObstacle;
                out->link = l;
                out->sphere = original_index_[i];
              }
              return true;
            }
          }
          continue;
        }
        const int ns = gather_sphere_candidates(bc, br, l, sphere_candidates);
        int nb = 0, nc = 0;
        for (std::size_t k = 0; k < boxes_.size(); ++k)
          if (!boxes_[k].allowed[l] && boxes_[k].query.intersects_sphere(bc, br)) box_candidates[nb++] = static_cast<int>(k);
        for (std::size_t k = 0; k < clouds_.size(); ++k)
          if (!clouds_[k].allowed[l] && !clouds_[k].cloud->surely_free(bc, br)) cloud_candidates[nc++] = static_cast<int>(k);
        if (ns + nb + nc == 0) continue;
        ensure_centers(l);
        for (int i = link_begin_[l]; i < link_begin_[l + 1]; ++i) {
          const Eigen::Vector3d& c = ws.centers[i];
          const double r = radius_[i] + pad;
          const std::string* hit = nullptr;
          for (int j = 0; j < ns && !hit; ++j) {
            const int k = sphere_candidates[j];
            const double dx = osx_[k] - c.x(), dy = osy_[k] - c.y(), dz = osz_[k] - c.z(), reach = r + osr_[k];
            if (dx * dx + dy * dy + dz * dz <= reach * reach) hit = &spheres_[k].name;
          }
          for (int j = 0; j < nb && !hit; ++j)
            if (boxes_[box_candidates[j]].query.intersects_sphere(c, r)) hit = &boxes_[box_candidates[j]].name;
          for (int j = 0; j < nc && !hit; ++j)
            if (cloud_hit(clouds_[cloud_candidates[j]], c, r, l)) hit = &clouds_[cloud_candidates[j]].name;
          if (hit) {
            if constexpr (kReport) {
              out->kind = Contact::Kind::kObstacle;
              out->link = l;
              out->sphere = original_index_[i];
              out->obstacle = *hit;
            }
            return true;
          }
        }
      }
    }

    // Held objects against obstacles and against the robot links they may not touch.
    for (const auto& a : attached_) {
      const Eigen::Matrix3d& Rl = ws.frames[a.link].R;
      const Eigen::Vector3d& tl = ws.frames[a.link].t;
      const Eigen::Vector3d bound_c = Rl * a.bound_center + tl;
      // The cover spheres move to the world frame only when the bound meets something: mostly it does not.
      bool attached_ready = false;
      auto ensure_attached_centers = [&] {
        if (attached_ready) return;
        attached_ready = true;
        ws.attached_centers.resize(a.cover_center.size());
        for (std::size_t i = 0; i < a.cover_center.size(); ++i) ws.attached_centers[i] = Rl * a.cover_center[i] + tl;
      };
      const int own_link = a.link;
      if (any_obstacle && !bound_clear_attached(bound_c, a.bound_radius + pad, a)) {
        ensure_attached_centers();
        for (std::size_t i = 0; i < a.cover_center.size(); ++i) {
          std::string* name = nullptr;
          if constexpr (kReport) name = &out->obstacle;
          if (attached_hits_obstacles<kReport>(ws.attached_centers[i], a.cover_radius[i] + pad, a, name)) {
            if constexpr (kReport) {
              out->kind = Contact::Kind::kAttachedObstacle;
              out->link = own_link;
              out->sphere = static_cast<int>(i);
              out->attached = a.name;
            }
            return true;
          }
        }
      }
      for (int l : links_with_spheres_) {
        if (a.link_allowed[l]) continue;
        const double reach = a.bound_radius + bound_radius_[l];
        if ((bound_c - ws.bound_centers[l]).squaredNorm() > reach * reach) continue;
        ensure_centers(l);
        for (int i = link_begin_[l]; i < link_begin_[l + 1]; ++i) {
          const double reach_i = a.bound_radius + radius_[i];
          if ((bound_c - ws.centers[i]).squaredNorm() > reach_i * reach_i) continue;
          ensure_attached_centers();
          for (std::size_t k = 0; k < a.cover_center.size(); ++k) {
            const double r2 = a.cover_radius[k] + radius_[i];
            if ((ws.attached_centers[k] - ws.centers[i]).squaredNorm() <= r2 * r2) {
              if constexpr (kReport) {
                out->kind = Contact::Kind::kAttachedRobot;
                out->link = own_link;
                out->sphere = static_cast<int>(k);
                out->other_link = l;
                out->attached = a.name;
              }
              return true;
            }
          }
        }
      }
    }

    // Self-collision over the non-excluded link pairs, behind the pair of link bounds.
    if (settings_.self_collision) {
      for (const auto& [la, lb] : self_pairs_) {
        const double reach = bound_radius_[la] + bound_radius_[lb];
        if ((ws.bound_centers[la] - ws.bound_centers[lb]).squaredNorm() > reach * reach) continue;
        ensure_centers(la);
        ensure_centers(lb);
        for (int i = link_begin_[la]; i < link_begin_[la + 1]; ++i) {
          const double reach_i = radius_[i] + bound_radius_[lb];
          if ((ws.centers[i] - ws.bound_centers[lb]).squaredNorm() > reach_i * reach_i) continue;
          for (int j = link_begin_[lb]; j < link_begin_[lb + 1]; ++j) {
            const double rij = radius_[i] + radius_[j];
            if ((ws.centers[i] - ws.centers[j]).squaredNorm() <= rij * rij) {
              if constexpr (kReport) {
                out->kind = Contact::Kind::kSelf;
                out->link = la;
                out->sphere = original_index_[i];
                out->other_link = lb;
              }
              return true;
            }
          }
        }
      }
    }
    return false;
  }

  /// Resolves every held object's allowances by name (allow_contact, allow_held_contact, set_held_overlap) to
  /// the indices of today's links and obstacles. Every modifier that changes obstacles, held objects or
  /// allowances calls it last.
  void resolve_held_allowances() {
    for (auto& a : attached_) {
      a.link_allowed = allowed_mask(a.name);  // allow_contact by name, as for obstacles
      for (std::size_t l = 0; l < a.link_allowed.size(); ++l) a.link_allowed[l] |= a.allowed[l];
      auto fill = [&](const auto& entries, std::vector<double>& out) {
        out.resize(entries.size());
        for (std::size_t k = 0; k < entries.size(); ++k)
          out[k] = pair_allowed(a.name, entries[k].name) ? -1.0 : held_overlap(a.name, entries[k].name);
      };
      fill(spheres_, a.sphere_overlap);
      fill(boxes_, a.box_overlap);
      fill(clouds_, a.cloud_overlap);
      a.lever_extension = held_lever_extension(a);
    }
  }

  /// Attachment::lever_extension. A point p fixed to a link moves per radian of joint j at most as fast as any
  /// sphere centre s of that link plus |p - s| (|w_j x (p - s)| <= |p - s| for a unit axis w_j), so the link's
  /// lever arm for j plus min_s |p - s| bounds it.
  double held_lever_extension(const Attachment& a) const {
    if (a.link < 0 || a.link >= num_links_) return std::numeric_limits<double>::infinity();  // a robot changed under it
    const int b = link_begin_[a.link], e = link_begin_[a.link + 1];
    if (b == e) return std::numeric_limits<double>::infinity();
    auto extension = [&](const Eigen::Vector3d& p) {
      double nearest = std::numeric_limits<double>::infinity();
      for (int i = b; i < e; ++i) nearest = std::min(nearest, (p - local_center_[i]).norm());
      return nearest;
    };
    double most = extension(a.bound_center);
    for (const auto& c : a.cover_center) most = std::max(most, extension(c));
    return most;
  }

  /// The bound sphere (c, r) of a held object misses every obstacle it may not touch (overlaps ignored: the bound
  /// test stays conservative).
  bool bound_clear_attached(const Eigen::Vector3d& c, double r, const Attachment& held) const {
    for (std::size_t k = 0; k < spheres_.size(); ++k) {
      if (held.sphere_overlap[k] < 0.0) continue;
      const double reach = r + spheres_[k].sphere.radius;
      if ((c - spheres_[k].sphere.center).squaredNorm() <= reach * reach) return false;
    }
    for (std::size_t k = 0; k < boxes_.size(); ++k) {
      if (held.box_overlap[k] < 0.0) continue;
      if (boxes_[k].query.intersects_sphere(c, r)) return false;
    }
    for (std::size_t k = 0; k < clouds_.size(); ++k) {
      if (held.cloud_overlap[k] < 0.0) continue;
      if (!clouds_[k].cloud->surely_free(c, r)) return false;
    }
    return true;
  }

  /// One cover sphere (c, r) of a held object against the obstacles, less the overlap allowed for each.
  template <bool kReport>
  bool attached_hits_obstacles(const Eigen::Vector3d& c, double r, const Attachment& held, std::string* obstacle) const {
    for (std::size_t k = 0; k < spheres_.size(); ++k) {
      if (held.sphere_overlap[k] < 0.0) continue;
      const double reach = r + spheres_[k].sphere.radius - held.sphere_overlap[k];
      if (reach > 0.0 && (c - spheres_[k].sphere.center).squaredNorm() <= reach * reach) {
        if constexpr (kReport) *obstacle = spheres_[k].name;
        return true;
      }
    }
    for (std::size_t k = 0; k < boxes_.size(); ++k) {
      if (held.box_overlap[k] < 0.0) continue;
      if (boxes_[k].query.intersects_sphere(c, std::max(r - held.box_overlap[k], 0.0))) {
        if constexpr (kReport) *obstacle = boxes_[k].name;
        return true;
      }
    }
    for (std::size_t k = 0; k < clouds_.size(); ++k) {
      if (held.cloud_overlap[k] < 0.0) continue;
      const double query_radius = r - held.cloud_overlap[k];
      if (query_radius + clouds_[k].cloud->radius() > 0.0 && clouds_[k].cloud->collides(c, query_radius)) {
        if constexpr (kReport) *obstacle = clouds_[k].name;
        return true;
      }
    }
    return false;
  }

 public:
  /// Lets the held object `held` touch the obstacle `obstacle` (e.g. a mug resting on the support it is lifted
  /// from, or inserted against a shelf). Kept by name, like allow_contact.
  void allow_held_contact(const std::string& held, const std::string& obstacle, bool allowed = true) {
    if (allowed) held_allowed_.insert({held, obstacle});
    else held_allowed_.erase({held, obstacle});
    resolve_held_allowances();
  }

  /// Lets the held object `held` overlap the obstacle `obstacle` by up to `depth` metres before it counts as a
  /// contact: each of the held object's cover spheres is tested against that obstacle with its radius less depth
  /// (what is left below zero comes off the obstacle's own sphere or point radius; against a box the radius stops
  /// at 0). For sensor noise: two observed clouds of objects that do not touch overlap by what their noise adds
  /// (SkillSimulationSettings::noise_overlap_sigmas). depth 0 restores the full check; allow_held_contact ignores the pair.
  /// Throws InvalidArgument for a negative or non-finite depth.
  void set_held_overlap(const std::string& held, const std::string& obstacle, double depth) {
    if (!std::isfinite(depth) || !(depth >= 0.0))
      detail::fail("set_held_overlap: depth for '" + held + "' against '" + obstacle + "' must be >= 0 and finite");
    if (depth > 0.0) held_overlap_[{held, obstacle}] = depth;
    else held_overlap_.erase({held, obstacle});
    resolve_held_allowances();
  }
  /// The overlap set_held_overlap allows between `held` and `obstacle` (0 when none was set).
  double held_overlap(const std::string& held, const std::string& obstacle) const {
    if (held_overlap_.empty()) return 0.0;
    const auto it = held_overlap_.find({held, obstacle});
    return it == held_overlap_.end() ? 0.0 : it->second;
  }

 private:
  bool pair_allowed(const std::string& held, const std::string& obstacle) const {
    return !held_allowed_.empty() && held_allowed_.count({held, obstacle}) > 0;
  }

  R robot_;
  SceneSettings settings_;
  int num_links_ = 0;
  std::vector<int> link_begin_;
  std::vector<Eigen::Vector3d> local_center_;
  std::vector<double> radius_;
  std::vector<int> original_index_;
  std::vector<Eigen::Vector3d> bound_local_center_;
  std::vector<double> bound_radius_;
  std::vector<int> links_with_spheres_;
  std::vector<std::pair<int, int>> self_pairs_;
  Configuration lever_;
  std::vector<double> link_lever_;  ///< num_links x dof, row-major (estimate_lever_arms)
  std::vector<char> link_moves_;    ///< num_links x dof: joint moves the link's frame
  std::vector<CloudEntry> clouds_;
  std::vector<BoxEntry> boxes_;
  std::vector<SphereEntry> spheres_;
  std::vector<double> osx_, osy_, osz_, osr_;
  bool spheres_allowed_ = false;
  std::vector<Attachment> attached_;
  std::map<std::string, std::set<int>> allowed_;
  std::set<std::pair<std::string, std::string>> held_allowed_;
  std::map<std::pair<std::string, std::string>, double> held_overlap_;
  std::map<std::string, std::map<int, double>> link_overlap_;
};

}  // namespace nodtamp::collision
