// The per-beat steps of the pipeline, each matching a scipy/numpy call.
//
//   auto y   = bcg::dsp::resample_fourier(beat, 800);      // scipy.signal.resample(beat, 800)
//   auto y2  = bcg::dsp::resample_linear(beat, 800);       // numpy.interp on the same grid
//   auto fit = bcg::dsp::best_lag(waveform, reference);    // argmax of the normalised xcorr
//   auto v   = bcg::dsp::integrate_periodic(acc, 0.001);   // trapezoid, drift and mean removed
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace bcg::dsp {

/// scipy.signal.resample(x, n): the spectrum truncated or zero-padded
/// (the Nyquist bin split or joined as scipy does). Treats x as one period.
std::vector<double> resample_fourier(std::span<const double> x, std::size_t n);

/// numpy.interp(arange(n) * len(x) / n, arange(len(x) + 1), [x, end]): output
/// sample j sits at input position j len(x)/n, the grid resample_fourier uses;
/// `end` (the sample after x, default x's last) closes the last interval.
std::vector<double> resample_linear(std::span<const double> x, std::size_t n, const double* end = nullptr);

/// The peak of the normalised cross-correlation
///   c(lag) = sum_n w[n + lag] r[n] / sqrt(sum w^2 sum r^2),  |lag| < len,
/// scipy.signal.correlate(w, r, 'full') divided by the norms (MATLAB
/// xcorr(w, r, 'coeff')). w shifted by -lag (w[n + lag]) lines up with r.
struct LagFit {
  long lag = 0;              ///< samples
  double correlation = 0.0;  ///< c at that lag, in [-1, 1]; 0 for an all-zero input
};
LagFit best_lag(std::span<const double> w, std::span<const double> r);

/// w circularly advanced by `lag` samples: out[n] = w[(n + lag) mod len].
std::vector<double> shift_circular(std::span<const double> w, long lag);

/// Integral over one period: the mean and the linear drift that one period of
/// a periodic signal cannot have are removed. In scipy:
///   y = cumulative_trapezoid(x - x.mean(), dx=dt, initial=0); y -= y.mean()
std::vector<double> integrate_periodic(std::span<const double> x, double dt);

}  // namespace bcg::dsp
