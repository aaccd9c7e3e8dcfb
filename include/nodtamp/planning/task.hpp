#pragma once
/// @file task.hpp
/// The task layer (beyond the paper, which takes the skeleton as given): a goal such as "mug_a in the cabinet,
/// mug_b in a bin" becomes plan skeletons: which skill types, on which objects, in what order.
///
/// A placement "o in g" becomes two slots, grasp(o, ee) then place(o, g); "pick o" (no target) the grasp alone. The candidates of a slot are the
/// library's skills whose object category is o's and whose frame is the hand (grasp) or a fixture of g's category
/// (place). Objects are ordered by the caller's order first; `skeleton_orders` also yields the other orders, so a
/// policy can fall back to them when a plan turns out infeasible.

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/skills/skill.hpp"

namespace nodtamp::planning {

struct Placement {
  std::string object;  ///< a movable object of the scene, e.g. "mug_a"
  std::string target;  ///< a fixture of the scene, e.g. "cabinet" or "bin_2"; empty: pick it up and hold it lifted
};

struct Goal {
  std::vector<Placement> placements;  ///< all must hold at the end
};

/// One slot of a skeleton: the skill type <l, o, f> it needs, and its candidate skills (library indices).
struct SkeletonSlot {
  bool grasp = true;       ///< true: grasp(o, ee); false: place(o, target)
  std::string object;      ///< the scene object
  std::string target;      ///< the scene fixture (place slots)
  std::vector<int> candidates;
};

using Skeleton = std::vector<SkeletonSlot>;

/// Categories of scene objects and fixtures ("mug_a" -> "mug", "bin_2" -> "bin"); names not listed are their own.
using Categories = std::map<std::string, std::string>;

inline std::string category_of(const Categories& categories, const std::string& name) {
  const auto it = categories.find(name);
  return it == categories.end() ? name : it->second;
}

/// The skeleton for the placements in the given order.
inline Skeleton make_skeleton(const std::vector<Placement>& ordered, const std::vector<skills::Skill>& library,
                              const Categories& scene_categories, const Categories& demo_categories = {}) {
  if (ordered.empty()) detail::fail("task: the goal has no placements");
  Skeleton skeleton;
  for (const Placement& p : ordered) {
    if (p.object.empty()) detail::fail("task: a placement needs an object");
    const std::string object_category = category_of(scene_categories, p.object);
    const std::string target_category = category_of(scene_categories, p.target);
    SkeletonSlot grasp{true, p.object, "", {}}, place{false, p.object, p.target, {}};
    for (int k = 0; k < static_cast<int>(library.size()); ++k) {
      const skills::Skill& s = library[static_cast<std::size_t>(k)];
      if (s.category != object_category) continue;
      if (s.grasps()) grasp.candidates.push_back(k);
      else if (category_of(demo_categories, s.frame) == target_category) place.candidates.push_back(k);
    }
    if (grasp.candidates.empty())
      detail::fail("task: no grasp skill in the library for objects of category '" + object_category + "'");
    skeleton.push_back(grasp);
    if (p.target.empty()) continue;  // pick and hold: the grasp alone
    if (place.candidates.empty())
      detail::fail("task: no skill in the library places a '" + object_category + "' into a '" + target_category + "'");
    skeleton.push_back(place);
  }
  return skeleton;
}

/// Every order of the placements (the given order first), up to max_orders: the task layer's fallbacks.
inline std::vector<std::vector<Placement>> skeleton_orders(const Goal& goal, int max_orders = 24) {
  std::vector<int> index(goal.placements.size());
  for (std::size_t i = 0; i < index.size(); ++i) index[i] = static_cast<int>(i);
  std::vector<std::vector<Placement>> orders;
  do {
    std::vector<Placement> order;
    for (int i : index) order.push_back(goal.placements[static_cast<std::size_t>(i)]);
    orders.push_back(order);
  } while (static_cast<int>(orders.size()) < max_orders && std::next_permutation(index.begin(), index.end()));
  return orders;
}

}  // namespace nodtamp::planning
