// The subcommands of `bcg`: each adds itself to the root app and runs from
// its callback. Errors are thrown as bcg::Error and reported by main().
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bcg/acquisition.hpp"

namespace bcg::tools {

/// Adds one subcommand (with its options and callback) to the root app.
using CommandAdder = void (*)(CLI::App& root);

/// Records a subcommand; `rank` orders them in --help. Use BCG_COMMAND.
bool register_command(int rank, CommandAdder adder);

/// Adds every registered subcommand to `root`.
void add_registered_commands(CLI::App& root);

/// In a tools/cmd_*.cpp file: BCG_COMMAND(10, add_info_command);
#define BCG_COMMAND(rank, adder) \
  [[maybe_unused]] static const bool bcg_registered_##adder = ::bcg::tools::register_command(rank, adder)

/// The command line as the user typed it (arguments joined by spaces), for provenance.
const std::string& command_line();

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
