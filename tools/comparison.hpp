// What `bcg compare` and `bcg report` share: the simulated side of the
// comparison (run here, or read from a `bcg simulate` folder) and the files
// a comparison leaves behind.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bcg/compare.hpp"
#include "bcg/dsp.hpp"
#include "bcg/dsp/filter.hpp"
#include "bcg/model/simulate.hpp"
#include "model_options.hpp"

namespace bcg::tools {

struct SimulatedSideOptions {
  ModelOptions model;
  std::string simulation_dir;    // a `bcg simulate` folder instead of running the model
  bool fit_heart_rate = false;   // run at Tc = the measured median beat length

  void add_to(CLI::App& command, bool with_simulation_dir);
};

struct SimulatedSide {
  model::Circuit circuit;
  std::optional<model::Simulation> simulation;  // absent when read from a folder
  compare::Cycle cycle;                         // band-limited, on the measured cycle's time scale
  double period_s = 0.0;                        // the simulated Tc
};

/// The simulated cycle, band-limited like the measurement and stretched to
/// the measured template's cycle length (the template was resampled to it).
SimulatedSide simulated_side(const SimulatedSideOptions& options, const dsp::BandpassConfig& band,
                             double template_cycle_s, std::optional<double> measured_beat_s);

/// The side of a simulation already run with `parameters` of `circuit` (a
/// full or last-cycle record), put in the measured template's terms as above.
SimulatedSide simulated_side_of(model::Circuit circuit, const model::Parameters& parameters,
                                model::Simulation simulation, const dsp::BandpassConfig& band,
                                double template_cycle_s);

/// The measured side from a template.csv of `bcg process`: its cycle times
/// the mass, and the pipeline its run used (the config.toml beside it, else
/// the defaults), whose cycle the template's length must be.
struct MeasuredSide {
  compare::Cycle cycle;
  dsp::PipelineConfig pipeline;
};
MeasuredSide measured_side(const std::filesystem::path& template_csv, double mass_kg);

/// The median beat length from the summary.json beside a template, if there is one.
std::optional<double> median_beat_beside(const std::filesystem::path& template_csv);

/// comparison_cycles.csv's columns: t_s and the measured (aligned) and
/// simulated f_A, f_V, f_D.
std::vector<NamedColumn> comparison_columns(const compare::Comparison& comparison);

/// DIR/comparison.json and DIR/comparison_cycles.csv (the aligned cycles behind the figures).
void write_comparison(const std::filesystem::path& dir, const compare::Comparison& comparison);

}  // namespace bcg::tools
