// The per-beat steps in the form the pipeline runs them on many beats: the
// work that depends only on the shared lengths or on the median waveform is
// done once, not once a beat.
#pragma once

#include <complex>
#include <cstddef>
#include <span>
#include <vector>

#include "bcg/dsp/waveforms.hpp"
#include "fft.hpp"

namespace bcg::dsp::detail {

/// resample_fourier(resample_fourier(x, middle), n) for beats of any length,
/// with one transform of each beat and one back: the first resampling only
/// truncates or pads the spectrum, which the second then reads again, so the
/// two compose to one spectrum (the same bins, the same Nyquist-bin factors).
/// A beat's spectrum is its DFT's first min(len, middle, n) / 2 + 1 bins,
/// found by Bluestein's chirp transform on a power-of-two FFT: an FFTW plan
/// for every beat length (hundreds in a recording) cost more than the beats.
/// Beats taken in order of length share the chirp of their length.
class TwoStepFourierResampler {
 public:
  TwoStepFourierResampler(std::size_t middle, std::size_t n);
  /// Writes the n samples into `out`; x holds at least one sample.
  void resample(std::span<const double> x, std::span<double> out);

 private:
  void prepare_chirp(std::size_t length, std::size_t bins);

  std::size_t middle_, n_;
  std::size_t chirp_length_ = 0, chirp_bins_ = 0;
  std::vector<std::complex<double>> chirp_;            ///< e^{-i pi j^2 / len}
  std::vector<std::complex<double>> kernel_spectrum_;  ///< of the conjugate chirp, divided by the FFT size
  std::vector<std::complex<double>> bins_;
  FftwArray<std::complex<double>> work_;               ///< at least kernel_spectrum_.size() values, transformed in place
  std::size_t work_capacity_ = 0;
};

/// Makes, on this thread, the plans that TwoStepFourierResampler(·, n) and
/// LagSearch(·, n) will need first: of each kind, the planner's first plan is
/// the slow one, and later ones (other lengths, other threads) are fast.
void plan_template_transforms(std::size_t n);

/// best_lag(w, reference) for many w of one length, with the reference's
/// spectrum computed once.
class LagSearch {
 public:
  LagSearch(std::span<const double> reference, std::size_t waveform_length);
  /// best_lag(w, reference) for w of at most waveform_length samples (none beyond).
  LagFit fit(std::span<const double> w);

 private:
  std::size_t reference_length_, waveform_length_, size_ = 0, written_ = 0;
  double rr_ = 0;
  std::vector<std::complex<double>> reference_spectrum_;
  FftwArray<double> padded_, correlation_;   ///< size_ values; padded_ is zero past each waveform
  FftwArray<std::complex<double>> spectrum_;  ///< size_ / 2 + 1 bins
};

}  // namespace bcg::dsp::detail
