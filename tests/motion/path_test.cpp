// Path simplification keeps rrt_connect's promise: every segment of the result passes motion_valid itself. A motion
// check samples at fixed steps, so a thin obstacle can fall between the samples of a segment and on a sample of a
// piece of it; the pieces a shortcut or a corner cut keeps must therefore be checked again. Here a wall 2 cm thick
// (0.3 tall) stands across the first segment of an L-shaped path, between the 10 cm samples of that segment, so
// that shortcuts must start right of it and keep a piece of the first segment that crosses it.
#include <gtest/gtest.h>

#include <cmath>

#include "nodtamp/collision/validity_checker.hpp"
#include "nodtamp/motion/path.hpp"

namespace {

using namespace nodtamp;
using Q = Eigen::Vector2d;

/// The plane less a thin wall; motion checks sample b - a at n = ceil(|b - a| / h) equal steps (a itself skipped),
/// as collision::Scene does.
struct ThinWall {
  using Configuration = Q;
  bool valid(const Q& q) const { return !(std::abs(q.x() - 0.15) <= 0.01 && q.y() >= -0.05 && q.y() <= 0.3); }
  bool motion_valid(const Q& a, const Q& b, double h) const {
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / h)));
    for (int k = 1; k <= n; ++k)
      if (!valid(a + (static_cast<double>(k) / n) * (b - a))) return false;
    return true;
  }
};
static_assert(collision::ValidityChecker<ThinWall>);

constexpr double kResolution = 0.1;

motion::Path<Q> l_shaped_path() { return {Q(0.0, 0.0), Q(1.0, 0.0), Q(1.0, 1.0)}; }

TEST(PathSimplification, TheLShapedPathIsValidAtItsResolutionAndItsPiecesNeedNotBe) {
  const ThinWall wall;
  EXPECT_TRUE(motion::path_valid(wall, l_shaped_path(), kResolution));  // samples at x = 0.1, 0.2: the wall between
  EXPECT_FALSE(wall.motion_valid(Q(0.0, 0.0), Q(0.3, 0.0), 0.08));       // a finer piece's samples hit it (x = 0.15)
  EXPECT_FALSE(wall.motion_valid(Q(0.0, 0.0), Q(0.31, 0.0), kResolution)); // and so do this piece's (4 steps)
}

TEST(PathSimplification, ShortcutsKeepEverySegmentValidOverManySeeds) {
  const ThinWall wall;
  motion::SimplifySettings settings;
  settings.vertex_shortcut_attempts = 0;  // the corner itself cannot be cut from its ends: only partial shortcuts
  int shortened = 0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    motion::Path<Q> path = l_shaped_path();
    Rng rng(seed);
    std::uint64_t states = 0;
    motion::shortcut_path(wall, path, kResolution, settings, rng, states);
    EXPECT_TRUE(motion::path_valid(wall, path, kResolution)) << "seed " << seed;
    shortened += motion::path_length(path) < 2.0 - 1e-9;
  }
  EXPECT_GT(shortened, 150);  // the shortcuts do happen
}

TEST(PathSimplification, CornerCuttingKeepsEverySegmentValid) {
  const ThinWall wall;
  motion::SimplifySettings settings;
  // From (0.46, 0): a first cut at 0.345 leaves a piece whose samples hit the wall; rounds of cuts walk toward it.
  for (const double start_x : {0.2, 0.3, 0.46, 0.6}) {
    motion::Path<Q> path{Q(0.0, 0.0), Q(start_x, 0.0), Q(start_x, 0.5), Q(1.0, 0.5)};
    ASSERT_TRUE(motion::path_valid(wall, path, kResolution)) << start_x;
    std::uint64_t states = 0;
    motion::smooth_path(wall, path, kResolution, settings, states);
    EXPECT_TRUE(motion::path_valid(wall, path, kResolution)) << "from x = " << start_x;
  }
}

}  // namespace
