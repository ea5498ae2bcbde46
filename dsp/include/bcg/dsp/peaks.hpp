// Reference beats: local peaks, the finger-pulse peaks, and ECG R-peaks.
//
//   auto peaks = bcg::dsp::find_peaks(x, {.distance = 300, .prominence = 0.5});
//   auto beats = bcg::dsp::pulse_peaks(pulse_samples, 1000.0);   // sample indices
//   auto r     = bcg::dsp::ecg_r_peaks(ecg_samples, 1000.0);
//
// find_peaks is scipy.signal.find_peaks(x, distance=, prominence=, wlen=):
// plateaus give their middle sample (rounded down), the distance rule keeps
// the higher of two close peaks, prominence is measured within wlen samples.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace bcg::dsp {

struct PeakCriteria {
  std::size_t distance = 1;  ///< minimum samples between peaks (scipy `distance`)
  double prominence = 0.0;   ///< minimum prominence (scipy `prominence`); 0: any
  std::size_t wlen = 0;      ///< prominence window in samples (scipy `wlen`); 0: whole signal
};

/// Indices of the local maxima of x that meet the criteria, in increasing order.
std::vector<std::size_t> find_peaks(std::span<const double> x, const PeakCriteria& criteria = {});

/// scipy.signal.peak_prominences(x, peaks, wlen) (wlen 0: none).
std::vector<double> peak_prominences(std::span<const double> x, std::span<const std::size_t> peaks,
                                     std::size_t wlen = 0);

/// A sine's peak-to-peak amplitude with the same robust SD as x
/// (2 sqrt 2 x 1.4826 x median absolute deviation): an amplitude that a few
/// large motion artefacts do not move.
double robust_amplitude(std::span<const double> x);

/// Finger-pulse peaks: local maxima of a band-passed (smoothed) copy, at
/// least `min_distance_s` apart, with a prominence of at least
/// `relative_prominence` x robust_amplitude of the smoothed copy.
struct PulsePeakConfig {
  double smooth_low_hz = 0.5;
  double smooth_high_hz = 8.0;
  double min_distance_s = 0.35;      ///< below the shortest accepted beat (0.4 s)
  double relative_prominence = 0.5;  ///< a dicrotic wave stays below half the pulse
};
std::vector<std::size_t> pulse_peaks(std::span<const double> pulse, double fs_hz,
                                     const PulsePeakConfig& config = {});

/// ECG R-peaks after Pan and Tompkins (1985): 5-15 Hz band-pass, derivative,
/// square, 150 ms moving-window integration; peaks of the integrated signal
/// above `relative_threshold` x its 90th-percentile peak and at least
/// `min_distance_s` apart; each R-peak is the extreme of the band-passed ECG
/// within `search_s` of that peak, in the polarity most QRS windows show.
struct EcgPeakConfig {
  double low_hz = 5.0;
  double high_hz = 15.0;
  double integration_s = 0.150;
  double min_distance_s = 0.25;      ///< the refractory period
  double relative_threshold = 0.3;
  double search_s = 0.1;
};
std::vector<std::size_t> ecg_r_peaks(std::span<const double> ecg, double fs_hz,
                                     const EcgPeakConfig& config = {});

}  // namespace bcg::dsp
