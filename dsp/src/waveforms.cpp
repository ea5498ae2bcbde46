#include "bcg/dsp/waveforms.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numeric>

#include "fft.hpp"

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
  const std::size_t n = std::max(w.size(), r.size());
  if (n == 0) return {};
  double ww = 0, rr = 0;
  for (double v : w) ww += v * v;
  for (double v : r) rr += v * v;
  if (!(ww > 0) || !(rr > 0)) return {};
  // Zero-padded to at least 2n - 1 so the circular correlation is the linear one.
  std::size_t size = 1;
  while (size < 2 * n - 1) size *= 2;
  std::vector<double> wp(size, 0.0), rp(size, 0.0);
  std::copy(w.begin(), w.end(), wp.begin());
  std::copy(r.begin(), r.end(), rp.begin());
  auto fw = detail::real_forward(wp);
  const auto fr = detail::real_forward(rp);
  for (std::size_t k = 0; k < fw.size(); ++k) fw[k] *= std::conj(fr[k]);
  const auto c = detail::real_inverse(fw, size);  // c[lag mod size] = sum w[n + lag] r[n]
  LagFit best{0, -INFINITY};
  const long span_w = static_cast<long>(w.size()), span_r = static_cast<long>(r.size());
  for (long lag = -(span_r - 1); lag <= span_w - 1; ++lag) {
    const double value = c[static_cast<std::size_t>((lag + static_cast<long>(size)) % static_cast<long>(size))];
    if (value > best.correlation) best = {lag, value};
  }
  best.correlation /= std::sqrt(ww * rr);
  return best;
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
