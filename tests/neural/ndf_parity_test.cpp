// Parity with the oracle for the variants shipped in tests/data (CI): small_dense and small.
#include "ndf_parity_cases.hpp"

namespace nodtamp {
INSTANTIATE_TEST_SUITE_P(Variants, NdfParity, ::testing::Values("small_dense", "small"),
                         [](const auto& param_info) { return param_info.param; });
}  // namespace nodtamp
