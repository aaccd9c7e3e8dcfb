#pragma once
// Helpers shared by the world-free stage tests of tests/policy/.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>

#include "nodtamp/common.hpp"
#include "nodtamp/descriptor/descriptor_field.hpp"

namespace nodtamp::test {

/// The message of the InvalidArgument that f() throws; records a test failure when it throws none.
template <class F>
std::string invalid_argument_message(F&& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InvalidArgument thrown";
  return {};
}

/// Whether `message` contains `part`.
inline bool has(const std::string& message, const std::string& part) { return message.find(part) != std::string::npos; }

/// n points uniformly on the surface of the box with half extents h, shifted up by h.z() (object frame: the bottom
/// face centred at the origin).
inline descriptor::Points box_cloud(const Eigen::Vector3d& h, int n, std::uint64_t seed) {
  Rng rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double areas[3] = {h.y() * h.z(), h.x() * h.z(), h.x() * h.y()};  // faces normal to x, y, z (each twice)
  const double total = areas[0] + areas[1] + areas[2];
  descriptor::Points p(3, n);
  for (int i = 0; i < n; ++i) {
    const double pick = 0.5 * (u(rng) + 1.0) * total;
    const int axis = pick < areas[0] ? 0 : pick < areas[0] + areas[1] ? 1 : 2;
    Eigen::Vector3d q(u(rng) * h.x(), u(rng) * h.y(), u(rng) * h.z());
    q[axis] = (u(rng) < 0.0 ? -1.0 : 1.0) * h[axis];
    q.z() += h.z();
    p.col(i) = q;
  }
  return p;
}

}  // namespace nodtamp::test
