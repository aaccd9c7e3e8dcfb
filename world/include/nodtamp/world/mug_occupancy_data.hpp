#pragma once
/// @file mug_occupancy_data.hpp
/// Occupancy samples of the reference world's procedural mugs, for training our own NDF model
/// (world/tools/make_ndf_dataset) and for checking the shipped one (world/tests/ndf_model_test): a partial, noisy
/// point cloud from the virtual depth cameras and query points labelled by the exact inside test.
///
/// Identity: sample.inside[i] == world::mug_inside(sample.mug, world_T_mug^-1 sample.queries(:, i)).
/// Part of the reference world (it renders the world's mugs with its cameras); the library never includes it.

#include <nodtamp/world/camera.hpp>
#include <nodtamp/world/objects.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace nodtamp::world {

struct MugOccupancySettings {
  int cloud_points = 500;    // observed points kept (random subset); the shape must show at least this many
  int queries = 1000;        // half uniform in the box around the mug, half near the surface
  double box_margin = 0.03;  // the uniform box: the mug's bounding box grown by this on every side (m)
  double surface_sigma = 0.005;  // near-surface queries: surface samples + N(0, sigma^2 I) (m)
  double noise_sigma = 0.001;    // camera noise (m)
  int camera_width = 320, camera_height = 240;  // the four default cameras at this resolution (~2000 points)
  // The wider training distribution (defaults: the test family, four cameras, fixed noise, every cloud full):
  double shape_spread = 1.0;      // world::sample_mug_parameters' spread: > 1 draws shapes beyond the test range
  double noise_sigma_max = 0.0;   // > noise_sigma: the camera noise is drawn uniformly from [noise_sigma, this]
  int min_cameras = 4;            // 1..4: a random subset of this many to four default cameras sees the mug
  bool allow_fewer_points = false;  // a cloud seeing fewer than cloud_points is filled by repeating its points
};

struct MugOccupancySample {
  world::MugParameters mug;
  se3::Pose world_T_mug = se3::Pose::Identity();
  Eigen::Matrix3Xd cloud;            // 3 x cloud_points, world frame
  int seen_points = 0;               // distinct points in `cloud` (its first columns); the rest repeat them
  int cameras = 4;                   // how many cameras saw the mug
  double noise_sigma = 0.0;          // the camera noise drawn (m)
  Eigen::Matrix3Xd queries;          // 3 x queries, world frame
  std::vector<std::uint8_t> inside;  // 1 = inside the mug's solid
};

/// The sample of seed `seed`: mug = world::sample_mug_parameters(seed), upright on the table at a random spot
/// and yaw. Deterministic. Throws InvalidArgument when the cameras see fewer than cloud_points points.
inline MugOccupancySample make_mug_occupancy_sample(std::uint64_t seed, const MugOccupancySettings& s = {}) {
  if (s.cloud_points < 20 || s.queries < 2) nodtamp::detail::fail("make_mug_occupancy_sample: need cloud_points >= 20, queries >= 2");
  if (s.min_cameras < 1 || s.min_cameras > 4) nodtamp::detail::fail("make_mug_occupancy_sample: min_cameras must lie in 1..4");
  if (!(s.noise_sigma >= 0.0) || !std::isfinite(s.noise_sigma_max))
    nodtamp::detail::fail("make_mug_occupancy_sample: noise_sigma must be >= 0 and noise_sigma_max finite");
  MugOccupancySample out;
  out.mug = world::sample_mug_parameters(seed, s.shape_spread);
  constexpr SeedStream kOccupancySampleSeeds{7919, 13, 0};  // the sample's placement and queries
  Rng rng(derive_seed(seed, kOccupancySampleSeeds));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double yaw = 2.0 * 3.14159265358979323846 * u(rng);
  const Eigen::Vector3d at(0.45 + 0.2 * u(rng), -0.15 + 0.3 * u(rng), 0.0);
  out.world_T_mug = se3::make_pose(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix(), at);
  world::World w;
  w.bodies.push_back(world::make_mug("mug", out.mug, out.world_T_mug));
  world::ObservationSettings obs;
  obs.cameras = world::default_cameras(s.camera_width, s.camera_height);
  // The wider distribution draws from its own stream, so that the defaults keep every sample's bytes.
  constexpr SeedStream kViewSeeds{7919, 29, 0};
  Rng view_rng(derive_seed(seed, kViewSeeds));
  if (s.min_cameras < 4) {
    std::shuffle(obs.cameras.begin(), obs.cameras.end(), view_rng);
    obs.cameras.resize(static_cast<std::size_t>(std::uniform_int_distribution<int>(s.min_cameras, 4)(view_rng)));
  }
  out.cameras = static_cast<int>(obs.cameras.size());
  out.noise_sigma = s.noise_sigma_max > s.noise_sigma
                        ? std::uniform_real_distribution<double>(s.noise_sigma, s.noise_sigma_max)(view_rng)
                        : s.noise_sigma;
  obs.noise_sigma = out.noise_sigma;
  obs.points_per_object = s.cloud_points;
  obs.seed = seed;
  out.cloud = world::observe(w, obs).at(0).world_points;
  out.seen_points = static_cast<int>(out.cloud.cols());
  if (out.cloud.cols() < s.cloud_points && !(s.allow_fewer_points && out.cloud.cols() > 0))
    nodtamp::detail::fail("make_mug_occupancy_sample: seed " + std::to_string(seed) + " shows only " +
                 std::to_string(out.cloud.cols()) + " points");
  if (out.cloud.cols() < s.cloud_points) {  // filled by repeating the seen points in order
    Eigen::Matrix3Xd filled(3, s.cloud_points);
    for (int i = 0; i < s.cloud_points; ++i) filled.col(i) = out.cloud.col(i % out.seen_points);
    out.cloud = filled;
  }
  const auto& m = out.mug;
  const double r_max = std::max(m.bottom_radius, m.top_radius);
  const double x_max = world::mug_handle_center_x(m) + m.handle_radius + m.handle_thickness;
  const double g = s.box_margin;
  const Eigen::Vector3d lo(-r_max - g, -r_max - g, -g), hi(x_max + g, r_max + g, m.height + g);
  const int uniform = s.queries / 2;
  const auto surface = world::sample_surface(w.bodies[0].mesh, s.queries - uniform, rng);
  std::normal_distribution<double> jitter(0.0, s.surface_sigma);
  out.queries.resize(3, s.queries);
  out.inside.resize(static_cast<std::size_t>(s.queries));
  for (int q = 0; q < s.queries; ++q) {
    Eigen::Vector3d p;
    if (q < uniform) {
      for (int k = 0; k < 3; ++k) p(k) = lo(k) + (hi(k) - lo(k)) * u(rng);
    } else {
      p = surface[static_cast<std::size_t>(q - uniform)] + Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
    }
    out.inside[static_cast<std::size_t>(q)] = world::mug_inside(m, p) ? 1 : 0;
    out.queries.col(q) = out.world_T_mug * p;
  }
  return out;
}

}  // namespace nodtamp::world
