#include "interrupt.hpp"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <mutex>
#include <set>
#include <thread>

namespace bcg::tools {
namespace {

std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}
std::set<std::filesystem::path>& registry() {
  static std::set<std::filesystem::path> dirs;
  return dirs;
}

std::string& interrupt_message() {
  static std::string message = "bcg: interrupted; unfinished output removed\n";
  return message;
}

}  // namespace

void set_interrupt_message(std::string message) {
  std::lock_guard lock(registry_mutex());
  interrupt_message() = std::move(message) + "\n";
}

void remove_on_interrupt(const std::filesystem::path& dir) {
  std::lock_guard lock(registry_mutex());
  registry().insert(dir);
}

void keep_on_interrupt(const std::filesystem::path& dir) {
  std::lock_guard lock(registry_mutex());
  registry().erase(dir);
}

void finish_uninterrupted(const std::filesystem::path& dir, const std::function<void()>& critical) {
  std::lock_guard lock(registry_mutex());
  struct Forget {
    const std::filesystem::path& dir;
    ~Forget() { registry().erase(dir); }
  } forget{dir};
  critical();
}

void run_uninterrupted(const std::function<void()>& critical) {
  std::lock_guard lock(registry_mutex());
  critical();
}

void install_interrupt_cleanup() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);  // inherited by every later thread
  std::thread([signals] {
    int received = 0;
    sigwait(&signals, &received);
    {
      // Holding the lock keeps a commit() from racing the removal.
      std::lock_guard lock(registry_mutex());
      for (const auto& dir : registry()) {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
        if (ec) std::filesystem::remove_all(dir, ec);  // files created meanwhile
      }
      const std::string& message = interrupt_message();
      [[maybe_unused]] auto written = ::write(2, message.data(), message.size());
      ::_exit(128 + received);
    }
  }).detach();
}

}  // namespace bcg::tools
