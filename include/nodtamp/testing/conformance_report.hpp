#pragma once
/// @file conformance_report.hpp
/// What a conformance suite (nodtamp/testing/*_conformance.hpp) found, independent of any test framework:
/// every check it evaluated, and one message per failed check naming the check, so that a user's test reads
///   const auto report = nodtamp::testing::check_robot(my_arm);
///   EXPECT_TRUE(report.passed()) << report.summary();      // GoogleTest
///   REQUIRE(report.passed());                               // Catch2, with INFO(report.summary())
///   assert(report.passed());                                // plain C++
///
/// Messages read "<check>: <what was wrong, with the numbers>", <check> a stable dotted name ("robot.jacobian",
/// "checker.motion_dense", "field.invariance"); failed(name) asks whether a given check failed.
///
/// Bad settings or bad inputs to a suite throw nodtamp::InvalidArgument (a mistake of the caller); a type that does
/// not conform, including one that throws where it must not, is reported here, never thrown.

#include <algorithm>
#include <exception>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace nodtamp::testing {

struct ConformanceReport {
  /// At most this many messages are kept per check; the rest are counted in failed_by_check only.
  static constexpr int kMessagesPerCheck = 5;

  std::string subject;                     ///< what was checked, e.g. "Robot" (set by the suite)
  int checks = 0;                          ///< checks evaluated
  int failed_checks = 0;                   ///< checks that failed (also those whose message was not kept)
  std::vector<std::string> failures;       ///< "<check>: <message>" for each failed check, up to the cap per check
  std::map<std::string, int> failed_by_check;  ///< failed checks per check name
  std::vector<std::string> notes;          ///< what was skipped and why (an optional concept the type does not model)

  /// No check failed.
  bool passed() const { return failed_checks == 0; }

  /// True when the check named `check` failed at least once.
  bool failed(std::string_view check) const { return failed_by_check.count(std::string(check)) > 0; }

  /// "Robot: 412 checks passed" or "Robot: 3 of 412 checks FAILED" followed by one line per kept message and the
  /// notes.
  std::string summary() const {
    std::ostringstream out;
    out << (subject.empty() ? std::string("conformance") : subject) << ": ";
    if (passed()) out << checks << " checks passed";
    else out << failed_checks << " of " << checks << " checks FAILED";
    for (const auto& f : failures) out << "\n  - " << f;
    const std::map<std::string, int> kept = kept_messages();
    for (const auto& [name, count] : failed_by_check) {
      const auto it = kept.find(name);
      const int listed = it == kept.end() ? 0 : it->second;
      if (count > listed) out << "\n  - " << name << ": " << (count - listed) << " more failures not listed";
    }
    for (const auto& n : notes) out << "\n  note: " << n;
    return out.str();
  }

  /// Counts one check; when `ok` is false records "<check>: " + message() (message is only evaluated then).
  template <class Message>
  bool expect(bool ok, std::string_view check, Message&& message) {
    ++checks;
    if (!ok) fail(check, std::forward<Message>(message)());
    return ok;
  }

  /// Records a failed check (counted as one check).
  void fail(std::string_view check, const std::string& message) {
    ++failed_checks;
    int& count = failed_by_check[std::string(check)];
    if (++count <= kMessagesPerCheck) failures.push_back(std::string(check) + ": " + message);
  }

  void note(std::string text) { notes.push_back(std::move(text)); }

  /// Adds another report's checks, failures and notes to this one (e.g. check_robot and check_sphere_robot).
  void merge(const ConformanceReport& other) {
    checks += other.checks;
    failed_checks += other.failed_checks;
    std::map<std::string, int> kept = kept_messages();
    for (const auto& f : other.failures) {
      const std::string name = check_name(f);
      if (kept[name] < kMessagesPerCheck) {
        failures.push_back(f);
        ++kept[name];
      }
    }
    for (const auto& [name, count] : other.failed_by_check) failed_by_check[name] += count;
    notes.insert(notes.end(), other.notes.begin(), other.notes.end());
    if (subject.empty()) subject = other.subject;
    else if (!other.subject.empty() && other.subject != subject) subject += " + " + other.subject;
  }

 private:
  static std::string check_name(const std::string& failure) { return failure.substr(0, failure.find(':')); }
  std::map<std::string, int> kept_messages() const {
    std::map<std::string, int> kept;
    for (const auto& f : failures) ++kept[check_name(f)];
    return kept;
  }
};

namespace conformance_detail {

/// "[a, b, c]" with 6 significant digits: the numbers in failure messages.
template <class Derived>
std::string format(const Eigen::DenseBase<Derived>& v) {
  std::ostringstream out;
  out.precision(6);
  out << "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) out << (i ? ", " : "") << v.derived().coeff(i);
  out << "]";
  return out.str();
}

inline std::string format(double x) {
  std::ostringstream out;
  out.precision(6);
  out << x;
  return out.str();
}

/// What an exception says, for "threw ..." messages.
inline std::string describe(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const std::exception& x) {
    return x.what();
  } catch (...) {
    return "an exception that is not a std::exception";
  }
}

/// Runs body(); an exception becomes a failure of `check` ("threw: ...") instead of leaving the suite.
template <class Body>
void guarded(ConformanceReport& report, std::string_view check, Body&& body) {
  try {
    body();
  } catch (...) {
    report.fail(check, "threw: " + describe(std::current_exception()));
  }
}

}  // namespace conformance_detail
}  // namespace nodtamp::testing
