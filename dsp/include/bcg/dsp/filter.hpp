// Butterworth band-pass as second-order sections, the way scipy builds and
// applies it, so a user gets the same numbers in scipy:
//
//   sos = scipy.signal.butter(4, [0.7, 15], 'bandpass', fs=fs, output='sos')
//   y   = scipy.signal.sosfiltfilt(sos, x)        # zero_phase = true
//   y   = scipy.signal.sosfilt(sos, x)            # zero_phase = false
//
//   std::vector<double> y = bcg::dsp::bandpass(x, 1000.0);            // defaults above
//   auto cycle = bcg::dsp::bandpass_periodic(one_period, 1000.0, {.order = 2});
//
// Bad parameters (edges not 0 < low < high < fs/2, order < 1, a signal not
// longer than sosfiltfilt's pad of 3 x (2 x sections + 1) samples, NaN) throw
// bcg::Error naming the parameter and the value.
#pragma once

#include <array>
#include <span>
#include <vector>

namespace bcg::dsp {

struct BandpassConfig {
  double low_hz = 0.7;   ///< lower -3 dB edge (paper, section III-B)
  double high_hz = 15.0; ///< upper -3 dB edge
  int order = 4;         ///< of the low-pass prototype: the band-pass has 2 x order poles
  bool zero_phase = true;///< forward-backward like sosfiltfilt; false: causal like sosfilt
};

/// One second-order section {b0, b1, b2, a0 = 1, a1, a2}, scipy's row layout.
using Section = std::array<double, 6>;

/// scipy butter(order, [low, high], 'bandpass', fs=fs, output='sos'): analog
/// prototype, band-pass transform, bilinear transform, zpk -> SOS with
/// 'nearest' pairing; the gain sits in the first section.
std::vector<Section> design_bandpass(double fs_hz, const BandpassConfig& config = {});

/// The filter applied like sosfiltfilt (zero_phase) or sosfilt (causal, zero initial state).
std::vector<double> bandpass(std::span<const double> x, double fs_hz, const BandpassConfig& config = {});

/// The same filter applied to the periodic extension of one period (circularly):
/// for a simulated periodic cycle. Exact periodic steady state, computed in the
/// frequency domain: zero_phase multiplies each DFT bin by |H|^2, causal by H.
std::vector<double> bandpass_periodic(std::span<const double> one_period, double fs_hz,
                                      const BandpassConfig& config = {});

/// sosfilt_zi: the state of each section in steady state for a unit step input.
std::vector<std::array<double, 2>> steady_state_initial(const std::vector<Section>& sos);

}  // namespace bcg::dsp
