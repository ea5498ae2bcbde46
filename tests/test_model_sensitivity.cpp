// The sensitivity designs and estimators on functions whose indices are known
// in closed form.
#include <cmath>
#include <limits>
#include <numbers>
#include <set>

#include <gtest/gtest.h>

#include "bcg/model/sensitivity.hpp"

namespace {

using namespace bcg::model;
constexpr double pi = std::numbers::pi;

// Ishigami & Homma (1990) on [-pi, pi]^3 with a = 7, b = 0.1.
double ishigami(std::span<const double> x) {
  return std::sin(x[0]) + 7.0 * std::sin(x[1]) * std::sin(x[1]) + 0.1 * std::pow(x[2], 4) * std::sin(x[0]);
}

// Sobol's G-function on [0, 1]^k: the smaller a_i, the more x_i matters.
double g_function(std::span<const double> x, std::span<const double> a) {
  double g = 1.0;
  for (std::size_t i = 0; i < x.size(); ++i) g *= (std::abs(4.0 * x[i] - 2.0) + a[i]) / (1.0 + a[i]);
  return g;
}

std::vector<double> evaluate(const Design& design, std::span<const Bounds> bounds,
                             double (*f)(std::span<const double>)) {
  std::vector<double> y(design.runs());
  for (std::size_t r = 0; r < y.size(); ++r) y[r] = f(scale(design.point(r), bounds));
  return y;
}

TEST(SaltelliDesign, BlocksAreABWithOneColumnFromB) {
  const auto d = saltelli_design(3, 8);
  ASSERT_EQ(d.runs(), 8u * 5u);
  EXPECT_EQ(d.skipped, 16u);
  std::set<std::vector<double>> distinct;
  for (std::size_t j = 0; j < 8; ++j) {
    const auto a = d.point(j * 5), b = d.point(j * 5 + 4);
    distinct.insert({a.begin(), a.end()});
    for (std::size_t i = 0; i < 3; ++i) {
      const auto ab = d.point(j * 5 + 1 + i);
      for (std::size_t c = 0; c < 3; ++c) EXPECT_EQ(ab[c], c == i ? b[c] : a[c]) << j << " " << i << " " << c;
    }
    for (double u : a) EXPECT_TRUE(u >= 0.0 && u < 1.0);
  }
  EXPECT_EQ(distinct.size(), 8u);
  // Sobol points 16..23 in the first dimension: a (0,1)-sequence in base 2,
  // so 8 consecutive points from 16 on fall one in each eighth of [0, 1).
  std::set<int> eighths;
  for (std::size_t j = 0; j < 8; ++j) eighths.insert(static_cast<int>(d.point(j * 5)[0] * 8));
  EXPECT_EQ(eighths.size(), 8u);
  // The first points of the sequence (Joe & Kuo's, as scipy.stats.qmc.Sobol
  // gives them unscrambled): 0, 1/2, 3/4, 1/4 in the first two dimensions.
  const auto start = saltelli_design(1, 4, 0);
  const double first[4][2] = {{0, 0}, {0.5, 0.5}, {0.75, 0.25}, {0.25, 0.75}};
  for (std::size_t j = 0; j < 4; ++j) {
    EXPECT_EQ(start.point(j * 3)[0], first[j][0]);      // A
    EXPECT_EQ(start.point(j * 3 + 2)[0], first[j][1]);  // B
  }
}

// The closed form of the Ishigami function's variances:
// V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2, V1 = (1 + b pi^4/5)^2 / 2, V2 = a^2/8,
// V3 = 0, VT3 = V13 = b^2 pi^8 (1/18 - 1/50).
struct IshigamiIndices {
  double V, S1[3], ST[3];
};
IshigamiIndices ishigami_indices() {
  const double a = 7.0, b = 0.1, p4 = std::pow(pi, 4), p8 = std::pow(pi, 8);
  const double V = a * a / 8 + b * p4 / 5 + b * b * p8 / 18 + 0.5;
  const double V1 = 0.5 * std::pow(1 + b * p4 / 5, 2), V2 = a * a / 8, V13 = b * b * p8 * (1.0 / 18 - 1.0 / 50);
  return {V, {V1 / V, V2 / V, 0.0}, {(V1 + V13) / V, V2 / V, V13 / V}};
}

TEST(SobolIndices, IshigamiAtTwoToTheFourteenWithinTwoHundredths) {
  const auto [V, S1, ST] = ishigami_indices();
  EXPECT_NEAR(S1[0], 0.314, 5e-4);  // the values the literature quotes
  EXPECT_NEAR(ST[2], 0.244, 5e-4);

  const std::vector<Bounds> bounds(3, {-pi, pi});
  const auto design = saltelli_design(3, 1u << 14);
  const auto y = evaluate(design, bounds, ishigami);
  const auto s = sobol_indices(design, y, {.resamples = 50, .confidence = 0.95, .seed = 3});
  EXPECT_EQ(s.blocks_used, 1u << 14);
  EXPECT_NEAR(s.variance, V, 0.02 * V);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(s.S1[i], S1[i], 0.02) << "S" << i + 1;
    EXPECT_NEAR(s.ST[i], ST[i], 0.02) << "ST" << i + 1;
    // A 95 % half-width at N = 2^14 is a few hundredths at most, and not zero.
    EXPECT_GT(s.S1_conf[i], 0.0);
    EXPECT_LT(s.S1_conf[i], 0.05);
    EXPECT_GT(s.ST_conf[i], 0.0);
    EXPECT_LT(s.ST_conf[i], 0.05);
  }
}

// An output far from zero (as LV EF, about 56 %, is) must not widen the
// first-order intervals: the indices of f + 100 are those of f (the closed
// form above). Uncentred, Saltelli's estimator gave half-widths of 1.1 to 1.9 here.
TEST(SobolIndices, IshigamiPlusAHundredAtTwoToTheTenHasNarrowFirstOrderIntervals) {
  const IshigamiIndices exact = ishigami_indices();
  const std::vector<Bounds> bounds(3, {-pi, pi});
  const auto design = saltelli_design(3, 1024);
  const auto y = evaluate(design, bounds, ishigami);
  std::vector<double> shifted = y;
  for (double& v : shifted) v += 100.0;
  const BootstrapConfig bootstrap{.resamples = 100, .confidence = 0.95, .seed = 1};
  const auto s = sobol_indices(design, shifted, bootstrap);
  const auto unshifted = sobol_indices(design, y, bootstrap);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(s.S1[i], exact.S1[i], 0.03) << "S" << i + 1;
    EXPECT_NEAR(s.ST[i], exact.ST[i], 0.03) << "ST" << i + 1;
    EXPECT_GT(s.S1_conf[i], 0.0);
    EXPECT_LE(s.S1_conf[i], 0.1) << "S" << i + 1;
    EXPECT_NEAR(s.S1[i], unshifted.S1[i], 1e-9);
    EXPECT_NEAR(s.S1_conf[i], unshifted.S1_conf[i], 1e-9);
  }
}

// y = sum c_i x_i with x_i uniform on [0, 1]: S1_i = ST_i = c_i^2 / sum c^2.
TEST(SobolIndices, LinearModelIsAdditive) {
  const std::vector<Bounds> bounds(3, {0.0, 1.0});
  const auto design = saltelli_design(3, 4096);
  const auto y = evaluate(design, bounds, [](std::span<const double> x) { return 1.0 * x[0] + 2.0 * x[1] + 3.0 * x[2]; });
  const auto s = sobol_indices(design, y, {.resamples = 0});
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(s.S1[i], (i + 1.0) * (i + 1.0) / 14.0, 0.01);
    EXPECT_NEAR(s.ST[i], (i + 1.0) * (i + 1.0) / 14.0, 0.01);
    EXPECT_TRUE(std::isnan(s.S1_conf[i]));  // no bootstrap asked for
  }
}

TEST(SobolIndices, ANonFiniteOutputDropsItsWholeBlock) {
  const std::vector<Bounds> bounds(3, {-pi, pi});
  const auto design = saltelli_design(3, 256);
  auto y = evaluate(design, bounds, ishigami);
  auto reference = y;
  y[7 * 5 + 2] = std::numeric_limits<double>::quiet_NaN();   // AB^2 of block 7
  y[100 * 5 + 4] = std::numeric_limits<double>::infinity();  // B of block 100
  const auto s = sobol_indices(design, y, {.resamples = 0});
  EXPECT_EQ(s.blocks_used, 254u);
  // The same as the estimate over the other 254 blocks alone.
  std::vector<double> kept;
  for (std::size_t j = 0; j < 256; ++j)
    if (j != 7 && j != 100) kept.insert(kept.end(), reference.begin() + j * 5, reference.begin() + j * 5 + 5);
  SaltelliDesign smaller = design;
  smaller.base_samples = 254;
  smaller.points.resize(254 * 5 * 3);
  const auto t = sobol_indices(smaller, kept, {.resamples = 0});
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(s.S1[i], t.S1[i]);
    EXPECT_DOUBLE_EQ(s.ST[i], t.ST[i]);
  }
}

TEST(SobolIndices, ConstantOutputHasNoIndices) {
  const auto design = saltelli_design(2, 16);
  const std::vector<double> y(design.runs(), 5.0);
  const auto s = sobol_indices(design, y);
  EXPECT_TRUE(std::isnan(s.S1[0]));
  EXPECT_TRUE(std::isnan(s.ST[1]));
}

TEST(MorrisDesign, EachStepMovesOneParameterByDeltaOnTheGrid) {
  const auto d = morris_design(5, 12, 4, 42);
  ASSERT_EQ(d.runs(), 12u * 6u);
  EXPECT_DOUBLE_EQ(d.delta, 2.0 / 3.0);  // p / (2 (p - 1)) at p = 4
  std::set<double> levels;
  for (std::size_t t = 0; t < 12; ++t) {
    std::set<std::size_t> moved;
    for (std::size_t s = 1; s <= 5; ++s) {
      const std::size_t r = t * 6 + s;
      const auto before = d.point(r - 1), after = d.point(r);
      int changed = 0;
      for (std::size_t i = 0; i < 5; ++i) {
        if (before[i] == after[i]) continue;
        ++changed;
        EXPECT_EQ(i, d.changed[r]);
        EXPECT_NEAR(std::abs(after[i] - before[i]), d.delta, 1e-15);
      }
      EXPECT_EQ(changed, 1);
      moved.insert(d.changed[r]);
    }
    EXPECT_EQ(moved.size(), 5u);  // every parameter once per trajectory
  }
  for (double u : d.points) levels.insert(std::round(u * 3));
  EXPECT_EQ(levels, (std::set<double>{0, 1, 2, 3}));
  for (double u : d.points) EXPECT_NEAR(u * 3, std::round(u * 3), 1e-12);
  // The seed fixes the design.
  EXPECT_EQ(morris_design(5, 12, 4, 42).points, d.points);
  EXPECT_NE(morris_design(5, 12, 4, 43).points, d.points);
}

// y = sum c_i x_i: every elementary effect is c_i (range 1), so mu = c, sigma = 0.
TEST(MorrisEffects, LinearModelHasExactEffects) {
  const auto d = morris_design(3, 10, 6, 7);
  const std::vector<Bounds> bounds{{0, 2}, {0, 2}, {0, 2}};
  const auto y = evaluate(d, bounds, [](std::span<const double> x) { return 3.0 * x[0] - 1.0 * x[1] + 0.5 * x[2]; });
  const auto m = morris_effects(d, y);
  const double c[3] = {3.0 * 2, -1.0 * 2, 0.5 * 2};  // per unit of the scaled range
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(m.mu[i], c[i], 1e-12);
    EXPECT_NEAR(m.mu_star[i], std::abs(c[i]), 1e-12);
    EXPECT_NEAR(m.sigma[i], 0.0, 1e-12);
    EXPECT_EQ(m.effects[i], 10u);
  }
}

// The G-function's x_i matter in the order of their a_i (the first-order
// variance of x_i is proportional to 1 / (3 (1 + a_i)^2)); mu* follows it.
TEST(MorrisEffects, GFunctionMuStarFollowsTheCoefficients) {
  static const std::vector<double> a{0.0, 1.0, 4.5, 9.0, 99.0};
  const auto d = morris_design(5, 50, 4, 2024);
  const std::vector<Bounds> bounds(5, {0.0, 1.0});
  const auto y = evaluate(d, bounds, [](std::span<const double> x) { return g_function(x, a); });
  const auto m = morris_effects(d, y);
  for (int i = 0; i + 1 < 5; ++i) EXPECT_GT(m.mu_star[i], m.mu_star[i + 1]) << "x" << i + 1 << " vs x" << i + 2;
  EXPECT_LT(m.mu_star[4], 0.05 * m.mu_star[0]);  // a = 99: almost no influence
  EXPECT_GT(m.mu_star_conf[0], 0.0);
}

TEST(MorrisEffects, ANonFiniteOutputDropsTheTwoEffectsItTakesPartIn) {
  const auto d = morris_design(3, 4, 4, 1);
  const std::vector<Bounds> bounds(3, {0.0, 1.0});
  auto y = evaluate(d, bounds, [](std::span<const double> x) { return x[0] + x[1] + x[2]; });
  y[1] = std::numeric_limits<double>::quiet_NaN();  // second point of trajectory 0
  const auto m = morris_effects(d, y);
  std::size_t total = 0;
  for (auto n : m.effects) total += n;
  EXPECT_EQ(total, 4u * 3u - 2u);
  EXPECT_EQ(m.effects[d.changed[1]], 3u);
  EXPECT_EQ(m.effects[d.changed[2]], 3u);  // a trajectory moves each parameter once
}

TEST(Sensitivity, DesignsRefuseWhatTheyCannotEstimate) {
  EXPECT_THROW(morris_design(3, 1, 4, 1), std::invalid_argument);
  EXPECT_THROW(morris_design(3, 4, 5, 1), std::invalid_argument);
  EXPECT_THROW(morris_design(0, 4, 4, 1), std::invalid_argument);
  EXPECT_THROW(saltelli_design(3, 1), std::invalid_argument);
  EXPECT_THROW(saltelli_design(0, 8), std::invalid_argument);
}

}  // namespace
