// The subcommands of `bcg`: each adds itself to the root app and runs from
// its callback. Errors are thrown as bcg::Error and reported by main().
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "bcg/acquisition.hpp"

namespace bcg::tools {

/// Adds one subcommand (with its options and callback) to the root app.
using CommandAdder = void (*)(CLI::App& root);

/// Records the subcommand `name`; `rank` orders them in --help. Use BCG_COMMAND.
bool register_command(int rank, const char* name, CommandAdder adder);

/// Adds the subcommand named `asked` alone when there is one: setting up the
/// options of all of them took a command about 0.7 ms. Otherwise (help, a
/// mistyped name) adds every registered subcommand, in rank order.
void add_registered_commands(CLI::App& root, std::string_view asked);

/// In a tools/cmd_*.cpp file: BCG_COMMAND(10, "info", add_info_command);
/// `name` is the one the adder gives its subcommand.
#define BCG_COMMAND(rank, name, adder) \
  [[maybe_unused]] static const bool bcg_registered_##adder = ::bcg::tools::register_command(rank, name, adder)

/// The command line as the user typed it (arguments joined by spaces), for provenance.
const std::string& command_line();

/// First thing in a command that reads a recording: two helper threads are
/// started for the reader and the pipeline, asleep (bcg/helper_task.hpp).
void prepare_threads_for_reading();

/// Options every command that reads a recording has: --channels, --fs, --format.
struct RecordingOptions {
  std::string channels;  // comma-separated names for unnamed channels
  std::optional<double> fs_hz;
  std::string format;
  std::string time_unit;
  bool resample_irregular = false;

  void add_to(CLI::App& command);
  acquisition::ReadOptions read_options() const;
};

}  // namespace bcg::tools
