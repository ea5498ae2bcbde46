// bcg::HelperTask (acquisition/base/src/helper_task.cpp): tasks run beside the
// caller on kept helper threads, which are reused, run side by side when
// started together, and pass on what their task threw.
#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "bcg/helper_task.hpp"

namespace {

// Counts arrivals; wait_for_all() is true once `expected` have arrived
// within the timeout (false instead of a test that never ends).
class Meeting {
 public:
  explicit Meeting(int expected) : expected_(expected) {}
  bool arrive_and_wait_for_all() {
    std::unique_lock lock(mutex_);
    if (++arrived_ == expected_) all_.notify_all();
    return all_.wait_for(lock, std::chrono::seconds(10), [this] { return arrived_ >= expected_; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable all_;
  int arrived_ = 0;
  const int expected_;
};

}  // namespace

TEST(HelperTask, RunsOnAnotherThreadAndPassesOnWhatItThrew) {
  std::thread::id ran_on;
  bcg::HelperTask task([&] { ran_on = std::this_thread::get_id(); });
  task.get();
  EXPECT_FALSE(task.valid());
  EXPECT_NE(ran_on, std::thread::id());
  EXPECT_NE(ran_on, std::this_thread::get_id());

  bcg::HelperTask failing([] { throw std::runtime_error("no such channel"); });
  try {
    failing.get();
    ADD_FAILURE() << "get() returned";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "no such channel");
  }
}

TEST(HelperTask, TheHelperOfADoneTaskRunsTheNextOne) {
  std::thread::id first, second;
  bcg::HelperTask([&] { first = std::this_thread::get_id(); }).get();
  bcg::HelperTask([&] { second = std::this_thread::get_id(); }).get();
  EXPECT_EQ(first, second);
}

// Each task waits for all the others: they finish only if they all run at
// once, on as many helpers, none queued behind a busy one.
TEST(HelperTask, TasksStartedTogetherRunSideBySide) {
  constexpr int tasks = 4;
  bcg::start_helper_threads(2);  // fewer than the tasks: the others are started as needed
  Meeting meeting(tasks + 1);
  std::atomic<int> met{0};
  std::vector<bcg::HelperTask> running;
  for (int i = 0; i < tasks; ++i)
    running.emplace_back([&] {
      if (meeting.arrive_and_wait_for_all()) ++met;
    });
  EXPECT_TRUE(meeting.arrive_and_wait_for_all());
  for (auto& task : running) task.get();
  EXPECT_EQ(met.load(), tasks);
}

TEST(HelperTask, DestroyingOneWaitsForItsTask) {
  std::atomic<bool> finished{false};
  {
    bcg::HelperTask task([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      finished = true;
    });
  }
  EXPECT_TRUE(finished.load());
}

// A forked child (the MAT reader's trial read forks) has none of the
// parent's helpers: its tasks get helpers of its own.
TEST(HelperTask, AForkedChildStartsHelpersOfItsOwn) {
  bcg::HelperTask([] {}).get();  // a helper kept in the parent
  GTEST_FLAG_SET(death_test_style, "fast");  // fork() alone: the child inherits the pool
  EXPECT_EXIT(
      {
        alarm(10);  // a task given to a helper that is not there would wait forever
        int value = 0;
        bcg::HelperTask([&] { value = 42; }).get();
        std::_Exit(value == 42 ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
}
