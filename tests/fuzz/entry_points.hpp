// Every parser of outside input, fed bytes the way a user's file or argument
// reaches it. The libFuzzer harnesses (fuzz_<parser>.cpp) and the ordinary
// test test_fuzz_regressions call these same functions, so an input that once
// crashed a parser is replayed by every build.
//
//   bcg::fuzz::run("csv", bytes);   // Outcome::refused when the parser threw bcg::Error
//
// A bcg::Error is the right answer to bad input and is caught here; anything
// else (another exception, a sanitizer report, a crash) escapes as a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string_view>

namespace bcg::fuzz {

enum class Outcome { accepted, refused };

struct EntryPoint {
  std::string_view name;  ///< also the name of the harness (fuzz_NAME) and of its corpus folders
  Outcome (*run)(std::string_view bytes);
};

std::span<const EntryPoint> entry_points();

/// Feeds `bytes` to the parser called `parser`; throws std::invalid_argument for an unknown name.
Outcome run(std::string_view parser, std::string_view bytes);

/// The folder the entry points write their inputs to: made on first use,
/// removed when the process that made it exits. A child forked after that
/// uses its parent's (and must leave by _exit, not to remove it).
const std::filesystem::path& scratch_dir();

}  // namespace bcg::fuzz

/// The body of every harness: LLVMFuzzerTestOneInput for one parser.
#define BCG_FUZZ_HARNESS(parser)                                                         \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {  \
    ::bcg::fuzz::run(parser, std::string_view(reinterpret_cast<const char*>(data), size)); \
    return 0;                                                                            \
  }
