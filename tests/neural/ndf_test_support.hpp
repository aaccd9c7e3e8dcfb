#pragma once
// Shared helpers for the neural-field tests: locating the oracle variants and comparing tensors.
#include <gtest/gtest.h>
#include <nodtamp/descriptor/neural/ndf_field.hpp>
#include <nodtamp/io/safetensors.hpp>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace nodtamp::test {

/// Directory of an oracle variant: tests/data/ndf/<variant> for the small ones shipped with the tests; for
/// `full`, $NODTAMP_NDF_FULL_DIR or <shared reference>/ndf-oracle/full. Empty when absent.
inline std::filesystem::path ndf_variant_dir(const std::string& variant) {
  namespace fs = std::filesystem;
  const auto complete = [](const fs::path& dir) {
    return fs::exists(dir / "weights.safetensors") && fs::exists(dir / "io.safetensors");
  };
  if (variant == "full") {
    if (const char* env = std::getenv("NODTAMP_NDF_FULL_DIR"); env && *env && complete(env)) return env;
#ifdef NODTAMP_SHARED_REFERENCE_DIR
    const fs::path shared = fs::path(NODTAMP_SHARED_REFERENCE_DIR) / "ndf-oracle" / "full";
    if (complete(shared)) return shared;
#endif
    return {};
  }
  const fs::path dir = fs::path(NODTAMP_TEST_DATA_DIR) / "ndf" / variant;
  return complete(dir) ? dir : fs::path{};
}

/// max |a - b| / max |b|: the relative error measure of the oracle's stats.json.
template <class A, class B>
double relative_error(const Eigen::MatrixBase<A>& actual, const Eigen::MatrixBase<B>& expected) {
  EXPECT_EQ(actual.rows(), expected.rows());
  EXPECT_EQ(actual.cols(), expected.cols());
  if (actual.rows() != expected.rows() || actual.cols() != expected.cols()) return 1e300;
  const double scale = expected.template cast<double>().cwiseAbs().maxCoeff();
  const double diff = (actual.template cast<double>() - expected.template cast<double>()).cwiseAbs().maxCoeff();
  return scale > 0 ? diff / scale : diff;
}

/// A [rows, 3] tensor as a 3 x rows point matrix.
inline descriptor::Points points_tensor(const io::SafetensorsFile& file, const std::string& name) {
  const auto& info = file.info(name);
  return file.matrix<double>(name, info.shape.at(0), 3).transpose();
}

}  // namespace nodtamp::test
