// Whole-process measurements for the benchmarks of what users wait for:
// a `bcg` command run as a child, its wall time and its peak memory.
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <vector>

extern char** environ;

namespace bcg::bench {

struct Finished {
  int exit_code = -1;
  double seconds = 0, peak_rss_mb = 0;
};

/// Runs `args` (args[0] a full path; no shell; stdout to /dev/null) and
/// waits: its exit code, wall time and ru_maxrss (kB on Linux) in MB.
inline Finished run_child(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t quiet;
  posix_spawn_file_actions_init(&quiet);
  posix_spawn_file_actions_addopen(&quiet, 1, "/dev/null", O_WRONLY, 0);
  Finished out;
  const auto start = std::chrono::steady_clock::now();
  pid_t pid = 0;
  int status = 0;
  rusage usage{};
  if (posix_spawn(&pid, args.front().c_str(), &quiet, nullptr, argv.data(), environ) == 0 &&
      wait4(pid, &status, 0, &usage) == pid && WIFEXITED(status)) {
    out.exit_code = WEXITSTATUS(status);
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    out.peak_rss_mb = double(usage.ru_maxrss) / 1024.0;
  }
  posix_spawn_file_actions_destroy(&quiet);
  return out;
}

}  // namespace bcg::bench
