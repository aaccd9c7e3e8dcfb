// The mug as convex pieces against the exact mug (objects.hpp): depth and distance tolerances, volume.
#include "nodtamp/world/physics/mug_pieces.hpp"

#include <gtest/gtest.h>

#include <random>

namespace nodtamp::world::physics {
namespace {

struct Comparison {
  double exact_volume = 0, pieces_volume = 0;
  int deep_missed = 0;   ///< exact points deeper than 1 mm that no piece holds
  int far_added = 0;     ///< piece points farther than 1 mm from the exact mug (away from the handle's roots)
  int samples = 0;
};

Comparison compare(const MugParameters& m, const MugPieces& pieces, int samples, std::uint64_t seed) {
  Comparison c;
  std::mt19937_64 rng(seed);
  const double r = std::max(m.bottom_radius, m.top_radius) + 0.002;
  const Eigen::Vector3d lo(-r, -r, -0.002), hi(mug_handle_outer_point(m).x() + m.handle_thickness + 0.002, r, m.height + 0.002);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double box_volume = (hi - lo).prod();
  const Eigen::Vector3d root_low(mug_handle_center_x(m), 0, m.handle_height - m.handle_radius);
  const Eigen::Vector3d root_high(mug_handle_center_x(m), 0, m.handle_height + m.handle_radius);
  int in_exact = 0, in_pieces = 0;
  for (int i = 0; i < samples; ++i) {
    const Eigen::Vector3d p = lo + (hi - lo).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const bool exact = mug_inside(m, p), piece = pieces.contains(p);
    in_exact += exact;
    in_pieces += piece;
    if (mug_inside(m, p, 0.001) && !piece) ++c.deep_missed;
    const bool near_root = std::min((p - root_low).norm(), (p - root_high).norm()) <= m.handle_thickness + 1e-9;
    if (piece && !mug_inside(m, p, -0.001) && !near_root) ++c.far_added;
  }
  c.samples = samples;
  c.exact_volume = box_volume * in_exact / samples;
  c.pieces_volume = box_volume * in_pieces / samples;
  return c;
}

TEST(MugPieces, MatchTheExactMugWithinAMillimetreAndTwoPercentOfVolume) {
  std::vector<MugParameters> mugs;
  for (int i = 0; i < 10; ++i) mugs.push_back(reference_mug(i));
  for (std::uint64_t seed : {101u, 102u, 103u}) mugs.push_back(sample_mug_parameters(seed, 1.5));  // wider shapes
  for (std::size_t k = 0; k < mugs.size(); ++k) {
    const MugPieces pieces = mug_pieces(mugs[k]);
    EXPECT_EQ(pieces.hulls.size(), 17u);
    EXPECT_EQ(pieces.capsules.size(), 10u);
    const Comparison c = compare(mugs[k], pieces, 200000, 7 + k);
    SCOPED_TRACE("mug " + std::to_string(k));
    EXPECT_EQ(c.deep_missed, 0);
    EXPECT_EQ(c.far_added, 0);
    EXPECT_NEAR(c.pieces_volume / c.exact_volume, 1.0, 0.02);
  }
}

TEST(MugPieces, TooFewWallSegmentsShowInTheComparison) {
  // The comparison can fail: six prisms leave the wall's chords more than a millimetre off the circle.
  const MugParameters m = reference_mug(3);
  const Comparison c = compare(m, mug_pieces(m, {.wall_segments = 6, .handle_capsules = 10}), 100000, 3);
  EXPECT_GT(c.deep_missed + c.far_added, 0);
}

TEST(MugPieces, PiecesAreConvexAndHoldTheirOwnVertices) {
  const MugPieces pieces = mug_pieces(reference_mug(0));
  for (const auto& h : pieces.hulls) {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& v : h.vertices) centre += v / static_cast<double>(h.vertices.size());
    EXPECT_TRUE(h.contains(centre));
    for (const auto& v : h.vertices)
      for (const auto& pl : h.planes) EXPECT_LE(pl.head<3>().dot(v) - pl[3], 1e-12);  // every face bounds every vertex
  }
}

TEST(MugPieces, BadInputIsNamed) {
  MugParameters m = reference_mug(0);
  m.handle_height = m.height;  // the handle would stand above the rim
  EXPECT_THROW(mug_pieces(m), InvalidArgument);
  m = reference_mug(0);
  m.wall_thickness = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(mug_pieces(m), InvalidArgument);
  EXPECT_THROW(mug_pieces(reference_mug(0), {.wall_segments = 3}), InvalidArgument);
  EXPECT_THROW(mug_pieces(reference_mug(0), {.handle_capsules = 1}), InvalidArgument);
}

}  // namespace
}  // namespace nodtamp::world::physics
