// What the model commands (simulate, sweep, parameters) share: which circuit,
// which parameter values, and how a simulation is written out.
//
//   ModelOptions options;
//   options.add_to(*cmd);                            // --circuit --parameters --set --preset
//   const auto circuit = options.circuit();
//   const auto parameters = options.parameters(circuit);
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bcg/model/circuit.hpp"
#include "bcg/model/simulate.hpp"

namespace bcg::tools {

struct ModelOptions {
  std::string circuit_file;          // empty: the built-in circuit
  std::string parameters_file;       // a parameters.toml written by an earlier run
  std::vector<std::string> sets;     // NAME=VALUE
  std::string preset;                // hfref:PCT | hfpef:PCT

  void add_to(CLI::App& command, bool with_preset = true);
  model::Circuit circuit() const;
  /// Defaults, then --parameters, then --preset, then each --set (in order).
  model::Parameters parameters(const model::Circuit& circuit) const;
};

/// metrics.json: {"LV": {...}, "RV": {...}, "aorta": {...}, "cycles": N, "volume_drift": x}.
nlohmann::ordered_json metrics_json(const model::Metrics& metrics);

/// One column of a table the commands write (simulation.csv,
/// comparison_cycles.csv): its header and its values.
struct NamedColumn {
  std::string name;
  std::vector<double> values;
};

/// simulation.csv's columns: time_s from the last cycle's start, every volume
/// V_*_ml, flow Q_*_ml_s and pressure P_*_mmHg, the BCG (fD_g_cm, fV_g_cm_s,
/// fA_dyne, fV_exact_g_cm_s, fA_exact_dyne) and fA_filtered_dyne, the
/// measurement's 0.7-15 Hz band-pass applied circularly.
std::vector<NamedColumn> simulation_columns(const model::Simulation& sim);

/// The last (periodic) cycle as CSV: simulation_columns() at full precision.
void write_simulation_csv(const std::filesystem::path& path, const model::Simulation& sim);

/// Every parameter with its value, unit and meaning (readable by --parameters).
void write_parameters_toml(const std::filesystem::path& path, const model::Circuit& circuit,
                           const model::Parameters& parameters, const model::SimulationConfig& config);

/// f_A of the last cycle through the measurement's band-pass (circularly).
std::vector<double> filtered_last_cycle_fA(const model::Simulation& sim);

void write_text_file(const std::filesystem::path& path, const std::string& text);
/// The whole file, as bytes (empty when it cannot be opened).
std::string read_text_file(const std::filesystem::path& path);

}  // namespace bcg::tools
