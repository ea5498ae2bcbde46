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
    transformed_ = fftw_complex_array(size);
    work_capacity_ = size;
  }
  chirp_length_ = length;
  chirp_bins_ = bins;
}

void TwoStepFourierResampler::spectrum_of(std::span<const double> x, std::vector<std::complex<double>>& bins) {
  const std::size_t nx = x.size(), m = middle_, n = n_;
  const std::size_t count = std::min({nx, m, n}) / 2 + 1;
  prepare_chirp(nx, count);
  const std::size_t size = kernel_spectrum_.size();
  std::complex<double>* work = work_.get();
  std::complex<double>* transformed = transformed_.get();
  for (std::size_t j = 0; j < nx; ++j) work[j] = x[j] * chirp_[j];
  std::fill(work + nx, work + size, 0.0);
  complex_transform_aligned(work, transformed, size, false);
  for (std::size_t k = 0; k < size; ++k) work[k] = times(transformed[k], kernel_spectrum_[k]);
  complex_transform_aligned(work, transformed, size, true);
  bins.resize(count);
  for (std::size_t k = 0; k < count; ++k) bins[k] = times(transformed[k], chirp_[k]);
  // resample_fourier's Nyquist-bin factors of both steps; the first step's
  // output is real, so its DC and (even m) Nyquist bins have no imaginary part.
  auto nyquist_factor = [&bins](std::size_t from, std::size_t to) {
    const std::size_t common = std::min(from, to);
    if (from != to && common % 2 == 0 && common / 2 < bins.size()) bins[common / 2] *= to < from ? 2.0 : 0.5;
  };
  nyquist_factor(nx, m);
  bins[0].imag(0.0);
  if (m % 2 == 0 && m / 2 < count) bins[m / 2].imag(0.0);
  nyquist_factor(m, n);
}

void TwoStepFourierResampler::transform_back(const std::vector<std::complex<double>>& first, double first_scale,
                                             std::span<double> out1,
                                             const std::vector<std::complex<double>>* second,
                                             double second_scale, std::span<double> out2) {
  // numpy irfft of each: the inverse DFT of the Hermitian spectrum the bins
  // stand for (the imaginary parts of the DC and Nyquist bins ignored). The
  // second spectrum, times i, is added to the first: the real part of the
  // inverse is then the first signal, the imaginary part the second.
  const std::size_t n = n_;
  if (!samples_) {
    spectrum_ = fftw_complex_array(n);
    samples_ = fftw_complex_array(n);
  }
  std::complex<double>* z = spectrum_.get();
  std::fill(z, z + n, 0.0);
  const std::complex<double> i(0.0, 1.0);
  auto add = [&](const std::vector<std::complex<double>>& bins, std::complex<double> factor) {
    z[0] += factor * bins[0].real();
    for (std::size_t k = 1; k < bins.size(); ++k) {
      if (2 * k == n) {
        z[k] += factor * bins[k].real();
      } else {
        z[k] += times(factor, bins[k]);
        z[n - k] += times(factor, std::conj(bins[k]));
      }
    }
  };
  add(first, 1.0);
  if (second) add(*second, i);
  std::complex<double>* samples = samples_.get();
  complex_transform_aligned(z, samples, n, true);
  const double first_factor = first_scale / double(n), second_factor = second_scale / double(n);
  for (std::size_t t = 0; t < n; ++t) out1[t] = samples[t].real() * first_factor;
  if (second)
    for (std::size_t t = 0; t < n; ++t) out2[t] = samples[t].imag() * second_factor;
}

void TwoStepFourierResampler::resample(std::span<const double> x, std::span<double> out) {
  spectrum_of(x, first_bins_);
  transform_back(first_bins_, double(n_) / double(x.size()), out, nullptr, 0.0, {});
}

void TwoStepFourierResampler::resample_pair(std::span<const double> x1, std::span<double> out1,
                                            std::span<const double> x2, std::span<double> out2) {
  spectrum_of(x1, first_bins_);
  spectrum_of(x2, second_bins_);
  transform_back(first_bins_, double(n_) / double(x1.size()), out1, &second_bins_, double(n_) / double(x2.size()),
                 out2);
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
  plan_ahead(n);                         // the resampler's last step
  plan_ahead(fft_friendly_size(2 * n));  // a chirp transform, as a beat's
  plan_ahead(lag_search_size(n));
}

LagSearch::LagSearch(std::span<const double> reference, std::size_t waveform_length)
    : reference_length_(reference.size()), waveform_length_(waveform_length) {
  const std::size_t n = std::max(waveform_length, reference.size());
  if (n == 0) return;
  for (double v : reference) rr_ += v * v;
  size_ = lag_search_size(n);
  work_ = fftw_complex_array(size_);
  correlation_ = fftw_complex_array(size_);
  std::complex<double>* z = work_.get();
  std::fill(z, z + size_, 0.0);
  std::copy(reference.begin(), reference.end(), z);
  complex_transform_aligned(z, correlation_.get(), size_, false);
  reference_conjugate_.resize(size_);
  for (std::size_t k = 0; k < size_; ++k) reference_conjugate_[k] = std::conj(correlation_[k]);
}

LagFit LagSearch::best_in(bool imaginary, double ww) const {
  // size_ x c[lag mod size] = size_ x sum w[n + lag] r[n]; size_ is a power of
  // two, so dividing the best by it is exact and orders the lags the same.
  const std::complex<double>* z = correlation_.get();
  LagFit best{0, -INFINITY};
  const long span_w = static_cast<long>(waveform_length_), span_r = static_cast<long>(reference_length_);
  // Negative lags sit at the end of the circular correlation; in order of lag.
  const long size = static_cast<long>(size_);
  for (long lag = -(span_r - 1); lag <= span_w - 1; ++lag) {
    const std::complex<double>& c = z[static_cast<std::size_t>(lag < 0 ? lag + size : lag)];
    const double value = imaginary ? c.imag() : c.real();
    if (value > best.correlation) best = {lag, value};
  }
  best.correlation = best.correlation / double(size_) / std::sqrt(ww * rr_);
  return best;
}

std::pair<LagFit, LagFit> LagSearch::fit_pair(std::span<const double> w1, std::span<const double> w2) {
  if (size_ == 0) return {};
  // 0 for a waveform that gets no fit: lags beyond the search's range, or
  // values that are not finite, which would spoil the other's transform too.
  auto energy = [this](std::span<const double> w) {
    if (w.size() > waveform_length_) return 0.0;
    double ww = 0;
    for (double v : w) ww += v * v;
    return rr_ > 0 && std::isfinite(ww) ? ww : 0.0;
  };
  const double ww1 = energy(w1), ww2 = energy(w2);
  if (!(ww1 > 0) && !(ww2 > 0)) return {};
  // One transform of w1 + i w2 and one back: the correlation of w1 with the
  // reference is the real part, that of w2 the imaginary part.
  std::complex<double>* z = work_.get();
  std::fill(z, z + size_, 0.0);
  if (ww1 > 0)
    for (std::size_t j = 0; j < w1.size(); ++j) z[j].real(w1[j]);
  if (ww2 > 0)
    for (std::size_t j = 0; j < w2.size(); ++j) z[j].imag(w2[j]);
  std::complex<double>* transformed = correlation_.get();
  complex_transform_aligned(z, transformed, size_, false);
  for (std::size_t k = 0; k < size_; ++k) z[k] = times(transformed[k], reference_conjugate_[k]);
  complex_transform_aligned(z, transformed, size_, true);
  return {ww1 > 0 ? best_in(false, ww1) : LagFit{}, ww2 > 0 ? best_in(true, ww2) : LagFit{}};
}

LagFit LagSearch::fit(std::span<const double> w) { return fit_pair(w, {}).first; }

}  // namespace bcg::dsp::detail
