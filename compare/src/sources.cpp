#include "bcg/compare/sources.hpp"

#include <cmath>

#include "bcg/acquisition.hpp"
#include "bcg/dsp/filter.hpp"
#include "bcg/error.hpp"

namespace bcg::compare {
namespace {

std::vector<double> last_cycle_of(const std::vector<double>& series, const model::Simulation& sim) {
  const auto range = sim.last_cycle();
  const auto first = series.begin() + std::ptrdiff_t(range.first);
  return {first, first + std::ptrdiff_t(range.count)};
}

// The named column of a CSV the program wrote (one cycle), as read back by acquisition.
std::vector<double> column(const acquisition::Recording& csv, const char* name, const char* expected) {
  for (const auto& c : csv.channels)
    if (c.name == name) return {c.samples.begin(), c.samples.end()};
  std::string found;
  for (const auto& c : csv.channels) found += (found.empty() ? "" : ",") + c.name;
  fail_data(csv.source.string(), "columns " + found, std::string("the columns of ") + expected);
}

}  // namespace

Cycle measured_cycle(const dsp::Template& measured, double mass_kg) {
  return forces_from_template(measured.acc, measured.vel, measured.disp, measured.dt_s, mass_kg);
}

Cycle band_limited_cycle(std::vector<double> fA, std::vector<double> fV, std::vector<double> fD, double dt_s,
                         const dsp::BandpassConfig& band) {
  const double fs = 1.0 / dt_s;
  return Cycle{dt_s, dsp::bandpass_periodic(fA, fs, band), dsp::bandpass_periodic(fV, fs, band),
               dsp::bandpass_periodic(fD, fs, band)};
}

Cycle simulated_cycle(const model::Simulation& sim, const dsp::BandpassConfig& band) {
  return band_limited_cycle(last_cycle_of(sim.fA_dyne, sim), last_cycle_of(sim.fV_g_cm_s, sim),
                            last_cycle_of(sim.fD_g_cm, sim), sim.dt, band);
}

Cycle read_template_csv(const std::filesystem::path& path, double mass_kg) {
  acquisition::ReadOptions options;
  options.format = "csv";
  const auto csv = acquisition::read(path, options);
  const char* layout = "a template.csv (t_s,acc_m_s2,acc_sd_m_s2,vel_m_s,disp_m)";
  for (const auto& c : csv.channels)
    if (c.name == "acc_raw")
      fail_data(path.string(), "a template in the sensor's own units (the recording was not calibrated)",
                "acc_m_s2: process the recording with its sensitivity (dsp.sensitivity_mV_per_g) and a channel in V "
                "or mV, so that f_A = M a can be formed");
  const auto acc = column(csv, "acc_m_s2", layout);
  const auto vel = column(csv, "vel_m_s", layout);
  const auto disp = column(csv, "disp_m", layout);
  for (const auto* series : {&acc, &vel, &disp})
    for (double v : *series)
      if (!std::isfinite(v)) fail_data(path.string(), "a sample that is not a finite number", layout);
  // One beat cycle: the pipeline keeps beats of 40 to 150 bpm and resamples them to one length.
  const double dt_s = 1.0 / csv.channels.front().rate_hz;
  const double cycle_s = double(acc.size()) * dt_s;
  if (!(cycle_s >= 0.4 && cycle_s <= 1.5))
    fail_data(path.string(), std::to_string(acc.size()) + " rows spanning " + std::to_string(cycle_s) + " s",
              "one beat cycle of 0.4 to 1.5 s");
  return forces_from_template(acc, vel, disp, dt_s, mass_kg);
}

Cycle read_simulation_csv(const std::filesystem::path& path, const dsp::BandpassConfig& band) {
  acquisition::ReadOptions options;
  options.format = "csv";
  const auto csv = acquisition::read(path, options);
  const char* layout = "a simulation.csv of bcg simulate (time_s, ..., fD_g_cm, fV_g_cm_s, fA_dyne, ...)";
  const double dt_s = 1.0 / csv.channels.front().rate_hz;
  const auto fA = column(csv, "fA_dyne", layout);
  const double cycle_s = double(fA.size()) * dt_s;
  if (!(cycle_s >= 0.3 && cycle_s <= 3.0))
    fail_data(path.string(), std::to_string(fA.size()) + " rows spanning " + std::to_string(cycle_s) + " s",
              "one cardiac cycle (0.3 to 3 s), the last one, as bcg simulate writes it");
  return band_limited_cycle(fA, column(csv, "fV_g_cm_s", layout), column(csv, "fD_g_cm", layout), dt_s, band);
}

}  // namespace bcg::compare
