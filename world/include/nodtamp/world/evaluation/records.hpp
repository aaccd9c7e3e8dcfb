#pragma once
// Per-trial records of an evaluation run, their files, shards of a trial set and the merge of shards.
//
// A record file is JSON Lines: a header line (the run's settings, its trial set, which shard of it the file holds and
// how many records that shard has), one line per trial in trial-set order, and an end line with the count. A file
// without its end line is incomplete (a run that was stopped or is still going); a line cut in the middle is only
// accepted as the last line of an incomplete file. Merging checks that every file belongs to the same run (equal
// settings, trial set and shard count), that every shard is there once and complete, and that each shard holds
// exactly its trials; it names what is missing instead of merging part of a run. Format: docs/evaluation.md.
//
// Plain data and free functions; nothing here keeps state between calls, so every function is safe to call from
// several threads on different objects.
#include <algorithm>
#include <cstdint>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "nodtamp/common.hpp"

namespace nodtamp::world::evaluation {

using Json = nlohmann::ordered_json;

/// One trial of a trial set: the task, the method and the seed, and the trial's place in the set.
struct TrialSpec {
  std::size_t index = 0;
  std::string task, method;
  std::uint64_t seed = 0;
};

/// Every task x method x seed (seeds first_seed, first_seed + 1, ...), in the order the table lists them: by task,
/// then method, then seed. index(task i, method j, trial k) = (i * methods + j) * trials + k.
struct TrialSet {
  std::vector<std::string> tasks, methods;
  int trials = 0;
  std::uint64_t first_seed = 0;

  std::size_t size() const { return tasks.size() * methods.size() * static_cast<std::size_t>(std::max(trials, 0)); }
  std::vector<TrialSpec> specs() const {
    std::vector<TrialSpec> out;
    out.reserve(size());
    for (const auto& task : tasks)
      for (const auto& method : methods)
        for (int k = 0; k < trials; ++k) out.push_back({out.size(), task, method, first_seed + static_cast<std::uint64_t>(k)});
    return out;
  }
  bool operator==(const TrialSet&) const = default;
};

/// Shard `index` of `count` (1 <= index <= count): the trials whose set index i has i mod count = index - 1. Dealt
/// out one by one, so that every shard gets about the same mix of tasks and methods, and so about the same time.
struct Shard {
  int index = 1, count = 1;
  bool operator==(const Shard&) const = default;
};

/// Parses "K/N" (1 <= K <= N); anything else is an InvalidArgument naming the spec.
inline Shard parse_shard(const std::string& spec) {
  const auto fail = [&](const std::string& why) -> Shard { detail::fail("shard '" + spec + "': " + why); };
  const std::size_t slash = spec.find('/');
  if (slash == std::string::npos) return fail("expected K/N, for example 2/4");
  const auto number = [&](const std::string& s, const char* what) {
    if (s.empty() || s.size() > 9 || !std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; }))
      fail(std::string(what) + " is not a whole number");
    return std::stoi(s);
  };
  const Shard shard{number(spec.substr(0, slash), "K"), number(spec.substr(slash + 1), "N")};
  if (shard.count < 1) return fail("N must be at least 1");
  if (shard.index < 1 || shard.index > shard.count) return fail("K must lie in 1.." + std::to_string(shard.count));
  return shard;
}

/// The trials of `shard`, in set order; the shards 1..N of one N are disjoint and together the whole set.
inline std::vector<TrialSpec> select_shard(const std::vector<TrialSpec>& specs, const Shard& shard) {
  std::vector<TrialSpec> out;
  for (const auto& s : specs)
    if (s.index % static_cast<std::size_t>(shard.count) == static_cast<std::size_t>(shard.index - 1)) out.push_back(s);
  return out;
}

/// The number of trials of `shard` in a set of `set_size`: ceil((set_size - (K - 1)) / N).
inline std::size_t shard_size(std::size_t set_size, const Shard& shard) {
  const auto k = static_cast<std::size_t>(shard.index - 1), n = static_cast<std::size_t>(shard.count);
  return set_size > k ? (set_size - k + n - 1) / n : 0;
}

/// One mug of a trial: its object name, which reference mug it was drawn as, and its shape.
struct MugRecord {
  std::string name;
  int reference = 0;  ///< world::Task::mug_indices
  std::map<std::string, double> parameters;  ///< world::MugParameters, field by field
  bool operator==(const MugRecord&) const = default;
};

/// Where a trial's time went (milliseconds of wall clock); the only part of a record that a rerun changes.
struct TrialTiming {
  double observe_ms = 0, plan_ms = 0, search_ms = 0, adapt_ms = 0, motion_ms = 0;
  double execute_ms = 0, simulated_s = 0;  ///< the execution: wall time, and simulated time (physics only)
  double look_ms = 0;       ///< the wrist camera's looks: views chosen, motions planned, observations (not in plan_ms)
  double look_motion_rad = 0;  ///< joint-space length of the motions to the looks' views
  bool operator==(const TrialTiming&) const = default;
};

/// What happened in one trial.
struct TrialRecord {
  std::size_t index = 0;  ///< TrialSpec::index
  std::string task, method, field, executor;
  std::uint64_t seed = 0;
  std::vector<MugRecord> mugs;
  bool success = false;
  std::string failure_kind;  ///< "ok" on success
  std::string reason;
  int plans_tried = 0, grasp_retries = 0;
  int looks = 0;  ///< the wrist camera's looks before planning
  TrialTiming timing;
  bool operator==(const TrialRecord&) const = default;
};

/// a and b have the same outcome: every field but the timing is equal (what a rerun of the same seed reproduces).
inline bool same_outcome(const TrialRecord& a, const TrialRecord& b) {
  TrialRecord b_timed_as_a = b;
  b_timed_as_a.timing = a.timing;
  return a == b_timed_as_a;
}

inline Json to_json(const TrialRecord& r) {
  Json mugs = Json::array();
  for (const auto& m : r.mugs) {
    Json parameters = Json::object();
    for (const auto& [key, value] : m.parameters) parameters[key] = value;
    mugs.push_back(Json{{"name", m.name}, {"reference", m.reference}, {"parameters", parameters}});
  }
  return Json{{"index", r.index}, {"task", r.task}, {"method", r.method}, {"field", r.field},
              {"executor", r.executor}, {"seed", r.seed}, {"mugs", mugs}, {"success", r.success},
              {"failure_kind", r.failure_kind}, {"reason", r.reason}, {"plans_tried", r.plans_tried},
              {"grasp_retries", r.grasp_retries}, {"looks", r.looks},
              {"timing", Json{{"observe_ms", r.timing.observe_ms}, {"plan_ms", r.timing.plan_ms},
                              {"search_ms", r.timing.search_ms}, {"adapt_ms", r.timing.adapt_ms},
                              {"motion_ms", r.timing.motion_ms}, {"execute_ms", r.timing.execute_ms},
                              {"simulated_s", r.timing.simulated_s}, {"look_ms", r.timing.look_ms},
                              {"look_motion_rad", r.timing.look_motion_rad}}}};
}

/// Reads a record from its JSON; a missing or mistyped field throws nlohmann::json's exception (read_record_file
/// turns it into a FileError naming the file and line).
inline TrialRecord record_from_json(const Json& j) {
  TrialRecord r;
  r.index = j.at("index").get<std::size_t>();
  r.task = j.at("task").get<std::string>();
  r.method = j.at("method").get<std::string>();
  r.field = j.at("field").get<std::string>();
  r.executor = j.at("executor").get<std::string>();
  r.seed = j.at("seed").get<std::uint64_t>();
  for (const auto& m : j.at("mugs")) {
    MugRecord mug{m.at("name").get<std::string>(), m.at("reference").get<int>(), {}};
    for (const auto& [key, value] : m.at("parameters").items()) mug.parameters[key] = value.get<double>();
    r.mugs.push_back(std::move(mug));
  }
  r.success = j.at("success").get<bool>();
  r.failure_kind = j.at("failure_kind").get<std::string>();
  r.reason = j.at("reason").get<std::string>();
  r.plans_tried = j.at("plans_tried").get<int>();
  r.grasp_retries = j.at("grasp_retries").get<int>();
  r.looks = j.value("looks", 0);  // absent from records before the wrist camera
  const Json& t = j.at("timing");
  r.timing = {t.at("observe_ms").get<double>(), t.at("plan_ms").get<double>(), t.at("search_ms").get<double>(),
              t.at("adapt_ms").get<double>(), t.at("motion_ms").get<double>(),
              t.value("execute_ms", 0.0), t.value("simulated_s", 0.0),  // absent before the physics executor
              t.value("look_ms", 0.0), t.value("look_motion_rad", 0.0)};  // absent before the wrist camera
  return r;
}

/// The first line of a record file: which run (settings and trial set) and which part of it (shard) the file holds.
struct RecordFileHeader {
  static constexpr int kVersion = 1;
  Json settings = Json::object();  ///< everything besides the trial set that changes an outcome (table1's options)
  TrialSet trial_set;
  Shard shard;
  std::size_t expected_records() const { return shard_size(trial_set.size(), shard); }
  /// Same run: settings and trial set equal (the shard may differ).
  bool same_run(const RecordFileHeader& o) const { return settings == o.settings && trial_set == o.trial_set; }
};

inline Json to_json(const RecordFileHeader& h) {
  return Json{{"nodtamp_records", RecordFileHeader::kVersion},
              {"settings", h.settings},
              {"trial_set", Json{{"tasks", h.trial_set.tasks}, {"methods", h.trial_set.methods},
                                 {"trials", h.trial_set.trials}, {"first_seed", h.trial_set.first_seed}}},
              {"shard", Json{{"index", h.shard.index}, {"count", h.shard.count}}},
              {"records", h.expected_records()}};
}

inline RecordFileHeader header_from_json(const Json& j) {
  const int version = j.at("nodtamp_records").get<int>();
  if (version != RecordFileHeader::kVersion)
    throw std::runtime_error("record format version " + std::to_string(version) + ", this build reads version " +
                             std::to_string(RecordFileHeader::kVersion));
  RecordFileHeader h;
  h.settings = j.at("settings");
  const Json& t = j.at("trial_set");
  h.trial_set = {t.at("tasks").get<std::vector<std::string>>(), t.at("methods").get<std::vector<std::string>>(),
                 t.at("trials").get<int>(), t.at("first_seed").get<std::uint64_t>()};
  h.shard = {j.at("shard").at("index").get<int>(), j.at("shard").at("count").get<int>()};
  parse_shard(std::to_string(h.shard.index) + "/" + std::to_string(h.shard.count));  // validates
  if (h.trial_set.trials < 1) throw std::runtime_error("trial_set.trials must be at least 1");
  return h;
}

/// Writes a record file line by line, flushing each line, so that a stopped run leaves a readable, incomplete file.
class RecordWriter {
 public:
  RecordWriter(const std::string& path, const RecordFileHeader& header) : path_(path), out_(path, std::ios::trunc) {
    if (!out_) throw FileError("cannot write record file " + path);
    line(to_json(header));
  }
  void write(const TrialRecord& record) {
    line(to_json(record));
    ++written_;
  }
  /// The end line: the file is complete.
  void finish() { line(Json{{"end", true}, {"records", written_}}); }

 private:
  void line(const Json& j) {
    out_ << j.dump() << '\n';
    out_.flush();
    if (!out_) throw FileError("writing record file " + path_ + " failed");
  }
  std::string path_;
  std::ofstream out_;
  std::size_t written_ = 0;
};

/// A record file as read back.
struct RecordFile {
  std::string path;
  RecordFileHeader header;
  std::vector<TrialRecord> records;
  bool complete = false;   ///< the end line is there and its count matches
  std::string incomplete;  ///< why not, in words ("" when complete)
};

/// Reads a record file. A malformed header or a malformed line before the last one is a FileError naming the file
/// and the line; a last line cut in the middle, or no end line, gives an incomplete file (`complete` false, with why).
inline RecordFile read_record_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError("cannot read record file " + path);
  std::vector<std::string> lines;
  bool last_line_ended = true;
  for (std::string l; std::getline(in, l);) {
    last_line_ended = !in.eof();
    lines.push_back(std::move(l));
  }
  if (in.bad()) throw FileError("reading record file " + path + " failed");
  if (lines.empty()) throw FileError("record file " + path + " is empty (no header line)");
  RecordFile file;
  file.path = path;
  const auto where = [&](std::size_t i) { return "record file " + path + " line " + std::to_string(i + 1); };
  try {
    file.header = header_from_json(Json::parse(lines[0]));
  } catch (const std::exception& e) {
    throw FileError(where(0) + ": not a nodtamp record header (" + e.what() + ")");
  }
  const std::size_t expected = file.header.expected_records();
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const bool last = i + 1 == lines.size();
    Json j;
    try {
      j = Json::parse(lines[i]);
    } catch (const std::exception& e) {
      if (last && !last_line_ended) {  // cut while being written: the run stopped there
        file.incomplete = where(i) + " is cut in the middle (the run stopped while writing it)";
        return file;
      }
      throw FileError(where(i) + ": malformed (" + e.what() + ")");
    }
    if (j.contains("end")) {
      if (!last) throw FileError(where(i) + ": the end line is followed by more lines");
      std::size_t count = 0;
      try {
        count = j.at("records").get<std::size_t>();
      } catch (const std::exception& e) {
        throw FileError(where(i) + ": malformed end line (" + e.what() + ")");
      }
      if (count != file.records.size() || count != expected)
        throw FileError(where(i) + ": the end line counts " + std::to_string(count) + " records, the file holds " +
                        std::to_string(file.records.size()) + " and its shard has " + std::to_string(expected));
      file.complete = true;
      return file;
    }
    try {
      file.records.push_back(record_from_json(j));
    } catch (const std::exception& e) {
      throw FileError(where(i) + ": not a trial record (" + e.what() + ")");
    }
  }
  file.incomplete = "record file " + path + " has " + std::to_string(file.records.size()) + " of its " +
                    std::to_string(expected) + " records and no end line (the run stopped or is still going)";
  return file;
}

/// What a run resumed with `header` (its run and shard) finds at `path`.
enum class ExistingRecords {
  kNone,        ///< no file
  kComplete,    ///< a complete record file of this run and shard: nothing to do
  kIncomplete,  ///< this run and shard, stopped early, or a file whose header was cut: run it again
  kOtherRun,    ///< the records of another run or shard: not to be overwritten by a resumed run
};

inline ExistingRecords existing_records(const std::string& path, const RecordFileHeader& header) {
  if (!std::ifstream(path)) return ExistingRecords::kNone;
  RecordFile file;
  try {
    file = read_record_file(path);
  } catch (const FileError&) {
    // A header that does not parse was cut while being written (a run stopped at once); a readable header of
    // another run with a malformed line later is still another run's file.
    std::ifstream in(path);
    std::string first;
    std::getline(in, first);
    try {
      const RecordFileHeader other = header_from_json(Json::parse(first));
      return other.same_run(header) && other.shard == header.shard ? ExistingRecords::kIncomplete : ExistingRecords::kOtherRun;
    } catch (const std::exception&) {
      return ExistingRecords::kIncomplete;
    }
  }
  if (!file.header.same_run(header) || !(file.header.shard == header.shard)) return ExistingRecords::kOtherRun;
  return file.complete ? ExistingRecords::kComplete : ExistingRecords::kIncomplete;
}

namespace detail_records {

/// The first top-level key whose value differs between two settings objects, or "" when they are equal.
inline std::string first_difference(const Json& a, const Json& b) {
  for (const auto& [key, value] : a.items())
    if (!b.contains(key) || b.at(key) != value) return key;
  for (const auto& [key, value] : b.items())
    if (!a.contains(key)) return key;
  return "";
}

inline std::string shown(const Json& j, const std::string& key) { return j.contains(key) ? j.at(key).dump() : "(absent)"; }

}  // namespace detail_records

/// The records of one whole run from the files of its shards, in trial-set order. Throws InvalidArgument when the
/// files do not make one complete run: files of different runs (the first differing setting named), of different
/// shard counts, a shard twice, shards missing or incomplete (each named), or a shard whose records are not its trials.
inline std::vector<TrialRecord> merge_records(const std::vector<RecordFile>& files) {
  if (files.empty()) nodtamp::detail::fail("merge_records: no record files");
  const RecordFile& first = files.front();
  std::map<int, const RecordFile*> by_shard;
  for (const RecordFile& f : files) {
    if (!f.header.same_run(first.header)) {
      const std::string key = detail_records::first_difference(f.header.settings, first.header.settings);
      const std::string what = key.empty() ? std::string("trial sets differ")
                                           : "setting '" + key + "' differs: " + detail_records::shown(first.header.settings, key) +
                                                 " in " + first.path + ", " + detail_records::shown(f.header.settings, key) + " in " + f.path;
      nodtamp::detail::fail("records of different runs are not merged: " + what);
    }
    if (f.header.shard.count != first.header.shard.count)
      nodtamp::detail::fail("records of different shard counts are not merged: " + first.path + " is a shard of " +
                            std::to_string(first.header.shard.count) + ", " + f.path + " of " + std::to_string(f.header.shard.count));
    const auto [it, inserted] = by_shard.emplace(f.header.shard.index, &f);
    if (!inserted)
      nodtamp::detail::fail("shard " + std::to_string(f.header.shard.index) + "/" + std::to_string(f.header.shard.count) +
                            " is given twice: " + it->second->path + " and " + f.path);
  }
  std::vector<std::string> problems;
  const int count = first.header.shard.count;
  for (int k = 1; k <= count; ++k) {
    const std::string name = "shard " + std::to_string(k) + "/" + std::to_string(count);
    const auto it = by_shard.find(k);
    if (it == by_shard.end()) problems.push_back(name + " is missing");
    else if (!it->second->complete) problems.push_back(name + " is incomplete: " + it->second->incomplete);
  }
  if (!problems.empty()) {
    std::string all;
    for (const auto& p : problems) all += (all.empty() ? "" : "; ") + p;
    nodtamp::detail::fail("the run is not complete, nothing merged: " + all);
  }
  const std::vector<TrialSpec> specs = first.header.trial_set.specs();
  std::vector<TrialRecord> merged;
  merged.reserve(specs.size());
  for (const auto& [k, file] : by_shard) {
    const std::vector<TrialSpec> expected = select_shard(specs, file->header.shard);
    for (std::size_t i = 0; i < expected.size(); ++i) {
      const TrialRecord& r = file->records[i];
      if (r.index != expected[i].index || r.task != expected[i].task || r.method != expected[i].method ||
          r.seed != expected[i].seed)
        nodtamp::detail::fail(file->path + ": record " + std::to_string(i + 1) + " is trial " + std::to_string(r.index) +
                              " (" + r.task + ", " + r.method + ", seed " + std::to_string(r.seed) + "), shard " +
                              std::to_string(k) + " expects trial " + std::to_string(expected[i].index));
      merged.push_back(r);
    }
  }
  std::sort(merged.begin(), merged.end(), [](const TrialRecord& a, const TrialRecord& b) { return a.index < b.index; });
  return merged;
}

}  // namespace nodtamp::world::evaluation
