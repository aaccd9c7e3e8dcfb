// Trial records, record files, shards and their merge, the threaded runner and the table from records: each checked
// against brute force or a hand count on constructed record sets (no trials run here; records.cmake and
// slurm/table1_array_test.sh run real ones).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "nodtamp/world/evaluation/records.hpp"
#include "nodtamp/world/evaluation/run_trials.hpp"
#include "nodtamp/world/evaluation/table.hpp"

using namespace nodtamp;
namespace eval = nodtamp::world::evaluation;

namespace {

eval::TrialSet small_set() { return {{"MugPicking", "TableClear"}, {"Ours", "NSC"}, 3, 1000}; }

/// A record whose every field follows from its spec (success on even seeds), with an awkward reason string.
eval::TrialRecord fake_record(const eval::TrialSpec& spec) {
  eval::TrialRecord r;
  r.index = spec.index;
  r.task = spec.task;
  r.method = spec.method;
  r.field = "analytic";
  r.executor = "kinematic";
  r.seed = spec.seed;
  r.mugs = {{"mug", static_cast<int>(spec.seed % 9) + 1, {{"height", 0.09 + 1e-3 * static_cast<double>(spec.seed % 7)}, {"top_radius", 0.1 / 3}}}};
  r.success = spec.seed % 2 == 0;
  r.failure_kind = r.success ? "ok" : "missed grasp";
  r.reason = r.success ? "all goals hold" : "grasp of \"mug\"\tmissed\n(by 3 mm) \u00b5";
  r.plans_tried = static_cast<int>(spec.index % 4) + 1;
  r.grasp_retries = static_cast<int>(spec.index % 2);
  r.timing = {1.5, 100.0 + static_cast<double>(spec.index), 10.25, 20.5, 30.75};
  return r;
}

eval::RecordFileHeader header_for(const eval::Shard& shard) {
  eval::RecordFileHeader h;
  h.settings = eval::Json{{"field", "analytic"}, {"executor", "kinematic"}, {"views", 4}, {"noise", 0.001},
                          {"mug_set", 0}, {"mug_spread", 1.0}};
  h.trial_set = small_set();
  h.shard = shard;
  return h;
}

class RecordFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("nodtamp_records_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  /// Writes shard `shard` of small_set() with fake records; `finish` false leaves it without the end line.
  std::string write_shard(const eval::Shard& shard, bool finish = true, eval::RecordFileHeader header = {}) {
    if (header.trial_set.trials == 0) header = header_for(shard);
    const std::string path = (dir_ / ("shard-" + std::to_string(shard.index) + "-of-" + std::to_string(shard.count) + ".jsonl")).string();
    eval::RecordWriter writer(path, header);
    for (const auto& spec : eval::select_shard(header.trial_set.specs(), shard)) writer.write(fake_record(spec));
    if (finish) writer.finish();
    return path;
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  std::filesystem::path dir_;
};

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_all(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

}  // namespace

TEST(Shards, ParseAcceptsKOfNAndNamesWhatIsWrong) {
  EXPECT_EQ(eval::parse_shard("1/1"), (eval::Shard{1, 1}));
  EXPECT_EQ(eval::parse_shard("3/4"), (eval::Shard{3, 4}));
  EXPECT_EQ(eval::parse_shard("12/100"), (eval::Shard{12, 100}));
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"5/4", "K must lie in 1..4"}, {"0/0", "N must be at least 1"}, {"0/3", "K must lie in 1..3"},
      {"1/0", "N must be at least 1"}, {"a/b", "not a whole number"}, {"2/", "not a whole number"},
      {"/2", "not a whole number"}, {"-1/4", "not a whole number"}, {"1/4/2", "not a whole number"},
      {"3", "expected K/N"}, {"", "expected K/N"}, {"99999999999/1", "not a whole number"}};
  for (const auto& [spec, why] : bad) {
    try {
      eval::parse_shard(spec);
      ADD_FAILURE() << "'" << spec << "' was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("'" + spec + "'"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << spec << ": " << e.what();
    }
  }
}

TEST(Shards, PartitionTheSetIntoNearlyEqualPartsForEveryCount) {
  for (int trials = 1; trials <= 7; ++trials) {
    const eval::TrialSet set{{"MugPicking", "MugInsertion", "TableClear"}, {"Ours", "NSC"}, trials, 1000};
    const auto all = set.specs();
    ASSERT_EQ(all.size(), set.size());
    for (std::size_t i = 0; i < all.size(); ++i) ASSERT_EQ(all[i].index, i);
    for (int n = 1; n <= 9; ++n) {
      std::vector<int> owner(all.size(), 0);
      std::size_t smallest = all.size(), largest = 0;
      for (int k = 1; k <= n; ++k) {
        const auto part = eval::select_shard(all, {k, n});
        EXPECT_EQ(part.size(), eval::shard_size(all.size(), {k, n}));
        smallest = std::min(smallest, part.size());
        largest = std::max(largest, part.size());
        for (std::size_t i = 0; i < part.size(); ++i) {
          ++owner[part[i].index];
          if (i) {
            EXPECT_LT(part[i - 1].index, part[i].index) << "shards keep set order";
          }
          EXPECT_EQ(part[i].task, all[part[i].index].task);
          EXPECT_EQ(part[i].seed, all[part[i].index].seed);
        }
      }
      for (std::size_t i = 0; i < owner.size(); ++i) EXPECT_EQ(owner[i], 1) << "trial " << i << " with " << n << " shards";
      EXPECT_LE(largest - smallest, 1u) << trials << " trials, " << n << " shards";
    }
  }
}

TEST(RunTrials, HandsRecordsOverInSetOrderForEveryNumberOfJobs) {
  const auto specs = small_set().specs();
  std::vector<eval::TrialRecord> sequential;
  eval::run_trials(specs, {1}, fake_record, [&](const eval::TrialRecord& r, std::size_t) { sequential.push_back(r); });
  ASSERT_EQ(sequential.size(), specs.size());
  for (int jobs : {2, 3, 4, 16}) {
    std::vector<eval::TrialRecord> parallel;
    std::vector<std::size_t> done;
    // Trials of uneven length, so that later trials finish before earlier ones.
    const auto slow = [](const eval::TrialSpec& spec) {
      std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>((7 * spec.index) % 5)));
      return fake_record(spec);
    };
    eval::run_trials(specs, {jobs}, slow, [&](const eval::TrialRecord& r, std::size_t n) {
      parallel.push_back(r);
      done.push_back(n);
    });
    ASSERT_EQ(parallel.size(), specs.size()) << jobs << " jobs";
    for (std::size_t i = 0; i < specs.size(); ++i) {
      EXPECT_EQ(parallel[i], sequential[i]) << jobs << " jobs, record " << i;
      EXPECT_EQ(done[i], i + 1);
    }
  }
}

TEST(RunTrials, ReportsTheFirstErrorAndStops) {
  const auto specs = eval::TrialSet{{"MugPicking"}, {"Ours"}, 40, 0}.specs();
  for (int jobs : {1, 2, 4}) {
    std::size_t delivered = 0;
    const auto failing = [](const eval::TrialSpec& spec) {
      if (spec.index == 5) throw std::runtime_error("trial 5 failed");
      return fake_record(spec);
    };
    try {
      eval::run_trials(specs, {jobs}, failing, [&](const eval::TrialRecord& r, std::size_t) {
        EXPECT_LT(r.index, 5u) << "no record after the failed one is handed over";
        ++delivered;
      });
      ADD_FAILURE() << "the error was swallowed";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "trial 5 failed");
    }
    EXPECT_LE(delivered, 5u);
  }
  EXPECT_THROW(eval::run_trials(specs, {0}, fake_record, [](const eval::TrialRecord&, std::size_t) {}), InvalidArgument);
}

TEST(Records, SameOutcomeIgnoresTimingOnly) {
  const auto specs = small_set().specs();
  const eval::TrialRecord a = fake_record(specs[1]);
  eval::TrialRecord b = a;
  b.timing.plan_ms += 1000;
  b.timing.search_ms = 0;
  EXPECT_TRUE(eval::same_outcome(a, b));
  EXPECT_FALSE(a == b);
  b.reason += ".";
  EXPECT_FALSE(eval::same_outcome(a, b));
  b = a;
  b.mugs[0].parameters["height"] += 1e-12;
  EXPECT_FALSE(eval::same_outcome(a, b));
}

TEST_F(RecordFiles, RoundTripBitForBit) {
  const std::string file = write_shard({1, 1});
  const eval::RecordFile read = eval::read_record_file(file);
  EXPECT_TRUE(read.complete) << read.incomplete;
  EXPECT_TRUE(read.header.same_run(header_for({1, 1})));
  const auto specs = small_set().specs();
  ASSERT_EQ(read.records.size(), specs.size());
  for (std::size_t i = 0; i < specs.size(); ++i) EXPECT_EQ(read.records[i], fake_record(specs[i])) << "record " << i;
  using eval::ExistingRecords;
  EXPECT_EQ(eval::existing_records(file, header_for({1, 1})), ExistingRecords::kComplete);
  EXPECT_EQ(eval::existing_records(file, header_for({1, 2})), ExistingRecords::kOtherRun) << "another shard";
  eval::RecordFileHeader other = header_for({1, 1});
  other.settings["noise"] = 0.005;
  EXPECT_EQ(eval::existing_records(file, other), ExistingRecords::kOtherRun) << "another run";
  EXPECT_EQ(eval::existing_records(path("absent.jsonl"), header_for({1, 1})), ExistingRecords::kNone);
  write_all(path("cut_header.jsonl"), read_all(file).substr(0, 50));
  EXPECT_EQ(eval::existing_records(path("cut_header.jsonl"), header_for({1, 1})), ExistingRecords::kIncomplete);
}

TEST_F(RecordFiles, AFileCutShortIsIncompleteAndSaysWhere) {
  const std::string file = write_shard({1, 1});
  const std::string text = read_all(file);
  // Cut in the middle of the fourth record (line 5).
  std::size_t line_start = 0;
  for (int l = 0; l < 4; ++l) line_start = text.find('\n', line_start) + 1;
  write_all(file, text.substr(0, line_start + 40));
  const eval::RecordFile cut = eval::read_record_file(file);
  EXPECT_FALSE(cut.complete);
  EXPECT_EQ(cut.records.size(), 3u);
  EXPECT_NE(cut.incomplete.find("line 5 is cut in the middle"), std::string::npos) << cut.incomplete;
  EXPECT_EQ(eval::existing_records(file, header_for({1, 1})), eval::ExistingRecords::kIncomplete);
  // Whole lines but no end line: a run that stopped between trials.
  const std::string unfinished = write_shard({1, 1}, false);
  const eval::RecordFile stopped = eval::read_record_file(unfinished);
  EXPECT_FALSE(stopped.complete);
  EXPECT_EQ(stopped.records.size(), small_set().size());
  EXPECT_NE(stopped.incomplete.find("no end line"), std::string::npos) << stopped.incomplete;
}

TEST_F(RecordFiles, MalformedFilesAreFileErrorsNamingTheLine) {
  const std::string good = read_all(write_shard({1, 1}));
  const auto lines = [&] {
    std::vector<std::string> out;
    std::size_t at = 0;
    for (std::size_t next; (next = good.find('\n', at)) != std::string::npos; at = next + 1) out.push_back(good.substr(at, next - at));
    return out;
  }();
  const auto join = [](const std::vector<std::string>& ls) {
    std::string s;
    for (const auto& l : ls) s += l + "\n";
    return s;
  };
  struct Case {
    std::string name, text, expected;
  };
  std::vector<Case> cases;
  cases.push_back({"empty", "", "is empty"});
  cases.push_back({"not json", "hello\n", "line 1: not a nodtamp record header"});
  cases.push_back({"other json", "{\"a\": 1}\n", "line 1: not a nodtamp record header"});
  {
    auto ls = lines;
    ls[2] = ls[2].substr(0, ls[2].size() / 2);  // cut in the middle, but not the last line
    cases.push_back({"cut inside", join(ls), "line 3: malformed"});
  }
  {
    auto ls = lines;
    ls[3] = "{\"index\": 2}";
    cases.push_back({"missing fields", join(ls), "line 4: not a trial record"});
  }
  {
    auto ls = lines;
    ls.erase(ls.begin() + 2);
    cases.push_back({"a record lost", join(ls), "the end line counts 12 records, the file holds 11"});
  }
  {
    auto ls = lines;
    ls.push_back(ls[1]);
    cases.push_back({"after the end", join(ls), "the end line is followed by more lines"});
  }
  {
    auto ls = lines;
    ls[0].replace(ls[0].find("\"nodtamp_records\":1"), 19, "\"nodtamp_records\":7");
    cases.push_back({"version", join(ls), "version 7"});
  }
  for (const auto& c : cases) {
    const std::string file = path(c.name + ".jsonl");
    write_all(file, c.text);
    try {
      eval::read_record_file(file);
      ADD_FAILURE() << c.name << ": accepted";
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << c.name << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(c.expected), std::string::npos) << c.name << ": " << e.what();
    }
  }
  EXPECT_THROW(eval::read_record_file(path("absent.jsonl")), FileError);
}

TEST_F(RecordFiles, MergedShardsAreTheUnshardedRecordsForEveryCount) {
  const std::vector<eval::TrialRecord> unsharded = eval::merge_records({eval::read_record_file(write_shard({1, 1}))});
  ASSERT_EQ(unsharded.size(), small_set().size());
  for (int n = 2; n <= 13; ++n) {
    std::vector<eval::RecordFile> files;
    for (int k = n; k >= 1; --k) files.push_back(eval::read_record_file(write_shard({k, n})));  // any order
    EXPECT_EQ(eval::merge_records(files), unsharded) << n << " shards";
  }
}

TEST_F(RecordFiles, MergeRefusesPartsOfARunAndNamesThem) {
  const auto expect_refused = [](const std::vector<eval::RecordFile>& files, const std::vector<std::string>& expected) {
    try {
      eval::merge_records(files);
      ADD_FAILURE() << "merged: " << expected.front();
    } catch (const InvalidArgument& e) {
      for (const auto& x : expected) EXPECT_NE(std::string(e.what()).find(x), std::string::npos) << e.what();
    }
  };
  const auto shard = [&](int k, int n, bool finish = true) { return eval::read_record_file(write_shard({k, n}, finish)); };
  expect_refused({}, {"no record files"});
  expect_refused({shard(1, 4), shard(3, 4)}, {"shard 2/4 is missing", "shard 4/4 is missing", "nothing merged"});
  expect_refused({shard(1, 3), shard(2, 3, false), shard(3, 3)}, {"shard 2/3 is incomplete", "no end line"});
  expect_refused({shard(1, 2), shard(1, 2), shard(2, 2)}, {"shard 1/2 is given twice"});
  expect_refused({shard(1, 2), shard(2, 3)}, {"different shard counts"});
  eval::RecordFileHeader noisier = header_for({2, 2});
  noisier.settings["noise"] = 0.005;
  const std::string other_run = write_shard({2, 2}, true, noisier);
  expect_refused({shard(1, 2), eval::read_record_file(other_run)}, {"different runs", "'noise'", "0.001", "0.005", other_run});
  eval::RecordFileHeader more_trials = header_for({2, 2});
  more_trials.trial_set.trials = 4;
  expect_refused({shard(1, 2), eval::read_record_file(write_shard({2, 2}, true, more_trials))}, {"trial sets differ"});
  // A complete file whose records are not its shard's trials (records copied between files).
  eval::RecordFile wrong = shard(2, 2);
  wrong.records[1].seed += 1;
  expect_refused({shard(1, 2), wrong}, {"record 2 is trial", "shard 2 expects trial"});
}

TEST(Table, CellsAndCsvAgreeWithAHandCount) {
  // Ours on MugPicking: seeds 1000, 1001, 1002 -> successes on 1000 and 1002 (fake_record: even seeds).
  const auto specs = small_set().specs();
  std::vector<eval::TrialRecord> records;
  for (const auto& s : specs) records.push_back(fake_record(s));
  const auto cells = eval::cells_of(records, 1);
  const eval::Cell& c = cells.at("MugPicking").at("Ours");
  EXPECT_EQ(c.trials, 3);
  EXPECT_EQ(c.successes, 2);
  EXPECT_EQ(c.failures.at("missed grasp"), 1);
  ASSERT_EQ(c.examples.size(), 1u);
  EXPECT_EQ(c.examples[0].rfind("seed 1001: grasp of", 0), 0u) << c.examples[0];
  EXPECT_DOUBLE_EQ(eval::median_of(c.plan_ms), 101.0);  // plan_ms 100, 101, 102
  const std::string csv = eval::format_csv(header_for({1, 1}), records);
  EXPECT_NE(csv.find("\nMugPicking,Ours,analytic,3,2,0.666667,101\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\nTableClear,NSC,analytic,3,2,0.666667,110\n"), std::string::npos) << csv;
  const std::string table = eval::format_table(header_for({1, 1}), records, 3);
  EXPECT_NE(table.find("| MugPicking | 67 [21-94] (85) | 67 [21-94] (85) |"), std::string::npos) << table;
  EXPECT_NE(table.find("- TableClear / NSC: missed grasp 1;"), std::string::npos) << table;
}

TEST(Table, PhysicsRunsShowTheExecutionTimeAndTheRealTimeFactor) {
  const auto specs = small_set().specs();
  std::vector<eval::TrialRecord> records;
  for (const auto& s : specs) records.push_back(fake_record(s));
  const std::string kinematic = eval::format_table(header_for({1, 1}), records, 3);
  EXPECT_EQ(kinematic.find("Execution in physics"), std::string::npos);  // no simulated time: no such section
  for (auto& r : records) {  // 500 ms of wall time for 10 s simulated: a real-time factor of 20
    r.timing.execute_ms = 500.0;
    r.timing.simulated_s = 10.0;
  }
  const std::string physics = eval::format_table(header_for({1, 1}), records, 3);
  EXPECT_NE(physics.find("Execution in physics"), std::string::npos) << physics;
  EXPECT_NE(physics.find("| MugPicking | 500 / 10.0 / 20.0 |"), std::string::npos) << physics;
}

TEST(Table, WilsonIntervalMatchesKnownValuesAndBrackets) {
  const auto [lo0, hi0] = eval::wilson_interval(0, 10);
  EXPECT_NEAR(lo0, 0.0, 1e-12);
  EXPECT_NEAR(hi0, 0.2775, 5e-5);  // the textbook value for 0 of 10 at 95%
  const auto [lo5, hi5] = eval::wilson_interval(5, 10);
  EXPECT_NEAR(lo5 + hi5, 1.0, 1e-12);  // symmetric about one half
  EXPECT_NEAR(hi5, 0.7634, 5e-5);
  for (int n = 1; n <= 60; ++n)
    for (int k = 0; k <= n; ++k) {
      const auto [lo, hi] = eval::wilson_interval(k, n);
      const double p = static_cast<double>(k) / n;
      EXPECT_LE(lo, p + 1e-12);
      EXPECT_GE(hi, p - 1e-12);
      const auto [mlo, mhi] = eval::wilson_interval(n - k, n);
      EXPECT_NEAR(lo, 1 - mhi, 1e-12);
      EXPECT_NEAR(hi, 1 - mlo, 1e-12);
    }
}
