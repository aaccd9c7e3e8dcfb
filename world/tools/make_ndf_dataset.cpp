// make_ndf_dataset: occupancy training data for our own NDF model from the reference world's procedural mugs.
//
//   world/tools/make_ndf_dataset <out.safetensors> <first_seed> <num_shapes> [cloud_points=500] [queries=1000]
//       [--spread S] [--noise LO HI] [--min-cameras K] [--fill]
//
// The options widen the distribution beyond the test mugs' (defaults: spread 1, 1 mm noise, four cameras):
// --spread S draws shapes with world::sample_mug_parameters(seed, S) (S in (0, 1.5]); --noise LO HI draws each
// sample's camera noise uniformly from [LO, HI] m; --min-cameras K lets a random subset of K..4 cameras see it;
// --fill repeats the seen points of a cloud that shows fewer than cloud_points (tensor `seen` says how many).
//
// Shape s is world::make_mug_occupancy_sample(first_seed + s) (mug_occupancy_data.hpp): the mug of
// world::sample_mug_parameters(seed) upright on the table at a random spot and yaw, observed by the four default
// virtual depth cameras at 320 x 240 (ray casting, 1 mm Gaussian noise), the cloud subsampled to `cloud_points`;
// queries (world frame) half uniform in the mug's bounding box grown by 3 cm, half near the true surface
// (surface samples + N(0, (5 mm)^2 I)); labels from the exact inside test world::mug_inside.
// Output tensors: points [S, N, 3] F32, queries [S, Q, 3] F32, occupancy [S, Q] U8 (1 = inside),
// params [S, 8] F64 (bottom_radius, top_radius, height, wall, bottom, handle_radius, handle_thickness,
// handle_height), seen [S] I32 (distinct cloud points), noise_sigma [S] F32. Deterministic: the same arguments give
// the same bytes.
#include <chrono>
#include <nodtamp/world/mug_occupancy_data.hpp>
#include <nodtamp/io/safetensors.hpp>

#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <span>
#include <string>
#include <vector>

using namespace nodtamp;

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s out.safetensors first_seed num_shapes [cloud_points=500] [queries=1000]\n", argv[0]);
    return 2;
  }
  const std::string out = argv[1];
  const std::uint64_t first_seed = std::stoull(argv[2]);
  const int shapes = std::stoi(argv[3]);
  world::MugOccupancySettings settings;
  int positional = 0;
  for (int a = 4; a < argc; ++a) {
    const std::string arg = argv[a];
    const auto value = [&](const char* name) {
      if (a + 1 >= argc) {
        std::fprintf(stderr, "make_ndf_dataset: %s needs a value\n", name);
        std::exit(2);
      }
      return std::stod(argv[++a]);
    };
    if (arg == "--spread") settings.shape_spread = value("--spread");
    else if (arg == "--noise") {
      settings.noise_sigma = value("--noise");
      settings.noise_sigma_max = value("--noise");
    } else if (arg == "--min-cameras") settings.min_cameras = static_cast<int>(value("--min-cameras"));
    else if (arg == "--fill") settings.allow_fewer_points = true;
    else if (arg.rfind("--", 0) != 0 && positional == 0) settings.cloud_points = std::stoi(arg), ++positional;
    else if (arg.rfind("--", 0) != 0 && positional == 1) settings.queries = std::stoi(arg), ++positional;
    else {
      std::fprintf(stderr, "make_ndf_dataset: unknown argument '%s'\n", arg.c_str());
      return 2;
    }
  }
  const int n_cloud = settings.cloud_points, n_query = settings.queries;
  if (shapes < 1 || n_cloud < 20 || n_query < 2) {
    std::fprintf(stderr, "make_ndf_dataset: need num_shapes >= 1, cloud_points >= 20, queries >= 2\n");
    return 2;
  }
  std::vector<float> points, queries;
  std::vector<std::uint8_t> occupancy;
  std::vector<double> params;
  std::vector<std::int32_t> seen;
  std::vector<float> noise;
  long long inside = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int s = 0; s < shapes; ++s) {
    // Progress with an estimate of the time left, on stderr, about once a second (and at the end).
    static double last_report = -1.0;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (s > 0 && (elapsed - last_report >= 1.0 || s + 1 == shapes)) {
      last_report = elapsed;
      std::fprintf(stderr, "\rmake_ndf_dataset: shape %d/%d (%.0f%%), %.0f s elapsed, about %.0f s left   ", s, shapes,
                   100.0 * s / shapes, elapsed, elapsed / s * (shapes - s));
    }
    const std::uint64_t seed = first_seed + static_cast<std::uint64_t>(s);
    const auto sample = world::make_mug_occupancy_sample(seed, settings);
    for (Eigen::Index i = 0; i < n_cloud; ++i)
      for (int k = 0; k < 3; ++k) points.push_back(static_cast<float>(sample.cloud(k, i)));
    for (Eigen::Index i = 0; i < n_query; ++i)
      for (int k = 0; k < 3; ++k) queries.push_back(static_cast<float>(sample.queries(k, i)));
    for (const auto v : sample.inside) inside += v;
    occupancy.insert(occupancy.end(), sample.inside.begin(), sample.inside.end());
    seen.push_back(sample.seen_points);
    noise.push_back(static_cast<float>(sample.noise_sigma));
    const auto& mug = sample.mug;
    for (double v : {mug.bottom_radius, mug.top_radius, mug.height, mug.wall_thickness, mug.bottom_thickness,
                     mug.handle_radius, mug.handle_thickness, mug.handle_height})
      params.push_back(v);
  }
  std::fprintf(stderr, "\n");
  io::SafetensorsWriter writer;
  const std::int64_t S = shapes, N = n_cloud, Q = n_query;
  writer.add<float>("points", {S, N, 3}, std::span<const float>(points));
  writer.add<float>("queries", {S, Q, 3}, std::span<const float>(queries));
  writer.add_raw("occupancy", io::Dtype::kU8, {S, Q}, std::as_bytes(std::span<const std::uint8_t>(occupancy)));
  writer.add<double>("params", {S, 8}, std::span<const double>(params));
  writer.add_raw("seen", io::Dtype::kI32, {S}, std::as_bytes(std::span<const std::int32_t>(seen)));
  writer.add<float>("noise_sigma", {S}, std::span<const float>(noise));
  writer.set_metadata("generator", "world/tools/make_ndf_dataset");
  writer.set_metadata("first_seed", std::to_string(first_seed));
  writer.set_metadata("num_shapes", std::to_string(shapes));
  writer.set_metadata("spread", std::to_string(settings.shape_spread));
  writer.set_metadata("noise", std::to_string(settings.noise_sigma) + " .. " + std::to_string(settings.noise_sigma_max));
  writer.set_metadata("min_cameras", std::to_string(settings.min_cameras));
  writer.write(out);
  std::printf("%s: %d shapes, %d cloud points, %d queries each, %.1f%% inside\n", out.c_str(), shapes, n_cloud,
              n_query, 100.0 * static_cast<double>(inside) / static_cast<double>(S * Q));
  return 0;
}
