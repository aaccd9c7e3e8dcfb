// Parity with the oracle's full-size variant (Z = H = 256); skipped unless $NODTAMP_NDF_FULL_DIR or
// ../shared/reference/ndf-oracle/full holds it.
#include "ndf_parity_cases.hpp"

namespace nodtamp {
INSTANTIATE_TEST_SUITE_P(Variants, NdfParity,
                         ::testing::Combine(::testing::Values("full"), ::testing::Values(simd::Isa::kPortable, simd::Isa::kAvx2Fma)),
                         parity_case_name);
}  // namespace nodtamp
