// Per-beat steps: resampling against scipy.signal.resample, the lag of the
// normalised cross-correlation against scipy.signal.correlate
// (tests/fixtures/dsp/waveforms.json), integration against closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <numbers>
#include <random>
#include <vector>

#include "bcg/dsp/waveforms.hpp"
#include "statistics.hpp"
#include "waveforms_internal.hpp"
#include "test_dsp_support.hpp"

namespace {

const nlohmann::json& fixture() {
  static const auto json = bcg::test::read_json(bcg::test::dsp_fixture("waveforms.json"));
  return json;
}

TEST(DspWaveforms, FourierResampleEqualsScipy) {
  for (const auto& c : fixture()["resample"]) {
    const std::vector<double> x = c["x"], expected = c["y"];
    const auto y = bcg::dsp::resample_fourier(x, c["n"]);
    EXPECT_LE(bcg::test::max_abs_difference(y, expected), 1e-10 * bcg::test::peak_abs(expected))
        << x.size() << " -> " << c["n"];
  }
}

// The pipeline's one-transform resampling against the two resamplings it
// stands for (each checked against scipy above): beats shorter and longer
// than the median length, equal to it, of even and odd lengths, with the
// cycle shorter, longer or equal, so that every Nyquist-bin case is met.
TEST(DspWaveforms, TwoStepResamplerEqualsResamplingTwice) {
  std::mt19937 rng(3);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (std::size_t middle : {7u, 8u, 797u, 800u}) {
    for (std::size_t n : {6u, 8u, 797u, 800u, 801u}) {
      bcg::dsp::detail::TwoStepFourierResampler resampler(middle, n);
      for (std::size_t length : {1u, 2u, 5u, 6u, 7u, 8u, 9u, 12u, 400u, 797u, 800u, 801u, 1499u, 1500u}) {
        std::vector<double> x(length);
        for (double& v : x) v = gauss(rng);
        const auto expected = bcg::dsp::resample_fourier(bcg::dsp::resample_fourier(x, middle), n);
        std::vector<double> got(n);
        resampler.resample(x, got);
        EXPECT_LE(bcg::test::max_abs_difference(got, expected), 1e-12 * bcg::test::peak_abs(expected))
            << length << " -> " << middle << " -> " << n;
      }
    }
  }
}

// The resampler and the lag search keep their buffers from one beat to the
// next: a shorter beat after a longer one (a larger buffer reused, padding
// written before) must give what a fresh one gives, bit for bit.
TEST(DspWaveforms, ReusedResamplerAndLagSearchEqualFreshOnes) {
  std::mt19937 rng(5);
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto random = [&](std::size_t n) {
    std::vector<double> x(n);
    for (double& v : x) v = gauss(rng);
    return x;
  };
  bcg::dsp::detail::TwoStepFourierResampler reused(800, 800);
  for (std::size_t length : {1400u, 1100u, 801u, 640u, 9u, 1u}) {
    const auto x = random(length);
    std::vector<double> got(800), fresh(800);
    reused.resample(x, got);
    bcg::dsp::detail::TwoStepFourierResampler(800, 800).resample(x, fresh);
    EXPECT_EQ(got, fresh) << length;
  }
  const auto reference = random(800);
  bcg::dsp::detail::LagSearch search(reference, 800);
  for (std::size_t length : {800u, 500u, 799u, 3u, 800u}) {
    const auto w = random(length);
    const auto got = search.fit(w);
    const auto fresh = bcg::dsp::detail::LagSearch(reference, 800).fit(w);
    EXPECT_EQ(got.lag, fresh.lag) << length;
    EXPECT_EQ(got.correlation, fresh.correlation) << length;
  }
  EXPECT_EQ(search.fit(random(801)).correlation, bcg::dsp::LagFit{}.correlation);  // beyond its range: none
}

// Two waveforms share one transform; one that is not finite gets no fit
// and leaves the other's as it is alone.
TEST(DspWaveforms, APairedLagSearchIsTheTwoSearchesAlone) {
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<double> reference(800), w1(800), w2(800);
  for (double& v : reference) v = gauss(rng);
  for (std::size_t i = 0; i < 800; ++i) {
    w1[i] = reference[(i + 37) % 800] + 0.3 * gauss(rng);
    w2[i] = 50.0 * reference[(i + 800 - 120) % 800] + 20.0 * gauss(rng);
  }
  bcg::dsp::detail::LagSearch search(reference, 800);
  const auto [fit1, fit2] = search.fit_pair(w1, w2);
  const auto alone1 = bcg::dsp::best_lag(w1, reference), alone2 = bcg::dsp::best_lag(w2, reference);
  EXPECT_EQ(fit1.lag, alone1.lag);
  EXPECT_EQ(fit2.lag, alone2.lag);
  EXPECT_NEAR(fit1.correlation, alone1.correlation, 1e-13);
  EXPECT_NEAR(fit2.correlation, alone2.correlation, 1e-13);
  std::vector<double> spoilt = w1;
  spoilt[400] = INFINITY;
  const auto [none, kept] = search.fit_pair(spoilt, w2);
  EXPECT_EQ(none.correlation, bcg::dsp::LagFit{}.correlation);
  EXPECT_EQ(kept.lag, alone2.lag);
  EXPECT_NEAR(kept.correlation, alone2.correlation, 1e-13);
}

TEST(DspWaveforms, LinearResampleInterpolatesOnTheSameGrid) {
  // Closed form: a straight line stays on the line, the closing sample included.
  std::vector<double> x(10);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 2.0 * double(i);
  const double end = 20.0;
  const auto y = bcg::dsp::resample_linear(x, 25, &end);
  ASSERT_EQ(y.size(), 25u);
  for (std::size_t j = 0; j < y.size(); ++j) EXPECT_NEAR(y[j], 2.0 * double(j) * 10.0 / 25.0, 1e-12);
}

TEST(DspWaveforms, LagAndCorrelationEqualScipyCorrelate) {
  for (const auto& c : fixture()["lag"]) {
    const std::vector<double> w = c["w"], r = c["r"];
    const auto fit = bcg::dsp::best_lag(w, r);
    EXPECT_EQ(fit.lag, c["lag"].get<long>());
    EXPECT_NEAR(fit.correlation, c["correlation"].get<double>(), 1e-12);
  }
}

TEST(DspWaveforms, ShiftCircularUndoesARoll) {
  const std::vector<double> w{1, 2, 3, 4, 5};
  EXPECT_EQ(bcg::dsp::shift_circular(w, 2), (std::vector<double>{3, 4, 5, 1, 2}));
  EXPECT_EQ(bcg::dsp::shift_circular(w, -1), (std::vector<double>{5, 1, 2, 3, 4}));
}

TEST(DspWaveforms, IntegrationOfACosineGivesSineAndMinusCosine) {
  // a = cos(wt) over one period: v = sin(wt)/w, d = -cos(wt)/w^2 (zero mean,
  // no drift), to the trapezoid rule's O(dt^2).
  const std::size_t n = 800;
  const double dt = 0.001, w = 2 * std::numbers::pi / (double(n) * dt);
  std::vector<double> a(n);
  for (std::size_t i = 0; i < n; ++i) a[i] = std::cos(w * double(i) * dt);
  const auto v = bcg::dsp::integrate_periodic(a, dt);
  const auto d = bcg::dsp::integrate_periodic(v, dt);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(v[i], std::sin(w * double(i) * dt) / w, 2e-3 / w);
    EXPECT_NEAR(d[i], -std::cos(w * double(i) * dt) / (w * w), 5e-3 / (w * w));
  }
}

TEST(DspWaveforms, IntegrationRemovesTheDriftOfAnOffset) {
  // a = c + cos(wt): the constant c cannot belong to one period of a periodic
  // acceleration (it would make v grow); v is the cosine's sin(wt)/w alone.
  const std::size_t n = 1000;
  const double dt = 0.0008, w = 2 * std::numbers::pi / (double(n) * dt);
  std::vector<double> a(n);
  for (std::size_t i = 0; i < n; ++i) a[i] = 0.7 + std::cos(w * double(i) * dt);
  const auto v = bcg::dsp::integrate_periodic(a, dt);
  for (std::size_t i = 0; i < n; ++i) EXPECT_NEAR(v[i], std::sin(w * double(i) * dt) / w, 1e-4 / w);
}

// The sample-wise median of the alignment step, one sample after another from
// the previous sample's median, against a full sort (numpy's median: the mean
// of the two middle values for an even count): a drifting waveform with
// noise and ties, jumps far from the guess, columns too short to window, a
// constant column, and NaN (which takes percentile's own route).
using bcg::test::sorted_median;

TEST(DspWaveforms, MedianNearThePreviousEqualsTheMedianOfASortedCopy) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (std::size_t n : {5u, 63u, 64u, 65u, 700u, 701u}) {
    bcg::dsp::detail::MedianNear median_near;
    double guess = NAN;
    for (int s = 0; s < 400; ++s) {
      const double centre = s < 200 ? std::sin(s / 20.0) : s < 300 ? 50.0 * (s % 2) : -3.0;
      const double spread = s == 350 ? 0.0 : 0.3;  // one constant column
      std::vector<double> column(n);
      for (double& v : column) v = centre + std::round(spread * noise(rng) * 256.0) / 256.0;  // ties
      const double expected = sorted_median(column);
      const std::vector<double> values = column;
      const double found = median_near(column, guess);
      ASSERT_EQ(found, expected) << n << " values, sample " << s;
      std::vector<double> sorted_in = column, sorted_values = values;
      std::sort(sorted_in.begin(), sorted_in.end());
      std::sort(sorted_values.begin(), sorted_values.end());
      ASSERT_EQ(sorted_in, sorted_values) << "the same values, reordered at most";
      guess = found;
    }
    std::vector<double> with_nan(n, 1.0);
    with_nan[n / 3] = NAN;
    std::vector<double> copy = with_nan;
    const double general = bcg::dsp::detail::percentile_in_place(copy, 50.0);
    const double found = median_near(with_nan, 1.0);
    EXPECT_TRUE(found == general || (std::isnan(found) && std::isnan(general))) << n;
  }
}

}  // namespace
