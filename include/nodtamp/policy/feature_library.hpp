#pragma once
/// @file feature_library.hpp
/// Stage 1 of plan_task: the feature library, i.e. every skill's feature trajectory Z under one descriptor field
/// (computed once per field and library, shared read-only by every plan), with the query point sets it was
/// computed on. Thread safety: a FeatureLibrary is immutable once made; plans may share it across threads.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"
#include "nodtamp/descriptor/query_points.hpp"
#include "nodtamp/se3/se3.hpp"
#include "nodtamp/skills/skill.hpp"

namespace nodtamp::policy {

/// Query point sets of the library's frames: the hand (grasps) and one per placement skill (around where the
/// object came to rest in the fixture frame), plus one per object category for NDF-ESTIMATE of object poses.
struct QuerySets {
  descriptor::Points hand;                           ///< in the tool frame
  std::vector<descriptor::Points> per_skill;         ///< in each skill's frame f
  std::map<std::string, descriptor::Points> object;  ///< per category, in the object frame
};

/// A skill library with its feature trajectories under one field.
template <descriptor::DescriptorField Field>
struct FeatureLibrary {
  std::vector<skills::Skill> skills;
  QuerySets queries;
  std::vector<std::vector<descriptor::Features>> trajectories;  ///< Z per skill
  std::vector<descriptor::Features> object_features;            ///< F(I | P_o) per skill, object queries
};

struct LibrarySettings {
  Eigen::Vector3d hand_box_half_extents{0.012, 0.05, 0.03};  ///< around the fingers, tool frame
  Eigen::Vector3d hand_box_center{0.0, 0.0, -0.015};
  int hand_queries = 160;
  double place_box_half_extent = 0.05;  ///< cube half edge around the resting object's centroid, frame f
  int place_queries = 160;
  double object_ball_radius = 0.06;     ///< for object pose estimates (MimicGen+)
  int object_queries = 128;
  std::uint64_t seed = 7;
};

/// Feature trajectories of every skill under `field` (the library's cost of switching fields).
template <descriptor::DescriptorField Field>
FeatureLibrary<Field> make_feature_library(const Field& field, std::vector<skills::Skill> library,
                                           const LibrarySettings& settings = {}) {
  if (library.empty()) detail::fail("make_feature_library: the skill library is empty");
  FeatureLibrary<Field> out;
  out.queries.hand = descriptor::box_query_points(settings.hand_box_half_extents, settings.hand_queries, settings.seed,
                                                   settings.hand_box_center);
  for (std::size_t k = 0; k < library.size(); ++k) {
    const skills::Skill& s = library[k];
    if (s.size() == 0) detail::fail("make_feature_library: skill '" + s.name + "' has no steps");
    const auto shape = field.encode(s.object_cloud);
    descriptor::Points frame_queries;
    if (s.grasps()) {
      frame_queries = out.queries.hand;
    } else {
      // Around the object's rest position in the fixture frame, at the end of the demonstration.
      const Eigen::Vector3d centroid = s.object_cloud.rowwise().mean();
      const Eigen::Vector3d center = se3::inverse(s.object_T_frame.back()) * centroid;
      frame_queries = descriptor::box_query_points(Eigen::Vector3d::Constant(settings.place_box_half_extent),
                                                    settings.place_queries, derive_seed(settings.seed, seed_streams::kPlaceQueries, k), center);
    }
    out.queries.per_skill.push_back(frame_queries);
    out.trajectories.push_back(skills::feature_trajectory(field, shape, s, frame_queries));
    if (!out.queries.object.count(s.category)) {
      const Eigen::Vector3d centroid = s.object_cloud.rowwise().mean();
      out.queries.object[s.category] =
          descriptor::ball_query_points(settings.object_ball_radius, settings.object_queries, derive_seed(settings.seed, seed_streams::kObjectQueries), centroid);
    }
    out.object_features.push_back(
        descriptor::features_at(field, shape, out.queries.object.at(s.category), se3::Pose::Identity()));
  }
  out.skills = std::move(library);
  return out;
}

}  // namespace nodtamp::policy
