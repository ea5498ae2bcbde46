// FFTs through FFTW, with plans kept per length and direction (beats share a
// few lengths, and planning one costs far more than running it).
#pragma once

#include <complex>
#include <cstddef>
#include <memory>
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

/// The DFT of `data`, written over it, unnormalised: sum_j x_j e^{-2 pi i jk/n}, or
/// with e^{+2 pi i jk/n} when `inverse`.
void complex_transform(std::span<std::complex<double>> data, bool inverse);

/// Makes the complex plans of length n, both ways, now, for this thread's
/// cache: the planner's first plan costs a few milliseconds, which a caller
/// can spend while it waits for something else.
void plan_ahead(std::size_t n);

// The same transforms on memory of FFTW's own alignment, run there rather
// than copied into the plans' buffers and back: for the many beats of a
// recording, the copies cost as much as the transforms.
struct FftwFree {
  void operator()(void* p) const noexcept;
};
template <class T>
using FftwArray = std::unique_ptr<T[], FftwFree>;
/// n values (not initialised) with FFTW's alignment; throws std::bad_alloc.
FftwArray<std::complex<double>> fftw_complex_array(std::size_t n);

/// complex_transform of n values of an fftw_complex_array into n values of
/// another: out of place, which FFTW runs 15-45 % faster than in place at the
/// pipeline's lengths (800 to 2048).
void complex_transform_aligned(const std::complex<double>* in, std::complex<double>* out, std::size_t n,
                               bool inverse);

}  // namespace bcg::dsp::detail
