// The dispatched float product against a double-precision reference, on both kernels (the AVX2+FMA one where the
// CPU has it, and the portable one), over shapes with and without full 16 x 6 and 16 x 4 tiles and over blocks of larger
// matrices; and the run-time choice itself.
#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <vector>

#include "nodtamp/simd/cpu.hpp"
#include "nodtamp/simd/gemm.hpp"

namespace {

using namespace nodtamp;
using Eigen::MatrixXd;
using Eigen::MatrixXf;

/// Restores automatic dispatch when a test ends.
struct IsaScope {
  explicit IsaScope(simd::Isa isa) { simd::set_isa_override(isa); }
  ~IsaScope() { simd::clear_isa_override(); }
};

/// |c - a b| <= 2 k eps (|a| |b|) elementwise: the standard bound for a float dot product of length k, whatever the
/// order of its sums (computed in double).
void expect_product(const MatrixXf& c, const MatrixXf& a, const MatrixXf& b, const MatrixXf& c0, const char* what) {
  const MatrixXd exact = c0.cast<double>() + a.cast<double>() * b.cast<double>();
  const MatrixXd bound = (c0.cast<double>().cwiseAbs() + a.cast<double>().cwiseAbs() * b.cast<double>().cwiseAbs()) *
                             (2.0 * static_cast<double>(a.cols() + 1) * std::numeric_limits<float>::epsilon()) +
                         MatrixXd::Constant(c.rows(), c.cols(), 1e-30);
  const MatrixXd excess = (c.cast<double>() - exact).cwiseAbs() - bound;
  EXPECT_LE(excess.maxCoeff(), 0.0) << what << " " << a.rows() << "x" << a.cols() << " * " << b.rows() << "x" << b.cols();
}

}  // namespace

TEST(Gemm, BothKernelsMatchTheProductWithinFloatRounding) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const auto random = [&](Eigen::Index r, Eigen::Index c) {
    MatrixXf m(r, c);
    for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
    return m;
  };
  const std::vector<Eigen::Index> rows = {1, 15, 16, 17, 40, 256}, cols = {1, 3, 4, 5, 6, 10, 11, 13, 500}, depths = {1, 7, 256};
  for (simd::Isa isa : {simd::Isa::kPortable, simd::Isa::kAvx2Fma}) {
    const IsaScope scope(isa);
    for (Eigen::Index m : rows)
      for (Eigen::Index n : cols)
        for (Eigen::Index k : depths) {
          const MatrixXf a = random(m, k), b = random(k, n), c0 = random(m, n);
          MatrixXf c(m, n);
          simd::gemm(c, a, b);
          expect_product(c, a, b, MatrixXf::Zero(m, n), simd::to_string(simd::active_isa()));
          c = c0;
          simd::gemm_add(c, a, b);
          expect_product(c, a, b, c0, simd::to_string(simd::active_isa()));
        }
  }
}

TEST(Gemm, BlocksOfLargerMatricesAreWrittenAndNothingElse) {
  for (simd::Isa isa : {simd::Isa::kPortable, simd::Isa::kAvx2Fma}) {
    const IsaScope scope(isa);
    const MatrixXf parent_a = MatrixXf::Random(70, 40), parent_b = MatrixXf::Random(50, 30);
    MatrixXf out = MatrixXf::Constant(90, 20, 7.0f);
    // rows 5..37 of out (33 rows: two full tiles and a remainder) = rows 3..35 of a's columns 0..24 x b's block.
    const auto a = parent_a.block(3, 0, 33, 25);
    const auto b = parent_b.block(10, 2, 25, 13);
    auto c = out.block(5, 4, 33, 13);
    simd::gemm(c, a, b);
    expect_product(MatrixXf(c), MatrixXf(a), MatrixXf(b), MatrixXf::Zero(33, 13), simd::to_string(simd::active_isa()));
    MatrixXf untouched = out;
    untouched.block(5, 4, 33, 13).setConstant(7.0f);
    EXPECT_TRUE((untouched.array() == 7.0f).all()) << "gemm wrote outside its block";
  }
}

TEST(Gemm, RejectsMismatchedShapes) {
  MatrixXf c(3, 4);
  EXPECT_THROW(simd::gemm(c, MatrixXf(3, 5), MatrixXf(4, 4)), InvalidArgument);
  EXPECT_THROW(simd::gemm(c, MatrixXf(2, 5), MatrixXf(5, 4)), InvalidArgument);
  EXPECT_THROW(simd::gemm_add(c, MatrixXf(3, 5), MatrixXf(5, 3)), InvalidArgument);
}

TEST(Isa, OverrideIsHonouredWhereSupportedAndCleared) {
  const simd::Isa detected = simd::detected_isa();
  simd::set_isa_override(simd::Isa::kPortable);
  EXPECT_EQ(simd::active_isa(), simd::Isa::kPortable);
  simd::set_isa_override(simd::Isa::kAvx2Fma);
  EXPECT_EQ(simd::active_isa(), detected == simd::Isa::kAvx2Fma ? simd::Isa::kAvx2Fma : simd::Isa::kPortable);
  simd::clear_isa_override();
  EXPECT_EQ(simd::active_isa(), detected);
  EXPECT_EQ(simd::detected_isa(), detected) << "read once";
}
