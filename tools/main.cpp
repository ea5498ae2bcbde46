// bcg: the command-line front of the toolkit. Each subcommand lives in its
// own file; this one maps errors to one line on stderr and an exit code
// (1: bad data, 2: wrong usage).
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "bcg/helper_task.hpp"
#include "commands.hpp"
#include "interrupt.hpp"

namespace bcg::tools {
namespace {
struct Registered {
  int rank;
  const char* name;
  CommandAdder adder;
};

std::vector<Registered>& registry() {
  static std::vector<Registered> commands;
  return commands;
}

std::string& command_line_storage() {
  static std::string line;
  return line;
}
}  // namespace

const std::string& command_line() { return command_line_storage(); }

bool register_command(int rank, const char* name, CommandAdder adder) {
  registry().push_back({rank, name, adder});
  return true;
}

void add_registered_commands(CLI::App& root, std::string_view asked) {
  auto commands = registry();
  for (const auto& command : commands)
    if (command.name == asked) return command.adder(root);
  std::stable_sort(commands.begin(), commands.end(), [](const auto& a, const auto& b) { return a.rank < b.rank; });
  for (const auto& command : commands) command.adder(root);
}

void prepare_threads_for_reading() {
  // The checksum and half of the rows at once, then the reference search
  // and half of the beats.
  start_helper_threads(2);
}
}  // namespace bcg::tools

int main(int argc, char** argv) {
  // Past `ulimit -f` a write fails with EFBIG, which the writers report and
  // the staging folder is removed; the default SIGXFSZ would kill us mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  bcg::tools::install_interrupt_cleanup();
  for (int i = 0; i < argc; ++i) {
    if (i) bcg::tools::command_line_storage() += ' ';
    bcg::tools::command_line_storage() += argv[i];
  }
  CLI::App app{"bcg: ballistocardiography toolkit (after Guidoboni et al. 2019)", "bcg"};
  app.set_version_flag("--version", "bcg " BCG_VERSION);
  app.require_subcommand(1);
  bcg::tools::add_registered_commands(app, argc > 1 ? argv[1] : "");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const bcg::Error& e) {
    std::fprintf(stderr, "bcg: %s\n", e.what());
    return e.exit_code();
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "bcg: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bcg: %s\n", e.what());
    return 1;
  }
  return 0;
}
