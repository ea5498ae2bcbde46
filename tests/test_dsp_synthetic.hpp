// A synthetic suspended-bed recording whose true BCG cycle is known: beats of
// a fixed shape stretched to each beat's length (heart-rate variability and
// respiratory sinus arrhythmia), respiration, a bed swing near 0.3 Hz, white
// noise, 50 Hz mains hum, ectopic beats (premature, of another shape and
// larger) and large motion bursts; a finger-pulse channel whose peaks start
// the beats, with a few ms of jitter. Shared by the dsp tests and benchmarks.
#pragma once

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "bcg/acquisition.hpp"

namespace bcg::test {

struct SyntheticOptions {
  double fs_hz = 1000.0;
  double duration_s = 300.0;
  double bcg_amplitude = 0.05;  ///< m/s^2, the J wave
  double noise_sd = 0.005;      ///< m/s^2, white
  bool ectopic = true;          ///< one premature beat about every 40
  int motion_bursts = 5;        ///< each 6 s of movement 30 times the BCG
  unsigned seed = 1;
};

struct SyntheticRecording {
  acquisition::Recording recording;   ///< channels acc_y (m/s^2) and pulse (V)
  std::vector<double> beat_starts_s;  ///< the true beat starts (before the pulse jitter)
  std::vector<bool> ectopic;          ///< per beat (interval from one start to the next)
  std::vector<std::pair<double, double>> bursts_s;
};

/// The true cycle shape at phase tau in [0, 1): H, I, J, K, L waves.
inline double true_bcg_shape(double tau) {
  auto wave = [tau](double centre, double width, double height) {
    return height * std::exp(-std::pow((tau - centre) / width, 2));
  };
  return wave(0.15, 0.035, 0.35) + wave(0.24, 0.035, -0.8) + wave(0.33, 0.04, 1.0) + wave(0.43, 0.045, -0.6) +
         wave(0.58, 0.06, 0.3);
}

/// The true template at n samples: the shape, made zero-mean.
inline std::vector<double> true_template(std::size_t n) {
  std::vector<double> t(n);
  double mean = 0;
  for (std::size_t j = 0; j < n; ++j) mean += t[j] = true_bcg_shape(double(j) / double(n));
  mean /= double(n);
  for (double& v : t) v -= mean;
  return t;
}

inline SyntheticRecording make_synthetic(const SyntheticOptions& o = {}) {
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  SyntheticRecording out;
  const auto n = static_cast<std::size_t>(o.duration_s * o.fs_hz);
  // Beat starts: 0.8 s with respiratory sinus arrhythmia and random variation.
  std::vector<double> starts{0.4};
  std::vector<bool> ectopic;
  int since_ectopic = 0;
  while (starts.back() < o.duration_s + 2.0) {
    const double t = starts.back();
    double rr = 0.8 + 0.04 * std::sin(2 * std::numbers::pi * 0.25 * t) + 0.02 * gauss(rng);
    const bool premature = o.ectopic && ++since_ectopic >= 35 && uniform(rng) < 0.2;
    if (premature) {
      since_ectopic = 0;
      starts.push_back(t + 0.55 * rr);       // the ectopic beat
      ectopic.push_back(true);
      starts.push_back(starts.back() + 1.45 * rr);  // the compensatory pause
      ectopic.push_back(false);
    } else {
      starts.push_back(t + rr);
      ectopic.push_back(false);
    }
  }
  for (int b = 0; b < o.motion_bursts; ++b) {
    const double from = (double(b) + 0.3 + 0.4 * uniform(rng)) * o.duration_s / double(o.motion_bursts);
    out.bursts_s.emplace_back(from, std::min(o.duration_s, from + 6.0));
  }
  std::vector<double> jitter(starts.size());
  for (double& j : jitter) j = 0.004 * gauss(rng);
  // Each burst: a sum of random sinusoids between 1 and 10 Hz.
  struct Tone { double f, phase, amplitude; };
  std::vector<std::vector<Tone>> burst_tones(out.bursts_s.size());
  for (auto& tones : burst_tones)
    for (int k = 0; k < 12; ++k) tones.push_back({1.0 + 9.0 * uniform(rng), 2 * std::numbers::pi * uniform(rng),
                                                   30.0 * o.bcg_amplitude / std::sqrt(6.0) * (0.5 + uniform(rng))});

  acquisition::Channel acc, pulse;
  acc.name = "acc_y";
  acc.unit = "m/s^2";
  pulse.name = "pulse";
  pulse.unit = "V";
  acc.rate_hz = pulse.rate_hz = o.fs_hz;
  acc.samples.resize(n);
  pulse.samples.resize(n);
  std::size_t beat = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = double(i) / o.fs_hz;
    while (beat + 1 < starts.size() && starts[beat + 1] <= t) ++beat;
    double a = 0.0;
    if (t >= starts[0] && beat < ectopic.size()) {
      const double tau = (t - starts[beat]) / (starts[beat + 1] - starts[beat]);
      a = ectopic[beat] ? 3.0 * std::exp(-std::pow((tau - 0.5) / 0.2, 2)) - 1.2 * true_bcg_shape(1.0 - tau)
                        : true_bcg_shape(tau);
    }
    a *= o.bcg_amplitude;
    a += 0.2 * std::sin(2 * std::numbers::pi * 0.25 * t) + 0.15 * std::sin(2 * std::numbers::pi * 0.31 * t + 1.0) +
         o.noise_sd * gauss(rng) + 0.02 * std::sin(2 * std::numbers::pi * 50.0 * t);
    double p = 0.3 * std::sin(2 * std::numbers::pi * 0.25 * t + 0.5) + 0.02 * gauss(rng);
    for (std::size_t k = beat > 0 ? beat - 1 : 0; k < std::min(starts.size(), beat + 3); ++k) {
      const double peak = starts[k] + jitter[k];
      p += std::exp(-std::pow((t - peak) / 0.09, 2)) + 0.35 * std::exp(-std::pow((t - peak - 0.3) / 0.07, 2));
    }
    for (std::size_t b = 0; b < out.bursts_s.size(); ++b) {
      const auto [from, to] = out.bursts_s[b];
      if (t < from || t > to) continue;
      const double envelope = std::sin(std::numbers::pi * (t - from) / (to - from));
      for (const Tone& tone : burst_tones[b]) a += envelope * tone.amplitude * std::sin(2 * std::numbers::pi * tone.f * t + tone.phase);
      p += 0.3 * envelope * std::sin(2 * std::numbers::pi * 2.3 * t);
    }
    acc.samples[i] = a;
    pulse.samples[i] = p;
  }
  out.recording.source = "synthetic.csv";
  out.recording.format = "synthetic";
  out.recording.channels = {std::move(acc), std::move(pulse)};
  out.beat_starts_s = std::move(starts);
  out.ectopic = std::move(ectopic);
  return out;
}

/// Pearson correlation of two equally long series.
inline double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= double(a.size());
  mb /= double(b.size());
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

}  // namespace bcg::test
