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

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/optimize/ndf_optimize.hpp"
#include "nodtamp/skills/skill.hpp"

namespace nodtamp::policy {

/// The scene-graph entry G[o] for an object held by the hand.
struct Attachment {
  se3::Pose world_T_ee_grasp = se3::Pose::Identity();  ///< hand pose when the object was grasped
};

struct AdaptSettings {
  optimize::OptimizeSettings first_step{};  ///< the first step: cold, many random starts
  optimize::OptimizeSettings next_steps = [] {
    optimize::OptimizeSettings s;
    s.num_starts_with_warm = 0;  // warm start only: consecutive steps differ little
    s.max_iterations = 15;
    return s;
  }();
  /// Optimize every `stride`-th step (and the last); steps in between follow the demonstration rigidly relative to
  /// their nearest optimized neighbours. 1 optimizes every step, as the paper does.
  int stride = 1;
  std::uint64_t seed = 0;
};

struct AdaptedSkill {
  std::vector<se3::Pose> world_T_ee;  ///< one target per skill step
  std::vector<double> gripper;        ///< the skill's gripper commands
  std::vector<se3::Pose> world_T_frame_estimate;  ///< T_z per step (where f sits relative to the observed cloud)
  double first_cost = 0.0;            ///< optimization cost of the first step
  double mean_cost = 0.0;
  int optimizations = 0;
  long long query_evaluations = 0;
  double time_s = 0.0;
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
  if (attachment && !world_T_frame) detail::fail("adapt_skill: a held object's skill needs the target frame pose");
  if (world_T_frame) se3::require_pose(*world_T_frame, "adapt_skill target frame pose");
  AdaptedSkill out;
  const std::size_t n = skill.size();
  std::vector<se3::Pose> T_z(n);
  std::vector<char> optimized(n, 0);
  std::optional<se3::Pose> warm;
  double cost_sum = 0.0;
  for (std::size_t t = 0; t < n; t += static_cast<std::size_t>(settings.stride)) {
    optimize::OptimizeSettings s = warm ? settings.next_steps : settings.first_step;
    s.seed = settings.seed * 7919 + t;
    const auto r = optimize::optimize(field, object_shape, frame_queries, z[t], s, warm);
    T_z[t] = r.world_T_local;
    optimized[t] = 1;
    warm = r.world_T_local;
    if (out.optimizations == 0) out.first_cost = r.cost;
    cost_sum += r.cost;
    ++out.optimizations;
    out.query_evaluations += r.query_evaluations;
    if (t + static_cast<std::size_t>(settings.stride) >= n && t != n - 1) t = n - 1 - static_cast<std::size_t>(settings.stride);
  }
  // Steps skipped by the stride: carry the demonstrated motion relative to the previous optimized step,
  // T_z(t) = T_z(k) * o_T_f(k)^-1 * o_T_f(t).
  std::size_t last = 0;
  for (std::size_t t = 0; t < n; ++t) {
    if (optimized[t]) {
      last = t;
      continue;
    }
    T_z[t] = T_z[last] * se3::inverse(skill.object_T_frame[last]) * skill.object_T_frame[t];
  }
  for (std::size_t t = 0; t < n; ++t) {
    se3::Pose world_T_ee;
    if (!attachment) {
      // f = ee: T_z is the hand target. f = some other frame of a free object: keep the demonstrated ee offset.
      world_T_ee = skill.grasps() ? T_z[t] : T_z[t] * se3::inverse(skill.object_T_frame[t]) * skill.object_T_ee[t];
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
