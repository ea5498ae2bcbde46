// A synthetic suspended-bed recording whose BCG template is known exactly.
//
//   SynthConfig config;                 // 10 min, seed 1, 78 kg
//   SynthRecording rec = synthesize(config, filtered_last_cycle_fA(sim));
//   rec.channels[1].volts;              // acc_y, 1 kHz
//   rec.true_template_m_s2;             // 800 samples from the pulse peak
//
// Every beat's acceleration along the bed is the simulator's band-limited
// f_A divided by the body's mass (a = f_A / M: dyne / g = cm/s^2), the
// model's 0.8 s cycle stretched or compressed to the beat's RR interval and
// started at the beat's onset. The finger pulse peaks a pulse-transit delay
// after each onset; beats are cut at the pulse peaks, so the true template
// is the cycle read from that delay on. Around the beats: heart-rate
// variability, respiration, the bed's pendulum swing, white noise, mains hum,
// ectopic beats and motion bursts, all drawn from std::mt19937_64 with
// distributions written out here, so one seed gives the same samples on
// every platform.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace bcg::tools {

struct SynthConfig {
  double minutes = 10.0;
  std::uint64_t seed = 1;
  double mass_kg = 78.0;  ///< the paper's methods section (its results say 87 kg)
};

/// What was drawn for a seed and what is fixed: written into the sidecar.
struct SynthFacts {
  static constexpr double rate_hz = 1000.0;
  static constexpr double sensitivity_V_per_g = 1.0;  ///< 1000 mV/g, zero-g output 0 V
  static constexpr double mean_rr_s = 0.8;            ///< the model's Tc: 75 bpm
  static constexpr double mains_hz = 50.0;
  static constexpr double mains_amplitude_V = 0.001;  ///< on every channel
  static constexpr double noise_sd_g = 0.002;         ///< white, on each accelerometer axis
  static constexpr double pulse_noise_sd_V = 0.005;
  static constexpr double ectopic_probability = 0.02; ///< per beat
  static constexpr double motion_bursts_per_minute = 0.3;
  double pulse_transit_delay_s = 0;  ///< onset to pulse peak, uniform in [0.25, 0.30] s
  double respiration_hz = 0;         ///< uniform in [0.22, 0.28] Hz
  double bed_swing_hz = 0;           ///< uniform in [0.28, 0.33] Hz (a pendulum of 2.3-3.2 m)
  std::size_t beats = 0, ectopic_beats = 0, motion_bursts = 0;
  std::vector<double> motion_burst_starts_s, motion_burst_lengths_s;
};

struct SynthChannel {
  std::string name, unit;
  std::vector<double> volts;
};

struct SynthRecording {
  std::vector<SynthChannel> channels;        ///< acc_x, acc_y (head-to-foot, the BCG axis), acc_z (+1 g), pulse
  std::vector<double> true_template_m_s2;    ///< one 0.8 s cycle at 1 kHz, from the pulse peak
  SynthFacts facts;
};

/// The recording for `config`, beats shaped by `cycle_fA_dyne` (one 0.8 s
/// cycle of band-limited f_A at 1 kHz). Throws a usage Error for minutes
/// outside (0, 120] or a mass outside (0, 500] kg.
SynthRecording synthesize(const SynthConfig& config, const std::vector<double>& cycle_fA_dyne);

}  // namespace bcg::tools
