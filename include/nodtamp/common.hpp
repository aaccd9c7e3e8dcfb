#pragma once
/// @file common.hpp
/// The error model shared by every part of nodtamp.
///
/// - Bad input (NaN or infinite numbers, wrong sizes, out-of-range values, malformed files) throws
///   nodtamp::InvalidArgument, whose message names the argument and what is wrong with it.
/// - An algorithm that ran on valid input but could not reach its goal (IK did not converge, the planner hit its
///   time limit) returns a result struct whose `status` says why; it never throws for that.

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

namespace nodtamp {

/// The one random engine used across nodtamp, so that a seed reproduces a result everywhere.
using Rng = std::mt19937_64;

/// A named stream of sub-seeds: each stage that draws random numbers takes its seeds from its own stream of the
/// caller's seed, so that results are reproducible from one seed and stages do not share draws.
struct SeedStream {
  std::uint64_t multiplier = 1;  ///< odd constants keep distinct seeds distinct (a bijection mod 2^64)
  std::uint64_t offset = 0;
  std::uint64_t stride = 1;      ///< between consecutive indices (steps, slots, rounds)
};

/// derive_seed(seed, s, i) = seed * s.multiplier + s.offset + i * s.stride (mod 2^64): the one function that derives
/// sub-seeds (the streams are listed in seed_streams below, and the reference world's beside its generators).
constexpr std::uint64_t derive_seed(std::uint64_t seed, SeedStream stream, std::uint64_t index = 0) {
  return seed * stream.multiplier + stream.offset + index * stream.stride;
}

/// The library's sub-seed streams, in one place so that no two stages draw the same numbers by accident.
namespace seed_streams {
inline constexpr SeedStream kPlaceQueries{1, 1, 1};            ///< make_feature_library: a placement skill's queries (index: skill)
inline constexpr SeedStream kObjectQueries{1, 999, 0};         ///< make_feature_library: an object category's queries
inline constexpr SeedStream kRandomSkillChoice{31, 17, 0};     ///< plan_task without skill reasoning: the random skills
inline constexpr SeedStream kTrackingIk{1, 0, 1};              ///< a tracked step's IK (index: step)
inline constexpr SeedStream kGoalDiagnosis{1, 7, 0};           ///< IK that says what an invalid goal touches
inline constexpr SeedStream kRigidPoseEstimate{1, 0, 101};     ///< MimicGen+'s object pose estimate (index: slot)
inline constexpr SeedStream kSkillAdaptation{131, 0, 1};       ///< adapt_skill (index: skill)
inline constexpr SeedStream kTransitionRrt{977, 0, 1};         ///< the transition's RRT-Connect (index: slot)
inline constexpr SeedStream kTransitionGoals{389, 0, 1};       ///< the transition's goal sampling (index: slot)
inline constexpr SeedStream kMoreGoalRounds{1, 0, 7919};       ///< further goal-sampling rounds (index: round)
inline constexpr SeedStream kAdaptStep{7919, 0, 1};            ///< adapt_skill's per-step optimization (index: step)
inline constexpr SeedStream kAnchorRetry{1, 0, 104729};        ///< adapt_skill's anchor-check retries (index: retry)
inline constexpr SeedStream kGoalIk{1000003, 0, 1};            ///< sample_goal_configurations' IK calls (index: call)
inline constexpr SeedStream kLookMotion{1009, 3, 1};           ///< gather_views: a look's motion and goal IK (index: attempt)
inline constexpr SeedStream kCloudFusion{1013, 5, 1};          ///< fuse_clouds' subsample (index: look)
}  // namespace seed_streams

/// Thrown for invalid input; the message says which argument and why.
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Thrown when a file cannot be read or is malformed; the message names the file and the problem and, like
/// InvalidArgument's, starts with "nodtamp: ".
class FileError : public std::runtime_error {
 public:
  explicit FileError(const std::string& what) : std::runtime_error(prefixed(what)) {}
  explicit FileError(const char* what) : FileError(std::string(what)) {}

 private:
  static std::string prefixed(const std::string& what) {
    return what.rfind("nodtamp: ", 0) == 0 ? what : "nodtamp: " + what;
  }
};

namespace detail {

[[noreturn]] inline void fail(const std::string& what) { throw InvalidArgument("nodtamp: " + what); }

/// The whole file as bytes; throws FileError "cannot open <kind> file '<path>'".
inline std::string read_file(const std::string& path, const char* kind) {
  // A directory opens as a stream on Linux (and reads as nothing or fails late): name it instead.
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw FileError(std::string(kind) + " file '" + path + "' is " +
                    (std::filesystem::is_directory(path, ec) ? "a directory" : "not a regular file"));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(std::string("cannot open ") + kind + " file '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Throws unless every coefficient of m is finite.
template <class Derived>
void require_finite(const Eigen::DenseBase<Derived>& m, const char* name) {
  if (!m.allFinite()) fail(std::string(name) + " contains NaN or infinite values");
}

}  // namespace detail
}  // namespace nodtamp
