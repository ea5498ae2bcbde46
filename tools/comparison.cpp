#include "comparison.hpp"

#include <charconv>
#include <cmath>

#include "bcg/compare/sources.hpp"
#include "bcg/error.hpp"

namespace bcg::tools {

void SimulatedSideOptions::add_to(CLI::App& command, bool with_simulation_dir) {
  model.add_to(command);
  if (with_simulation_dir)
    command.add_option("--simulation", simulation_dir, "A `bcg simulate` output folder to compare with");
  command.add_flag("--fit-heart-rate", fit_heart_rate,
                   "Run the model at Tc = the measured median beat length instead of its own Tc");
}

SimulatedSide simulated_side(const SimulatedSideOptions& options, const dsp::BandpassConfig& band,
                             double template_cycle_s, std::optional<double> measured_beat_s) {
  SimulatedSide side{options.model.circuit(), std::nullopt, {}, 0.0};
  if (!options.simulation_dir.empty()) {
    if (options.fit_heart_rate)
      fail_usage("--fit-heart-rate", "together with --simulation", "one of them: a read simulation is not re-run");
    if (!options.model.sets.empty() || !options.model.preset.empty() || !options.model.parameters_file.empty())
      fail_usage("--simulation", "together with --set, --preset or --parameters",
                 "one of them: a read simulation is not re-run");
    const std::filesystem::path dir(options.simulation_dir);
    const auto csv = dir / "simulation.csv";
    if (!std::filesystem::exists(csv))
      fail_data(options.simulation_dir, "no simulation.csv", "a folder written by bcg simulate");
    side.cycle = compare::read_simulation_csv(csv, band);
    side.period_s = double(side.cycle.fA_dyne.size()) * side.cycle.dt_s;
    // simulation.csv holds the last cycle: it must span the Tc it was run with.
    const auto parameters_toml = dir / "parameters.toml";
    if (std::filesystem::exists(parameters_toml)) {
      ModelOptions written = options.model;
      written.parameters_file = parameters_toml.string();
      const double period_s = side.circuit.period.evaluate(written.parameters(side.circuit));
      if (std::abs(period_s - side.period_s) > 1.5 * side.cycle.dt_s)
        fail_data(csv.string(), "a cycle of " + std::to_string(side.period_s) + " s",
                  "the cycle of Tc = " + std::to_string(period_s) + " s that " + parameters_toml.string() +
                      " gives");
    }
  } else {
    model::Parameters parameters = options.model.parameters(side.circuit);
    if (options.fit_heart_rate) {
      if (!measured_beat_s) fail_usage("--fit-heart-rate", "no measured beat length", "a template with its summary");
      parameters.set(side.circuit.period.names.empty() ? "Tc" : side.circuit.period.names.front(), *measured_beat_s);
      side.circuit.validate(parameters);
    }
    model::SimulationConfig config;
    config.keep_only_last_cycle = true;  // the comparison and the report show the last cycle
    side.simulation = model::simulate(side.circuit, parameters, config);
    side.cycle = compare::simulated_cycle(*side.simulation, band);
    side.period_s = side.circuit.period.evaluate(parameters);
  }
  // The measured beats were each resampled to template_cycle_s: so is the model's.
  side.cycle.dt_s *= template_cycle_s / side.period_s;
  return side;
}

namespace {
void append(std::string& out, double v) {
  char buffer[32];
  out.append(buffer, std::to_chars(buffer, buffer + sizeof buffer, v).ptr);
}
}  // namespace

void write_comparison(const std::filesystem::path& dir, const compare::Comparison& c) {
  write_text_file(dir / "comparison.json", compare::comparison_json(c));
  std::string csv =
      "t_s,fA_measured_dyne,fA_simulated_dyne,fV_measured_g_cm_s,fV_simulated_g_cm_s,fD_measured_g_cm,"
      "fD_simulated_g_cm\n";
  const auto& m = c.measured_aligned;
  const auto& s = c.simulated;
  for (std::size_t i = 0; i < m.fA_dyne.size(); ++i) {
    append(csv, double(i) * m.dt_s);
    for (double v : {m.fA_dyne[i], s.fA_dyne[i], m.fV_g_cm_s[i], s.fV_g_cm_s[i], m.fD_g_cm[i], s.fD_g_cm[i]}) {
      csv += ',';
      append(csv, v);
    }
    csv += '\n';
  }
  write_text_file(dir / "comparison_cycles.csv", csv);
}

}  // namespace bcg::tools
