#include "bcg/dsp/waveforms.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <numbers>
#include <numeric>

#include "fft.hpp"
#include "waveforms_internal.hpp"

namespace bcg::dsp {

std::vector<double> resample_fourier(std::span<const double> x, std::size_t n) {
  const std::size_t nx = x.size();
  if (nx == 0 || n == 0) return std::vector<double>(n, 0.0);
  if (n == nx) return {x.begin(), x.end()};
  const auto spectrum = detail::real_forward(x);
  std::vector<std::complex<double>> out(n / 2 + 1);
  const std::size_t common = std::min(n, nx);
  const std::size_t copied = common / 2 + 1;
  std::copy_n(spectrum.begin(), std::min(copied, out.size()), out.begin());
  if (common % 2 == 0) {
    // The bin at common/2 stands for both +f and -f: joined when shrinking, split when growing.
    if (n < nx) out[common / 2] *= 2.0;
    else out[common / 2] *= 0.5;
  }
  auto y = detail::real_inverse(out, n);
  const double scale = double(n) / double(nx);
  for (double& v : y) v *= scale;
  return y;
}

std::vector<double> resample_linear(std::span<const double> x, std::size_t n, const double* end) {
  const std::size_t nx = x.size();
  std::vector<double> y(n, 0.0);
  if (nx == 0) return y;
  const double closing = end ? *end : x[nx - 1];
  for (std::size_t j = 0; j < n; ++j) {
    const double position = double(j) * double(nx) / double(n);
    const auto i = std::min(static_cast<std::size_t>(position), nx - 1);
    const double frac = position - double(i);
    const double next = i + 1 < nx ? x[i + 1] : closing;
    y[j] = x[i] + frac * (next - x[i]);
  }
  return y;
}

LagFit best_lag(std::span<const double> w, std::span<const double> r) {
  return detail::LagSearch(r, w.size()).fit(w);
}

std::vector<double> shift_circular(std::span<const double> w, long lag) {
  const long n = static_cast<long>(w.size());
  std::vector<double> out(w.size());
  if (n == 0) return out;
  for (long i = 0; i < n; ++i) out[static_cast<std::size_t>(i)] = w[static_cast<std::size_t>(((i + lag) % n + n) % n)];
  return out;
}

std::vector<double> integrate_periodic(std::span<const double> x, double dt) {
  // Over one period the trapezoid sum (with the wrap from the last sample to
  // the first) is dt x sum(x): the drift is the mean of x times t. Removing
  // the mean first removes it; the integral's own mean goes after.
  std::vector<double> integral(x.size(), 0.0);
  if (x.empty()) return integral;
  const double mean_x = std::accumulate(x.begin(), x.end(), 0.0) / double(x.size());
  for (std::size_t i = 1; i < x.size(); ++i)
    integral[i] = integral[i - 1] + 0.5 * dt * ((x[i] - mean_x) + (x[i - 1] - mean_x));
  const double mean = std::accumulate(integral.begin(), integral.end(), 0.0) / double(integral.size());
  for (double& v : integral) v -= mean;
  return integral;
}

}  // namespace bcg::dsp

namespace bcg::dsp::detail {
namespace {

// The least 2^k, 3 x 2^k or 5 x 2^k not below n: fast for FFTW, and few
// enough sizes that their plans are made once.
// a b as std::complex computes it when the result is not NaN, without the
// check for its recovery of infinities (a library call that keeps these
// loops from being vectorised). The values here are finite.
std::complex<double> times(std::complex<double> a, std::complex<double> b) {
  return {a.real() * b.real() - a.imag() * b.imag(), a.real() * b.imag() + a.imag() * b.real()};
}

std::size_t fft_friendly_size(std::size_t n) {
  std::size_t size = 1;
  while (size < n) size *= 2;
  for (std::size_t odd : {3, 5})
    for (std::size_t candidate = odd; candidate < size; candidate *= 2)
      if (candidate >= n) size = candidate;
  return size;
}

}  // namespace

TwoStepFourierResampler::TwoStepFourierResampler(std::size_t middle, std::size_t n) : middle_(middle), n_(n) {}

void TwoStepFourierResampler::prepare_chirp(std::size_t length, std::size_t bins) {
  if (length == chirp_length_ && bins == chirp_bins_) return;
  chirp_length_ = chirp_bins_ = 0;  // until the chirp below is complete
  // X_k = w_k sum_j (x_j w_j) conj(w_{k-j}), w_j = e^{-i pi j^2 / N}: a linear
  // convolution, circular without wrap-around for k < bins when the FFT size
  // is at least N + bins - 1. j^2 is reduced modulo 2N first, so that the
  // angle stays below 2 pi and the chirp keeps full precision. Half of it is
  // computed: (N - j)^2 = j^2 + N^2 (mod 2N), and N^2 is 0 (mod 2N) for an
  // even N, N for an odd one, so w_{N-j} = w_j or -w_j.
  const std::size_t size = fft_friendly_size(length + bins - 1);
  chirp_.resize(length);
  const auto period = static_cast<std::uint64_t>(2 * length);
  for (std::size_t j = 0; j < length && j <= length / 2; ++j) {
    const std::uint64_t phase = (std::uint64_t{j} * j) % period;
    chirp_[j] = std::polar(1.0, -std::numbers::pi * double(phase) / double(length));
  }
  const double mirror = length % 2 == 0 ? 1.0 : -1.0;
  for (std::size_t j = length / 2 + 1; j < length; ++j) chirp_[j] = mirror * chirp_[length - j];
  kernel_spectrum_.assign(size, 0.0);
  for (std::size_t j = 0; j < bins; ++j) kernel_spectrum_[j] = std::conj(chirp_[j]);
  for (std::size_t j = 1; j < length; ++j) kernel_spectrum_[size - j] = std::conj(chirp_[j]);
  complex_transform(kernel_spectrum_, false);
  for (auto& v : kernel_spectrum_) v /= double(size);
  if (work_capacity_ < size) {
    work_ = fftw_complex_array(size);
    work_capacity_ = size;
  }
  chirp_length_ = length;
  chirp_bins_ = bins;
}

void TwoStepFourierResampler::resample(std::span<const double> x, std::span<double> out) {
  const std::size_t nx = x.size(), m = middle_, n = n_;
  const std::size_t bins = std::min({nx, m, n}) / 2 + 1;
  prepare_chirp(nx, bins);
  const std::size_t size = kernel_spectrum_.size();
  std::complex<double>* work = work_.get();
  for (std::size_t j = 0; j < nx; ++j) work[j] = x[j] * chirp_[j];
  std::fill(work + nx, work + size, 0.0);
  complex_transform_aligned(work, size, false);
  for (std::size_t k = 0; k < size; ++k) work[k] = times(work[k], kernel_spectrum_[k]);
  complex_transform_aligned(work, size, true);
  bins_.resize(bins);
  for (std::size_t k = 0; k < bins; ++k) bins_[k] = times(work[k], chirp_[k]);
  // resample_fourier's Nyquist-bin factors of both steps; the first step's
  // output is real, so its DC and (even m) Nyquist bins have no imaginary part.
  auto nyquist_factor = [&bins = bins_](std::size_t from, std::size_t to) {
    const std::size_t common = std::min(from, to);
    if (from != to && common % 2 == 0 && common / 2 < bins.size()) bins[common / 2] *= to < from ? 2.0 : 0.5;
  };
  nyquist_factor(nx, m);
  bins_[0].imag(0.0);
  if (m % 2 == 0 && m / 2 < bins) bins_[m / 2].imag(0.0);
  nyquist_factor(m, n);
  real_inverse(bins_, out);
  const double scale = double(n) / double(nx);
  for (double& v : out) v *= scale;
}

namespace {

// Zero-padded to at least 2n - 1 so the circular correlation is the linear one.
std::size_t lag_search_size(std::size_t n) {
  std::size_t size = 1;
  while (size < 2 * n - 1) size *= 2;
  return size;
}

}  // namespace

void plan_template_transforms(std::size_t n) {
  if (n == 0) return;
  plan_ahead(n, PlanKind::real_inverse);                           // the resampler's last step
  plan_ahead(fft_friendly_size(2 * n), PlanKind::complex_both_ways);  // a chirp transform, as a beat's
  plan_ahead(lag_search_size(n), PlanKind::real_forward);
  plan_ahead(lag_search_size(n), PlanKind::real_inverse);
}

LagSearch::LagSearch(std::span<const double> reference, std::size_t waveform_length)
    : reference_length_(reference.size()), waveform_length_(waveform_length) {
  const std::size_t n = std::max(waveform_length, reference.size());
  if (n == 0) return;
  for (double v : reference) rr_ += v * v;
  size_ = lag_search_size(n);
  padded_ = fftw_real_array(size_);
  correlation_ = fftw_real_array(size_);
  spectrum_ = fftw_complex_array(size_ / 2 + 1);
  std::fill(padded_.get(), padded_.get() + size_, 0.0);
  std::copy(reference.begin(), reference.end(), padded_.get());
  reference_spectrum_.resize(size_ / 2 + 1);
  real_forward_aligned(padded_.get(), size_, spectrum_.get());
  std::copy(spectrum_.get(), spectrum_.get() + size_ / 2 + 1, reference_spectrum_.begin());
  // Past each waveform the padding stays zero: the transform keeps its input.
  std::fill(padded_.get(), padded_.get() + size_, 0.0);
}

LagFit LagSearch::fit(std::span<const double> w) {
  if (size_ == 0) return {};
  double ww = 0;
  for (double v : w) ww += v * v;
  if (!(ww > 0) || !(rr_ > 0)) return {};
  if (w.size() > waveform_length_) return {};  // lags beyond the search's range
  std::copy(w.begin(), w.end(), padded_.get());
  if (w.size() < written_) std::fill(padded_.get() + w.size(), padded_.get() + written_, 0.0);
  written_ = w.size();
  std::complex<double>* spectrum = spectrum_.get();
  real_forward_aligned(padded_.get(), size_, spectrum);
  for (std::size_t k = 0; k <= size_ / 2; ++k) spectrum[k] = times(spectrum[k], std::conj(reference_spectrum_[k]));
  // size_ x c[lag mod size] = size_ x sum w[n + lag] r[n]; size_ is a power of
  // two, so dividing the best by it is exact and orders the lags the same.
  const double* correlation = correlation_.get();
  real_inverse_unscaled_aligned(spectrum, size_, correlation_.get());
  LagFit best{0, -INFINITY};
  const long span_w = static_cast<long>(waveform_length_), span_r = static_cast<long>(reference_length_);
  // Negative lags sit at the end of the circular correlation; in order of lag.
  const long size = static_cast<long>(size_);
  for (long lag = -(span_r - 1); lag <= span_w - 1; ++lag) {
    const double value = correlation[static_cast<std::size_t>(lag < 0 ? lag + size : lag)];
    if (value > best.correlation) best = {lag, value};
  }
  best.correlation = best.correlation / double(size_) / std::sqrt(ww * rr_);
  return best;
}

}  // namespace bcg::dsp::detail
