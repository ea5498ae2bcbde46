#include "parallel.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <exception>
#include <thread>
#include <vector>

namespace bcg::tools {

unsigned worker_count(int requested) {
  return requested > 0 ? static_cast<unsigned>(requested) : std::max(1u, std::thread::hardware_concurrency());
}

void parallel_for(std::size_t count, unsigned threads, const std::function<void(std::size_t)>& task) {
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr first_error;
  std::mutex error_mutex;
  auto work = [&] {
    for (std::size_t i; !failed && (i = next++) < count;) {
      try {
        task(i);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!first_error) first_error = std::current_exception();
        failed = true;
      }
    }
  };
  const unsigned workers = std::min<std::size_t>(std::max(1u, threads), count);
  if (workers <= 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (unsigned w = 0; w < workers; ++w) pool.emplace_back(work);
    for (auto& t : pool) t.join();
  }
  if (first_error) std::rethrow_exception(first_error);
}

Progress::Progress(std::string label, std::size_t total, std::size_t already_done)
    : label_(std::move(label)),
      total_(total),
      done_(already_done),
      done_at_start_(already_done),
      start_(std::chrono::steady_clock::now()),
      shown_(isatty(STDERR_FILENO) != 0) {
  std::lock_guard lock(mutex_);
  draw();
}

Progress::~Progress() {
  if (shown_) std::fputc('\n', stderr);
}

void Progress::step(std::size_t count) {
  std::lock_guard lock(mutex_);
  done_ += count;
  draw();
}

void Progress::draw() {
  if (!shown_) return;
  const int width = 30;
  const int filled = static_cast<int>(width * std::min(done_, total_) / std::max<std::size_t>(total_, 1));
  std::fprintf(stderr, "\r%s [%.*s%*s] %zu/%zu", label_.c_str(), filled, "##############################",
               width - filled, "", done_, total_);
  // Time left from the rate of this session's steps (resumed ones took no time here).
  const std::size_t done_here = done_ - done_at_start_;
  if (done_here > 0 && done_ < total_) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const auto left = static_cast<long>(elapsed / static_cast<double>(done_here) * static_cast<double>(total_ - done_));
    std::fprintf(stderr, "  %ld:%02ld left ", left / 60, left % 60);
  } else {
    std::fputs("           ", stderr);
  }
  std::fflush(stderr);
}

}  // namespace bcg::tools
