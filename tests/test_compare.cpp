// compare: units, circular shift, metrics and wave annotation, on signals
// whose answers are known in closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "bcg/compare.hpp"
#include "bcg/error.hpp"

namespace cmp = bcg::compare;

namespace {

constexpr double dt = 0.001;
constexpr std::size_t n = 800;  // one 0.8 s cycle at 1 kHz

struct Bump {
  double center_s, height, width_s;
};

// I, J, K, L, M, N as Gaussian bumps at known times (valleys negative).
const std::vector<Bump> ijklmn{{0.10, -0.30, 0.015}, {0.18, 1.00, 0.015}, {0.26, -0.90, 0.015},
                               {0.36, 0.50, 0.015},  {0.45, -0.30, 0.015}, {0.55, 0.20, 0.015}};

std::vector<double> bumps(const std::vector<Bump>& list, double scale = 1.0) {
  std::vector<double> x(n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (const auto& b : list) {
      const double u = (double(i) * dt - b.center_s) / b.width_s;
      x[i] += scale * b.height * std::exp(-0.5 * u * u);
    }
  return x;
}

cmp::Cycle cycle_of(std::vector<double> fA) {
  // f_V and f_D stand-ins with shapes of their own (the metrics treat each alike).
  std::vector<double> fV(n), fD(n);
  for (std::size_t i = 0; i < n; ++i) {
    fV[i] = std::sin(2 * M_PI * double(i) / double(n)) + 0.3 * fA[i];
    fD[i] = std::cos(2 * M_PI * double(i) / double(n)) - 0.1 * fA[i];
  }
  return cmp::Cycle{dt, std::move(fA), std::move(fV), std::move(fD)};
}

// The cycle starting `lag` samples later on the simulated time line.
std::vector<double> starting_later(const std::vector<double>& x, std::size_t lag, double scale) {
  std::vector<double> y(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) y[i] = scale * x[(i + lag) % x.size()];
  return y;
}

}  // namespace

TEST(Forces, MassTimesAccelerationInDyne) {
  // 87 kg x 1 m/s^2 = 87,000 g x 100 cm/s^2 = 8.7e6 dyne; the same factor for f_V, f_D.
  const std::vector<double> a{1.0, -0.5}, v{0.01, 0.0}, d{1e-4, 0.0};
  const auto c = cmp::forces_from_template(a, v, d, dt, 87.0);
  EXPECT_DOUBLE_EQ(c.fA_dyne[0], 8.7e6);
  EXPECT_DOUBLE_EQ(c.fA_dyne[1], -4.35e6);
  EXPECT_DOUBLE_EQ(c.fV_g_cm_s[0], 8.7e4);
  EXPECT_DOUBLE_EQ(c.fD_g_cm[0], 870.0);
  for (double mass : {0.0, -70.0, 19.9, 300.1, double(NAN)}) {
    try {
      (void)cmp::forces_from_template(a, v, d, dt, mass);
      FAIL() << "mass " << mass << " accepted";
    } catch (const bcg::Error& e) {
      EXPECT_EQ(e.exit_code(), 1);  // bad data, as the issue asks of an absurd mass
    }
  }
}

TEST(Compare, ItselfGivesCorrelationOneAndNoShift) {
  const auto sim = cycle_of(bumps(ijklmn));
  const auto c = cmp::compare(sim, sim);
  EXPECT_DOUBLE_EQ(c.shift_s, 0.0);
  EXPECT_NEAR(c.fA.correlation, 1.0, 1e-12);
  EXPECT_NEAR(c.fV.correlation, 1.0, 1e-12);
  EXPECT_NEAR(c.fD.correlation, 1.0, 1e-12);
  EXPECT_NEAR(c.fA.rmse, 0.0, 1e-12);
  EXPECT_NEAR(c.fA.amplitude_ratio, 1.0, 1e-12);
}

TEST(Compare, ShiftedScaledCopyComesBackWithItsShiftAndScale) {
  const auto sim = cycle_of(bumps(ijklmn));
  for (std::size_t lag : {120u, 35u, 700u}) {
    const double scale = 2.5;
    const cmp::Cycle measured{dt, starting_later(sim.fA_dyne, lag, scale),
                              starting_later(sim.fV_g_cm_s, lag, scale),
                              starting_later(sim.fD_g_cm, lag, scale)};
    const auto c = cmp::compare(measured, sim);
    // 700 samples later on a 800-sample circle is 100 samples earlier.
    const double expected_shift = lag > n / 2 ? double(lag) - double(n) : double(lag);
    EXPECT_NEAR(c.shift_s * 1000.0, expected_shift, 1e-9) << "lag " << lag;
    for (const auto* m : {&c.fA, &c.fV, &c.fD}) {
      EXPECT_NEAR(m->correlation, 1.0, 1e-12);
      EXPECT_NEAR(m->amplitude_ratio, scale, 1e-12);
      EXPECT_NEAR(m->fitted_scale, scale, 1e-12);
    }
    // measured - simulated = 1.5 x simulated once aligned.
    double energy = 0;
    for (double v : sim.fA_dyne) energy += v * v;
    EXPECT_NEAR(c.fA.rmse, 1.5 * std::sqrt(energy / double(n)), 1e-12);
    EXPECT_NEAR(c.measured_waves[1].t_s, c.simulated_waves[1].t_s, 1e-12);
  }
}

TEST(Compare, RefusesMismatchedOrFlatCycles) {
  const auto sim = cycle_of(bumps(ijklmn));
  auto shorter = sim;
  shorter.dt_s = 0.0005;  // a 0.4 s cycle
  EXPECT_THROW((void)cmp::compare(sim, shorter), bcg::Error);
  EXPECT_THROW((void)cmp::compare(cycle_of(std::vector<double>(n, 0.0)), sim), bcg::Error);
  auto ragged = sim;
  ragged.fV_g_cm_s.pop_back();
  EXPECT_THROW((void)cmp::compare(ragged, sim), bcg::Error);
}

TEST(Compare, SimulationOnAnotherGridIsResampledToTheMeasuredOne) {
  // The same 0.8 s cycle sampled at 2 kHz: resampled, it matches the 1 kHz one.
  const auto measured = cycle_of(bumps(ijklmn));
  std::vector<double> fine(2 * n);
  for (std::size_t i = 0; i < fine.size(); ++i)
    for (const auto& b : ijklmn) {
      const double u = (double(i) * dt / 2 - b.center_s) / b.width_s;
      fine[i] += b.height * std::exp(-0.5 * u * u);
    }
  cmp::Cycle simulated{dt / 2, fine, std::vector<double>(2 * n, 0.0), std::vector<double>(2 * n, 0.0)};
  simulated.fV_g_cm_s[3] = simulated.fD_g_cm[5] = 1.0;  // not flat
  const auto c = cmp::compare(measured, simulated);
  EXPECT_EQ(c.simulated.fA_dyne.size(), n);
  EXPECT_DOUBLE_EQ(c.shift_s, 0.0);
  EXPECT_NEAR(c.fA.correlation, 1.0, 1e-12);
}

TEST(Waves, IJKLMNAtTheBumpsThatMadeThem) {
  const auto x = bumps(ijklmn);
  const auto w = cmp::annotate_waves(x, dt);
  for (std::size_t k = 0; k < 6; ++k) {
    ASSERT_TRUE(w[k].present) << cmp::wave_names[k];
    // Neighbouring bumps overlap a little, moving an extremum by under 3 ms.
    EXPECT_NEAR(w[k].t_s, ijklmn[k].center_s, 0.003) << cmp::wave_names[k];
    EXPECT_NEAR(w[k].amplitude, ijklmn[k].height, 0.02) << cmp::wave_names[k];
    EXPECT_NEAR(w[k].t_from_J_s, w[k].t_s - w[1].t_s, 1e-12);
  }
}

TEST(Waves, AbsentWavesAreNotInvented) {
  // I, J, K only: L, M, N are absent, not ripples promoted to waves.
  std::vector<Bump> ijk(ijklmn.begin(), ijklmn.begin() + 3);
  auto x = bumps(ijk);
  for (std::size_t i = 400; i < n; ++i) x[i] += 0.01 * std::sin(0.2 * double(i));  // 1 % ripple
  const auto w = cmp::annotate_waves(x, dt);
  EXPECT_TRUE(w[0].present && w[1].present && w[2].present);
  EXPECT_FALSE(w[3].present);
  EXPECT_FALSE(w[4].present);
  EXPECT_FALSE(w[5].present);
  // A largest peak after systole (0.4 s) is not J.
  const auto late = cmp::annotate_waves(bumps({{0.6, 1.0, 0.02}}), dt);
  EXPECT_FALSE(late[1].present);
}

TEST(Json, ComparisonJsonHasExactlyTheDocumentedFields) {
  const auto sim = cycle_of(bumps(ijklmn));
  const cmp::Cycle measured{dt, starting_later(sim.fA_dyne, 50, 1.0), starting_later(sim.fV_g_cm_s, 50, 1.0),
                            starting_later(sim.fD_g_cm, 50, 1.0)};
  const auto c = cmp::compare(measured, sim);
  const auto j = nlohmann::json::parse(cmp::comparison_json(c));
  EXPECT_NEAR(j["shift_ms"].get<double>(), 50.0, 1e-9);
  for (const char* signal : {"fA", "fV", "fD"}) {
    ASSERT_TRUE(j.contains(signal));
    EXPECT_EQ(j[signal].size(), 3u);
    EXPECT_NEAR(j[signal]["correlation"].get<double>(), 1.0, 1e-12);
  }
  EXPECT_DOUBLE_EQ(j["waves"]["measured"]["J"]["t_ms"].get<double>(), 0.0);
  EXPECT_NEAR(j["waves"]["simulated"]["K"]["t_ms"].get<double>(), 80.0, 3.0);
  EXPECT_EQ(j.size(), 5u);
}
