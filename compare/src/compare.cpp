// Model versus measurement on one periodic cycle: units, shift, metrics, waves.
#include "bcg/compare.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

#include <nlohmann/json.hpp>

#include "bcg/error.hpp"
#include "correlation.hpp"

namespace bcg::compare {
namespace {

double peak_to_peak(std::span<const double> x) {
  const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
  return *hi - *lo;
}

double mean_of(std::span<const double> x) {
  return std::accumulate(x.begin(), x.end(), 0.0) / double(x.size());
}

// A signal that does not vary correlates 0 in comparison.json.
double pearson(std::span<const double> a, std::span<const double> b) {
  const double r = detail::pearson(a, b);
  return std::isnan(r) ? 0.0 : r;
}

// x shifted circularly later by k samples: y[i] = x[i - k].
std::vector<double> rotate_later(std::span<const double> x, std::ptrdiff_t k) {
  const auto n = std::ptrdiff_t(x.size());
  std::vector<double> y(x.size());
  for (std::ptrdiff_t i = 0; i < n; ++i) y[std::size_t(i)] = x[std::size_t((((i - k) % n) + n) % n)];
  return y;
}

SignalMetrics metrics(std::span<const double> measured, std::span<const double> simulated) {
  SignalMetrics m;
  m.correlation = pearson(measured, simulated);
  double squared = 0, cross = 0, sim_energy = 0;
  for (std::size_t i = 0; i < measured.size(); ++i) {
    const double d = measured[i] - simulated[i];
    squared += d * d;
    cross += measured[i] * simulated[i];
    sim_energy += simulated[i] * simulated[i];
  }
  m.rmse = std::sqrt(squared / double(measured.size()));
  const double sim_range = peak_to_peak(simulated);
  m.amplitude_ratio = sim_range > 0 ? peak_to_peak(measured) / sim_range : 0.0;
  m.fitted_scale = sim_energy > 0 ? cross / sim_energy : 0.0;
  return m;
}

void check_cycle(const Cycle& c, const char* which) {
  const std::string where = std::string(which) + " cycle";
  const std::size_t n = c.fA_dyne.size();
  if (n < 8) fail_data(where, std::to_string(n) + " samples", "a cycle of at least 8 samples");
  if (c.fV_g_cm_s.size() != n || c.fD_g_cm.size() != n)
    fail_data(where, "f_A, f_V, f_D of " + std::to_string(n) + ", " + std::to_string(c.fV_g_cm_s.size()) +
                         ", " + std::to_string(c.fD_g_cm.size()) + " samples",
              "three signals of one length");
  if (!(c.dt_s > 0) || !std::isfinite(c.dt_s))
    fail_data(where, "a sample step of " + std::to_string(c.dt_s) + " s", "a positive step");
  for (const auto* signal : {&c.fA_dyne, &c.fV_g_cm_s, &c.fD_g_cm})
    for (double v : *signal)
      if (!std::isfinite(v)) fail_data(where, "a non-finite sample", "finite values");
  if (!(peak_to_peak(c.fA_dyne) > 0)) fail_data(where, "a flat f_A", "a waveform to compare");
}

struct Extremum {
  std::size_t index;
  bool is_peak;
};

// Alternating peaks and valleys, each confirmed once the signal has moved
// away from it by at least min_height (a zigzag with hysteresis), so ripples
// smaller than min_height never count as waves.
std::vector<Extremum> turning_points(std::span<const double> x, double min_height) {
  std::vector<Extremum> points;
  int direction = 0;  // +1: tracking a peak, -1: tracking a valley, 0: not yet known
  std::size_t lo = 0, hi = 0, candidate = 0;
  for (std::size_t i = 1; i < x.size(); ++i) {
    if (direction == 0) {
      if (x[i] > x[hi]) hi = i;
      if (x[i] < x[lo]) lo = i;
      if (x[hi] - x[lo] < min_height) continue;
      if (lo < hi) {
        points.push_back({lo, false});
        direction = +1, candidate = hi;
      } else {
        points.push_back({hi, true});
        direction = -1, candidate = lo;
      }
    } else if (direction > 0) {
      if (x[i] > x[candidate]) candidate = i;
      else if (x[candidate] - x[i] >= min_height) points.push_back({candidate, true}), direction = -1, candidate = i;
    } else {
      if (x[i] < x[candidate]) candidate = i;
      else if (x[i] - x[candidate] >= min_height) points.push_back({candidate, false}), direction = +1, candidate = i;
    }
  }
  // An extremum on the first sample is the record's edge, not a turning point.
  if (!points.empty() && points.front().index == 0) points.erase(points.begin());
  return points;
}

}  // namespace

Cycle forces_from_template(std::span<const double> acc, std::span<const double> vel,
                           std::span<const double> disp, double dt_s, double mass_kg) {
  if (!(mass_kg >= 20 && mass_kg <= 300))
    fail_data("subject mass", std::to_string(mass_kg) + " kg", "a subject's mass between 20 and 300 kg");
  // g x cm/s^2 = dyne: 1000 g/kg x 100 cm/m.
  const double scale = mass_kg * 1000.0 * 100.0;
  auto times = [scale](std::span<const double> x) {
    std::vector<double> y(x.begin(), x.end());
    for (double& v : y) v *= scale;
    return y;
  };
  return Cycle{dt_s, times(acc), times(vel), times(disp)};
}

std::vector<double> resample_periodic(std::span<const double> x, std::size_t samples) {
  std::vector<double> y(samples);
  const std::size_t n = x.size();
  for (std::size_t i = 0; i < samples; ++i) {
    const double position = double(i) * double(n) / double(samples);
    const auto k = std::size_t(position);
    const double frac = position - double(k);
    y[i] = (1 - frac) * x[k % n] + frac * x[(k + 1) % n];
  }
  return y;
}

Waves annotate_waves(std::span<const double> fA, double dt_s, const WaveConfig& config) {
  Waves waves{};
  if (fA.size() < 3) return waves;
  const auto points = turning_points(fA, config.min_prominence * peak_to_peak(fA));
  // J: the largest confirmed peak in the systolic part.
  std::optional<std::size_t> j;
  for (std::size_t p = 0; p < points.size(); ++p) {
    if (!points[p].is_peak || double(points[p].index) * dt_s >= config.systole_end_s) continue;
    if (!j || fA[points[p].index] > fA[points[*j].index]) j = p;
  }
  if (!j) return waves;
  auto set = [&](std::size_t wave, std::size_t point) {
    const std::size_t i = points[point].index;
    waves[wave] = Wave{true, double(i) * dt_s, (double(i) - double(points[*j].index)) * dt_s, fA[i]};
  };
  set(1, *j);
  if (*j >= 1) set(0, *j - 1);  // the valley just before J: turning points alternate
  for (std::size_t w = 2; w < waves.size() && *j + w - 1 < points.size(); ++w) set(w, *j + w - 1);
  return waves;
}

Comparison compare(const Cycle& measured, const Cycle& simulated_in, const CompareConfig& config) {
  check_cycle(measured, "measured");
  check_cycle(simulated_in, "simulated");
  const std::size_t n = measured.fA_dyne.size();
  const double period = double(n) * measured.dt_s;
  const double sim_period = double(simulated_in.fA_dyne.size()) * simulated_in.dt_s;
  if (std::abs(period - sim_period) > 0.01 * period)
    fail_data("simulated cycle", "a period of " + std::to_string(sim_period) + " s",
              "the measured template's period of " + std::to_string(period) + " s");

  Comparison out;
  out.simulated = Cycle{measured.dt_s, resample_periodic(simulated_in.fA_dyne, n),
                        resample_periodic(simulated_in.fV_g_cm_s, n), resample_periodic(simulated_in.fD_g_cm, n)};

  // The measured cycle starting `shift` after the simulated one means its
  // sample i is the simulated sample i + lag; every circular lag is tried (n^2 for n = 800 is
  // cheaper than the FFT's set-up).
  // Both centred once, and the circular index split into two straight runs
  // (no modulo in the inner loop): the same products summed in the same order.
  std::vector<double> m(n), s(n);
  const double mm = mean_of(measured.fA_dyne), ms = mean_of(out.simulated.fA_dyne);
  for (std::size_t i = 0; i < n; ++i) m[i] = measured.fA_dyne[i] - mm, s[i] = out.simulated.fA_dyne[i] - ms;
  std::ptrdiff_t best_lag = 0;
  double best = -INFINITY;
  for (std::size_t lag = 0; lag < n; ++lag) {
    double sum = 0;
    for (std::size_t i = 0; i < n - lag; ++i) sum += m[i] * s[i + lag];
    for (std::size_t i = n - lag; i < n; ++i) sum += m[i] * s[i + lag - n];
    if (sum > best) best = sum, best_lag = std::ptrdiff_t(lag);
  }
  if (best_lag > std::ptrdiff_t(n / 2)) best_lag -= std::ptrdiff_t(n);
  out.shift_s = double(best_lag) * measured.dt_s;

  // On the simulated time line, measured sample i sits at i + lag.
  out.measured_aligned = Cycle{measured.dt_s, rotate_later(measured.fA_dyne, best_lag),
                               rotate_later(measured.fV_g_cm_s, best_lag), rotate_later(measured.fD_g_cm, best_lag)};
  out.fA = metrics(out.measured_aligned.fA_dyne, out.simulated.fA_dyne);
  out.fV = metrics(out.measured_aligned.fV_g_cm_s, out.simulated.fV_g_cm_s);
  out.fD = metrics(out.measured_aligned.fD_g_cm, out.simulated.fD_g_cm);
  out.measured_waves = annotate_waves(out.measured_aligned.fA_dyne, measured.dt_s, config.waves);
  out.simulated_waves = annotate_waves(out.simulated.fA_dyne, measured.dt_s, config.waves);
  return out;
}

std::string comparison_json(const Comparison& c) {
  nlohmann::ordered_json j;
  j["shift_ms"] = c.shift_s * 1000.0;
  auto signal = [](const SignalMetrics& m) {
    return nlohmann::ordered_json{
        {"correlation", m.correlation}, {"rmse", m.rmse}, {"amplitude_ratio", m.amplitude_ratio}};
  };
  j["fA"] = signal(c.fA);
  j["fV"] = signal(c.fV);
  j["fD"] = signal(c.fD);
  auto waves = [](const Waves& w) {
    nlohmann::ordered_json out = nlohmann::ordered_json::object();
    for (std::size_t i = 0; i < w.size(); ++i) {
      const std::string name(1, wave_names[i]);
      if (w[i].present)
        out[name] = {{"t_ms", w[i].t_from_J_s * 1000.0}, {"amplitude", w[i].amplitude}};
      else
        out[name] = nullptr;  // absent, not invented
    }
    return out;
  };
  j["waves"] = {{"measured", waves(c.measured_waves)}, {"simulated", waves(c.simulated_waves)}};
  return j.dump(2) + "\n";
}

}  // namespace bcg::compare
