#include "fft.hpp"

#include <algorithm>
#include <map>
#include <memory>
#include <mutex>

#include <fftw3.h>

namespace bcg::dsp::detail {
namespace {

// FFTW's planner is not thread-safe (only fftw_execute is): creating and
// destroying plans takes this lock, so threads with their own caches can
// filter at once (a sensitivity study's runs).
std::mutex& planner_mutex() {
  static std::mutex m;
  return m;
}

// One length's plans and aligned buffers. Planning with FFTW_ESTIMATE does not
// touch the buffers, and reusing a plan for many beats of one length keeps
// the per-beat cost to the transform itself.
struct Plans {
  std::size_t n;
  double* real;
  fftw_complex* spectrum;
  fftw_plan forward;
  fftw_plan inverse;

  explicit Plans(std::size_t length) : n(length) {
    std::lock_guard lock(planner_mutex());
    real = fftw_alloc_real(n);
    spectrum = fftw_alloc_complex(n / 2 + 1);
    forward = fftw_plan_dft_r2c_1d(static_cast<int>(n), real, spectrum, FFTW_ESTIMATE);
    inverse = fftw_plan_dft_c2r_1d(static_cast<int>(n), spectrum, real, FFTW_ESTIMATE);
  }
  Plans(const Plans&) = delete;
  Plans& operator=(const Plans&) = delete;
  ~Plans() {
    std::lock_guard lock(planner_mutex());
    fftw_destroy_plan(forward);
    fftw_destroy_plan(inverse);
    fftw_free(real);
    fftw_free(spectrum);
  }
};

Plans& plans_for(std::size_t n) {
  thread_local std::map<std::size_t, std::unique_ptr<Plans>> cache;
  auto& slot = cache[n];
  if (!slot) {
    // Beat lengths span a few hundred values; the bound only guards memory.
    if (cache.size() > 4096) {
      cache.clear();
      return *(cache[n] = std::make_unique<Plans>(n));
    }
    slot = std::make_unique<Plans>(n);
  }
  return *slot;
}

}  // namespace

std::vector<std::complex<double>> real_forward(std::span<const double> x) {
  Plans& plans = plans_for(x.size());
  std::copy(x.begin(), x.end(), plans.real);
  fftw_execute(plans.forward);
  std::vector<std::complex<double>> out(x.size() / 2 + 1);
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = {plans.spectrum[k][0], plans.spectrum[k][1]};
  return out;
}

std::vector<double> real_inverse(std::span<const std::complex<double>> spectrum, std::size_t n) {
  Plans& plans = plans_for(n);
  const std::size_t bins = n / 2 + 1;
  for (std::size_t k = 0; k < bins; ++k) {
    const auto v = k < spectrum.size() ? spectrum[k] : std::complex<double>{};
    plans.spectrum[k][0] = v.real();
    plans.spectrum[k][1] = v.imag();
  }
  plans.spectrum[0][1] = 0.0;
  if (n % 2 == 0) plans.spectrum[bins - 1][1] = 0.0;
  fftw_execute(plans.inverse);  // c2r overwrites its input: refilled on every call
  std::vector<double> out(plans.real, plans.real + n);
  for (double& v : out) v /= static_cast<double>(n);
  return out;
}

}  // namespace bcg::dsp::detail
