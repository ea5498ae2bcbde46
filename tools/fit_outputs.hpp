// What `bcg fit` and `bcg report --fit` share: reading the parameters to fit
// from the command line, and the files a fit leaves behind.
//
//   auto config = fit_config("--params", "qL,ELS,ELD", {"qL=2:8"}, 8, 60, 0);
//   auto fit = compare::fit(circuit, parameters, target, config);
//   write_fit_outputs(dir, target, fit);  // DIR/fit.json, DIR/fit_cycles.csv
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bcg/compare/fit.hpp"

namespace bcg::tools {

/// The non-empty items of "a,b,,c".
std::vector<std::string> split_commas(const std::string& text);

/// The parameters to fit, NAME[,NAME...] as `names_option` (--params, --fit)
/// gave them, with each --bounds NAME=LOW:HIGH; unbounded ones keep 0:0 (the
/// circuit's range). Throws a usage Error for a malformed list or bound.
std::vector<compare::FittedParameterSpec> fit_parameter_specs(const std::string& names_option,
                                                              const std::string& names,
                                                              const std::vector<std::string>& bounds);

/// A FitConfig of those parameters, `starts` starts and `max_iterations`
/// per start (both at least 1, else a usage Error), on `threads` threads.
compare::FitConfig fit_config(const std::string& names_option, const std::string& names,
                              const std::vector<std::string>& bounds, std::size_t starts,
                              std::size_t max_iterations, std::size_t threads);

/// A body mass of 20 to 300 kg, else a usage Error naming --mass-kg.
double checked_mass(double mass_kg);

/// The fit's target from a template.csv of `bcg process` and the
/// summary.json (heart period, beats) and config.toml (band-pass) beside it.
/// A template in m/s^2 needs `mass_kg`; one in the sensor's units is fitted
/// by shape. Throws a bad-data Error naming the file for any other layout.
compare::FitTarget fit_target_from_template(const std::filesystem::path& template_csv, std::optional<double> mass_kg,
                                            std::vector<std::string> signals);

/// DIR/fit.json (compare::fit_json) and DIR/fit_cycles.csv: per sample of the
/// measured cycle, f_A, f_V and f_D measured, fitted and at the given values.
void write_fit_outputs(const std::filesystem::path& dir, const compare::FitTarget& target,
                       const compare::FitResult& fit);

}  // namespace bcg::tools
