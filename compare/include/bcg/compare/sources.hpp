// Where compared cycles come from: a dsp template or its template.csv, and
// the simulator's last cycle or its simulation.csv, each put in the same
// terms (f_A, f_V, f_D in CGS; the simulation through the measurement's
// band-pass, circularly, since a measured BCG went through that filter).
//
//   auto measured = bcg::compare::measured_cycle(result.overall, 87.0);
//   auto simulated = bcg::compare::simulated_cycle(sim, config.bandpass);
//   auto comparison = bcg::compare::compare(measured, simulated);
#pragma once

#include <filesystem>

#include "bcg/compare.hpp"
#include "bcg/dsp.hpp"
#include "bcg/model/simulate.hpp"

namespace bcg::compare {

/// M x the template's acceleration, velocity and displacement (SI in, CGS out).
Cycle measured_cycle(const dsp::Template& measured, double mass_kg);

/// The simulation's last cycle of f_A, f_V, f_D, each band-passed circularly.
Cycle simulated_cycle(const model::Simulation& simulation, const dsp::BandpassConfig& band);

/// The same from three raw signals of one periodic cycle at step dt_s.
Cycle band_limited_cycle(std::vector<double> fA, std::vector<double> fV, std::vector<double> fD, double dt_s,
                         const dsp::BandpassConfig& band);

/// A template.csv as `bcg process` writes it (t_s,acc_m_s2,acc_sd_m_s2,vel_m_s,disp_m),
/// times M. Throws bad-data errors naming the file for any other layout.
Cycle read_template_csv(const std::filesystem::path& path, double mass_kg);

/// SIMDIR/simulation.csv as `bcg simulate` writes it, band-limited.
Cycle read_simulation_csv(const std::filesystem::path& path, const dsp::BandpassConfig& band);

}  // namespace bcg::compare
