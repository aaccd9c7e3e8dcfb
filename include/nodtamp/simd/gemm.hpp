#pragma once
/// @file gemm.hpp
/// C = A B for float matrices, dispatched at run time: an AVX2+FMA kernel where the CPU has it and the translation
/// unit is not already compiled for AVX2 (see cpu.hpp), else Eigen's product. The two agree to float rounding (the
/// kernel sums each dot product in order; Eigen blocks it), so results may differ in the last bits between machines.
///
/// Identity: gemm(C, A, B) leaves C = A * B for any shapes with A.cols() == B.rows() and C of size A.rows() x B.cols().
/// Blocks of column-major matrices (middleRows, a column range) are fine as long as their inner stride is 1.

#include <Eigen/Core>
#include <nodtamp/common.hpp>
#include <nodtamp/simd/cpu.hpp>

#include <cstring>

namespace nodtamp::simd {

namespace detail {

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
using Float8 = float __attribute__((vector_size(32)));

/// C[0:16, 0:N] (+)= A[0:16, 0:k] B[0:k, 0:N] (column-major, leading dimensions lda, ldb, ldc), N = 6 or 4:
/// 2N accumulators, two A vectors and one broadcast stay in the 16 ymm registers. Six columns keep twelve FMAs in
/// flight, enough to cover the FMA latency on both ports (the encoder's block products at -O2, before the unroll
/// pragma: 185 -> 146 ms against 16 x 4, one scratch run each).
template <bool Accumulate, int N>
__attribute__((target("avx2,fma"), always_inline)) inline void gemm_tile_16xn(const float* a, Eigen::Index lda,
                                                                              const float* b, Eigen::Index ldb, float* c,
                                                                              Eigen::Index ldc, Eigen::Index k) {
  // The j loops are unrolled by pragma: at -O2 (RelWithDebInfo, distribution builds) GCC 12 kept them rolled and acc
  // in memory, which made the kernel 2.8x slower than at -O3.
  Float8 acc[2][N] = {};
  if constexpr (Accumulate)
#pragma GCC unroll 6
    for (int j = 0; j < N; ++j) {
      std::memcpy(&acc[0][j], c + j * ldc, sizeof(Float8));
      std::memcpy(&acc[1][j], c + j * ldc + 8, sizeof(Float8));
    }
  for (Eigen::Index p = 0; p < k; ++p) {
    Float8 a0, a1;
    std::memcpy(&a0, a + p * lda, sizeof a0);
    std::memcpy(&a1, a + p * lda + 8, sizeof a1);
#pragma GCC unroll 6
    for (int j = 0; j < N; ++j) {
      const float bv = b[j * ldb + p];
      const Float8 bj = {bv, bv, bv, bv, bv, bv, bv, bv};
      acc[0][j] += a0 * bj;
      acc[1][j] += a1 * bj;
    }
  }
#pragma GCC unroll 6
  for (int j = 0; j < N; ++j) {
    std::memcpy(c + j * ldc, &acc[0][j], sizeof(Float8));
    std::memcpy(c + j * ldc + 8, &acc[1][j], sizeof(Float8));
  }
}

/// The full tiles of C (+)= A B: 16 x 6, then one 16 x 4 where four columns are left; leaves the bottom m % 16 rows
/// and the right columns that fill no tile (n % 6 % 4 of them) alone; returns how many columns it covered.
template <bool Accumulate>
__attribute__((target("avx2,fma"))) inline Eigen::Index gemm_tiles_avx2(const float* a, Eigen::Index lda, const float* b,
                                                                        Eigen::Index ldb, float* c, Eigen::Index ldc,
                                                                        Eigen::Index m, Eigen::Index n, Eigen::Index k) {
  Eigen::Index j = 0;
  for (; j + 6 <= n; j += 6)
    for (Eigen::Index i = 0; i + 16 <= m; i += 16)
      gemm_tile_16xn<Accumulate, 6>(a + i, lda, b + j * ldb, ldb, c + j * ldc + i, ldc, k);
  if (j + 4 <= n) {
    for (Eigen::Index i = 0; i + 16 <= m; i += 16)
      gemm_tile_16xn<Accumulate, 4>(a + i, lda, b + j * ldb, ldb, c + j * ldc + i, ldc, k);
    j += 4;
  }
  return j;
}
#endif

}  // namespace detail

namespace detail {

template <bool Accumulate>
void dispatched_gemm(Eigen::Ref<Eigen::MatrixXf>& c, const Eigen::Ref<const Eigen::MatrixXf>& a,
                     const Eigen::Ref<const Eigen::MatrixXf>& b) {
  const Eigen::Index m = a.rows(), k = a.cols(), n = b.cols();
  if (b.rows() != k || c.rows() != m || c.cols() != n)
    nodtamp::detail::fail("simd::gemm: shapes " + std::to_string(m) + "x" + std::to_string(k) + " times " +
                          std::to_string(b.rows()) + "x" + std::to_string(n) + " into " + std::to_string(c.rows()) +
                          "x" + std::to_string(c.cols()));
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  if (!kCompiledForAvx2Fma && active_isa() == Isa::kAvx2Fma && m >= 16 && n >= 4 && k > 0) {
    const Eigen::Index m16 = m - m % 16;
    const Eigen::Index n4 = gemm_tiles_avx2<Accumulate>(a.data(), a.outerStride(), b.data(), b.outerStride(), c.data(),
                                                        c.outerStride(), m16, n, k);
    if constexpr (Accumulate) {
      if (m16 < m) c.bottomRows(m - m16).noalias() += a.bottomRows(m - m16) * b;
      if (n4 < n) c.topRightCorner(m16, n - n4).noalias() += a.topRows(m16) * b.rightCols(n - n4);
    } else {
      if (m16 < m) c.bottomRows(m - m16).noalias() = a.bottomRows(m - m16) * b;
      if (n4 < n) c.topRightCorner(m16, n - n4).noalias() = a.topRows(m16) * b.rightCols(n - n4);
    }
    return;
  }
#endif
  if constexpr (Accumulate) c.noalias() += a * b;
  else c.noalias() = a * b;
}

}  // namespace detail

/// c = a * b (see the file comment); c must not alias a or b.
inline void gemm(Eigen::Ref<Eigen::MatrixXf> c, const Eigen::Ref<const Eigen::MatrixXf>& a,
                 const Eigen::Ref<const Eigen::MatrixXf>& b) {
  detail::dispatched_gemm<false>(c, a, b);
}

/// c += a * b; c must not alias a or b.
inline void gemm_add(Eigen::Ref<Eigen::MatrixXf> c, const Eigen::Ref<const Eigen::MatrixXf>& a,
                     const Eigen::Ref<const Eigen::MatrixXf>& b) {
  detail::dispatched_gemm<true>(c, a, b);
}

}  // namespace nodtamp::simd
