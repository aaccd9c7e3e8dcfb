#pragma once
// Running a set of trials on several threads, with the records handed over in trial-set order.
#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "nodtamp/world/evaluation/records.hpp"

namespace nodtamp::world::evaluation {

/// Settings of run_trials.
struct RunSettings {
  int jobs = 1;  ///< threads running trials (>= 1); the records do not depend on it (see run_trials)
};

inline void validate(const RunSettings& s) {
  if (s.jobs < 1) nodtamp::detail::fail("RunSettings.jobs must be at least 1 (got " + std::to_string(s.jobs) + ")");
}

/// Runs `run_one(spec) -> TrialRecord` for every spec on `settings.jobs` threads and hands each record to
/// `on_record(record, done)` in the order of `specs` (done = records handed over so far), one call at a time, as soon
/// as the records before it are done: a file written from on_record is the same for every number of jobs, and a
/// stopped run leaves a prefix of it. run_one is called concurrently from several threads (it must only read what
/// it shares: the library's const members are safe for that). The first exception from run_one or on_record stops
/// the handing-out of new trials and is rethrown here once the running ones have finished.
template <class RunOne, class OnRecord>
void run_trials(const std::vector<TrialSpec>& specs, const RunSettings& settings, RunOne&& run_one, OnRecord&& on_record) {
  validate(settings);
  std::vector<std::optional<TrialRecord>> finished(specs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex mutex;  // guards finished, delivered, error and the calls of on_record
  std::size_t delivered = 0;
  std::exception_ptr error;
  const auto worker = [&] {
    for (std::size_t i; !stop && (i = next.fetch_add(1)) < specs.size();) {
      try {
        TrialRecord record = run_one(specs[i]);
        const std::lock_guard lock(mutex);
        finished[i] = std::move(record);
        while (delivered < specs.size() && finished[delivered]) {
          on_record(*finished[delivered], delivered + 1);
          finished[delivered].reset();  // delivered: not kept
          ++delivered;
        }
      } catch (...) {
        const std::lock_guard lock(mutex);
        if (!error) error = std::current_exception();
        stop = true;
      }
    }
  };
  const int threads = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(settings.jobs), std::max<std::size_t>(specs.size(), 1)));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace nodtamp::world::evaluation
