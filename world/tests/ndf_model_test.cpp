// Our own shipped NDF models (data/models/ndf_mug_e2e.safetensors, trained end to end, and
// ndf_mug_small.safetensors, a frozen trunk; both by tools/train_ndf.py on the reference world's procedural mugs):
// they load, model the field, and predict the occupancy of held-out procedural mugs (seeds never used in training:
// train 1000..1239 and 10000..13999, test 100000..100049, here 200000..200004) from partial camera clouds, through
// the C++ inference.
#include "ndf_test_support.hpp"

#include <nodtamp/policy/nodtamp_policy.hpp>
#include <nodtamp/world/mug_occupancy_data.hpp>
#include <nodtamp/world/run_policy.hpp>

#include <cstdio>
#include <filesystem>

namespace nodtamp {
namespace {

using descriptor::neural::NdfField;

const std::filesystem::path kModels = std::filesystem::path(NODTAMP_SOURCE_DATA_DIR) / "models";

struct HeldOutScore {
  double accuracy = 0.0, iou = 0.0, all_outside = 0.0;
};

// Occupancy of the 5 held-out mugs (test family, four cameras, 1 mm) through the C++ inference, threshold 0.5.
HeldOutScore score_held_out(const NdfField& field) {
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
  return {static_cast<double>(correct) / static_cast<double>(total),
          static_cast<double>(tp) / static_cast<double>(tp + fp + fn),
          1.0 - static_cast<double>(inside) / static_cast<double>(total)};
}

// A shipped model's file, its widths, and its held-out score (printed): thresholds below the measured numbers
// (docs/neural.md) with a margin for the 5-mug sample; `margin` over answering "outside" everywhere.
void expect_model_scores(const char* file, int encoder_hidden, int latent_dim, double min_accuracy, double min_iou,
                         double margin) {
  const auto path = kModels / file;
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " is missing (tools/train_ndf.py, docs/neural.md)";
  const NdfField field = NdfField::load(path);
  EXPECT_EQ(field.network().weights().encoder_hidden, encoder_hidden);
  EXPECT_EQ(field.network().weights().latent_dim, latent_dim);
  const HeldOutScore s = score_held_out(field);
  std::printf("[%s] 5 held-out mugs: accuracy %.4f, IoU %.4f (all-outside baseline %.4f)\n", file, s.accuracy, s.iou,
              s.all_outside);
  EXPECT_GT(s.accuracy, min_accuracy);
  EXPECT_GT(s.iou, min_iou);
  EXPECT_GT(s.accuracy, s.all_outside + margin);
}

TEST(NdfShippedModel, FrozenTrunkModelPredictsOccupancyOfHeldOutMugs) {
  // measured 0.857 / IoU 0.425 on these 5 mugs, 0.867 / 0.474 on the 50 held-out test mugs
  expect_model_scores("ndf_mug_small.safetensors", 128, 32, 0.83, 0.35, 0.02);
}

TEST(NdfShippedModel, EndToEndModelPredictsOccupancyOfHeldOutMugs) {
  // measured 0.934 / IoU 0.700 on these 5 mugs, 0.929 / 0.683 on the 50 held-out test mugs
  expect_model_scores("ndf_mug_e2e.safetensors", 64, 64, 0.91, 0.62, 0.05);
}

// The shipped model in the planner, on MugInsertion's handle grasp of mugs never trained on (mug set 1): its
// optimum can sit 1-5 cm beside the handle tube, and the closure check's candidates centred on the tube cost 2-50x
// more. Ranked within 2x of the best optimum (the training-free field's setting) they are dropped and the fingers
// close beside the handle; policy::use_learned_field_settings ranks them within 100x and turns them to the
// demonstrated bearing, and the insertion succeeds.
TEST(NdfShippedModel, LearnedFieldSettingsCloseHandleGraspsOnTheHandle) {
  const NdfField field = NdfField::load(kModels / "ndf_mug_e2e.safetensors");
  const world::ObservationSettings observation;
  const auto library = policy::make_feature_library(
      field, world::skills_from_demonstrations(std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos", observation));
  int missed_default = 0, missed_learned = 0, succeeded_learned = 0;
  for (std::uint64_t seed = 1000; seed < 1008; ++seed) {
    world::TaskSettings task_settings;
    task_settings.mug_set = 1;
    const world::Task task = world::make_task(world::TaskKind::kMugInsertion, seed, task_settings);
    for (const bool learned : {false, true}) {
      world::TrialSettings settings;
      settings.observation = observation;
      settings.observation.seed = seed;
      settings.policy.seed = seed;
      if (learned) policy::use_learned_field_settings(settings.policy);
      const auto trial = world::run_trial(task, field, library, settings);
      (learned ? missed_learned : missed_default) += trial.failure_kind == "missed grasp";
      if (learned) succeeded_learned += trial.success;
    }
  }
  std::printf("of 8: missed handle grasps %d with the default settings, %d with the learned field's (%d succeeded)\n",
              missed_default, missed_learned, succeeded_learned);
  EXPECT_LE(missed_learned, 2);
  EXPECT_GE(missed_default - missed_learned, 3);
  EXPECT_GE(succeeded_learned, 5);
}

// The training distribution's settings: a random camera subset, drawn noise, a filled sparse cloud; the defaults
// stay the test family seen by all four cameras at the fixed noise.
TEST(MugOccupancySample, WiderSettingsDrawCamerasNoiseAndFillSparseClouds) {
  const auto plain = world::make_mug_occupancy_sample(200000);
  EXPECT_EQ(plain.cameras, 4);
  EXPECT_EQ(plain.seen_points, 500);
  EXPECT_DOUBLE_EQ(plain.noise_sigma, 0.001);
  world::MugOccupancySettings wide;
  wide.cloud_points = 1000;
  wide.shape_spread = 1.3;
  wide.noise_sigma = 0.001;
  wide.noise_sigma_max = 0.005;
  wide.min_cameras = 1;
  wide.allow_fewer_points = true;
  int single_camera = 0, filled = 0;
  for (std::uint64_t seed = 300000; seed < 300040; ++seed) {
    const auto sample = world::make_mug_occupancy_sample(seed, wide);
    ASSERT_EQ(sample.cloud.cols(), 1000);
    EXPECT_GE(sample.cameras, 1);
    EXPECT_LE(sample.cameras, 4);
    EXPECT_GE(sample.noise_sigma, 0.001);
    EXPECT_LE(sample.noise_sigma, 0.005);
    single_camera += sample.cameras == 1;
    if (sample.seen_points < 1000) {
      ++filled;
      for (Eigen::Index i = sample.seen_points; i < 1000; ++i)  // the fill repeats the seen points in order
        EXPECT_EQ(sample.cloud.col(i), sample.cloud.col(i % sample.seen_points));
    }
    const se3::Pose mug_T_world = se3::inverse(sample.world_T_mug);
    for (Eigen::Index q = 0; q < sample.queries.cols(); q += 50)  // the labels' identity (file comment)
      EXPECT_EQ(sample.inside[static_cast<std::size_t>(q)] != 0,
                world::mug_inside(sample.mug, mug_T_world * Eigen::Vector3d(sample.queries.col(q))));
  }
  EXPECT_GT(single_camera, 0);  // 40 draws of 1..4 cameras
  EXPECT_GT(filled, 0);         // one camera at 320 x 240 sees ~550 points of a mug
  wide.allow_fewer_points = false;
  wide.cloud_points = 5000;
  EXPECT_THROW(world::make_mug_occupancy_sample(300000, wide), InvalidArgument);
  wide.cloud_points = 1000;  // valid again, so that only min_cameras is wrong
  wide.min_cameras = 0;
  EXPECT_THROW(world::make_mug_occupancy_sample(300000, wide), InvalidArgument);
}

}  // namespace
}  // namespace nodtamp
