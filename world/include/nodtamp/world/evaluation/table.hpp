#pragma once
// The paper's Table 1 computed from trial records: success rates with 95% Wilson intervals beside the paper's numbers,
// median planning times, failure reasons per cell, and the CSV. Everything is a function of the records and the run's
// header alone, so a table from merged shard files is the table of the unsharded run.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "nodtamp/world/evaluation/records.hpp"

namespace nodtamp::world::evaluation {

/// The paper's Table 1 (success %, 20 trials per cell): task -> method -> rate.
inline const std::map<std::string, std::map<std::string, int>>& paper_table1() {
  static const std::map<std::string, std::map<std::string, int>> table = {
      {"MugPicking", {{"NDF+", 80}, {"MimicGen+", 70}, {"NSC", 85}, {"Ours(-MP)", 80}, {"Ours(-SR)", 85}, {"Ours", 85}}},
      {"MugInsertion", {{"NDF+", 75}, {"MimicGen+", 55}, {"NSC", 80}, {"Ours(-MP)", 85}, {"Ours(-SR)", 80}, {"Ours", 90}}},
      {"TableClear", {{"NDF+", 60}, {"MimicGen+", 75}, {"NSC", 80}, {"Ours(-MP)", 75}, {"Ours(-SR)", 85}, {"Ours", 85}}},
      {"TableClearHard", {{"NDF+", 40}, {"MimicGen+", 55}, {"NSC", 15}, {"Ours(-MP)", 50}, {"Ours(-SR)", 10}, {"Ours", 80}}}};
  return table;
}

/// 95% Wilson score interval for k successes in n trials (0, 0 for n = 0).
inline std::pair<double, double> wilson_interval(int k, int n) {
  if (n == 0) return {0, 0};
  const double z = 1.96, p = static_cast<double>(k) / n;
  const double denom = 1 + z * z / n;
  const double centre = (p + z * z / (2 * n)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / n + z * z / (4.0 * n * n)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

/// The median (the mean of the middle two for an even count; 0 for none).
inline double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

/// One task x method cell of the table.
struct Cell {
  int trials = 0, successes = 0;
  std::vector<double> plan_ms;
  std::vector<double> execute_ms, simulated_s;  ///< the execution's wall time and simulated time (physics)
  int looks = 0;                                ///< the wrist camera's looks, all trials
  std::vector<double> look_ms, look_motion_rad; ///< per trial
  std::map<std::string, int> failures;  ///< failure kind -> count
  std::vector<std::string> examples;    ///< "seed S: reason" of the first failures, in seed order
  double rate() const { return trials ? static_cast<double>(successes) / trials : 0.0; }
};

/// task -> method -> cell, from records in trial-set order (examples: the first `examples` failures of each cell).
inline std::map<std::string, std::map<std::string, Cell>> cells_of(const std::vector<TrialRecord>& records, int examples) {
  std::map<std::string, std::map<std::string, Cell>> cells;
  for (const TrialRecord& r : records) {
    Cell& c = cells[r.task][r.method];
    ++c.trials;
    c.successes += r.success;
    c.plan_ms.push_back(r.timing.plan_ms);
    c.execute_ms.push_back(r.timing.execute_ms);
    c.looks += r.looks;
    c.look_ms.push_back(r.timing.look_ms);
    c.look_motion_rad.push_back(r.timing.look_motion_rad);
    c.simulated_s.push_back(r.timing.simulated_s);
    if (r.success) continue;
    ++c.failures[r.failure_kind];
    if (c.examples.size() < static_cast<std::size_t>(std::max(examples, 0)))
      c.examples.push_back("seed " + std::to_string(r.seed) + ": " + r.reason);
  }
  return cells;
}

namespace detail_table {

inline std::string format(const char* fmt, auto... args) {
  const int n = std::snprintf(nullptr, 0, fmt, args...);
  std::string s(static_cast<std::size_t>(std::max(n, 0)), '\0');
  std::snprintf(s.data(), s.size() + 1, fmt, args...);
  return s;
}

inline std::string header_row(const std::vector<std::string>& methods) {
  std::string s = "| task |";
  for (const auto& m : methods) s += " " + m + " |";
  s += "\n|---|";
  for (std::size_t i = 0; i < methods.size(); ++i) s += "---|";
  return s + "\n";
}

inline const Json& setting(const Json& settings, const char* key) {
  static const Json absent;
  return settings.contains(key) ? settings.at(key) : absent;
}

}  // namespace detail_table

/// The table as table1 prints it: title (from the run's settings), success rates [95% CI] (paper), median planning
/// time, failure reasons with the first examples. A function of the header and the records only.
inline std::string format_table(const RecordFileHeader& header, const std::vector<TrialRecord>& records, int examples) {
  using detail_table::format;
  const auto& ts = header.trial_set;
  const Json& s = header.settings;
  const auto number = [&](const char* key) {
    const Json& v = detail_table::setting(s, key);
    return v.is_number() ? v.get<double>() : 0.0;
  };
  const Json& field = detail_table::setting(s, "field");
  const Json& executor = detail_table::setting(s, "executor");
  const auto cells = cells_of(records, examples);
  const auto cell = [&](const std::string& t, const std::string& m) -> const Cell& {
    static const Cell empty;
    const auto it = cells.find(t);
    if (it == cells.end()) return empty;
    const auto jt = it->second.find(m);
    return jt == it->second.end() ? empty : jt->second;
  };
  std::string out = format(
      "Table 1 in the nodtamp reference world: success rate %% [95%% CI] (paper's number), %d trials per cell, "
      "field %s, executor %s, %d camera view(s), noise %.1f mm, mug set %.0f, mug spread %.2f\n\n",
      ts.trials, field.is_string() ? field.get<std::string>().c_str() : "?",
      executor.is_string() ? executor.get<std::string>().c_str() : "?", static_cast<int>(number("views")),
      1e3 * number("noise"), number("mug_set"), number("mug_spread"));
  // One table: a row per task, a column per method, each entry entry(cell) (a string ending in " |").
  const auto add_table = [&](const std::string& title, const auto& entry) {
    out += title + detail_table::header_row(ts.methods);
    for (const auto& t : ts.tasks) {
      out += "| " + t + " |";
      for (const auto& m : ts.methods) out += entry(cell(t, m), t, m);
      out += "\n";
    }
  };
  add_table("", [&](const Cell& c, const std::string& t, const std::string& m) {
    const auto [lo, hi] = wilson_interval(c.successes, c.trials);
    const auto paper_task = paper_table1().find(t);
    const int paper = paper_task == paper_table1().end() || !paper_task->second.count(m) ? -1 : paper_task->second.at(m);
    return format(" %.0f [%.0f-%.0f] (%d) |", 100.0 * c.rate(), 100 * lo, 100 * hi, paper);
  });
  add_table("\nMedian planning time per trial (ms):\n\n", [&](const Cell& c, const std::string&, const std::string&) {
    return format(" %.0f |", median_of(c.plan_ms));
  });
  bool looked = false;
  for (const TrialRecord& r : records) looked = looked || r.looks > 0;
  if (looked)  // the wrist camera: how often it looked and what that added
    add_table("\nWrist-camera looks: looks per trial / median added ms (views, motions, observations) / median motion "
              "rad to the views:\n\n",
              [&](const Cell& c, const std::string&, const std::string&) {
                return format(" %.2f / %.0f / %.1f |", c.trials ? static_cast<double>(c.looks) / c.trials : 0.0,
                              median_of(c.look_ms), median_of(c.look_motion_rad));
              });
  bool simulated = false;
  for (const TrialRecord& r : records) simulated = simulated || r.timing.simulated_s > 0.0;
  if (simulated)  // the physics executor: where the execution's time went
    add_table("\nExecution in physics per trial: median wall ms / median simulated s / real-time factor (simulated over "
              "wall time, all trials):\n\n",
              [&](const Cell& c, const std::string&, const std::string&) {
                double wall = 0.0, sim = 0.0;
                for (std::size_t i = 0; i < c.execute_ms.size(); ++i) {
                  wall += 1e-3 * c.execute_ms[i];
                  sim += c.simulated_s[i];
                }
                return format(" %.0f / %.1f / %.1f |", median_of(c.execute_ms), median_of(c.simulated_s),
                              wall > 0.0 ? sim / wall : 0.0);
              });
  out += "\nFailure reasons (count by kind; first examples):\n";
  for (const auto& t : ts.tasks)
    for (const auto& m : ts.methods) {
      const Cell c = cell(t, m);
      if (c.failures.empty()) continue;
      out += "- " + t + " / " + m + ":";
      for (const auto& [kind, n] : c.failures) out += format(" %s %d;", kind.c_str(), n);
      out += "\n";
      for (const auto& e : c.examples) out += "    " + e + "\n";
    }
  return out;
}

/// The CSV: task,method,field,trials,successes,success_rate,median_plan_ms, one row per cell in table order.
inline std::string format_csv(const RecordFileHeader& header, const std::vector<TrialRecord>& records) {
  const auto cells = cells_of(records, 0);
  const Json& field = detail_table::setting(header.settings, "field");
  const std::string field_name = field.is_string() ? field.get<std::string>() : "";
  std::string out = "task,method,field,trials,successes,success_rate,median_plan_ms\n";
  for (const auto& t : header.trial_set.tasks)
    for (const auto& m : header.trial_set.methods) {
      Cell c;
      if (cells.count(t) && cells.at(t).count(m)) c = cells.at(t).at(m);
      out += t + "," + m + "," + field_name + "," + std::to_string(c.trials) + "," + std::to_string(c.successes) + "," +
             detail_table::format("%g", c.rate()) + "," + detail_table::format("%g", median_of(c.plan_ms)) + "\n";
    }
  return out;
}

}  // namespace nodtamp::world::evaluation
