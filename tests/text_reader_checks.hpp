// What the text-reader tests share: the error a bad file gives, through the
// library and through `bcg info`, and a check that reading left the file as it was.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include "bcg/acquisition.hpp"
#include "support.hpp"

namespace bcg::test {

/// The bcg::Error read() throws for `path`; a test failure when it reads the file.
inline bcg::Error read_error(const std::filesystem::path& path, const acquisition::ReadOptions& options = {}) {
  try {
    (void)acquisition::read(path, options);
  } catch (const bcg::Error& e) {
    return e;
  } catch (const std::exception& e) {
    ADD_FAILURE() << path << ": not a bcg::Error: " << e.what();
    return bcg::Error(bcg::ErrorKind::bad_data, "", "another exception", "");
  }
  ADD_FAILURE() << path << " was read";
  return bcg::Error(bcg::ErrorKind::bad_data, "", "no error", "");
}

/// Expects `message` to contain every one of `parts`.
inline void expect_mentions(const std::string& message, std::initializer_list<std::string> parts) {
  for (const auto& part : parts)
    EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' missing from: " << message;
}

/// `bcg info FILE [extra...]` fails with `exit_code` and one line on stderr
/// that mentions every one of `parts`; nothing on stdout.
inline void expect_info_fails(const std::filesystem::path& file, int exit_code,
                              std::initializer_list<std::string> parts,
                              const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args{"info", file.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  const RunResult run = run_bcg(args);
  EXPECT_EQ(run.exit_code, exit_code) << run.err;
  EXPECT_EQ(run.out, "");
  ASSERT_FALSE(run.err.empty());
  EXPECT_EQ(run.err.find('\n'), run.err.size() - 1) << "more than one line: " << run.err;
  expect_mentions(run.err, parts);
}

/// `x` with all 17 significant digits, so that it reads back exactly.
inline std::string full(double x) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", x);
  return text;
}

/// The bytes and modification time of a file, to show a read left it alone.
struct FileState {
  std::string bytes;
  std::filesystem::file_time_type modified;
  explicit FileState(const std::filesystem::path& path)
      : bytes(read_text(path)), modified(std::filesystem::last_write_time(path)) {}
  bool operator==(const FileState&) const = default;
};

}  // namespace bcg::test
