#pragma once
// Helpers shared by the world-free stage tests of tests/policy/.
#include <gtest/gtest.h>

#include <string>

#include "nodtamp/common.hpp"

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

}  // namespace nodtamp::test
