// Tasks run beside the calling thread on kept helper threads: the reader's
// checksum and its parts of rows, the pipeline's reference search and its
// halves. A helper is kept, asleep, once its task is done, for the next, so
// that the short tasks of one command do not each pay for a new thread.
//
//   std::vector<double> second;
//   bcg::HelperTask beside([&] { second = process(second_half); });
//   const auto first = process(first_half);  // meanwhile, on this thread
//   beside.get();                            // waits; rethrows what the task threw
#pragma once

#include <functional>
#include <memory>

namespace bcg {

namespace detail {
struct HelperTaskState;
}

/// A task running on a helper thread. Destroying it waits for the task (and
/// drops its exception), so the task may use what the caller's scope holds.
class HelperTask {
 public:
  HelperTask() = default;
  /// Starts task() on an idle helper thread, or on a new one, kept once the
  /// task is done. If no thread can be started, runs it here and now.
  explicit HelperTask(std::function<void()> task);
  HelperTask(HelperTask&&) noexcept = default;
  HelperTask& operator=(HelperTask&& other) noexcept;
  HelperTask(const HelperTask&) = delete;
  HelperTask& operator=(const HelperTask&) = delete;
  ~HelperTask();

  /// True from the start of a task until get().
  bool valid() const { return state_ != nullptr; }
  /// Waits for the task and rethrows what it threw.
  void get();

 private:
  void wait() noexcept;
  std::shared_ptr<detail::HelperTaskState> state_;
};

/// Starts helper threads now, until `count` are kept, so that the first
/// tasks find them asleep rather than starting them.
void start_helper_threads(unsigned count);

}  // namespace bcg
