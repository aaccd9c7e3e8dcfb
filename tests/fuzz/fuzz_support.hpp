#pragma once
// Shared helpers of the libFuzzer targets (scripts/fuzz builds each tests/fuzz/*_fuzz.cpp with clang and
// -fsanitize=fuzzer,address,undefined). A target feeds the bytes to one reader; the reader may return a value or
// throw its documented exception (nodtamp::FileError for files); anything else escaping, a crash, a sanitizer
// report, a leak or a hang is a finding. `check(cond)` traps on a broken post-condition of an accepted input (for
// example a parsed mesh whose indices point outside its vertices), which libFuzzer reports as a crash.
#include <cstddef>
#include <cstdint>
#include <string>

namespace nodtamp::fuzz {

inline std::string as_string(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

inline void check(bool condition) {
  if (!condition) __builtin_trap();
}

}  // namespace nodtamp::fuzz
