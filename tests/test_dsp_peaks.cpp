// Peak finding against scipy.signal.find_peaks / peak_prominences (fixture
// tests/fixtures/dsp/peaks.json), and the pulse and ECG detectors on signals
// whose peak times are known by construction.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>

#include "bcg/dsp/peaks.hpp"
#include "test_dsp_support.hpp"

namespace {

const nlohmann::json& fixture() {
  static const auto json = bcg::test::read_json(bcg::test::dsp_fixture("peaks.json"));
  return json;
}

TEST(DspPeaks, FindPeaksEqualsScipy) {
  const std::vector<double> x = fixture()["x"];
  ASSERT_EQ(fixture()["cases"].size(), 5u);
  for (const auto& c : fixture()["cases"]) {
    const std::vector<std::size_t> expected = c["peaks"];
    const auto peaks = bcg::dsp::find_peaks(
        x, {.distance = c["distance"], .prominence = c["prominence"], .wlen = c["wlen"]});
    EXPECT_EQ(peaks, expected) << "distance " << c["distance"] << " prominence " << c["prominence"];
  }
}

TEST(DspPeaks, ProminencesEqualScipy) {
  const std::vector<double> x = fixture()["x"];
  const std::vector<std::size_t> peaks = fixture()["all_peaks"];
  const std::vector<double> expected = fixture()["prominences"], expected_w = fixture()["prominences_wlen101"];
  const auto prominences = bcg::dsp::peak_prominences(x, peaks);
  const auto prominences_w = bcg::dsp::peak_prominences(x, peaks, 101);
  EXPECT_LT(bcg::test::max_abs_difference(prominences, expected), 1e-12);
  EXPECT_LT(bcg::test::max_abs_difference(prominences_w, expected_w), 1e-12);
}

// A pulse-like wave (systolic peak and a dicrotic wave) with beat-to-beat
// variability, respiration and noise: every true peak found within 30 ms.
TEST(DspPeaks, PulsePeaksFindEveryBeat) {
  const double fs = 500.0;
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<double> truth;
  for (double t = 0.5; t < 60.0; t += 0.8 + 0.08 * std::sin(2 * std::numbers::pi * t / 4.0)) truth.push_back(t);
  std::vector<double> x(static_cast<std::size_t>(61.0 * fs));
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double t = double(i) / fs;
    double v = 0.5 * std::sin(2 * std::numbers::pi * 0.25 * t) + 0.05 * gauss(rng);
    for (double p : truth)
      v += std::exp(-std::pow((t - p) / 0.09, 2)) + 0.35 * std::exp(-std::pow((t - p - 0.3) / 0.07, 2));
    x[i] = v;
  }
  const auto peaks = bcg::dsp::pulse_peaks(x, fs);
  ASSERT_EQ(peaks.size(), truth.size());
  for (std::size_t k = 0; k < truth.size(); ++k) EXPECT_NEAR(double(peaks[k]) / fs, truth[k], 0.03) << k;
}

// A synthetic ECG (narrow R, broader T, noise and baseline wander) of either
// polarity: every R found within 10 ms, no T wave counted.
TEST(DspPeaks, EcgRPeaksEitherPolarity) {
  const double fs = 1000.0;
  std::mt19937 rng(3);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<double> truth;
  for (double t = 0.4; t < 30.0; t += 0.7 + 0.05 * std::sin(t)) truth.push_back(t);
  for (double polarity : {1.0, -1.0}) {
    std::vector<double> x(static_cast<std::size_t>(30.5 * fs));
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double t = double(i) / fs;
      double v = 0.3 * std::sin(2 * std::numbers::pi * 0.2 * t) + 0.02 * gauss(rng);
      for (double r : truth)
        v += polarity * (std::exp(-std::pow((t - r) / 0.012, 2)) - 0.2 * std::exp(-std::pow((t - r - 0.03) / 0.01, 2))) +
             0.3 * std::exp(-std::pow((t - r - 0.25) / 0.05, 2));
      x[i] = v;
    }
    const auto peaks = bcg::dsp::ecg_r_peaks(x, fs);
    ASSERT_EQ(peaks.size(), truth.size()) << "polarity " << polarity;
    for (std::size_t k = 0; k < truth.size(); ++k) EXPECT_NEAR(double(peaks[k]) / fs, truth[k], 0.01) << k;
  }
}

TEST(DspPeaks, RobustAmplitudeOfASineIsItsPeakToPeak) {
  // Closed form: the MAD of a sine of amplitude A is A sin(pi/4) = A / sqrt 2,
  // so 2 sqrt 2 x 1.4826 x MAD = 2.9652 A ~ 1.48 x peak-to-peak.
  std::vector<double> x(100000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 2.0 * std::sin(2 * std::numbers::pi * double(i) / 1000.0);
  EXPECT_NEAR(bcg::dsp::robust_amplitude(x), 2.0 * 2.0 * 1.4826, 1e-3);
  for (std::size_t i = 0; i < 2000; ++i) x[i * 50] = 1000.0;  // 2 % wild samples barely move it
  EXPECT_NEAR(bcg::dsp::robust_amplitude(x), 2.0 * 2.0 * 1.4826, 0.3);
}

// The median and the median absolute deviation by a full sort, numpy's way
// (the mean of the two middle values for an even count), against the
// selection robust_amplitude uses: short inputs and long ones (which are not
// copied), with ties, negative zero, a constant offset that puts every value
// in one exponent, and an even and an odd count.
using bcg::test::sorted_median;

TEST(DspPeaks, RobustAmplitudeEqualsTheMadOfASortedCopy) {
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (std::size_t n : {7u, 24u, 25u, 1000u, 1001u, 65536u, 300001u}) {
    for (double offset : {0.0, 2.5}) {
      std::vector<double> x(n);
      for (double& v : x) v = offset + std::round(gauss(rng) * 64.0) / 64.0;  // many ties
      x[0] = -0.0;
      const double centre = sorted_median(x);
      std::vector<double> deviation(n);
      for (std::size_t i = 0; i < n; ++i) deviation[i] = std::abs(x[i] - centre);
      const double expected = 2.0 * std::sqrt(2.0) * (1.4826 * sorted_median(deviation));
      EXPECT_EQ(bcg::dsp::robust_amplitude(x), expected) << n << " values about " << offset;
    }
  }
  // Two clusters: the two middle values lie far apart (median 2, MAD 1).
  std::vector<double> clusters(100000, 1.0);
  std::fill(clusters.begin() + 50000, clusters.end(), 3.0);
  std::shuffle(clusters.begin(), clusters.end(), rng);
  EXPECT_EQ(bcg::dsp::robust_amplitude(clusters), 2.0 * std::sqrt(2.0) * 1.4826);
  // The two middle distances from the median far apart (1 and 100, MAD 50.5):
  // a long input's MAD needs both, from different parts of the histogram.
  std::vector<double> spread(100000);
  for (std::size_t i = 0; i < spread.size(); ++i) spread[i] = (i % 2 ? 1.0 : -1.0) * (i % 4 < 2 ? 1.0 : 100.0);
  std::shuffle(spread.begin(), spread.end(), rng);
  EXPECT_EQ(bcg::dsp::robust_amplitude(spread), 2.0 * std::sqrt(2.0) * (1.4826 * 50.5));
}

}  // namespace

#include "bcg/acquisition.hpp"
#include "support.hpp"

namespace {

// The recording's own annotation (peaks_r, 1-based MATLAB sample numbers,
// kept by the MAT reader as text in the metadata) against our R-peaks.
TEST(DspPeaksReal, EcgRPeaksMatchTheFilesAnnotation) {
  BCG_REQUIRE_REAL_DATA(real);
  const auto rec = bcg::acquisition::read(real / "dorsoventral-left-1.mat");
  const auto found = rec.metadata.other.find("peaks_r");
  ASSERT_NE(found, rec.metadata.other.end());
  std::vector<double> annotated;
  std::stringstream text(found->second.substr(found->second.find(':') + 1));
  for (double v; text >> v;) annotated.push_back(v - 1.0);
  ASSERT_EQ(annotated.size(), 28u);
  const auto& ecg = rec.channel("ecg");
  const auto peaks = bcg::dsp::ecg_r_peaks(ecg.samples, ecg.rate_hz);
  ASSERT_EQ(peaks.size(), annotated.size());
  for (std::size_t k = 0; k < peaks.size(); ++k) EXPECT_NEAR(double(peaks[k]), annotated[k], 10.0) << k;
}

}  // namespace
