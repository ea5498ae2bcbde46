// What the tests share: scratch folders, the shared real recordings, and
// running the `bcg` program as a user would.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace bcg::test {

/// A fresh folder under the system's temp dir, removed with the object.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

/// ../shared/data/real beside the source tree, when it is there.
std::optional<std::filesystem::path> real_data_dir();

/// Skips the current test with a message when ../shared/data/real is absent.
#define BCG_REQUIRE_REAL_DATA(var)                                                   \
  const auto var##_opt = ::bcg::test::real_data_dir();                               \
  if (!var##_opt) GTEST_SKIP() << "../shared/data/real is absent: real-data test skipped"; \
  const std::filesystem::path var = *var##_opt

void write_text(const std::filesystem::path& path, const std::string& text);
std::string read_text(const std::filesystem::path& path);

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

/// Runs build/bin/bcg with `args` (no shell), capturing stdout and stderr.
RunResult run_bcg(const std::vector<std::string>& args);

/// The program's full path when it is on PATH.
std::optional<std::string> on_path(const std::string& program);

/// Runs `command` through the shell, its stdout and stderr together in `out`.
RunResult run_shell(const std::string& command);

/// Chromium's path, when it is installed (Debian package chromium), to read pages as a user's browser would.
std::optional<std::string> chromium();
/// Flags for a headless Chromium that reaches no network and keeps its profile in `profile`.
std::string chromium_flags(const std::filesystem::path& profile);

/// Runs `argv` (argv[0] looked up on PATH; no shell) with `environment`
/// ("NAME=value" entries; empty: this process's), capturing stdout and
/// stderr. Past `timeout_s` (0: none) the program is killed, its exit code
/// is -1 and `err` ends with a line saying so.
RunResult run_program(const std::vector<std::string>& argv, const std::vector<std::string>& environment = {},
                      double timeout_s = 0);

}  // namespace bcg::test
