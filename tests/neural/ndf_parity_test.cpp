// Parity with the oracle for the variants shipped in tests/data (CI): small_dense and small.
#include "ndf_parity_cases.hpp"

namespace nodtamp {
INSTANTIATE_TEST_SUITE_P(Variants, NdfParity,
                         ::testing::Combine(::testing::Values("small_dense", "small"), ::testing::Values(simd::Isa::kPortable, simd::Isa::kAvx2Fma)),
                         parity_case_name);
}  // namespace nodtamp
