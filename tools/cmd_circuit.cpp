// bcg circuit: print the built-in netlist (the paper's circuit), the starting
// point for a --circuit FILE.toml of one's own.
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "bcg/model/circuit.hpp"

namespace bcg::tools {
namespace {

void add_circuit_command(CLI::App& root) {
  auto* cmd = root.add_subcommand("circuit", "Print the built-in netlist TOML (Guidoboni et al. 2019, Fig. 2)");
  cmd->callback([] { std::cout << model::default_circuit_text(); });
}

}  // namespace

BCG_COMMAND(42, "circuit", add_circuit_command);

}  // namespace bcg::tools
