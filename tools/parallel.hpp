// Work spread over the cores, and a progress bar for it on a terminal.
//
//   Progress progress("sweep", runs.size());        // drawn only when stderr is a terminal
//   parallel_for(runs.size(), threads, [&](std::size_t i) {
//     results[i] = model::simulate(circuit, parameters[i], config);  // each run its own SUNDIALS context
//     progress.step();
//   });
#pragma once

#include <chrono>
#include <cstddef>
#include <functional>
#include <mutex>
#include <string>

namespace bcg::tools {

/// Worker threads for `requested` (0: every core).
unsigned worker_count(int requested);

/// Calls task(i) for i = 0 .. count - 1 on `threads` threads (0: every core),
/// each index once, in no particular order. The first exception a task
/// throws is rethrown here once every thread has stopped; tasks not yet
/// started are skipped after it.
void parallel_for(std::size_t count, unsigned threads, const std::function<void(std::size_t)>& task);

/// "label [#####     ] 12/40  0:35 left" on stderr, redrawn as steps finish
/// (thread-safe); nothing at all unless stderr is a terminal.
class Progress {
 public:
  Progress(std::string label, std::size_t total, std::size_t already_done = 0);
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress();
  void step(std::size_t count = 1);

 private:
  void draw();
  std::mutex mutex_;
  std::string label_;
  std::size_t total_, done_, done_at_start_;
  std::chrono::steady_clock::time_point start_;
  bool shown_;
};

}  // namespace bcg::tools
