// table1: the paper's Table 1 reproduced in the reference world, side by side with the paper's numbers.
//
// Running trials:
//   table1 [--trials N] [--tasks MugPicking,MugInsertion,TableClear,TableClearHard] [--methods Ours,NDF+,...]
//          [--seed S] [--field analytic|neural] [--model PATH] [--executor kinematic|mujoco] [--views K] [--noise METRES]
//          [--mug-set S] [--mug-spread F] [--grasp-retries N] [--smoothing M] [--overlap-sigmas K] [--cloud-radius M]
//          [--skill-collisions on|off] [--grasp-closure on|off] [--wrist-camera on|off] [--certified-motions on|off] [--finger-spheres panda-md|finger-box] [--demos DIR]
//          [--deterministic] [--jobs J] [--shard K/N] [--records FILE [--skip-complete]]
//          [--csv PATH] [--examples N] [--quiet] [--min-success-rate R]
// From records (the table of a finished run, or of the merged shards of one):
//   table1 --from-records FILE... [--records MERGED] [--expect-records FILE] [--csv PATH] [--examples N]
//          [--min-success-rate R]
//
// Progress (with an estimate of the time left) goes to stderr; the table, 95% Wilson confidence intervals,
// failure reasons per method and the median planning time per trial go to stdout. Records: docs/evaluation.md.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "nodtamp/descriptor/analytic_field.hpp"
#include "nodtamp/descriptor/neural/ndf_field.hpp"
#include "nodtamp/world/evaluation/table.hpp"
#include "nodtamp/world/evaluation/run_trials.hpp"
#include "nodtamp/world/evaluation/world_trials.hpp"
#include "nodtamp/world/run_policy.hpp"
#if NODTAMP_WITH_MUJOCO
#include "nodtamp/world/physics/physics_trial.hpp"
#endif

namespace {

using namespace nodtamp;
namespace eval = world::evaluation;

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) if (!item.empty()) out.push_back(item);
  return out;
}

struct Options {
  int trials = 50;
  std::vector<std::string> tasks = {"MugPicking", "MugInsertion", "TableClear", "TableClearHard"};
  std::vector<std::string> methods = {"NDF+", "MimicGen+", "NSC", "Ours(-MP)", "Ours(-SR)", "Ours"};
  std::string field = "analytic";
  std::string model = std::string(NODTAMP_SOURCE_DATA_DIR) + "/models/ndf_mug_e2e.safetensors";
  std::string demos = std::string(NODTAMP_SOURCE_DATA_DIR) + "/demos";
  std::string executor = "kinematic";
  std::uint64_t seed = 1000;
  int views = 4;
  std::uint64_t mug_set = 0;  ///< world::TaskSettings::mug_set: 0 = test mugs 1..9, s > 0 = mugs 9s+1..9s+9
  double mug_spread = 1.0;  ///< world::TaskSettings::mug_spread: > 1 widens the mugs' shape ranges (at most 1.5)
  double noise = 0.001;
  int grasp_retries = policy::PolicySettings{}.enumeration.max_grasp_retries;  ///< PlanEnumerationSettings::max_grasp_retries
  double smoothing = policy::PolicySettings{}.observed.cloud_smoothing.radius;  ///< ObservedSceneSettings::cloud_smoothing.radius
  double cloud_radius = policy::PolicySettings{}.observed.cloud_radius;         ///< ObservedSceneSettings::cloud_radius
  double overlap_sigmas = policy::PolicySettings{}.simulation.noise_overlap_sigmas;  ///< SkillSimulationSettings::noise_overlap_sigmas
  bool skill_collisions = policy::PolicySettings{}.simulation.check_skill_collisions;  ///< SkillSimulationSettings::check_skill_collisions
  bool grasp_closure = policy::PolicySettings{}.grasp_closure.enabled;  ///< PolicySettings::grasp_closure.enabled
  bool wrist_camera = false;  ///< world::TrialSettings::wrist_camera.enabled: look before planning
  /// collision::SceneSettings::certify_motions of the planning scene (off: every state of a motion checked)
  bool certified_motions = policy::PolicySettings{}.observed.scene.certify_motions;
  /// world::TrialSettings::planning_fingers: the planner's finger spheres
  robot::PandaArm::FingerSpheres planning_fingers = world::TrialSettings{}.planning_fingers;
  bool deterministic = false;  ///< evaluation::use_iteration_limits_only: outcomes from the seed alone
  int jobs = 1;
  eval::Shard shard;
  std::string records;         ///< write the records here (in --from-records mode: the merged records)
  bool skip_complete = false;  ///< --records FILE already complete for this run and shard: do nothing
  std::vector<std::string> from_records;
  std::string expect_records;  ///< with --from-records: the outcomes must equal this file's
  std::string csv;
  bool quiet = false;
  int examples = 3;  ///< failure examples printed per cell
  double min_success_rate = -1.0;  ///< exit 3 when any cell falls below it (for the CI-sized run)
  std::set<std::string> given;     ///< the options on the command line
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr, "table1: %s\nusage: table1 [--trials N] [--tasks A,B] [--methods A,B] [--seed S] "
               "[--field analytic|neural] [--model PATH] [--executor kinematic|mujoco] [--views K] [--noise M] [--mug-set S] "
               "[--mug-spread F] [--grasp-retries N] [--smoothing M] [--overlap-sigmas K] [--cloud-radius M] "
               "[--skill-collisions on|off] [--grasp-closure on|off] [--wrist-camera on|off] [--certified-motions on|off] [--finger-spheres panda-md|finger-box] [--demos DIR] "
               "[--deterministic] [--jobs J] [--shard K/N] [--records FILE [--skip-complete]] [--csv PATH] [--examples N] "
               "[--quiet] [--min-success-rate R]\n"
               "       table1 --from-records FILE... [--records MERGED] [--expect-records FILE] [--csv PATH] "
               "[--examples N] [--min-success-rate R]\n", why.c_str());
  std::exit(2);
}

bool on_off(const std::string& option, const std::string& v) {
  if (v != "on" && v != "off") usage(option + " must be on or off");
  return v == "on";
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    o.given.insert(a);
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage("missing value for " + a);
      return argv[++i];
    };
    try {
      if (a == "--trials") o.trials = std::stoi(value());
      else if (a == "--tasks") o.tasks = split(value());
      else if (a == "--methods") o.methods = split(value());
      else if (a == "--field") o.field = value();
      else if (a == "--model") o.model = value();
      else if (a == "--demos") o.demos = value();
      else if (a == "--executor") o.executor = value();
      else if (a == "--seed") o.seed = std::stoull(value());
      else if (a == "--views") o.views = std::stoi(value());
      else if (a == "--mug-set") o.mug_set = std::stoull(value());
      else if (a == "--mug-spread") o.mug_spread = std::stod(value());
      else if (a == "--noise") o.noise = std::stod(value());
      else if (a == "--grasp-retries") o.grasp_retries = std::stoi(value());
      else if (a == "--smoothing") o.smoothing = std::stod(value());
      else if (a == "--cloud-radius") o.cloud_radius = std::stod(value());
      else if (a == "--overlap-sigmas") o.overlap_sigmas = std::stod(value());
      else if (a == "--skill-collisions") o.skill_collisions = on_off(a, value());
      else if (a == "--grasp-closure") o.grasp_closure = on_off(a, value());
      else if (a == "--wrist-camera") o.wrist_camera = on_off(a, value());
      else if (a == "--certified-motions") o.certified_motions = on_off(a, value());
      else if (a == "--finger-spheres") {
        const std::string v = value();
        if (v != "panda-md" && v != "finger-box") usage("--finger-spheres must be panda-md or finger-box");
        o.planning_fingers = v == "panda-md" ? robot::PandaArm::FingerSpheres::kPandaMd
                                             : robot::PandaArm::FingerSpheres::kFingerBox;
      }
      else if (a == "--deterministic") o.deterministic = true;
      else if (a == "--jobs") o.jobs = std::stoi(value());
      else if (a == "--shard") {
        const std::string v = value();
        try {
          o.shard = eval::parse_shard(v);
        } catch (const InvalidArgument& e) {
          usage(std::string("--shard: ") + e.what());
        }
      }
      else if (a == "--records") o.records = value();
      else if (a == "--skip-complete") o.skip_complete = true;
      else if (a == "--from-records") {
        while (i + 1 < argc && std::string(argv[i + 1]).rfind("--", 0) != 0) o.from_records.push_back(argv[++i]);
        if (o.from_records.empty()) usage("--from-records needs at least one record file");
      }
      else if (a == "--expect-records") o.expect_records = value();
      else if (a == "--csv") o.csv = value();
      else if (a == "--quiet") o.quiet = true;
      else if (a == "--examples") o.examples = std::stoi(value());
      else if (a == "--min-success-rate") o.min_success_rate = std::stod(value());
      else usage("unknown option " + a);
    } catch (const std::logic_error&) {
      usage("bad value for " + a);
    }
  }
  if (o.examples < 0) usage("--examples must be >= 0");
  if (!o.from_records.empty()) {
    // The run's settings come from the files: only what the output looks like may be given.
    const std::set<std::string> allowed = {"--from-records", "--records", "--expect-records", "--csv", "--examples",
                                           "--quiet", "--min-success-rate"};
    for (const auto& g : o.given)
      if (!allowed.count(g)) usage("--from-records takes the run from the files; " + g + " cannot be given with it");
    return o;
  }
  if (!o.expect_records.empty()) usage("--expect-records goes with --from-records");
  if (o.skip_complete && o.records.empty()) usage("--skip-complete needs --records FILE");
  if (o.trials < 1) usage("--trials must be >= 1");
  if (o.jobs < 1) usage("--jobs must be >= 1");
  if (o.views < 1 || o.views > 4) usage("--views must be 1 to 4");
  if (!(o.noise >= 0.0)) usage("--noise must be >= 0");
  if (!(o.mug_spread > 0.0 && o.mug_spread <= 1.5)) usage("--mug-spread must lie in (0, 1.5]");
  if (o.grasp_retries < 0) usage("--grasp-retries must be >= 0");
  if (!(o.smoothing >= 0.0) || !std::isfinite(o.smoothing)) usage("--smoothing must be >= 0 metres");
  if (!(o.cloud_radius > 0.0) || !std::isfinite(o.cloud_radius)) usage("--cloud-radius must be > 0 metres");
  if (!(o.overlap_sigmas >= 0.0) || !std::isfinite(o.overlap_sigmas)) usage("--overlap-sigmas must be >= 0");
  if (o.field != "analytic" && o.field != "neural") usage("--field must be analytic or neural");
#if NODTAMP_WITH_MUJOCO
  if (o.executor != "kinematic" && o.executor != "mujoco") usage("--executor must be kinematic or mujoco");
#else
  if (o.executor != "kinematic") usage("--executor must be kinematic (this build has no MuJoCo: install libmujoco-dev)");
#endif
  if (o.tasks.empty()) usage("--tasks names no task");
  if (o.methods.empty()) usage("--methods names no method");
  for (const auto& t : o.tasks) if (!eval::paper_table1().count(t)) usage("unknown task " + t);
  for (const auto& m : o.methods) if (!eval::paper_table1().at("MugPicking").count(m)) usage("unknown method " + m);
  return o;
}

world::TaskKind task_kind(const std::string& name) {
  if (name == "MugPicking") return world::TaskKind::kMugPicking;
  if (name == "MugInsertion") return world::TaskKind::kMugInsertion;
  if (name == "TableClear") return world::TaskKind::kTableClear;
  return world::TaskKind::kTableClearHard;
}

policy::Method method_of(const std::string& name) {
  for (policy::Method m : policy::kAllMethods)
    if (name == policy::to_string(m)) return m;
  return policy::Method::kOurs;
}

/// Everything besides the trial set that changes an outcome: two record files merge only when these are equal.
/// Paths enter by file name, so that runs from two checkouts of the same data merge.
eval::RecordFileHeader header_of(const Options& o) {
  eval::RecordFileHeader h;
  const auto file_name = [](const std::string& p) { return std::filesystem::path(p).filename().string(); };
  h.settings = eval::Json{{"field", o.field},
                          {"model", o.field == "neural" ? file_name(o.model) : ""},
                          {"demos", file_name(o.demos)},
                          {"executor", o.executor},
                          {"views", o.views},
                          {"noise", o.noise},
                          {"mug_set", o.mug_set},
                          {"mug_spread", o.mug_spread},
                          {"grasp_retries", o.grasp_retries},
                          {"smoothing", o.smoothing},
                          {"cloud_radius", o.cloud_radius},
                          {"overlap_sigmas", o.overlap_sigmas},
                          {"skill_collisions", o.skill_collisions},
                          {"grasp_closure", o.grasp_closure},
                          {"wrist_camera", o.wrist_camera},
                          {"certified_motions", o.certified_motions},
                          {"finger_spheres", o.planning_fingers == robot::PandaArm::FingerSpheres::kPandaMd ? "panda-md" : "finger-box"},
                          {"limits", o.deterministic ? "iterations" : "time"}};
  h.trial_set = {o.tasks, o.methods, o.trials, o.seed};
  h.shard = o.shard;
  return h;
}

/// Exit 3 when a cell falls below --min-success-rate.
int check_rates(const Options& o, const eval::RecordFileHeader& header, const std::vector<eval::TrialRecord>& records) {
  int status = 0;
  const auto cells = eval::cells_of(records, 0);
  for (const auto& [t, row] : cells)
    for (const auto& [m, c] : row)
      if (c.rate() < o.min_success_rate) {
        std::fprintf(stderr, "table1: %s / %s succeeded in %d of %d trials, below --min-success-rate %.2f\n", t.c_str(),
                     m.c_str(), c.successes, c.trials, o.min_success_rate);
        status = 3;
      }
  if (!o.csv.empty()) {
    std::ofstream csv(o.csv);
    csv << eval::format_csv(header, records);
    if (!csv) {
      std::fprintf(stderr, "table1: cannot write %s\n", o.csv.c_str());
      return 1;
    }
  }
  return status;
}

template <class Field>
int run(const Options& o, const Field& field) {
  eval::RecordFileHeader header = header_of(o);
  const std::string shard_name = std::to_string(o.shard.index) + "/" + std::to_string(o.shard.count);
  if (o.skip_complete) {
    switch (eval::existing_records(o.records, header)) {
      case eval::ExistingRecords::kComplete:
        std::fprintf(stderr, "table1: shard %s: %s is complete, skipped\n", shard_name.c_str(), o.records.c_str());
        return 0;
      case eval::ExistingRecords::kOtherRun:
        std::fprintf(stderr, "table1: --skip-complete: %s holds the records of another run or shard (other options); "
                     "it is left as it is: remove it or write elsewhere\n", o.records.c_str());
        return 1;
      case eval::ExistingRecords::kNone:
      case eval::ExistingRecords::kIncomplete:
        break;
    }
  }
  world::ObservationSettings observation;
  observation.cameras.resize(static_cast<std::size_t>(o.views));
  observation.noise_sigma = o.noise;
  world::WristCameraSettings wrist_camera;
  wrist_camera.enabled = o.wrist_camera;  // the demonstrations are observed as the trials are: with the looks
  const skills::SegmentationSettings segmentation;
  const auto library =
      policy::make_feature_library(field, world::skills_from_demonstrations(o.demos, observation, segmentation, wrist_camera));
  const std::vector<eval::TrialSpec> specs = eval::select_shard(header.trial_set.specs(), o.shard);
  std::optional<eval::RecordWriter> writer;
  if (!o.records.empty()) writer.emplace(o.records, header);
  std::vector<eval::TrialRecord> records;
  int successes = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto run_one = [&](const eval::TrialSpec& spec) {
    world::TaskSettings task_settings;
    task_settings.mug_set = o.mug_set;
    task_settings.mug_spread = o.mug_spread;
    const world::Task task = world::make_task(task_kind(spec.task), spec.seed, task_settings);
    world::TrialSettings settings;
    settings.observation = observation;
    settings.observation.seed = spec.seed;
    settings.policy.method = policy::config_of(method_of(spec.method));
    settings.policy.seed = spec.seed;
    settings.policy.enumeration.max_grasp_retries = o.grasp_retries;
    settings.policy.grasp_closure.enabled = o.grasp_closure;
    settings.wrist_camera.enabled = o.wrist_camera;
    settings.policy.observed.cloud_smoothing.radius = o.smoothing;
    settings.policy.observed.cloud_radius = o.cloud_radius;
    settings.policy.simulation.noise_overlap_sigmas = o.overlap_sigmas;
    settings.policy.simulation.check_skill_collisions = o.skill_collisions;
    settings.policy.observed.scene.certify_motions = o.certified_motions;
    if (o.field == "neural") policy::use_learned_field_settings(settings.policy);
    settings.planning_fingers = o.planning_fingers;
    if (o.deterministic) eval::use_iteration_limits_only(settings);
#if NODTAMP_WITH_MUJOCO
    if (o.executor == "mujoco")
      return eval::make_record(spec, task, world::physics::run_physics_trial(task, field, library, settings), o.field,
                               o.executor);
#endif
    return eval::make_record(spec, task, world::run_trial(task, field, library, settings), o.field, o.executor);
  };
  const auto on_record = [&](const eval::TrialRecord& record, std::size_t done) {
    if (writer) writer->write(record);
    records.push_back(record);
    successes += record.success;
    if (o.quiet) return;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "\r[shard %s: %zu/%zu] %-14s %-10s %d ok, %.0f s elapsed, ~%.0f s left   ", shard_name.c_str(),
                 done, specs.size(), record.task.c_str(), record.method.c_str(), successes, elapsed,
                 elapsed / static_cast<double>(done) * static_cast<double>(specs.size() - done));
  };
  eval::run_trials(specs, eval::RunSettings{o.jobs}, run_one, on_record);
  if (writer) writer->finish();
  if (!o.quiet) std::fprintf(stderr, "\n");
  if (o.shard.count > 1) std::printf("Shard %s of the trial set: %zu of its %zu trials.\n", shard_name.c_str(), specs.size(), header.trial_set.size());
  std::fputs(eval::format_table(header, records, o.examples).c_str(), stdout);
  return check_rates(o, header, records);
}

int from_records(const Options& o) {
  std::vector<eval::RecordFile> files;
  for (const auto& path : o.from_records) files.push_back(eval::read_record_file(path));
  const std::vector<eval::TrialRecord> records = eval::merge_records(files);
  eval::RecordFileHeader header = files.front().header;
  header.shard = {};
  if (!o.records.empty()) {
    eval::RecordWriter writer(o.records, header);
    for (const auto& r : records) writer.write(r);
    writer.finish();
  }
  std::fputs(eval::format_table(header, records, o.examples).c_str(), stdout);
  int status = check_rates(o, header, records);
  if (!o.expect_records.empty()) {
    const eval::RecordFile expected_file = eval::read_record_file(o.expect_records);
    std::string difference;
    std::vector<eval::TrialRecord> expected;
    if (!expected_file.header.same_run(header)) difference = "it is a record of another run (settings or trial set differ)";
    else expected = eval::merge_records({expected_file});
    for (std::size_t i = 0; difference.empty() && i < std::min(records.size(), expected.size()); ++i)
      if (!eval::same_outcome(records[i], expected[i]))
        difference = "trial " + std::to_string(records[i].index) + " (" + records[i].task + ", " + records[i].method +
                     ", seed " + std::to_string(records[i].seed) + ") differs: " + eval::to_json(records[i]).dump() +
                     " against " + eval::to_json(expected[i]).dump();
    if (difference.empty() && records.size() != expected.size()) difference = "the record counts differ";
    if (!difference.empty()) {
      std::fprintf(stderr, "table1: the records are not those of %s: %s\n", o.expect_records.c_str(), difference.c_str());
      return 4;
    }
    std::fprintf(stderr, "table1: the %zu records have the outcomes of %s\n", records.size(), o.expect_records.c_str());
  }
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  try {
    if (!o.from_records.empty()) return from_records(o);
    if (o.field == "neural") {
      const auto field = descriptor::neural::NdfField::load(o.model);
      return run(o, field);
    }
    const descriptor::AnalyticField field;
    return run(o, field);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "table1: %s\n", e.what());
    return 1;
  }
}
