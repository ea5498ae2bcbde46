// What `bcg compare` and `bcg report` share: the simulated side of the
// comparison (run here, or read from a `bcg simulate` folder) and the files
// a comparison leaves behind.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "bcg/compare.hpp"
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

/// DIR/comparison.json and DIR/comparison_cycles.csv (the aligned cycles behind the figures).
void write_comparison(const std::filesystem::path& dir, const compare::Comparison& comparison);

}  // namespace bcg::tools
