// The kept helper threads behind bcg::HelperTask.
#include "bcg/helper_task.hpp"

#include <pthread.h>

#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace bcg {

namespace detail {
struct HelperTaskState {
  std::function<void()> task;
  std::mutex mutex;
  std::condition_variable finished;
  bool done = false;
  std::exception_ptr error;
};
}  // namespace detail

namespace {

using detail::HelperTaskState;

// Runs the task, keeping what it throws for get().
void execute(HelperTaskState& state) noexcept {
  try {
    state.task();
  } catch (...) {
    state.error = std::current_exception();
  }
  state.task = nullptr;  // what it holds goes before the caller learns it is done
}

void report_done(HelperTaskState& state) noexcept {
  {
    std::lock_guard lock(state.mutex);
    state.done = true;
  }
  state.finished.notify_all();
}

class Helper;

// The helpers asleep, the last one back first (its caches the warmest).
class Pool {
 public:
  static Pool& instance() {
    static Pool* pool = [] {
      auto* created = new Pool;  // never destroyed: its helpers may still sleep at exit
      // A forked child has only the thread that forked: it forgets the
      // helpers, which are not there, and starts its own.
      ::pthread_atfork([] { instance().mutex_.lock(); },
                       [] { instance().mutex_.unlock(); },
                       [] {
                         instance().idle_.clear();
                         instance().kept_ = 0;
                         instance().mutex_.unlock();
                       });
      return created;
    }();
    return *pool;
  }
  // An idle helper, or a new one; null if no thread can be started.
  Helper* take();
  void give_back(Helper* helper) {
    std::lock_guard lock(mutex_);
    idle_.push_back(helper);  // room reserved in start(): no allocation, no exception
  }
  // Starts helpers until `count` are kept.
  void keep(unsigned count);

 private:
  Helper* start();
  std::mutex mutex_;
  std::vector<Helper*> idle_;
  unsigned kept_ = 0;
};

class Helper {
 public:
  void assign(std::shared_ptr<HelperTaskState> state) {
    {
      std::lock_guard lock(mutex_);
      next_ = std::move(state);
    }
    wake_.notify_one();
  }
  void serve() {
    for (;;) {
      std::shared_ptr<HelperTaskState> state;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [this] { return next_ != nullptr; });
        state = std::move(next_);
      }
      execute(*state);
      // Back in the pool before the task is reported done: a caller that
      // starts another task at once finds this helper, not a new one.
      Pool::instance().give_back(this);
      report_done(*state);
    }
  }

 private:
  std::mutex mutex_;
  std::condition_variable wake_;
  std::shared_ptr<HelperTaskState> next_;
};

Helper* Pool::take() {
  {
    std::lock_guard lock(mutex_);
    if (!idle_.empty()) {
      Helper* helper = idle_.back();
      idle_.pop_back();
      return helper;
    }
  }
  return start();
}

void Pool::keep(unsigned count) {
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (kept_ >= count) return;
    }
    Helper* helper = start();
    if (!helper) return;
    give_back(helper);
  }
}

Helper* Pool::start() {
  try {
    auto helper = std::make_unique<Helper>();
    {
      std::lock_guard lock(mutex_);
      idle_.reserve(kept_ + 1);
      ++kept_;
    }
    try {
      std::thread([raw = helper.get()] { raw->serve(); }).detach();
    } catch (...) {
      std::lock_guard lock(mutex_);
      --kept_;
      throw;
    }
    return helper.release();  // never destroyed, as the pool
  } catch (...) {  // no thread (std::system_error) or no memory
    return nullptr;
  }
}

}  // namespace

HelperTask::HelperTask(std::function<void()> task) : state_(std::make_shared<HelperTaskState>()) {
  state_->task = std::move(task);
  if (Helper* helper = Pool::instance().take()) {
    helper->assign(state_);
  } else {
    execute(*state_);
    report_done(*state_);
  }
}

HelperTask& HelperTask::operator=(HelperTask&& other) noexcept {
  if (this != &other) {
    wait();
    state_ = std::move(other.state_);
  }
  return *this;
}

HelperTask::~HelperTask() { wait(); }

void HelperTask::wait() noexcept {
  if (!state_) return;
  std::unique_lock lock(state_->mutex);
  state_->finished.wait(lock, [this] { return state_->done; });
}

void HelperTask::get() {
  wait();
  const auto state = std::move(state_);
  if (state && state->error) std::rethrow_exception(state->error);
}

void start_helper_threads(unsigned count) { Pool::instance().keep(count); }

}  // namespace bcg
