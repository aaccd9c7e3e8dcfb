#pragma once
/// @file cpu.hpp
/// Which vector instructions the running CPU has, read once at run time, so that a header-only library compiled with
/// a user's default flags (x86-64: SSE2 only) can still call kernels written for AVX2 and FMA where the CPU has them.
///
/// active_isa() = override if set, else detected_isa(). The detection runs once (a function-local static, safe from
/// several threads); the override is an atomic, meant for tests that compare the kernels with the portable path.

#include <atomic>

namespace nodtamp::simd {

/// The instruction sets the library has kernels for, from the most portable.
enum class Isa {
  kPortable,  ///< whatever the compiler was told to use (Eigen's own vectorisation)
  kAvx2Fma,   ///< x86-64 with AVX2 and FMA (Haswell, Zen and later): the hand-written kernels
};

inline const char* to_string(Isa isa) { return isa == Isa::kAvx2Fma ? "avx2+fma" : "portable"; }

/// Whether this compiler can build the AVX2 kernels (GCC or Clang on x86-64).
inline constexpr bool kAvx2KernelsBuilt =
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    true;
#else
    false;
#endif

/// Whether the translation unit is already compiled for AVX2 and FMA (-march=native or -mavx2 -mfma): then Eigen
/// vectorises for them (or wider) itself and is at least as fast as the kernels.
inline constexpr bool kCompiledForAvx2Fma =
#if defined(__AVX2__) && defined(__FMA__)
    true;
#else
    false;
#endif

/// The best Isa of the running CPU that the kernels support (read once).
inline Isa detected_isa() {
  static const Isa isa = [] {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return Isa::kAvx2Fma;
#endif
    return Isa::kPortable;
  }();
  return isa;
}

namespace detail {
/// -1: no override; otherwise the Isa's value.
inline std::atomic<int>& isa_override() {
  static std::atomic<int> value{-1};
  return value;
}
}  // namespace detail

/// Forces an Isa (tests, benchmarks): kAvx2Fma is only honoured where the CPU has it. Affects every thread.
inline void set_isa_override(Isa isa) { detail::isa_override().store(static_cast<int>(isa)); }
inline void clear_isa_override() { detail::isa_override().store(-1); }

/// The Isa the kernels use now: the override where set (and supported), else the detected one.
inline Isa active_isa() {
  const int forced = detail::isa_override().load(std::memory_order_relaxed);
  const Isa detected = detected_isa();
  if (forced < 0) return detected;
  return static_cast<Isa>(forced) == Isa::kAvx2Fma && detected != Isa::kAvx2Fma ? Isa::kPortable : static_cast<Isa>(forced);
}

}  // namespace nodtamp::simd
