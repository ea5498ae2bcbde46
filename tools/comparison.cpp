#include "comparison.hpp"

#include <charconv>
#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "bcg/compare/sources.hpp"
#include "bcg/error.hpp"
#include "dsp_config.hpp"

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
    auto simulation = model::simulate(side.circuit, parameters, config);
    return simulated_side_of(std::move(side.circuit), parameters, std::move(simulation), band, template_cycle_s);
  }
  // The measured beats were each resampled to template_cycle_s: so is the model's.
  side.cycle.dt_s *= template_cycle_s / side.period_s;
  return side;
}

SimulatedSide simulated_side_of(model::Circuit circuit, const model::Parameters& parameters,
                                model::Simulation simulation, const dsp::BandpassConfig& band,
                                double template_cycle_s) {
  SimulatedSide side{std::move(circuit), std::move(simulation), {}, 0.0};
  side.cycle = compare::simulated_cycle(*side.simulation, band);
  side.period_s = side.circuit.period.evaluate(parameters);
  // The measured beats were each resampled to template_cycle_s: so is the model's.
  side.cycle.dt_s *= template_cycle_s / side.period_s;
  return side;
}

MeasuredSide measured_side(const std::filesystem::path& template_csv, double mass_kg) {
  // The band-pass the measurement went through: the config.toml beside the
  // template when there is one (bcg process writes it), else the defaults.
  MeasuredSide side;
  const auto config = template_csv.parent_path() / "config.toml";
  if (std::filesystem::exists(config)) DspSettings{}.load_file(config, side.pipeline);
  side.cycle = compare::read_template_csv(template_csv, mass_kg);
  if (std::filesystem::exists(config)) {
    const auto rows = std::size_t(std::lround(side.pipeline.resample.cycle_s * side.pipeline.resample.output_rate_hz));
    if (side.cycle.fA_dyne.size() != rows)
      fail_data(template_csv.string(), std::to_string(side.cycle.fA_dyne.size()) + " rows",
                std::to_string(rows) + " (cycle_s x output_rate_hz of " + config.string() + ")");
  }
  return side;
}

std::optional<double> median_beat_beside(const std::filesystem::path& template_csv) {
  const auto summary = template_csv.parent_path() / "summary.json";
  std::ifstream in(summary);
  if (!in) return std::nullopt;
  const auto j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.contains("median_beat_s") || !j["median_beat_s"].is_number())
    fail_data(summary.string(), "no number median_beat_s", "a summary.json written by bcg process");
  return j["median_beat_s"].get<double>();
}

std::vector<NamedColumn> comparison_columns(const compare::Comparison& c) {
  const auto& m = c.measured_aligned;
  const auto& s = c.simulated;
  std::vector<double> time(m.fA_dyne.size());
  for (std::size_t i = 0; i < time.size(); ++i) time[i] = double(i) * m.dt_s;
  return {{"t_s", std::move(time)},
          {"fA_measured_dyne", m.fA_dyne},
          {"fA_simulated_dyne", s.fA_dyne},
          {"fV_measured_g_cm_s", m.fV_g_cm_s},
          {"fV_simulated_g_cm_s", s.fV_g_cm_s},
          {"fD_measured_g_cm", m.fD_g_cm},
          {"fD_simulated_g_cm", s.fD_g_cm}};
}

namespace {
void append(std::string& out, double v) {
  char buffer[32];
  out.append(buffer, std::to_chars(buffer, buffer + sizeof buffer, v).ptr);
}
}  // namespace

void write_comparison(const std::filesystem::path& dir, const compare::Comparison& c) {
  write_text_file(dir / "comparison.json", compare::comparison_json(c));
  const auto columns = comparison_columns(c);
  std::string csv;
  for (const auto& column : columns) csv += (csv.empty() ? "" : ",") + column.name;
  csv += '\n';
  for (std::size_t i = 0; i < columns.front().values.size(); ++i) {
    for (std::size_t k = 0; k < columns.size(); ++k) {
      if (k) csv += ',';
      append(csv, columns[k].values[i]);
    }
    csv += '\n';
  }
  write_text_file(dir / "comparison_cycles.csv", csv);
}

}  // namespace bcg::tools
