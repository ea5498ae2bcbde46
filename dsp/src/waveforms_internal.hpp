// The per-beat steps in the form the pipeline runs them on many beats: the
// work that depends only on the shared lengths or on the median waveform is
// done once, not once a beat.
#pragma once

#include <complex>
#include <cstddef>
#include <span>
#include <utility>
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
/// The transform back to n samples is a complex one, which takes two beats
/// at once (one in its real part, one in its imaginary part): FFTW plans a
/// real transform far more slowly than a complex one (several milliseconds
/// against a tenth of one), and runs it no faster than half a complex one.
class TwoStepFourierResampler {
 public:
  TwoStepFourierResampler(std::size_t middle, std::size_t n);
  /// Writes the n samples into `out`; x holds at least one sample.
  void resample(std::span<const double> x, std::span<double> out);
  /// Two beats at once. Each result differs from resample's only by the
  /// rounding the other beat adds to the shared transform.
  void resample_pair(std::span<const double> x1, std::span<double> out1, std::span<const double> x2,
                     std::span<double> out2);

 private:
  void prepare_chirp(std::size_t length, std::size_t bins);
  /// The bins of x's single spectrum (both steps' Nyquist factors applied).
  void spectrum_of(std::span<const double> x, std::vector<std::complex<double>>& bins);
  /// The n samples of the spectra `first` and (if not null) `second`.
  void transform_back(const std::vector<std::complex<double>>& first, double first_scale, std::span<double> out1,
                      const std::vector<std::complex<double>>* second, double second_scale, std::span<double> out2);

  std::size_t middle_, n_;
  std::size_t chirp_length_ = 0, chirp_bins_ = 0;
  std::vector<std::complex<double>> chirp_;            ///< e^{-i pi j^2 / len}
  std::vector<std::complex<double>> kernel_spectrum_;  ///< of the conjugate chirp, divided by the FFT size
  std::vector<std::complex<double>> first_bins_, second_bins_;
  FftwArray<std::complex<double>> work_;               ///< at least kernel_spectrum_.size() values: a transform's input
  FftwArray<std::complex<double>> transformed_;        ///< as many: its output
  std::size_t work_capacity_ = 0;
  FftwArray<std::complex<double>> spectrum_, samples_;  ///< n values each: the transform back, from and to
};

/// Makes, on this thread, the plans that TwoStepFourierResampler(·, n) and
/// LagSearch(·, n) will need first: the planner's first plan is the slow
/// one, and later ones (other lengths, other threads) are fast.
void plan_template_transforms(std::size_t n);

/// best_lag(w, reference) for many w of one length, with the reference's
/// spectrum computed once. Its transforms are complex ones, two waveforms
/// at once, for the reason TwoStepFourierResampler gives.
class LagSearch {
 public:
  LagSearch(std::span<const double> reference, std::size_t waveform_length);
  /// best_lag(w, reference) for w of at most waveform_length samples (none beyond).
  LagFit fit(std::span<const double> w);
  /// fit of two waveforms at once. Each result differs from fit's only by
  /// the rounding the other waveform adds to the shared transforms.
  std::pair<LagFit, LagFit> fit_pair(std::span<const double> w1, std::span<const double> w2);

 private:
  /// The best lag in the correlation of one part (real or imaginary) of work_.
  LagFit best_in(bool imaginary, double ww) const;

  std::size_t reference_length_, waveform_length_, size_ = 0;
  double rr_ = 0;
  std::vector<std::complex<double>> reference_conjugate_;  ///< size_ bins of the reference's DFT, conjugated
  FftwArray<std::complex<double>> work_;                   ///< size_ values: a transform's input
  FftwArray<std::complex<double>> correlation_;            ///< size_ values: its output, the last one the correlation
};

}  // namespace bcg::dsp::detail
