// Real FFTs through FFTW, with plans kept per length (beats share a few lengths).
#pragma once

#include <complex>
#include <cstddef>
#include <span>
#include <vector>

namespace bcg::dsp::detail {

/// The n / 2 + 1 non-negative-frequency bins of x's DFT (unnormalised, like numpy rfft).
std::vector<std::complex<double>> real_forward(std::span<const double> x);

/// numpy irfft(spectrum, n): the imaginary parts of the DC and Nyquist bins are ignored.
std::vector<double> real_inverse(std::span<const std::complex<double>> spectrum, std::size_t n);

}  // namespace bcg::dsp::detail
