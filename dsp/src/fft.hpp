// FFTs through FFTW, with plans kept per length and direction (beats share a
// few lengths, and planning one costs far more than running it).
#pragma once

#include <complex>
#include <cstddef>
#include <span>
#include <vector>

namespace bcg::dsp::detail {

/// The n / 2 + 1 non-negative-frequency bins of x's DFT (unnormalised, like numpy rfft).
std::vector<std::complex<double>> real_forward(std::span<const double> x);
/// The same into `spectrum`, which holds x.size() / 2 + 1 bins.
void real_forward(std::span<const double> x, std::span<std::complex<double>> spectrum);

/// numpy irfft(spectrum, n): the imaginary parts of the DC and Nyquist bins are ignored.
std::vector<double> real_inverse(std::span<const std::complex<double>> spectrum, std::size_t n);
/// The same into `out` (n = out.size()); bins beyond `spectrum` are zero.
void real_inverse(std::span<const std::complex<double>> spectrum, std::span<double> out);

/// The DFT of `data` in place, unnormalised: sum_j x_j e^{-2 pi i jk/n}, or
/// with e^{+2 pi i jk/n} when `inverse`.
void complex_transform(std::span<std::complex<double>> data, bool inverse);

}  // namespace bcg::dsp::detail
