#include "fft.hpp"

#include <algorithm>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <new>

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

// One length's aligned buffers and its plans, each made on first use: a
// beat's length needs only the forward real transform, and an estimated plan
// of an awkward length costs about half a millisecond. Planning with
// FFTW_ESTIMATE does not touch the buffers.
struct Plans {
  std::size_t n;
  double* real = nullptr;
  fftw_complex* spectrum = nullptr;  // n / 2 + 1 bins, or n for the complex transforms
  fftw_complex* transformed = nullptr;  // n: the complex transforms' output
  fftw_plan real_to_spectrum = nullptr, spectrum_to_real = nullptr, forward = nullptr, inverse = nullptr;

  explicit Plans(std::size_t length) : n(length) {
    std::lock_guard lock(planner_mutex());
    real = fftw_alloc_real(n);
    spectrum = fftw_alloc_complex(n);
    transformed = fftw_alloc_complex(n);
  }
  Plans(const Plans&) = delete;
  Plans& operator=(const Plans&) = delete;
  ~Plans() {
    std::lock_guard lock(planner_mutex());
    for (fftw_plan p : {real_to_spectrum, spectrum_to_real, forward, inverse})
      if (p) fftw_destroy_plan(p);
    fftw_free(real);
    fftw_free(spectrum);
    fftw_free(transformed);
  }

  fftw_plan r2c() { return made(real_to_spectrum, [&] { return fftw_plan_dft_r2c_1d(int(n), real, spectrum, FFTW_ESTIMATE); }); }
  fftw_plan c2r() { return made(spectrum_to_real, [&] { return fftw_plan_dft_c2r_1d(int(n), spectrum, real, FFTW_ESTIMATE); }); }
  fftw_plan c2c(bool backward) {
    return made(backward ? inverse : forward, [&] {
      return fftw_plan_dft_1d(int(n), spectrum, transformed, backward ? FFTW_BACKWARD : FFTW_FORWARD, FFTW_ESTIMATE);
    });
  }

 private:
  template <class Make>
  static fftw_plan made(fftw_plan& slot, Make make) {
    if (!slot) {
      std::lock_guard lock(planner_mutex());
      slot = make();
    }
    return slot;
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

void real_forward(std::span<const double> x, std::span<std::complex<double>> out) {
  Plans& plans = plans_for(x.size());
  const fftw_plan plan = plans.r2c();
  std::copy(x.begin(), x.end(), plans.real);
  fftw_execute(plan);
  std::memcpy(static_cast<void*>(out.data()), plans.spectrum, out.size_bytes());
}

std::vector<std::complex<double>> real_forward(std::span<const double> x) {
  std::vector<std::complex<double>> out(x.size() / 2 + 1);
  real_forward(x, out);
  return out;
}

void real_inverse(std::span<const std::complex<double>> spectrum, std::span<double> out) {
  const std::size_t n = out.size();
  Plans& plans = plans_for(n);
  const fftw_plan plan = plans.c2r();
  const std::size_t bins = n / 2 + 1;
  for (std::size_t k = 0; k < bins; ++k) {
    const auto v = k < spectrum.size() ? spectrum[k] : std::complex<double>{};
    plans.spectrum[k][0] = v.real();
    plans.spectrum[k][1] = v.imag();
  }
  plans.spectrum[0][1] = 0.0;
  if (n % 2 == 0) plans.spectrum[bins - 1][1] = 0.0;
  fftw_execute(plan);  // c2r overwrites its input: refilled on every call
  for (std::size_t i = 0; i < n; ++i) out[i] = plans.real[i] / static_cast<double>(n);
}

std::vector<double> real_inverse(std::span<const std::complex<double>> spectrum, std::size_t n) {
  std::vector<double> out(n);
  real_inverse(spectrum, out);
  return out;
}

void complex_transform(std::span<std::complex<double>> data, bool inverse) {
  Plans& plans = plans_for(data.size());
  const fftw_plan plan = plans.c2c(inverse);
  // std::complex<double> and fftw_complex share their layout (FFTW manual, 4.1.1).
  std::memcpy(plans.spectrum, data.data(), data.size_bytes());
  fftw_execute(plan);
  std::memcpy(static_cast<void*>(data.data()), plans.transformed, data.size_bytes());
}

void plan_ahead(std::size_t n) {
  Plans& plans = plans_for(n);
  plans.c2c(false);
  plans.c2c(true);
}

void FftwFree::operator()(void* p) const noexcept {
  std::lock_guard lock(planner_mutex());
  fftw_free(p);
}

FftwArray<std::complex<double>> fftw_complex_array(std::size_t n) {
  std::lock_guard lock(planner_mutex());
  // std::complex<double> and fftw_complex share their layout (FFTW manual, 4.1.1).
  auto* memory = reinterpret_cast<std::complex<double>*>(fftw_alloc_complex(std::max<std::size_t>(n, 1)));
  if (!memory) throw std::bad_alloc();
  return FftwArray<std::complex<double>>(memory);
}

// The new-array execute function takes arrays of the plan's alignment and
// placement (out of place: two arrays), which FFTW's allocation gives.
void complex_transform_aligned(const std::complex<double>* in, std::complex<double>* out, std::size_t n,
                               bool inverse) {
  // An out-of-place plan with FFTW's default flags leaves its input as it is.
  auto* values = reinterpret_cast<fftw_complex*>(const_cast<std::complex<double>*>(in));
  fftw_execute_dft(plans_for(n).c2c(inverse), values, reinterpret_cast<fftw_complex*>(out));
}

}  // namespace bcg::dsp::detail
