// Our own shipped NDF model (data/models/ndf_mug_small.safetensors, trained by tools/train_ndf.py on the
// reference world's procedural mugs): it loads, models the field, and predicts the occupancy of held-out
// procedural mugs (seeds never used in training: train 1000..1399, test 100000..100049, here 200000..200004)
// from partial camera clouds, through the C++ inference.
#include "ndf_test_support.hpp"

#include <nodtamp/world/mug_occupancy_data.hpp>

#include <cstdio>
#include <filesystem>

namespace nodtamp {
namespace {

using descriptor::neural::NdfField;

const std::filesystem::path kModel = std::filesystem::path(NODTAMP_SOURCE_DATA_DIR) / "models" / "ndf_mug_small.safetensors";

// Thresholds below the measured held-out numbers (docs/neural.md) with a margin for the 5-mug sample.
constexpr double kMinAccuracy = 0.83;  // measured 0.857 on these 5 mugs, 0.867 on the 50 held-out test mugs
constexpr double kMinIou = 0.35;       // measured 0.425 here, 0.474 on the 50 test mugs

TEST(NdfShippedModel, PredictsOccupancyOfHeldOutMugs) {
  ASSERT_TRUE(std::filesystem::exists(kModel)) << kModel << " is missing (tools/train_ndf.py, docs/neural.md)";
  const NdfField field = NdfField::load(kModel);
  EXPECT_EQ(field.network().weights().latent_dim, 32);
  long long correct = 0, total = 0, tp = 0, fp = 0, fn = 0, inside = 0;
  for (std::uint64_t seed = 200000; seed < 200005; ++seed) {
    const auto sample = world::make_mug_occupancy_sample(seed);
    const Eigen::VectorXd occ = field.occupancy(field.encode(sample.cloud), sample.queries);
    for (Eigen::Index i = 0; i < occ.size(); ++i) {
      const bool predicted = occ[i] > 0.5, truth = sample.inside[static_cast<std::size_t>(i)] != 0;
      correct += predicted == truth;
      tp += predicted && truth;
      fp += predicted && !truth;
      fn += !predicted && truth;
      inside += truth;
      ++total;
    }
  }
  const double accuracy = static_cast<double>(correct) / static_cast<double>(total);
  const double iou = static_cast<double>(tp) / static_cast<double>(tp + fp + fn);
  const double majority = 1.0 - static_cast<double>(inside) / static_cast<double>(total);
  std::printf("[shipped model] 5 held-out mugs, %lld queries: accuracy %.4f, IoU %.4f (all-outside baseline %.4f)\n",
              total, accuracy, iou, majority);
  EXPECT_GT(accuracy, kMinAccuracy);
  EXPECT_GT(iou, kMinIou);
  EXPECT_GT(accuracy, majority + 0.02);  // better than answering "outside" everywhere
}

}  // namespace
}  // namespace nodtamp
