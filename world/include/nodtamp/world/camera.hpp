#pragma once
/// @file camera.hpp
/// Observation: segmented point clouds from virtual depth cameras, by ray casting against every body's true
/// mesh (so occlusion is exact), with Gaussian noise; or, for tests, samples over the full surface.
/// A pixel (u, v) of a camera casts the ray world_T_camera * (t * [(u + 0.5 - cx) / f, (v + 0.5 - cy) / f, 1]),
/// camera frame: z along the optical axis, x right, y down. The first hit labels the point with its body.
/// Deterministic: the same world, cameras and seed give the same clouds.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "nodtamp/perception/depth_camera.hpp"
#include "nodtamp/world/geometry.hpp"
#include "nodtamp/world/objects.hpp"

namespace nodtamp::world {

/// The cameras are the library's pinhole model (perception/depth_camera.hpp).
using perception::DepthCamera;

/// Four views around a table workspace centred at (0.55, 0, 0): front, left, right and top.
inline std::vector<DepthCamera> default_cameras(int width = 160, int height = 120) {
  const Eigen::Vector3d target(0.55, 0.0, 0.05);
  return {DepthCamera::look_at({1.35, 0.0, 0.65}, target, Eigen::Vector3d::UnitZ(), width, height),
          DepthCamera::look_at({0.55, 0.85, 0.60}, target, Eigen::Vector3d::UnitZ(), width, height),
          DepthCamera::look_at({0.55, -0.85, 0.60}, target, Eigen::Vector3d::UnitZ(), width, height),
          DepthCamera::look_at({0.40, 0.0, 1.10}, target, Eigen::Vector3d::UnitX(), width, height)};
}

struct ObservationSettings {
  std::vector<DepthCamera> cameras = default_cameras();
  double noise_sigma = 0.001;   ///< isotropic Gaussian noise per point (metres)
  int points_per_object = 1500; ///< random subset per object when more points were seen; 0 keeps every point
  bool full_surface = false;    ///< sample the whole true surface instead of rendering (tests, training)
  bool include_table = false;   ///< whether the table gets a cloud too
  std::uint64_t seed = 0;
};

/// What the planner sees of one body: points in the world frame and the category label.
struct ObjectCloud {
  std::string name;
  Category category = Category::kMug;
  Eigen::Matrix3Xd world_points;
};

/// Builds the ray caster over every body's true mesh, tag = body index.
inline TriangleBvh build_scene_bvh(const World& world, int skip_body = -1) {
  TriangleBvh bvh;
  for (std::size_t i = 0; i < world.bodies.size(); ++i) {
    if (static_cast<int>(i) == skip_body) continue;
    bvh.add(world.bodies[i].mesh, world.bodies[i].world_T_body, static_cast<int>(i));
  }
  bvh.build();
  return bvh;
}

/// Renders one camera: per body, the visible surface points (noise-free), world frame.
inline std::vector<std::vector<Eigen::Vector3d>> render(const TriangleBvh& bvh, int num_bodies, const DepthCamera& cam) {
  perception::validate(cam, "DepthCamera");
  std::vector<std::vector<Eigen::Vector3d>> out(static_cast<std::size_t>(num_bodies));
  const Eigen::Vector3d o = cam.world_T_camera.translation();
  for (int v = 0; v < cam.height; ++v) {
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d d = cam.pixel_direction(u, v);  // camera-frame z = 1: the hit's t is its depth
      const RayHit hit = bvh.intersect(o, d, cam.max_range / d.norm());
      if (hit.hit && hit.t >= cam.min_range && hit.tag >= 0 && hit.tag < num_bodies)
        out[static_cast<std::size_t>(hit.tag)].push_back(o + hit.t * d);
    }
  }
  return out;
}

/// Segmented clouds of every body (the table only when asked), in world order; deterministic from settings.seed.
/// Bodies that no camera sees get an empty cloud.
inline std::vector<ObjectCloud> observe(const World& world, const ObservationSettings& s) {
  if (!(s.noise_sigma >= 0.0) || !std::isfinite(s.noise_sigma)) detail::fail("ObservationSettings: noise_sigma must be >= 0");
  if (s.points_per_object < 0) detail::fail("ObservationSettings: points_per_object must be >= 0");
  if (!s.full_surface && s.cameras.empty()) detail::fail("ObservationSettings: no cameras (or set full_surface)");
  const int n = static_cast<int>(world.bodies.size());
  std::vector<std::vector<Eigen::Vector3d>> seen(static_cast<std::size_t>(n));
  Rng rng(s.seed);
  if (s.full_surface) {
    const int per = s.points_per_object > 0 ? s.points_per_object : 2000;
    for (int i = 0; i < n; ++i) {
      const Body& b = world.bodies[static_cast<std::size_t>(i)];
      // Oversample, then drop points buried inside the body's own solid (box seams, the handle's ends).
      auto local = sample_surface(b.mesh, 2 * per, rng);
      for (const auto& p : local) {
        if (b.inside_local(p, 2e-4)) continue;
        seen[static_cast<std::size_t>(i)].push_back(b.world_T_body * p);
      }
    }
  } else {
    const TriangleBvh bvh = build_scene_bvh(world);
    for (const auto& cam : s.cameras) {
      auto views = render(bvh, n, cam);
      for (int i = 0; i < n; ++i)
        seen[static_cast<std::size_t>(i)].insert(seen[static_cast<std::size_t>(i)].end(), views[i].begin(), views[i].end());
    }
  }
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<ObjectCloud> out;
  for (int i = 0; i < n; ++i) {
    const Body& b = world.bodies[static_cast<std::size_t>(i)];
    if (b.category == Category::kTable && !s.include_table) continue;
    auto& pts = seen[static_cast<std::size_t>(i)];
    if (s.points_per_object > 0 && static_cast<int>(pts.size()) > s.points_per_object) {
      for (int k = 0; k < s.points_per_object; ++k) {  // partial Fisher-Yates: a uniform subset
        std::uniform_int_distribution<std::size_t> pick(static_cast<std::size_t>(k), pts.size() - 1);
        std::swap(pts[static_cast<std::size_t>(k)], pts[pick(rng)]);
      }
      pts.resize(static_cast<std::size_t>(s.points_per_object));
    }
    ObjectCloud c;
    c.name = b.name;
    c.category = b.category;
    c.world_points.resize(3, static_cast<Eigen::Index>(pts.size()));
    for (std::size_t k = 0; k < pts.size(); ++k) {
      Eigen::Vector3d p = pts[k];
      if (s.noise_sigma > 0.0) p += s.noise_sigma * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      c.world_points.col(static_cast<Eigen::Index>(k)) = p;
    }
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace nodtamp::world
