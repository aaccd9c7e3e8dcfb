#pragma once
/// @file adapt.hpp
/// Algorithm 1 (ADAPT-TRAJ): a skill's feature trajectory Z becomes end-effector targets on a new object.
///
/// For each step t, T_z = NDF-OPTIMIZE(F, P_o, X_f, z_t) is where frame f would be relative to the object's
/// observed cloud (world frame), warm-started from step t - 1. Then, with G the scene graph of attachments:
/// - o is not attached (a grasp, f = ee):                 world_T_ee(t) = T_z
/// - o is attached to the hand, grasped at world_T_ee_grasp when the cloud was observed, and f is a fixture
///   standing at world_T_f:                               world_T_ee(t) = world_T_f * T_z^-1 * world_T_ee_grasp
///   (the object moves with the hand: world_T_o = world_T_ee * world_T_ee_grasp^-1 * world_T_o_observed, and
///   we ask world_T_o * o_T_f(t) = world_T_f).
/// Thread safety: reentrant; the field and shape are only read.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"
#include "nodtamp/skills/skill.hpp"

namespace nodtamp::policy {

/// The contact step of a skill: the first step whose gripper command differs from the one before (a grasp
/// closing, a release opening), else the last step.
inline std::size_t contact_index(const skills::Skill& skill) {
  for (std::size_t t = 1; t < skill.gripper.size(); ++t)
    if (std::abs(skill.gripper[t] - skill.gripper[t - 1]) > 0.5) return t;
  return skill.size() == 0 ? 0 : skill.size() - 1;
}

/// True when the skill lets go of its object at its contact step (the gripper opens there).
inline bool releases_at_contact(const skills::Skill& skill) {
  const std::size_t c = contact_index(skill);
  return c >= 1 && c < skill.gripper.size() && skill.gripper[c] > 0.5 && skill.gripper[c - 1] < 0.5;
}

/// The step whose object pose anchors an adaptation: the contact step for a grasp, and for a release the step
/// before it, the last one with the object still in the hand. A demonstration records the object where it came to
/// rest once released (after a drop of up to a few centimetres), and the hand pose at release must be paired with
/// the object pose while held: hand = world_T_f T_z^-1 world_T_ee_grasp holds only while the object is in the hand.
inline std::size_t anchor_index(const skills::Skill& skill) {
  const std::size_t c = contact_index(skill);
  return releases_at_contact(skill) ? c - 1 : c;
}

/// The scene-graph entry G[o] for an object held by the hand.
struct Attachment {
  Attachment() = default;
  /// Attachment{grasp} or Attachment{grasp, bottom_z} (a constructor, so that the optional height may be left out).
  explicit Attachment(const se3::Pose& world_T_ee_grasp_, std::optional<double> observed_bottom_z_ = std::nullopt)
      : world_T_ee_grasp(world_T_ee_grasp_), observed_bottom_z(observed_bottom_z_) {}
  se3::Pose world_T_ee_grasp = se3::Pose::Identity();  ///< hand pose when the object was grasped
  /// The grasp as adapted is world_T_ee_grasp * grasp_roll^-1: a parallel-jaw hand holds the same way turned half a
  /// turn about its approach axis, and the policy may execute the turned twin (see SkillSimulationSettings::use_hand_symmetry).
  /// Demonstrated hand poses relative to a fixture are then turned the same way.
  se3::Pose grasp_roll = se3::Pose::Identity();
  /// The demonstrated grasp of the skill that picked the object up (its object_T_ee at the contact step). With it a
  /// hand-anchored placement starts from the object pose that grasp implies, world_T_ee_grasp (object_T_ee_demo)^-1,
  /// so that a placement composes with a grasp from another demonstration (a rim grasp, then the cabinet's
  /// insertion). Without it the placement skill's own demonstrated grasp is assumed.
  std::optional<se3::Pose> object_T_ee_demo;
  /// The height (world z) of the bottom of the held object's cloud as observed before the grasp (see
  /// lowest_height); with it, placements of upright objects align the bottom with the demonstration's.
  std::optional<double> observed_bottom_z;
};

/// A robust lowest height of a cloud: the z below which `fraction` of its points lie (sensor noise and stray
/// points do not move it the way the minimum would).
inline double lowest_height(const descriptor::Points& cloud, double fraction = 0.02) {
  if (cloud.cols() == 0) detail::fail("lowest_height: empty cloud");
  std::vector<double> z;
  z.reserve(static_cast<std::size_t>(cloud.cols()));
  for (Eigen::Index i = 0; i < cloud.cols(); ++i) z.push_back(cloud(2, i));
  const std::size_t k = std::min(z.size() - 1, static_cast<std::size_t>(fraction * static_cast<double>(z.size())));
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(k), z.end());
  return z[k];
}

namespace detail_adapt {

/// An upright object's cloud as a cylinder: the vertical axis through the centroid, the bottom, the height and the
/// median radial distance of the points.
struct Cylinder {
  Eigen::Vector2d axis;
  double bottom = 0.0, height = 0.0, radius = 0.0;
};

inline Cylinder upright_cylinder(const descriptor::Points& cloud) {
  Cylinder c;
  c.axis = cloud.topRows<2>().rowwise().mean();
  c.bottom = cloud.row(2).minCoeff();
  c.height = std::max(cloud.row(2).maxCoeff() - c.bottom, 1e-3);
  std::vector<double> r(static_cast<std::size_t>(cloud.cols()));
  for (Eigen::Index i = 0; i < cloud.cols(); ++i) r[static_cast<std::size_t>(i)] = (cloud.col(i).head<2>() - c.axis).norm();
  std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
  c.radius = std::max(r[r.size() / 2], 1e-3);
  return c;
}

/// The demonstration's object cloud in the world frame of the demonstration.
inline descriptor::Points demonstrated_cloud(const skills::Skill& skill) {
  return descriptor::place_points(skill.world_T_object_demo, skill.object_cloud);
}

}  // namespace detail_adapt

/// The anchor frame's turn about an upright object's vertical axis, as demonstrated: a pose of frame f keeps its
/// origin and takes the demonstrated rotation turned about the vertical by the bearing of that origin about the
/// object's axis, R = Rz(bearing - bearing_demo) R_demo (as demonstrated_contact_starts orients its starts). Why: a
/// learned field can turn a handle grasp 30-40 degrees about the vertical, a turn its features barely tell apart,
/// and the held mug then swings into the cabinet (docs/neural.md); the demonstration says how the hand faced the
/// object's axis. Thread safety: const calls are safe from several threads.
class DemonstratedBearing {
 public:
  /// Throws InvalidArgument on a cloud (or the skill's) with fewer than 8 points or a skill with no steps.
  DemonstratedBearing(const skills::Skill& skill, const descriptor::Points& object_cloud) {
    if (skill.size() == 0) detail::fail("DemonstratedBearing: the skill has no steps");
    if (object_cloud.cols() < 8 || skill.object_cloud.cols() < 8)
      detail::fail("DemonstratedBearing: a cloud has fewer than 8 points");
    const se3::Pose world_T_frame_demo = skill.world_T_object_demo * skill.object_T_frame[anchor_index(skill)];
    const Eigen::Vector2d radial_demo =
        world_T_frame_demo.translation().head<2>() - detail_adapt::upright_cylinder(detail_adapt::demonstrated_cloud(skill)).axis;
    has_bearing_ = radial_demo.norm() >= kMinBearingRadius;  // a frame on the demonstrated axis has none
    bearing_demo_ = std::atan2(radial_demo.y(), radial_demo.x());
    world_R_frame_demo_ = world_T_frame_demo.linear();
    axis_ = detail_adapt::upright_cylinder(object_cloud).axis;
  }
  /// Origins this close to the axis (m) have no bearing.
  static constexpr double kMinBearingRadius = 1e-3;
  /// The pose with the demonstrated turn; unchanged when its origin (or the demonstrated one) lies within
  /// kMinBearingRadius of the axis, or is not finite.
  se3::Pose operator()(const se3::Pose& world_T_frame) const {
    const Eigen::Vector2d radial = world_T_frame.translation().head<2>() - axis_;
    if (!has_bearing_ || !(radial.norm() >= kMinBearingRadius)) return world_T_frame;
    const double turn = std::atan2(radial.y(), radial.x()) - bearing_demo_;
    return se3::make_pose(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix() * world_R_frame_demo_,
                          world_T_frame.translation());
  }

 private:
  Eigen::Vector2d axis_ = Eigen::Vector2d::Zero();
  bool has_bearing_ = false;
  double bearing_demo_ = 0.0;
  Eigen::Matrix3d world_R_frame_demo_ = Eigen::Matrix3d::Identity();
};

/// Where on an upright object a skill's anchor frame sat in the demonstration, found again on a new object's cloud:
/// the frame's origin in cylindrical coordinates about the object's vertical axis (through the cloud's centroid) -
/// height above the bottom as a fraction of the object's height, radial distance as a multiple of the cloud's median
/// radius - is matched against every observed point; the best-matching points, at least `separation` apart, each
/// give a start: the demonstrated frame turned about the vertical by the bearing between them, at the point.
/// Why: the handle grasp's basin is a few millimetres wide and random starts missed it on 9 to 12 of 40
/// MugInsertion seeds with 30 to 120 starts (docs/policy.md); its bearing is what the starts must find, and the
/// demonstration says at what height and how far out it lies.
struct ContactStartSettings {
  int count = 8;                ///< starts; 0 turns them off
  double separation = 0.01;     ///< m between the chosen points
  double height_scale = 0.1;    ///< the height fraction's mismatch that costs as much as ...
  double radius_scale = 0.2;    ///< ... this radial multiple's
};

/// The starts of ContactStartSettings for the anchor step of `skill` on `object_cloud` (world frame, the object
/// upright): poses of the skill's frame f, empty with count = 0. Throws InvalidArgument on a cloud with fewer than
/// 8 points or bad settings.
inline std::vector<se3::Pose> demonstrated_contact_starts(const skills::Skill& skill, const descriptor::Points& object_cloud,
                                                          const ContactStartSettings& settings = {}) {
  if (settings.count < 0) detail::fail("ContactStartSettings.count must be >= 0");
  if (!(settings.separation >= 0.0) || !std::isfinite(settings.separation) || !(settings.height_scale > 0.0) ||
      !std::isfinite(settings.height_scale) || !(settings.radius_scale > 0.0) || !std::isfinite(settings.radius_scale))
    detail::fail("ContactStartSettings: separation must be finite and >= 0, the scales finite and > 0");
  if (settings.count == 0 || skill.size() == 0) return {};
  if (object_cloud.cols() < 8 || skill.object_cloud.cols() < 8)
    detail::fail("demonstrated_contact_starts: a cloud has fewer than 8 points");
  using detail_adapt::upright_cylinder;
  const detail_adapt::Cylinder demo = upright_cylinder(detail_adapt::demonstrated_cloud(skill)), now = upright_cylinder(object_cloud);
  const se3::Pose world_T_frame_demo = skill.world_T_object_demo * skill.object_T_frame[anchor_index(skill)];
  const Eigen::Vector3d f = world_T_frame_demo.translation();
  const Eigen::Vector2d radial_demo = f.head<2>() - demo.axis;
  const double height_demo = (f.z() - demo.bottom) / demo.height, radius_demo = radial_demo.norm() / demo.radius;
  const double bearing_demo = std::atan2(radial_demo.y(), radial_demo.x());
  std::vector<std::pair<double, Eigen::Index>> scored;
  scored.reserve(static_cast<std::size_t>(object_cloud.cols()));
  for (Eigen::Index i = 0; i < object_cloud.cols(); ++i) {
    const Eigen::Vector3d p = object_cloud.col(i);
    const double dh = ((p.z() - now.bottom) / now.height - height_demo) / settings.height_scale;
    const double dr = ((p.head<2>() - now.axis).norm() / now.radius - radius_demo) / settings.radius_scale;
    scored.emplace_back(dh * dh + dr * dr, i);
  }
  std::sort(scored.begin(), scored.end());
  std::vector<se3::Pose> starts;
  std::vector<Eigen::Vector3d> chosen;
  for (const auto& [score, i] : scored) {
    if (static_cast<int>(starts.size()) >= settings.count) break;
    const Eigen::Vector3d p = object_cloud.col(i);
    if (std::any_of(chosen.begin(), chosen.end(), [&](const Eigen::Vector3d& q) { return (p - q).norm() < settings.separation; }))
      continue;
    chosen.push_back(p);
    const Eigen::Vector2d radial = p.head<2>() - now.axis;
    // A point on the axis has no bearing: keep the demonstrated one.
    const double turn = radial.norm() > 1e-9 ? std::atan2(radial.y(), radial.x()) - bearing_demo : 0.0;
    starts.push_back(se3::make_pose(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                        world_T_frame_demo.linear(),
                                    p));
  }
  return starts;
}

struct AdaptSettings {
  /// The contact step: cold, many random starts (it anchors the whole chain, so it gets more than the default).
  /// Every start is refined (no halving by coarse cost), duplicates of a basin once: the coarse stage's smooth
  /// features cannot see a handle, and on the handle grasp the true handle ranked in the pruned half on 5 of 40
  /// MugInsertion seeds (docs/policy.md).
  optimize::OptimizeSettings first_step = [] {
    optimize::OptimizeSettings s;
    s.num_starts = 30;
    s.refine_starts = 30;
    s.refine_separation = 0.004;
    s.use_local_feature_weights = true;  // a grasp is about local geometry (AnalyticField::local_feature_weights)
    return s;
  }();
  optimize::OptimizeSettings next_steps = [] {
    optimize::OptimizeSettings s;
    s.num_starts_with_warm = 0;  // warm start only: consecutive steps differ little
    s.max_iterations = 15;
    return s;
  }();
  /// Optimize every `stride`-th step (and the last); steps in between follow the demonstration rigidly relative to
  /// their nearest optimized neighbours. 1 optimizes every step, as the paper does.
  int stride = 1;
  /// Objects stand upright on a support in the demonstration and now (every task of the reference world): each
  /// step then searches x, y, z and the yaw about the world's vertical only (optimize::UprightConstraint), with
  /// the tilt of the demonstrated frame, world_T_object_demo * object_T_frame(t). A 4-DOF search has far fewer
  /// wrong basins than SE(3) (tilted grasps, grasps from below). false: the full SE(3) with the prior below.
  bool upright_objects = true;
  /// Gravity prior for the cold contact step (SE(3) search only): the angle between frame f's z axis and the world's up direction
  /// should be within this of the demonstration's (objects standing upright in both); up to `prior_retries` more
  /// cold runs with other seeds look for a solution that is. 0 disables the prior (objects in any orientation).
  double upright_prior_rad = 0.8;
  int prior_retries = 3;
  /// Placements of upright objects (with Attachment::observed_bottom_z): shift the adapted placement vertically
  /// so that the object's bottom ends as high above the fixture as the demonstration's did. Descriptor matching
  /// aligns shapes as wholes; a taller mug then ends lower (its centroid sits higher), which a tight cabinet does
  /// not forgive. Gravity makes the bottom what a placement is about.
  bool align_support = true;
  /// Placements of held objects: the release step starts from the object pose the grasp implies, placed where the
  /// demonstration put the object (T_z = world_T_ee_grasp o_T_ee_grasp^-1 o_T_f(t), see
  /// Attachment::object_T_ee_demo), and is refined locally from there (`placement_step`), not by a cold search. A held
  /// object's yaw about the vertical is where descriptor matching is weakest (a body of revolution whose only
  /// asymmetry, the handle, sits where the fixture's query points are sparse); cold starts found lower-cost wrong
  /// yaws on 9 of 10 cabinet insertions, swinging the hand into the cabinet, and a local refinement still drifted
  /// 0.4-0.6 rad. The grasp already fixed the yaw: with upright_objects, placements search translation only.
  bool placement_from_demonstrated_hand = true;
  optimize::OptimizeSettings placement_step = [] {
    optimize::OptimizeSettings s;
    s.num_starts_with_warm = 0;  // local refinement of the hand-anchored guess only
    s.max_iterations = 40;
    return s;
  }();
  /// Which local optimum of the cold anchor step to build on: 0 the lowest cost; k the k-th next distinct one (refined
  /// starts that ended at least alternative_separation m or alternative_separation_rad apart, with a cost within
  /// alternative_max_cost_ratio of the best). A k past the last distinct optimum uses the last. The policy asks for
  /// k > 0 when a plan built on the best grasp fails (AdaptedSkill::anchor_optima says how many there are): where
  /// the field ranks a wrong-side grasp first, the true handle is often the next optimum.
  int anchor_optimum = 0;
  /// Grasp skills only (the object is not held): a test of the cold contact step's pose T_z (the hand target) that
  /// returns the pose to use (it may correct it) or nullopt when it fails; the policy passes grasp_closure.hpp's
  /// centred_grasp on the object's cloud. With it, around every distinct optimum the candidates T_z * (offset, I),
  /// offset in anchor_search_offsets (contact frame), that pass are ranked by the optimizer's cost
  /// (optimize::evaluate_costs); each optimum is replaced by its best passing candidate, optima with one rank first,
  /// and anchor_optimum counts in that order. Empty: no test.
  std::function<std::optional<se3::Pose>(const se3::Pose&)> anchor_check;
  std::vector<Eigen::Vector3d> anchor_search_offsets = {Eigen::Vector3d::Zero()};
  /// Upright objects: the policy turns every anchor_check candidate to the demonstrated bearing first
  /// (DemonstratedBearing). Off for the training-free field, whose grasps face the handle as demonstrated; on with
  /// use_learned_field_settings.
  bool anchor_bearing_from_demonstration = false;
  /// Starts of the cold anchor step besides the random ones (optimize::OptimizeSettings::seed_starts): poses of
  /// frame f, e.g. demonstrated_contact_starts on the object's cloud, which the policy passes for grasps.
  std::vector<se3::Pose> anchor_seed_starts;
  ContactStartSettings contact_starts{};  ///< how the policy makes anchor_seed_starts
  double alternative_separation = 0.015;
  double alternative_separation_rad = 0.3;
  double alternative_max_cost_ratio = 2.0;
  /// A warm-started step whose optimum lies farther than this from the demonstrated motion is replaced by it.
  double max_step_deviation = 0.01;           ///< m
  double max_step_rotation_deviation = 0.15;  ///< rad
  std::uint64_t seed = 0;
};

struct AdaptedSkill {
  std::vector<se3::Pose> world_T_ee;  ///< one target per skill step
  std::vector<double> gripper;        ///< the skill's gripper commands
  std::vector<se3::Pose> world_T_frame_estimate;  ///< T_z per step (where f sits relative to the observed cloud)
  double first_cost = 0.0;            ///< optimization cost of the anchor (contact) step, solved cold
  double mean_cost = 0.0;
  int optimizations = 0;
  int rejected_steps = 0;             ///< warm steps replaced by the demonstrated motion
  double support_shift = 0.0;         ///< m, the vertical shift of align_support (0 when not applied)
  int anchor_optima = 1;              ///< distinct optima of the cold anchor step (see AdaptSettings::anchor_optimum)
  int anchor_optimum = 0;             ///< the one this adaptation builds on
  /// With AdaptSettings::anchor_check: the distinct optima with a passing candidate, and whether the one built on
  /// passed (false: it has none, because no optimum had one or anchor_optimum counted past them).
  int anchor_passing = 0;
  bool anchor_passed = false;
  long long query_evaluations = 0;
  double time_s = 0.0;         ///< the whole adaptation
  double anchor_time_s = 0.0;  ///< of which the cold anchor step (its starts, its prior retries and anchor_check)
};

/// Adapts `skill` (feature trajectory z, query points X_f in frame f) to an object encoded as `object_shape`.
/// `attachment` is set when the skill's object is held; world_T_frame is the target fixture's pose then.
template <descriptor::DescriptorField Field>
AdaptedSkill adapt_skill(const Field& field, const typename Field::Shape& object_shape, const skills::Skill& skill,
                         const std::vector<descriptor::Features>& z, const descriptor::Points& frame_queries,
                         const std::optional<Attachment>& attachment, const std::optional<se3::Pose>& world_T_frame,
                         const AdaptSettings& settings = {}) {
  const auto t0 = std::chrono::steady_clock::now();
  if (z.size() != skill.size() || z.empty())
    detail::fail("adapt_skill: skill '" + skill.name + "' has " + std::to_string(skill.size()) + " steps but " +
                 std::to_string(z.size()) + " feature targets");
  if (settings.stride < 1) detail::fail("adapt_skill: stride must be >= 1");
  if (settings.anchor_optimum < 0) detail::fail("adapt_skill: anchor_optimum must be >= 0");
  if (attachment && !world_T_frame) detail::fail("adapt_skill: a held object's skill needs the target frame pose");
  if (world_T_frame) se3::require_pose(*world_T_frame, "adapt_skill target frame pose");
  AdaptedSkill out;
  const std::size_t n = skill.size();
  std::vector<se3::Pose> T_z(n);
  std::vector<char> optimized(n, 0);
  double cost_sum = 0.0;
  // The chain of warm starts begins at the contact step, where the hand is nearest the object and the features
  // pin the pose down best; far from the object (the start of an approach) a near-symmetric object leaves the
  // pose ambiguous, and a chain started there inherits the ambiguity.
  // After a release (held objects only) the hand follows the demonstrated hand motion relative to the fixture
  // from the last held step on: the object stays where it was let go, so the steps after carry no new
  // information about where it is, and the attachment formula no longer applies.
  const bool release = attachment.has_value() && releases_at_contact(skill);
  const std::size_t anchor = std::min(release ? anchor_index(skill) : contact_index(skill), n - 1);
  const std::size_t last_optimized = release ? anchor : n - 1;
  const bool hand_anchored = release && settings.placement_from_demonstrated_hand;
  // Optima sorted by cost, one per basin: a pose within alternative_separation (m and rad) of a cheaper kept one is a
  // duplicate; with cost_cut, those costing more than alternative_max_cost_ratio times the best are dropped.
  auto distinct_by_cost = [&](std::vector<std::pair<double, se3::Pose>> optima, bool cost_cut) {
    std::stable_sort(optima.begin(), optima.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::pair<double, se3::Pose>> kept;
    for (const auto& [cost, T] : optima) {
      if (cost_cut && !kept.empty() && cost > settings.alternative_max_cost_ratio * optima.front().first) break;
      const bool seen = std::any_of(kept.begin(), kept.end(), [&](const auto& K) {
        const auto gap = se3::distance(T, K.second);
        return gap.translation < settings.alternative_separation && gap.rotation < settings.alternative_separation_rad;
      });
      if (!seen) kept.emplace_back(cost, T);
    }
    return kept;
  };
  // AdaptSettings::anchor_check: every optimum replaced by its best passing candidate nearby; passing ones first,
  // by cost, one per basin; then the failing ones as they were.
  auto checked_optima = [&](const std::vector<std::pair<double, se3::Pose>>& optima, const optimize::OptimizeSettings& s,
                            const descriptor::Features& target, AdaptedSkill& result) {
    std::vector<std::pair<double, se3::Pose>> passing, failing;
    std::vector<se3::Pose> candidates;
    for (const auto& [cost, T] : optima) {
      candidates.clear();
      for (const auto& offset : settings.anchor_search_offsets)
        if (auto c = settings.anchor_check(T * se3::make_pose(Eigen::Matrix3d::Identity(), offset))) candidates.push_back(*c);
      if (candidates.empty()) {
        failing.emplace_back(cost, T);
        continue;
      }
      const std::vector<double> costs = optimize::evaluate_costs(field, object_shape, frame_queries, target, s, candidates);
      result.query_evaluations += static_cast<long long>(candidates.size()) * frame_queries.cols();
      const auto best = static_cast<std::size_t>(std::min_element(costs.begin(), costs.end()) - costs.begin());
      // A passing pose that matches the demonstration much worse than the best optimum is another kind of grasp
      // (the mug's wall at its rim or bottom where a handle was demonstrated), not the demonstrated one moved.
      if (costs[best] > settings.alternative_max_cost_ratio * optima.front().first) {
        failing.emplace_back(cost, T);
        continue;
      }
      passing.emplace_back(costs[best], candidates[best]);
    }
    std::vector<std::pair<double, se3::Pose>> ranked = distinct_by_cost(std::move(passing), false);
    result.anchor_passing = static_cast<int>(ranked.size());
    ranked.insert(ranked.end(), failing.begin(), failing.end());
    return ranked;
  };
  auto run = [&](std::size_t t, const std::optional<std::size_t>& from) {
    optimize::OptimizeSettings s = from ? settings.next_steps : (hand_anchored ? settings.placement_step : settings.first_step);
    s.seed = derive_seed(settings.seed, seed_streams::kAdaptStep, t);
    if (settings.upright_objects) {
      s.upright = optimize::UprightConstraint{Eigen::Vector3d::UnitZ(), (skill.world_T_object_demo * skill.object_T_frame[t]).linear()};
      // Starts about the cloud's centre rather than the field's centre hint: the hint derives translations from
      // random rotations, and on mug 4 (narrow, tall, reverse taper) it sent every rim-grasp start 46 mm low.
      s.use_center_hint = false;
      // A hand-anchored placement keeps the rotation its start gives it: the grasp fixed the object's yaw in the
      // hand, and the demonstration fixes the hand's yaw relative to the fixture; the field moves it only.
      s.upright->fixed_yaw = hand_anchored;
    }
    // Warm start: the previous solution moved by the demonstrated motion between the two steps.
    std::optional<se3::Pose> prediction;
    if (from) prediction = T_z[*from] * se3::inverse(skill.object_T_frame[*from]) * skill.object_T_frame[t];
    const bool anchored_start = !from && hand_anchored;
    if (anchored_start) {
      // T_z = world_T_object_now o_T_f(t), world_T_object_now = world_T_ee_grasp roll^-1 o_T_ee_grasp^-1 (the
      // placement skill's own held grasp o_T_ee(t) when the grasp's demonstration is not known).
      const se3::Pose& o_T_ee = attachment->object_T_ee_demo ? *attachment->object_T_ee_demo : skill.object_T_ee[t];
      prediction = attachment->world_T_ee_grasp * se3::inverse(attachment->grasp_roll) * se3::inverse(o_T_ee) *
                   skill.object_T_frame[t];
    }
    if (!from && !anchored_start) s.seed_starts = settings.anchor_seed_starts;
    const auto r = optimize::optimize(field, object_shape, frame_queries, z[t], s, prediction);
    T_z[t] = r.world_T_local;
    double step_cost = r.cost;
    if (!from && !anchored_start) {
      // The distinct optima of the cold anchor step, by cost: the k-th is where an alternative adaptation starts.
      std::vector<std::pair<double, se3::Pose>> optima;
      for (const auto& st : r.starts)
        if (st.refined && std::isfinite(st.final_cost)) optima.emplace_back(st.final_cost, st.final_pose);
      std::vector<std::pair<double, se3::Pose>> distinct = distinct_by_cost(std::move(optima), true);
      const bool checked = settings.anchor_check && !attachment && !distinct.empty();
      if (checked) distinct = checked_optima(distinct, s, z[t], out);
      out.anchor_optima = std::max<int>(1, static_cast<int>(distinct.size()));
      out.anchor_optimum = std::min(settings.anchor_optimum, out.anchor_optima - 1);
      out.anchor_passed = out.anchor_optimum < out.anchor_passing;
      if (out.anchor_optimum > 0 || checked)
        std::tie(step_cost, T_z[t]) = distinct[static_cast<std::size_t>(out.anchor_optimum)];
    }
    if (prediction && !anchored_start) {
      // Where the features are weak (far from the object) a step can jump to another basin; the demonstrated
      // motion is the better guess there.
      const auto d = se3::distance(*prediction, r.world_T_local);
      if (d.translation > settings.max_step_deviation || d.rotation > settings.max_step_rotation_deviation) {
        T_z[t] = *prediction;
        ++out.rejected_steps;
      }
    }
    optimized[t] = 1;
    if (out.optimizations == 0) out.first_cost = step_cost;
    cost_sum += step_cost;
    ++out.optimizations;
    out.query_evaluations += r.query_evaluations;
  };
  run(anchor, std::nullopt);
  if (!hand_anchored && !settings.upright_objects && settings.upright_prior_rad > 0.0) {
    const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    const double demo_angle =
        std::acos(std::clamp((skill.world_T_object_demo * skill.object_T_frame[anchor]).linear().col(2).dot(up), -1.0, 1.0));
    auto off_prior = [&](const se3::Pose& T) {
      return std::abs(std::acos(std::clamp(T.linear().col(2).dot(up), -1.0, 1.0)) - demo_angle) > settings.upright_prior_rad;
    };
    for (int retry = 1; retry <= settings.prior_retries && off_prior(T_z[anchor]); ++retry) {
      const se3::Pose previous = T_z[anchor];
      auto s = settings.first_step;
      s.seed = derive_seed(derive_seed(settings.seed, seed_streams::kAdaptStep, anchor), seed_streams::kAnchorRetry,
                          static_cast<std::uint64_t>(retry));
      const auto r = optimize::optimize(field, object_shape, frame_queries, z[anchor], s);
      ++out.optimizations;
      out.query_evaluations += r.query_evaluations;
      T_z[anchor] = off_prior(r.world_T_local) ? previous : r.world_T_local;
    }
  }
  out.anchor_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::size_t stride = static_cast<std::size_t>(settings.stride);
  for (std::size_t last = anchor; last + 1 <= last_optimized;) {  // forward from the anchor
    const std::size_t t = std::min(last + stride, last_optimized);
    run(t, last);
    last = t;
  }
  for (std::size_t last = anchor; last > 0;) {  // backward from the anchor
    const std::size_t t = last >= stride ? last - stride : 0;
    run(t, last);
    last = t;
  }
  // Steps skipped by the stride: carry the demonstrated motion relative to the previous optimized step,
  // T_z(t) = T_z(k) * o_T_f(k)^-1 * o_T_f(t).
  for (std::size_t t = 0; t < n; ++t) {
    if (optimized[t]) continue;
    if (t > last_optimized) {  // released: the object rests where the last held step put it
      T_z[t] = T_z[last_optimized];
      continue;
    }
    std::size_t k = t;  // nearest optimized step towards the anchor
    while (!optimized[k]) k = k < anchor ? k + 1 : k - 1;
    T_z[t] = T_z[k] * se3::inverse(skill.object_T_frame[k]) * skill.object_T_frame[t];
  }
  if (release && settings.upright_objects && settings.align_support && attachment->observed_bottom_z &&
      skill.object_cloud.cols() > 0) {
    // Heights in frame f (vertical z, upright): h = bottom z - frame origin z, in the demonstration and now.
    descriptor::Points demo_world = skill.world_T_object_demo.linear() * skill.object_cloud;
    demo_world.colwise() += skill.world_T_object_demo.translation();
    const double demo_bottom_in_object = lowest_height(demo_world) - skill.world_T_object_demo.translation().z();
    const double h_demo = demo_bottom_in_object - skill.object_T_frame[anchor].translation().z();
    const double h_now = *attachment->observed_bottom_z - T_z[anchor].translation().z();
    const se3::Pose shift = se3::make_pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, h_now - h_demo));
    for (auto& T : T_z) T = T * shift;
    out.support_shift = h_now - h_demo;
  }
  // f_T_ee(t) = o_T_f(t)^-1 o_T_ee(t): the demonstrated hand in the fixture frame (the fixture does not move).
  auto frame_T_ee = [&](std::size_t t) { return se3::inverse(skill.object_T_frame[t]) * skill.object_T_ee[t]; };
  for (std::size_t t = 0; t < n; ++t) {
    se3::Pose world_T_ee;
    if (!attachment) {
      // f = ee: T_z is the hand target. f = some other frame of a free object: keep the demonstrated ee offset.
      world_T_ee = skill.grasps() ? T_z[t] : T_z[t] * se3::inverse(skill.object_T_frame[t]) * skill.object_T_ee[t];
    } else if (t > last_optimized) {
      // world_T_ee(t) = world_T_ee(r) R^-1 f_T_ee(r)^-1 f_T_ee(t) R, r the last held step, R the grasp roll: the
      // demonstrated retreat.
      const se3::Pose& R = attachment->grasp_roll;
      world_T_ee = out.world_T_ee[last_optimized] * se3::inverse(R) * se3::inverse(frame_T_ee(last_optimized)) *
                   frame_T_ee(t) * R;
    } else {
      world_T_ee = *world_T_frame * se3::inverse(T_z[t]) * attachment->world_T_ee_grasp;
    }
    out.world_T_ee.push_back(world_T_ee);
    out.gripper.push_back(skill.gripper[t]);
    out.world_T_frame_estimate.push_back(T_z[t]);
  }
  out.mean_cost = cost_sum / std::max(out.optimizations, 1);
  out.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace nodtamp::policy
