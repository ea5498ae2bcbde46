// compare: a measured BCG template against the simulated one, like with like.
//
//   bcg::compare::Cycle measured = bcg::compare::forces_from_template(acc, vel, disp, 0.001, 87.0);
//   bcg::compare::Cycle simulated{0.001, fA, fV, fD};        // the model's last cycle, CGS units
//   bcg::compare::Comparison c = bcg::compare::compare(measured, simulated);
//   c.shift_s;  c.fA.correlation;  c.measured_waves[1];     // J
//
// Both cycles are periodic and in the paper's auxiliary functions (section
// IV-B): f_A [dyne], f_V [g cm/s], f_D [g cm]. The simulated cycle starts at
// the onset of ventricular activation and the measured one at the reference
// (finger-pulse) peak, so the measured cycle is shifted circularly by the lag
// that best aligns f_A, and the same shift is applied to f_V and f_D.
#pragma once

#include <array>
#include <span>
#include <string>
#include <vector>

namespace bcg::compare {

/// One period of f_A, f_V, f_D on a uniform grid starting at t = 0.
struct Cycle {
  double dt_s = 0.001;
  std::vector<double> fA_dyne;
  std::vector<double> fV_g_cm_s;
  std::vector<double> fD_g_cm;
};

/// f = M x (acceleration, velocity, displacement) in CGS: M in g, a in cm/s^2
/// (the paper's f_A = M BCG_acc). Inputs in SI (m/s^2, m/s, m), mass in kg.
/// Throws a usage Error for a mass outside 20-300 kg.
Cycle forces_from_template(std::span<const double> acc_m_s2, std::span<const double> vel_m_s,
                           std::span<const double> disp_m, double dt_s, double mass_kg);

/// A periodic signal resampled to `samples` points over the same period
/// (linear interpolation on the circle).
std::vector<double> resample_periodic(std::span<const double> x, std::size_t samples);

/// The BCG waves in the order of the paper's Fig. 6: I (valley), J (peak),
/// K (valley), L (peak), M (valley), N (peak).
inline constexpr std::array<char, 6> wave_names{'I', 'J', 'K', 'L', 'M', 'N'};

struct Wave {
  bool present = false;
  double t_s = 0.0;        ///< time in the cycle
  double t_from_J_s = 0.0; ///< time relative to J
  double amplitude = 0.0;  ///< f_A there [dyne]
};
using Waves = std::array<Wave, 6>;  ///< indexed like wave_names

struct WaveConfig {
  /// J is the largest peak before this time (the systolic part of the cycle;
  /// the paper's Ts = 0.4 s of ventricular activation).
  double systole_end_s = 0.4;
  /// Extrema less prominent than this fraction of the peak-to-peak amplitude
  /// are ripples, not waves.
  double min_prominence = 0.05;
};

/// J: the largest peak in [0, systole_end); I: the nearest valley before J;
/// K, L, M, N: the alternating valleys and peaks after it. A wave with no
/// extremum where it should be is absent, never invented.
Waves annotate_waves(std::span<const double> fA, double dt_s, const WaveConfig& config = {});

struct SignalMetrics {
  double correlation = 0.0;      ///< Pearson, after the shift
  double rmse = 0.0;             ///< in the signal's unit
  double amplitude_ratio = 0.0;  ///< measured peak-to-peak / simulated peak-to-peak
  double fitted_scale = 0.0;     ///< least-squares a in measured ~ a * simulated
};

struct CompareConfig {
  WaveConfig waves;
};

struct Comparison {
  /// Circular shift applied to the measured cycle [s], in (-T/2, T/2]:
  /// positive when the measured cycle starts that long after the simulated one.
  double shift_s = 0.0;
  SignalMetrics fA, fV, fD;
  Waves measured_waves, simulated_waves;
  Cycle measured_aligned;  ///< the measured cycle after the shift, on the simulated grid
  Cycle simulated;         ///< as given, on the measured grid
};

/// Puts `simulated` on the measured grid, finds the shift by circular
/// cross-correlation of f_A, and measures the agreement of all three signals.
/// Throws a bad-data Error for cycles that are empty, flat or of unequal period.
Comparison compare(const Cycle& measured, const Cycle& simulated, const CompareConfig& config = {});

/// comparison.json: {"shift_ms", "fA": {"correlation", "rmse", "amplitude_ratio"}, "fV", "fD",
/// "waves": {"measured": {"J": {"t_ms", "amplitude"}, ...}, "simulated": {...}}}; absent waves are left out.
std::string comparison_json(const Comparison& comparison);

}  // namespace bcg::compare
