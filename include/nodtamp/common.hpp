#pragma once
/// @file common.hpp
/// The error model shared by every part of nodtamp.
///
/// - Bad input (NaN or infinite numbers, wrong sizes, out-of-range values, malformed files) throws
///   nodtamp::InvalidArgument, whose message names the argument and what is wrong with it.
/// - An algorithm that ran on valid input but could not reach its goal (IK did not converge, the planner hit its
///   time limit) returns a result struct whose `status` says why; it never throws for that.

#include <Eigen/Core>
#include <random>
#include <stdexcept>
#include <string>

namespace nodtamp {

/// The one random engine used across nodtamp, so that a seed reproduces a result everywhere.
using Rng = std::mt19937_64;

/// Thrown for invalid input; the message says which argument and why.
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Thrown when a file cannot be read or is malformed; the message names the file and the problem.
class FileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace detail {

[[noreturn]] inline void fail(const std::string& what) { throw InvalidArgument("nodtamp: " + what); }

/// Throws unless every coefficient of m is finite.
template <class Derived>
void require_finite(const Eigen::DenseBase<Derived>& m, const char* name) {
  if (!m.allFinite()) fail(std::string(name) + " contains NaN or infinite values");
}

}  // namespace detail
}  // namespace nodtamp
