// bcg simulate: the paper's closed-loop model (or another netlist) run to a
// periodic cycle, with its volumes, flows, pressures, BCG and metrics.
#include <cstdio>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "model_options.hpp"
#include "output_dir.hpp"

namespace bcg::tools {
namespace {

struct SimulateArgs {
  ModelOptions model;
  int cycles = 8;
  bool steady = false;
  double dt = 1e-3;
  double rtol = 1e-6;
  double atol = 0.0;
  std::string out;
  bool force = false;
  bool json = false;
};

void run_simulate(const SimulateArgs& args) {
  const model::Circuit circuit = args.model.circuit();
  const model::Parameters parameters = args.model.parameters(circuit);
  model::SimulationConfig config;
  config.cycles = args.cycles;
  config.steady = args.steady;
  config.dt = args.dt;
  config.rtol = args.rtol;
  config.atol = args.atol;
  config.keep_only_last_cycle = true;  // simulation.csv is the last cycle
  const model::Simulation sim = model::simulate(circuit, parameters, config);
  StagedOutput out(args.out, args.force);
  write_simulation_csv(out.path() / "simulation.csv", sim);
  const std::string metrics = metrics_json(sim.metrics).dump(2) + "\n";
  write_text_file(out.path() / "metrics.json", metrics);
  write_parameters_toml(out.path() / "parameters.toml", circuit, parameters, config);
  out.commit();
  if (args.json) std::cout << metrics;
  else if (args.steady)
    std::printf("periodic after %d cycles\n", sim.metrics.cycles);
}

void add_simulate_command(CLI::App& root) {
  auto args = std::make_shared<SimulateArgs>();
  auto* cmd = root.add_subcommand(
      "simulate",
      "Run the closed-loop cardiovascular model; write DIR/simulation.csv (the last cycle, time from its start), "
      "DIR/metrics.json and DIR/parameters.toml");
  auto* cycles = cmd->add_option("--cycles", args->cycles, "Cardiac cycles to run (the paper: 8)")->check(CLI::PositiveNumber);
  cmd->add_flag("--steady", args->steady,
                "Run until every volume changes by less than 1e-4 (relative) over a cycle; print how many it took")
      ->excludes(cycles);
  args->model.add_to(*cmd);
  cmd->add_option("--dt", args->dt, "Output step in s (rounded so a cycle holds whole steps)");
  cmd->add_option("--rtol", args->rtol, "Solver relative tolerance");
  cmd->add_option("--atol", args->atol, "Solver absolute tolerance in ml and ml/s (default: 10 x rtol)")
      ->check(CLI::NonNegativeNumber);
  add_output_folder_options(*cmd, args->out, args->force);
  cmd->add_flag("--json", args->json, "Also print metrics.json to stdout");
  cmd->callback([args] { run_simulate(*args); });
}

}  // namespace

BCG_COMMAND(40, "simulate", add_simulate_command);

}  // namespace bcg::tools
