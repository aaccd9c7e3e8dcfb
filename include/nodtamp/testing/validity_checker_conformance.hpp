#pragma once
/// @file validity_checker_conformance.hpp
/// Conformance suite for collision::ValidityChecker (collision/validity_checker.hpp), run on a user's checker in
/// one line, from any test framework:
///   const auto report = nodtamp::testing::check_validity_checker(scene, scene.robot());  // configurations from a robot
///   const auto report = nodtamp::testing::check_validity_checker(checker, [](nodtamp::Rng& rng) { ... });  // or yours
///   EXPECT_TRUE(report.passed()) << report.summary();
///
/// The concept: valid(q) = q within the joint limits and collision free; motion_valid(a, b, h) = valid(a + s (b - a))
/// for every s in {k / n : k = 1..n}, n = ceil(|b - a| / h): the end b is checked, the start a is taken as already
/// checked (by design: a planner checks each state once, and an edge starts where the last one ended).
/// What the suite tests (check names in brackets), on configurations q drawn from the sampler and motions (a, b)
/// between pairs of them (the whole segment, and a short piece of it, short_motion_steps * h long, in both
/// directions), all with h = settings.resolution:
/// - [checker.valid_deterministic]: valid(q) gives the same answer twice; [checker.motion_deterministic]: so does
///   motion_valid(a, b, h).
/// - [checker.motion_same_end]: motion_valid(q, q, h) == valid(q) (the motion q -> q is the state q).
/// - [checker.motion_end]: motion_valid(a, b, h) implies valid(b). Nothing is asked of a: an invalid start may
///   give true (the convention above); a checker that also checks a is conforming too.
/// - [checker.motion_dense]: when valid(a) and valid(b) and the segment, sampled at step h / dense_factor, has a run
///   of invalid samples at least h + one step long, motion_valid(a, b, h) is false: every discretization with step
///   <= h puts a state in that run. (A run shorter than h may be missed by a conforming checker, so it is not
///   counted; the suite assumes invalid sets are not thinner than the dense step.)
/// - [checker.motion_reverse], only with settings.check_reverse_motion: motion_valid(a, b, h) ==
///   motion_valid(b, a, h) for valid a and b. The concept's grid is the same set of states both ways in exact
///   arithmetic, but it does not promise equal answers under rounding, so this is off unless the checker promises it.
/// - [checker.threads]: valid and motion_valid called on the same const checker from settings.threads threads at
///   once give the single-threaded answers, configuration by configuration. The concept itself says nothing of
///   threads; collision::Scene promises it, FclChecker does not (use threads = 1 for such a checker).
/// - [checker.limits], only with the robot overload: a configuration outside the robot's limits is not valid.
/// Not checked: bad sizes (the concept does not document a throw; fixed-size configurations cannot be mis-sized),
/// the count overload of CountingValidityChecker.
///
/// What the user passes: the checker (as const) and a source of configurations that reaches both valid and
/// invalid ones: a robot (configurations uniform in its limits widened by limit_margin of the range on each side),
/// or any callable Configuration(Rng&). What the suite needs of the checker: the concept, and (unless threads = 1)
/// that its const members may run concurrently.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "nodtamp/collision/validity_checker.hpp"
#include "nodtamp/common.hpp"
#include "nodtamp/robot/robot_concept.hpp"
#include "nodtamp/testing/conformance_report.hpp"
#include "nodtamp/testing/robot_conformance.hpp"

namespace nodtamp::testing {

struct ValidityCheckerConformanceSettings {
  std::uint64_t seed = 0;        ///< seeds the sampler's engine
  int samples = 48;              ///< configurations for the state checks
  int motions = 24;              ///< pairs (a, b); each gives 4 motions (a -> b, b -> a, and a short piece both ways)
  double resolution = 0.05;      ///< h passed to motion_valid (joint-space L2 step)
  int dense_factor = 8;          ///< the segment is sampled at h / dense_factor for checker.motion_dense
  double short_motion_steps = 6; ///< length of the short motions, in units of h
  int threads = 3;               ///< threads of the concurrency check; 1 skips it
  bool check_reverse_motion = false;  ///< also require motion_valid(a, b) == motion_valid(b, a) for valid a, b
  double limit_margin = 0.05;    ///< robot overload: sample this fraction of each joint's range beyond its limits
  long max_dense_samples = 200000;  ///< a motion needing more dense samples is skipped (with a note)
};

/// Throws InvalidArgument naming the field unless the settings are usable.
inline void validate(const ValidityCheckerConformanceSettings& s) {
  if (s.samples < 1) detail::fail("ValidityCheckerConformanceSettings.samples must be >= 1");
  if (s.motions < 0) detail::fail("ValidityCheckerConformanceSettings.motions must be >= 0");
  if (!(s.resolution > 0.0) || !std::isfinite(s.resolution))
    detail::fail("ValidityCheckerConformanceSettings.resolution must be finite and > 0");
  if (s.dense_factor < 2) detail::fail("ValidityCheckerConformanceSettings.dense_factor must be >= 2");
  if (!(s.short_motion_steps > 0.0) || !std::isfinite(s.short_motion_steps))
    detail::fail("ValidityCheckerConformanceSettings.short_motion_steps must be finite and > 0");
  if (s.threads < 1 || s.threads > 64) detail::fail("ValidityCheckerConformanceSettings.threads must lie in [1, 64]");
  if (!(s.limit_margin >= 0.0) || !std::isfinite(s.limit_margin))
    detail::fail("ValidityCheckerConformanceSettings.limit_margin must be finite and >= 0");
  if (s.max_dense_samples < 2) detail::fail("ValidityCheckerConformanceSettings.max_dense_samples must be >= 2");
}

namespace conformance_detail {

template <class C>
struct Motion {
  typename C::Configuration a, b;
};

/// The checks on configurations `states` and motions `motions` (shared by both overloads).
template <collision::ValidityChecker C>
void check_checker_on(const C& checker, const std::vector<typename C::Configuration>& states,
                      const std::vector<Motion<C>>& motions, const ValidityCheckerConformanceSettings& settings,
                      ConformanceReport& report) {
  using Configuration = typename C::Configuration;
  const double h = settings.resolution;
  std::vector<char> state_valid(states.size(), 0), motion_answer(motions.size(), 0);

  // ---- states: determinism, q -> q ----------------------------------------------------------------------------
  for (std::size_t i = 0; i < states.size(); ++i) {
    const Configuration& q = states[i];
    guarded(report, "checker.valid_deterministic", [&] {
      const bool first = checker.valid(q), second = checker.valid(q);
      state_valid[i] = first;
      report.expect(first == second, "checker.valid_deterministic", [&] {
        return "valid(q) at q = " + format(q) + " was " + (first ? "true" : "false") + ", then " + (second ? "true" : "false");
      });
    });
    guarded(report, "checker.motion_same_end", [&] {
      const bool same = checker.motion_valid(q, q, h);
      report.expect(same == static_cast<bool>(state_valid[i]), "checker.motion_same_end", [&] {
        return "motion_valid(q, q) = " + std::string(same ? "true" : "false") + " but valid(q) = " +
               (state_valid[i] ? "true" : "false") + " at q = " + format(q);
      });
    });
  }

  // ---- motions: determinism, the end, dense sampling, reverse -------------------------------------------------
  int between_valid = 0, forced_invalid = 0;  // for the note: how much the dense check had to bite on
  for (std::size_t m = 0; m < motions.size(); ++m) {
    const Configuration& a = motions[m].a;
    const Configuration& b = motions[m].b;
    guarded(report, "checker.motion_end", [&] {
      const bool first = checker.motion_valid(a, b, h), second = checker.motion_valid(a, b, h);
      motion_answer[m] = first;
      report.expect(first == second, "checker.motion_deterministic", [&] {
        return "motion_valid(a, b) was " + std::string(first ? "true" : "false") + ", then " + (second ? "true" : "false") +
               " for a = " + format(a) + ", b = " + format(b);
      });
      const bool b_valid = checker.valid(b);
      report.expect(!first || b_valid, "checker.motion_end", [&] {
        return "motion_valid(a, b) is true but valid(b) is false, b = " + format(b) + " (a = " + format(a) + ")";
      });
      const bool a_valid = checker.valid(a);
      if (!a_valid || !b_valid) return;  // checker.motion_dense is about motions between valid states
      ++between_valid;
      const double length = (b - a).norm();
      const double dense_step = h / settings.dense_factor;
      const double count = std::ceil(length / dense_step);
      if (!(count <= static_cast<double>(settings.max_dense_samples))) {
        report.note("a motion of length " + format(length) + " needs more than max_dense_samples dense samples: not sampled");
        return;
      }
      const long n = std::max(1L, static_cast<long>(count));
      const double step = length / static_cast<double>(n);
      // Longest run of consecutive invalid samples a + (k / n)(b - a), k = 1..n-1.
      long run = 0, longest = 0, longest_end = 0;
      for (long k = 1; k < n; ++k) {
        const Configuration q = a + (static_cast<double>(k) / static_cast<double>(n)) * (b - a);
        if (!checker.valid(q)) {
          if (++run > longest) {
            longest = run;
            longest_end = k;
          }
        } else {
          run = 0;
        }
      }
      // A run of r samples spans (r - 1) steps; require h plus one step of margin.
      const bool must_fail = longest >= 2 && static_cast<double>(longest - 1) * step >= h + step;
      if (must_fail) {
        ++forced_invalid;
        report.expect(!first, "checker.motion_dense", [&] {
          const long begin = longest_end - longest + 1;
          return "motion_valid(a, b, " + format(h) + ") is true although valid(a) and valid(b) and the states at s in [" +
                 format(static_cast<double>(begin) / static_cast<double>(n)) + ", " +
                 format(static_cast<double>(longest_end) / static_cast<double>(n)) + "] of a + s (b - a) are invalid (a run of " +
                 format(static_cast<double>(longest - 1) * step) + " in joint space, longer than the resolution); a = " +
                 format(a) + ", b = " + format(b);
        });
      }
      if (settings.check_reverse_motion) {
        const bool reverse = checker.motion_valid(b, a, h);
        report.expect(reverse == first, "checker.motion_reverse", [&] {
          return "motion_valid(a, b) = " + std::string(first ? "true" : "false") + " but motion_valid(b, a) = " +
                 (reverse ? "true" : "false") + " for valid a = " + format(a) + ", b = " + format(b);
        });
      }
    });
  }

  const auto valid_states = std::count(state_valid.begin(), state_valid.end(), char{1});
  report.note(std::to_string(valid_states) + " of " + std::to_string(states.size()) + " sampled configurations valid; " +
              std::to_string(between_valid) + " of " + std::to_string(motions.size()) + " motions between valid states, " +
              std::to_string(forced_invalid) + " of them crossing an invalid run longer than the resolution");
  if (valid_states == 0 || valid_states == static_cast<long>(states.size()))
    report.note("every sampled configuration had the same validity: the sampler should reach valid and invalid ones");

  // ---- several threads on the same const checker ---------------------------------------------------------------
  if (settings.threads > 1) {
    guarded(report, "checker.threads", [&] {
      const std::size_t ns = states.size(), nm = motions.size(), total = ns + nm;
      const auto threads = static_cast<std::size_t>(settings.threads);
      std::vector<std::vector<char>> answers(threads, std::vector<char>(total, 0));
      const auto errors = run_concurrently(settings.threads, [&](int t) {
        // Each thread starts at a different place, so that different queries overlap in time.
        for (std::size_t k = 0; k < total; ++k) {
          const std::size_t i = (k + static_cast<std::size_t>(t) * total / threads) % total;
          answers[static_cast<std::size_t>(t)][i] =
              i < ns ? checker.valid(states[i]) : checker.motion_valid(motions[i - ns].a, motions[i - ns].b, h);
        }
      });
      for (std::size_t t = 0; t < threads; ++t) {
        if (!report.expect(errors[t].empty(), "checker.threads", [&] { return "thread " + std::to_string(t) + " " + errors[t]; }))
          continue;
        for (std::size_t i = 0; i < total; ++i) {
          const bool expected = i < ns ? state_valid[i] : motion_answer[i - ns];
          report.expect(static_cast<bool>(answers[t][i]) == expected, "checker.threads", [&] {
            return (i < ns ? "valid(q) at q = " + format(states[i])
                           : "motion_valid(a, b) for a = " + format(motions[i - ns].a) + ", b = " + format(motions[i - ns].b)) +
                   " is " + (answers[t][i] ? "true" : "false") + " on thread " + std::to_string(t) + " of " +
                   std::to_string(threads) + " but " + (expected ? "true" : "false") + " on one thread";
          });
        }
      }
    });
  }
}

/// States and motions drawn from `sample`: `samples` states, then `motions` pairs each giving a -> b, b -> a and a
/// short piece of a -> b both ways.
template <collision::ValidityChecker C, class Sampler>
void draw(Sampler& sample, const ValidityCheckerConformanceSettings& settings,
          std::vector<typename C::Configuration>& states, std::vector<Motion<C>>& motions) {
  using Configuration = typename C::Configuration;
  Rng rng(settings.seed);
  for (int i = 0; i < settings.samples; ++i) states.push_back(Configuration(sample(rng)));
  const double short_length = settings.short_motion_steps * settings.resolution;
  for (int i = 0; i < settings.motions; ++i) {
    const Configuration a = sample(rng), b = sample(rng);
    motions.push_back({a, b});
    motions.push_back({b, a});
    const double length = (b - a).norm();
    if (!(length > short_length) || !std::isfinite(length)) continue;
    const Configuration c = a + (short_length / length) * (b - a);
    motions.push_back({a, c});
    motions.push_back({c, a});
  }
}

}  // namespace conformance_detail

/// Runs the ValidityChecker checks (see the file comment) on configurations from `sample`, a callable
/// Configuration(Rng&) that should reach both valid and invalid configurations. Throws InvalidArgument for bad
/// settings or for a sampler that returns configurations of different sizes.
template <collision::ValidityChecker C, class Sampler>
  requires std::invocable<Sampler&, Rng&> &&
           std::convertible_to<std::invoke_result_t<Sampler&, Rng&>, typename C::Configuration>
ConformanceReport check_validity_checker(const C& checker, Sampler&& sample,
                                         const ValidityCheckerConformanceSettings& settings = {}) {
  namespace cd = conformance_detail;
  validate(settings);
  ConformanceReport report;
  report.subject = "ValidityChecker";
  std::vector<typename C::Configuration> states;
  std::vector<cd::Motion<C>> motions;
  cd::draw<C>(sample, settings, states, motions);
  for (const auto& q : states)
    if (q.size() != states.front().size()) detail::fail("check_validity_checker: the sampler returned configurations of different sizes");
  cd::check_checker_on(checker, states, motions, settings, report);
  return report;
}

/// The same, with configurations uniform in `robot`'s limits widened by settings.limit_margin of each joint's range
/// on each side; also checks that configurations outside the limits are not valid [checker.limits]. `robot` is the
/// robot whose limits the checker enforces (e.g. scene.robot()).
template <collision::ValidityChecker C, robot::Robot R>
  requires std::same_as<typename R::Configuration, typename C::Configuration>
ConformanceReport check_validity_checker(const C& checker, const R& robot,
                                         const ValidityCheckerConformanceSettings& settings = {}) {
  namespace cd = conformance_detail;
  using Configuration = typename C::Configuration;
  validate(settings);
  const Configuration lo = robot.lower_limits(), hi = robot.upper_limits();
  if (lo.size() != robot.dof() || hi.size() != robot.dof() || !lo.allFinite() || !hi.allFinite() ||
      !(lo.array() <= hi.array()).all())
    detail::fail("check_validity_checker: the robot's limits are unusable (run check_robot on it)");
  const Configuration margin = settings.limit_margin * (hi - lo);
  const Configuration wide_lo = lo - margin, wide_hi = hi + margin;
  auto sample = [&](Rng& rng) { return robot::uniform_in_limits(wide_lo, wide_hi, rng); };
  ConformanceReport report;
  report.subject = "ValidityChecker";
  std::vector<Configuration> states;
  std::vector<cd::Motion<C>> motions;
  cd::draw<C>(sample, settings, states, motions);
  cd::check_checker_on(checker, states, motions, settings, report);
  int outside = 0;
  for (const Configuration& q : states) {
    const bool out = (q.array() < lo.array()).any() || (q.array() > hi.array()).any();
    if (!out) continue;
    ++outside;
    cd::guarded(report, "checker.limits", [&] {
      report.expect(!checker.valid(q), "checker.limits", [&] {
        return "valid(q) is true for q = " + cd::format(q) + " outside the limits [" + cd::format(lo) + ", " + cd::format(hi) + "]";
      });
    });
  }
  if (outside == 0) report.note("no sampled configuration fell outside the limits: checker.limits did not run");
  return report;
}

}  // namespace nodtamp::testing
