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
    motion::shortcut_path(wall, path, kResolution, settings, rng);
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
    settings.smoothing_rounds = 3;
    motion::smooth_path(wall, path, kResolution, settings);
    EXPECT_TRUE(motion::path_valid(wall, path, kResolution)) << "from x = " << start_x;
  }
}

/// ThinWall that counts its motion checks and the states they sample (a CountingValidityChecker).
struct CountingWall : ThinWall {
  mutable int motion_checks = 0;
  using ThinWall::motion_valid;
  bool motion_valid(const Q& a, const Q& b, double h, std::uint64_t& states) const {
    ++motion_checks;
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / h)));
    for (int k = 1; k <= n; ++k) {
      ++states;
      if (!valid(a + (static_cast<double>(k) / n) * (b - a))) return false;
    }
    return true;
  }
};
static_assert(collision::CountingValidityChecker<CountingWall>);

/// A staircase below the wall's reach (y < -0.05 is free of it): every vertex shortcut is valid.
motion::Path<Q> staircase(int steps) {
  motion::Path<Q> path{Q(0.0, -0.1)};
  for (int k = 0; k < steps; ++k) {
    path.push_back(path.back() + Q(0.1, 0.0));
    path.push_back(path.back() + Q(0.0, -0.1));
  }
  return path;
}

TEST(PathSimplification, TheStateBudgetStopsShortcutsAndTheResultStaysValid) {
  const CountingWall wall;
  motion::SimplifySettings settings;
  settings.vertex_shortcut_attempts = 0;
  settings.max_state_checks = 40;
  int exhausted = 0;
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    motion::Path<Q> path = staircase(20);
    const double before = motion::path_length(path);
    Rng rng(seed);
    const auto report = motion::shortcut_path(wall, path, kResolution, settings, rng);
    EXPECT_TRUE(motion::path_valid(wall, path, kResolution)) << "seed " << seed;
    EXPECT_LE(motion::path_length(path), before + 1e-12);
    // No check starts past the budget: at most the budget plus one shortcut's three checks (each at most the
    // staircase's diagonal, 2.9 long, over 30 steps).
    EXPECT_LE(report.states, settings.max_state_checks + 3 * 30) << "seed " << seed;
    exhausted += report.budget_exhausted;
  }
  EXPECT_GT(exhausted, 40);  // 40 states cannot pay for the shortcuts this path offers
}

TEST(PathSimplification, PartialShortcutsThatGainTooLittleCostNoCheck) {
  const CountingWall wall;
  motion::SimplifySettings settings;
  settings.vertex_shortcut_attempts = 0;
  // A straight path of four collinear waypoints: every partial shortcut gains nothing.
  motion::Path<Q> path{Q(0.0, -0.2), Q(0.3, -0.2), Q(0.6, -0.2), Q(0.9, -0.2)};
  Rng rng(3);
  const auto report = motion::shortcut_path(wall, path, kResolution, settings, rng);
  EXPECT_EQ(wall.motion_checks, 0);
  EXPECT_EQ(report.states, 0u);
  EXPECT_EQ(report.shortcuts, 0);
  EXPECT_FALSE(report.budget_exhausted);
}

/// Free space where only short motions are valid: no waypoint of a staircase of 0.1 steps joins a non-neighbour.
struct ShortHops {
  using Configuration = Q;
  mutable int motion_checks = 0;
  bool valid(const Q& q) const { return q.allFinite(); }
  bool motion_valid(const Q& a, const Q& b, double) const {
    ++motion_checks;
    return (b - a).norm() <= 0.12;
  }
};
static_assert(collision::ValidityChecker<ShortHops>);

TEST(PathSimplification, VertexShortcutsTryEachPairAtMostOnce) {
  const ShortHops hops;
  motion::Path<Q> path = staircase(4);  // 9 waypoints, 28 pairs i < j - 1, none joinable
  motion::SimplifySettings settings;
  settings.partial_shortcut_attempts = 0;
  Rng rng(1);
  const auto before = path;
  const auto report = motion::shortcut_path(hops, path, kResolution, settings, rng);
  const int n = static_cast<int>(before.size());
  EXPECT_EQ(hops.motion_checks, (n - 1) * (n - 2) / 2);
  EXPECT_EQ(report.shortcuts, 0);
  EXPECT_EQ(path, before);
}

TEST(PathSimplification, BadSettingsAreNamed) {
  const ThinWall wall;
  motion::Path<Q> path = l_shaped_path();
  Rng rng(0);
  const auto expect_named = [&](motion::SimplifySettings s, const char* field) {
    try {
      motion::shortcut_path(wall, path, kResolution, s, rng);
      ADD_FAILURE() << "no error for " << field;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  motion::SimplifySettings s;
  s.min_partial_gain = std::nan("");
  expect_named(s, "min_partial_gain");
  s = {};
  s.partial_patience = 0;
  expect_named(s, "partial_patience");
  s = {};
  s.time_limit_s = 0.0;
  expect_named(s, "time_limit_s");
  s = {};
  s.smoothing_rounds = -1;
  expect_named(s, "smoothing_rounds");
}

}  // namespace
