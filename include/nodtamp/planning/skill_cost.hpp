#pragma once
/// @file skill_cost.hpp
/// The paper's transition cost between consecutive skills (Alg. 2): for skills i and i+1 on the same object,
/// c = |F(T_i | P) - F(T_{i+1} | P)| with T_i the hand pose at the end of skill i and T_{i+1} the hand pose at the
/// start of skill i+1, both relative to the object, P the object's demonstration cloud of skill i, and the query
/// points of the hand frame. It is small when skill i+1 was demonstrated holding the object the way skill i
/// leaves it (a rim grasp followed by an upright placement) and large otherwise (a rim grasp followed by a side
/// insertion that was demonstrated with a handle grasp). Skills on different objects cost 0.
/// The cost is the root mean square over query points of the feature difference.

#include <map>
#include <string>

#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/skills/skill.hpp"

namespace nodtamp::planning {

/// Transition costs between skills, with the encoded demonstration clouds cached per skill.
template <descriptor::DescriptorField Field>
class SkillTransitionCost {
 public:
  SkillTransitionCost(const Field& field, descriptor::Points hand_queries)
      : field_(&field), hand_queries_(std::move(hand_queries)) {
    if (hand_queries_.cols() == 0) detail::fail("SkillTransitionCost: hand query set is empty");
  }

  /// c(a, b) >= 0; 0 when the skills act on different objects.
  double operator()(const skills::Skill& a, const skills::Skill& b) {
    if (a.object != b.object || a.size() == 0 || b.size() == 0) return 0.0;
    const auto& shape = shape_of(a);
    const descriptor::Features za = descriptor::features_at(*field_, shape, hand_queries_, a.object_T_ee.back());
    const descriptor::Features zb = descriptor::features_at(*field_, shape, hand_queries_, b.object_T_ee.front());
    return std::sqrt((za - zb).squaredNorm() / static_cast<double>(hand_queries_.cols()));
  }

 private:
  const typename Field::Shape& shape_of(const skills::Skill& s) {
    auto it = shapes_.find(s.name);
    if (it == shapes_.end()) it = shapes_.emplace(s.name, field_->encode(s.object_cloud)).first;
    return it->second;
  }
  const Field* field_;
  descriptor::Points hand_queries_;
  std::map<std::string, typename Field::Shape> shapes_;
};

}  // namespace nodtamp::planning
