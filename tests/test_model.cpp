// The closed-loop model against the paper: Appendix A's M, A, b coded entry
// by entry, Table 2's ventricular figures, section IV-C's trends.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "bcg/error.hpp"
#include "bcg/model/circuit.hpp"
#include "bcg/model/simulate.hpp"
#include "equations.hpp"
#include "test_model_residual.hpp"

namespace {

using namespace bcg::model;

// Appendix A, typed from the paper: M(Y) Y' - A(Y) Y - b(Y) for the state
// order Y = [VL, V2..V9, VR, V11..V15, Q3..Q9, Q12..Q15] (1-based below).
std::vector<double> appendix_residual(const Parameters& p, double aL, double aR, bool s12, bool s131,
                                      bool s910, bool s1011, const std::vector<double>& Y,
                                      const std::vector<double>& Yp) {
  auto P = [&](const char* name) { return p.get(name); };
  const double EL = P("ELD") + P("ELS") * aL, ER = P("ERD") + P("ERS") * aR;
  const double UL = P("ULO") * aL, UR = P("URO") * aR;
  const double RLt = P("RL") + P("R1") + P("R2a"), RRt = P("RR") + P("R11");
  const double Rcapt = P("R14b") + P("Rcap1") + P("Rcap2") + P("R15a"), Lcapt = P("Lcap") + P("L15");
  const double sa = s12, sm = s131, st = s910, sp = s1011;
  auto C = [&](int i) { return P(("C" + std::to_string(i)).c_str()); };
  auto g = [&](int i) { return P(("gamma" + std::to_string(i)).c_str()); };
  auto L = [&](int i) { return P(("L" + std::to_string(i)).c_str()); };
  auto Ra = [&](int i) { return P(("R" + std::to_string(i) + "a").c_str()); };
  auto Rb = [&](int i) { return P(("R" + std::to_string(i) + "b").c_str()); };
  std::vector<std::vector<double>> M(27, std::vector<double>(27, 0.0)), A = M;
  std::vector<double> b(27, 0.0);
  M[1][1] = 1;
  M[1][2] = -g(2) / RLt * sa;
  M[2][2] = 1 + g(2) / RLt * sa;
  for (int i = 3; i <= 15; ++i) M[i][i] = 1;
  for (int i = 16; i <= 19; ++i) {
    const int j = i - 14;
    M[i][j] = g(j);
    M[i][j + 1] = -g(j + 1);
    M[i][i] = -L(j + 1);
  }
  M[20][6] = g(6);
  M[20][20] = -L(7);
  for (int i = 21; i <= 22; ++i) M[i][i] = -L(i - 13);
  for (int i = 23; i <= 24; ++i) M[i][i] = -L(i - 11);
  M[25][3] = g(3);
  M[25][14] = -g(14);
  M[25][25] = -L(14);
  M[26][14] = g(14);
  M[26][26] = -Lcapt;

  A[1][1] = -EL * (sm / P("R13b") + sa / RLt);
  A[1][2] = sa / (RLt * C(2));
  A[1][13] = sm / (P("R13b") * C(13));
  A[2][1] = EL * sa / RLt;
  A[2][2] = -sa / (RLt * C(2));
  A[2][16] = -1;
  A[3][16] = 1;
  A[3][17] = -1;
  A[3][25] = -1;
  for (int i = 4; i <= 8; ++i) {
    const int j = i + 13;
    A[i][j] = 1;
    A[i][j + 1] = -1;
  }
  A[9][9] = -1 / C(9) * (st / P("R10") + 1 / P("R15b"));
  A[9][10] = ER / P("R10") * st;
  A[9][15] = 1 / (P("R15b") * C(15));
  A[9][22] = 1;
  A[10][9] = st / (P("R10") * C(9));
  A[10][10] = -ER * (st / P("R10") + sp / RRt);
  A[10][11] = sp / (RRt * C(11));
  A[11][10] = ER * sp / RRt;
  A[11][11] = -sp / (RRt * C(11));
  A[11][23] = -1;
  A[12][23] = 1;
  A[12][24] = -1;
  A[13][1] = EL * sm / P("R13b");
  A[13][13] = -sm / (P("R13b") * C(13));
  A[13][24] = 1;
  A[14][25] = 1;
  A[14][26] = -1;
  A[15][9] = 1 / (P("R15b") * C(9));
  A[15][15] = -1 / (P("R15b") * C(15));
  A[15][26] = 1;
  for (int i = 16; i <= 19; ++i) {
    const int j = i - 14;
    A[i][j] = -1 / C(j);
    A[i][j + 1] = 1 / C(j + 1);
    A[i][i] = Rb(j) + Ra(j + 1);
  }
  A[20][6] = -1 / C(6);
  A[20][7] = 1 / C(7);
  A[20][20] = P("R7") + Rb(6);
  for (int i = 21; i <= 22; ++i) {
    const int j = i - 14;
    A[i][j] = -1 / C(j);
    A[i][j + 1] = 1 / C(j + 1);
    A[i][i] = P(("R" + std::to_string(j + 1)).c_str());
  }
  A[23][11] = -1 / C(11);
  A[23][12] = 1 / C(12);
  A[23][23] = P("R12");
  A[24][12] = -1 / C(12);
  A[24][13] = 1 / C(13);
  A[24][24] = P("R13a");
  A[25][3] = -1 / C(3);
  A[25][14] = 1 / C(14);
  A[25][25] = P("R14a");
  A[26][14] = -1 / C(14);
  A[26][15] = 1 / C(15);
  A[26][26] = Rcapt;

  b[1] = -UL * (sm / P("R13b") + sa / RLt);
  b[2] = UL / RLt * sa;
  b[9] = UR / P("R10") * st;
  b[10] = -UR * (st / P("R10") + sp / RRt);
  b[11] = UR / RRt * sp;
  b[13] = UL / P("R13b") * sm;

  std::vector<double> r(26);
  for (int i = 1; i <= 26; ++i) {
    double sum = -b[i];
    for (int j = 1; j <= 26; ++j) sum += M[i][j] * Yp[j - 1] - A[i][j] * Y[j - 1];
    r[i - 1] = sum;
  }
  return r;
}

double table_activation(double t, double q) {
  // Eq. (activ) with Table 3's timing, typed independently of the model.
  const double tm = std::fmod(t, 0.8);
  if (tm >= 0.4) return 0.0;
  return (std::tanh(q * (tm - 0.08)) - std::tanh(q * (tm - 0.45))) / 2;
}

TEST(ModelResidual, NetlistEqualsAppendixAtRandomStates) {
  std::mt19937 rng(20190501);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Circuit& circuit = default_circuit();
  ASSERT_EQ(circuit.nodes.size(), 15u);
  for (int trial = 0; trial < 500; ++trial) {
    // Perturb every parameter so that equal defaults (R1 = R10 = R11 = R13b) cannot hide a swap.
    Parameters p = circuit.parameters;
    for (auto& item : p.items)
      if (item.name != "Tc" && item.name != "Ts" && item.name != "Ta" && item.name != "Tb")
        item.value *= 0.5 + 1.5 * unit(rng);
    const auto compiled = detail::compile(circuit, p);
    ASSERT_EQ(compiled.state_size, 26u);
    std::vector<double> y(26), yp(26);
    for (int i = 0; i < 15; ++i) y[i] = 200 * unit(rng);
    for (int i = 15; i < 26; ++i) y[i] = 400 * unit(rng) - 100;
    for (auto& v : yp) v = 2000 * unit(rng) - 1000;
    const double t = 6.4 * unit(rng);
    const double aL = table_activation(t, p.get("qL")), aR = table_activation(t, p.get("qR"));
    const std::uint32_t open = static_cast<std::uint32_t>(trial % 16);  // valves: mitral, aortic, tricuspid, pulmonary
    const std::vector<double> activations{aL, aR};
    const auto ours = bcg::test::assembled_residual(compiled, open, activations, y, yp);
    const auto paper = appendix_residual(p, aL, aR, open & 2, open & 1, open & 4, open & 8, y, yp);
    for (int i = 0; i < 26; ++i) {
      const double scale = 1.0 + std::abs(paper[i]);
      EXPECT_NEAR(ours[i], paper[i], 1e-12 * scale) << "row " << i + 1 << " trial " << trial;
    }
  }
}

TEST(ModelResidual, ActivationMatchesEquation) {
  const auto compiled = detail::compile(default_circuit(), default_circuit().parameters);
  for (double t : {0.0, 0.05, 0.2, 0.3999, 0.4, 0.6, 0.7999}) {
    EXPECT_NEAR(detail::activation(t, 2 * M_PI, compiled), table_activation(t, 2 * M_PI), 1e-15) << t;
  }
  // DESIGN: a(0) is about 0.26 and a(Ts-) about 0.63 because Tb > Ts.
  EXPECT_NEAR(table_activation(0.0, 2 * M_PI), 0.264, 1e-3);
  EXPECT_NEAR(table_activation(0.4 - 1e-12, 2 * M_PI), 0.63, 1e-2);
}

const Simulation& baseline() {
  static const Simulation sim = simulate(default_circuit(), default_circuit().parameters);
  return sim;
}

// Table 2 of the paper (closed-loop model column).
TEST(ModelTable2, VentricularFunctionWithinTwoPercent) {
  const Metrics& m = baseline().metrics;
  auto near = [](double ours, double paper, const char* what) {
    EXPECT_NEAR(ours, paper, 0.02 * paper) << what;
  };
  near(m.left.EDV, 155.6, "LV EDV");
  near(m.left.ESV, 67.3, "LV ESV");
  near(m.left.SV, 88.2, "LV SV");
  near(m.left.CO, 6.6, "LV CO");
  near(m.left.EF, 56.7, "LV EF");
  near(m.right.EDV, 157.7, "RV EDV");
  near(m.right.ESV, 68.8, "RV ESV");
  near(m.right.SV, 88.8, "RV SV");
  near(m.right.CO, 6.6, "RV CO");
  near(m.right.EF, 56.3, "RV EF");
  EXPECT_EQ(m.cycles, 8);
}


// Table 5 read as pressures (capacitor nodes) and volumes (ventricles), with
// Table 3's capacitances: the total blood volume the circuit must conserve.
TEST(ModelConservation, TotalVolumeIsTable5sAndStaysConstant) {
  const double total = 71.27 + 0.13853688 * 73.5486 + 0.12078980 * 71.9746 + 0.21968142 * 71.9983 +
                       0.17355893 * 71.9327 + 0.02062154 * 72.2213 + 0.8 * 80.9077 + 1.46 * 70.537 +
                       20.0 * 3.3268 + 3.1638 + 0.09 * 13.4160 + 2.67 * 13.3920 + 46.7 * 11.2950 +
                       0.03790125 * 70.9869 + 0.688 * 3.3268;
  const Simulation& sim = baseline();
  for (std::size_t i = 0; i < sim.time_s.size(); i += 97) {
    double sum = 0;
    for (const auto& v : sim.volume_ml) sum += v[i];
    EXPECT_NEAR(sum, total, 1e-9 * total) << "t = " << sim.time_s[i];
  }
  EXPECT_LT(sim.metrics.volume_drift, 1e-6);
  EXPECT_NEAR(sim.time_s.back(), 6.4, 1e-12);
  EXPECT_EQ(sim.samples_per_cycle, 800u);
}

// dV/dt of each node is its inflow minus outflow: f_V rebuilt from the flows.
TEST(ModelBcg, ExactVelocityEqualsFlowBalanceAndDifferences) {
  const Circuit& circuit = default_circuit();
  const Simulation& sim = baseline();
  const auto range = sim.last_cycle();
  double peak = 0;
  for (std::size_t i = range.first; i < range.first + range.count; ++i) {
    double fv = 0;
    for (std::size_t k = 0; k < circuit.nodes.size(); ++k) {
      if (!circuit.nodes[k].in_bcg) continue;
      double dv = 0;
      for (std::size_t b = 0; b < circuit.branches.size(); ++b) {
        if (circuit.branches[b].to == k) dv += sim.flow_ml_s[b][i];
        if (circuit.branches[b].from == k) dv -= sim.flow_ml_s[b][i];
      }
      fv += 1.05 * circuit.nodes[k].y_cm * dv;
    }
    EXPECT_NEAR(sim.fV_exact_g_cm_s[i], fv, 1e-9 * (1 + std::abs(fv)));
    peak = std::max(peak, std::abs(fv));
  }
  // f_D = rho_b sum y_i V_i over the nine compartments of Table 1.
  const std::size_t i = range.first + 123;
  const std::vector<std::pair<std::size_t, double>> nine{{0, 0.5}, {1, -2}, {2, -7}, {3, 20}, {4, 35},
                                                         {5, 45}, {9, 0.5}, {10, -5}, {13, -10}};
  double fd = 0;
  for (const auto& [node, y] : nine) fd += 1.05 * y * sim.volume_ml[node][i];
  EXPECT_NEAR(sim.fD_g_cm[i], fd, 1e-9 * std::abs(fd));
  // Central differences agree with the exact derivative to O(dt^2) away from
  // the activation jumps (phase 0 and Ts), where f_D has a kink.
  for (std::size_t r = 5; r + 3 < range.count; ++r) {
    if (r > 395 && r < 405) continue;
    const std::size_t j = range.first + r;
    EXPECT_NEAR(sim.fV_g_cm_s[j], sim.fV_exact_g_cm_s[j], 2e-3 * peak) << "t = " << sim.time_s[j];
  }
  double rms = 0, diff = 0;
  for (std::size_t r = 5; r + 5 < range.count; ++r) {
    if (r > 395 && r < 405) continue;
    const std::size_t j = range.first + r;
    rms += sim.fA_exact_dyne[j] * sim.fA_exact_dyne[j];
    diff += std::pow(sim.fA_dyne[j] - sim.fA_exact_dyne[j], 2);
  }
  EXPECT_LT(std::sqrt(diff / rms), 0.05);
}

TEST(ModelSolver, TighterToleranceGivesTheSameResult) {
  SimulationConfig tight;
  tight.rtol = 1e-8;
  const Metrics a = baseline().metrics;
  const Metrics b = simulate(default_circuit(), default_circuit().parameters, tight).metrics;
  for (auto [x, y] : {std::pair{a.left.EDV, b.left.EDV}, {a.left.ESV, b.left.ESV}, {a.right.EDV, b.right.EDV},
                      {a.right.ESV, b.right.ESV}, {a.aortic_systolic, b.aortic_systolic},
                      {a.aortic_diastolic, b.aortic_diastolic}, {a.left.EDP, b.left.EDP}})
    EXPECT_NEAR(x, y, 1e-3 * std::abs(y));
}

// The default absolute tolerance (rtol x 10 ml or ml/s) must keep the run as
// accurate as rtol 1e-6 alone makes it: against a run at rtol 1e-10 (atol
// 1e-12), the last cycle's volumes and pressures agree to 2e-5 of their
// peaks, and f_A, the most sensitive, to 1e-4 of its peak. Ten times looser
// an absolute tolerance misses the f_A bound.
TEST(ModelSolver, DefaultAbsoluteToleranceKeepsTheLastCycleAccurate) {
  SimulationConfig reference_config;
  reference_config.rtol = 1e-10;
  reference_config.atol = 1e-12;
  reference_config.keep_only_last_cycle = true;
  const Simulation reference = simulate(default_circuit(), default_circuit().parameters, reference_config);
  auto worst_error = [&](const Simulation& sim, auto series) {
    const auto a = sim.last_cycle(), b = reference.last_cycle();
    EXPECT_EQ(a.count, b.count);
    double error = 0, peak = 0;
    for (std::size_t i = 0; i < a.count; ++i) {
      error = std::max(error, std::abs(series(sim)[a.first + i] - series(reference)[b.first + i]));
      peak = std::max(peak, std::abs(series(reference)[b.first + i]));
    }
    return error / peak;
  };
  SimulationConfig defaults, looser;
  defaults.keep_only_last_cycle = looser.keep_only_last_cycle = true;
  looser.atol = 10 * defaults.rtol * SimulationConfig::nominal_magnitude;
  const Simulation sim = simulate(default_circuit(), default_circuit().parameters, defaults);
  const Simulation loose = simulate(default_circuit(), default_circuit().parameters, looser);
  for (std::size_t k = 0; k < sim.volume_ml.size(); ++k) {
    EXPECT_LT(worst_error(sim, [k](const Simulation& s) -> const std::vector<double>& { return s.volume_ml[k]; }), 2e-5)
        << sim.node_names[k];
    EXPECT_LT(worst_error(sim, [k](const Simulation& s) -> const std::vector<double>& { return s.pressure_mmHg[k]; }), 2e-5)
        << sim.node_names[k];
  }
  auto fA = [](const Simulation& s) -> const std::vector<double>& { return s.fA_exact_dyne; };
  auto fA_differences = [](const Simulation& s) -> const std::vector<double>& { return s.fA_dyne; };
  EXPECT_LT(worst_error(sim, fA), 1e-4);
  EXPECT_LT(worst_error(sim, fA_differences), 1e-4);
  EXPECT_GT(worst_error(loose, fA_differences), 1e-4);
}

TEST(ModelSolver, SteadyRunIsPeriodic) {
  SimulationConfig config;
  config.steady = true;
  const Simulation sim = simulate(default_circuit(), default_circuit().parameters, config);
  EXPECT_GE(sim.metrics.cycles, 2);
  const std::size_t end = sim.time_s.size() - 1, start = end - sim.samples_per_cycle;
  for (std::size_t k = 0; k < sim.volume_ml.size(); ++k)
    EXPECT_NEAR(sim.volume_ml[k][end], sim.volume_ml[k][start], 1e-4 * sim.volume_ml[k][end]) << sim.node_names[k];
  EXPECT_EQ(sim.time_s.size(), static_cast<std::size_t>(sim.metrics.cycles) * 800 + 1);
}

// A study keeps only the last cycle: its samples, derivatives and metrics must
// be those of the full record's last cycle, bit for bit.
void expect_last_cycle_equal(const Simulation& full, const Simulation& last) {
  const auto a = full.last_cycle(), b = last.last_cycle();
  ASSERT_EQ(a.count, b.count);
  EXPECT_EQ(b.first, 2u);  // two samples before it, for the central differences
  EXPECT_EQ(last.time_s.size(), b.first + b.count + 1);
  auto same = [&](const std::vector<double>& x, const std::vector<double>& y, const char* what) {
    for (std::size_t i = 0; i <= a.count; ++i) ASSERT_EQ(x[a.first + i], y[b.first + i]) << what << " sample " << i;
  };
  same(full.time_s, last.time_s, "t");
  for (std::size_t k = 0; k < full.volume_ml.size(); ++k) {
    same(full.volume_ml[k], last.volume_ml[k], "V");
    same(full.pressure_mmHg[k], last.pressure_mmHg[k], "P");
  }
  for (std::size_t b2 = 0; b2 < full.flow_ml_s.size(); ++b2) same(full.flow_ml_s[b2], last.flow_ml_s[b2], "Q");
  same(full.fD_g_cm, last.fD_g_cm, "fD");
  same(full.fV_g_cm_s, last.fV_g_cm_s, "fV");
  same(full.fA_dyne, last.fA_dyne, "fA");
  same(full.fA_exact_dyne, last.fA_exact_dyne, "fA exact");
  EXPECT_EQ(full.metrics.left.SV, last.metrics.left.SV);
  EXPECT_EQ(full.metrics.right.EDP, last.metrics.right.EDP);
  EXPECT_EQ(full.metrics.aortic_mean, last.metrics.aortic_mean);
  EXPECT_EQ(full.metrics.cycles, last.metrics.cycles);
}

TEST(ModelSolver, KeepingOnlyTheLastCycleKeepsItsNumbers) {
  for (bool steady : {false, true}) {
    SimulationConfig config;
    config.steady = steady;
    config.cycles = 5;
    const Simulation full = simulate(default_circuit(), default_circuit().parameters, config);
    config.keep_only_last_cycle = true;
    const Simulation last = simulate(default_circuit(), default_circuit().parameters, config);
    SCOPED_TRACE(steady ? "steady" : "5 cycles");
    expect_last_cycle_equal(full, last);
  }
}

// Physiological aortic pressure (the paper's Fig. 2 ascending aorta, about 130/73 mmHg).
TEST(ModelPressure, AorticPressureIsPhysiological) {
  const Metrics& m = baseline().metrics;
  EXPECT_NEAR(m.aortic_systolic, 130, 6);
  EXPECT_NEAR(m.aortic_diastolic, 73, 5);
  EXPECT_GT(m.aortic_mean, m.aortic_diastolic);
  EXPECT_LT(m.aortic_mean, m.aortic_systolic);
}

// Section IV-C, Figs. 8 and 9.
TEST(ModelHeartFailure, TrendsOfSectionIVC) {
  const Circuit& circuit = default_circuit();
  Parameters hfref = circuit.parameters, hfpef = circuit.parameters;
  apply_preset(hfref, "hfref:75");
  apply_preset(hfpef, "hfpef:75");
  EXPECT_NEAR(hfref.get("qL"), 0.25 * 2 * M_PI, 1e-12);
  EXPECT_NEAR(hfpef.get("ELD"), 0.07, 1e-12);
  const Metrics base = baseline().metrics;
  for (const auto* p : {&hfref, &hfpef}) {
    const Metrics m = simulate(circuit, *p).metrics;
    EXPECT_LT(m.left.CO, base.left.CO);
    EXPECT_LT(m.left.SV, base.left.SV);
    EXPECT_GT(m.left.EDP, base.left.EDP);
    EXPECT_GT(m.pulmonary_artery_EDP, base.pulmonary_artery_EDP);
    if (p == &hfref) EXPECT_LT(m.left.EF, base.left.EF - 15);
    else EXPECT_NEAR(m.left.EF, base.left.EF, 5);
  }
}

TEST(ModelInput, BadParametersNameTheParameter) {
  const Circuit& circuit = default_circuit();
  auto message = [&](const char* name, double value) {
    Parameters p = circuit.parameters;
    try {
      p.set(name, value);
      simulate(circuit, p);
    } catch (const bcg::Error& e) {
      EXPECT_EQ(e.kind(), bcg::ErrorKind::bad_data);
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("R1", -1).find("R1"), std::string::npos);
  EXPECT_NE(message("C7", 0).find("C7"), std::string::npos);
  EXPECT_NE(message("L9", -0.1).find("L9"), std::string::npos);
  EXPECT_NE(message("Tc", 0).find("Tc"), std::string::npos);
  EXPECT_NE(message("Ts", 0.8).find("Ts < Tc"), std::string::npos);
  EXPECT_NE(message("Ta", 0.5).find("Ta < Tb"), std::string::npos);
  EXPECT_NE(message("gamma3", -1).find("gamma3"), std::string::npos);
  EXPECT_NE(message("ELD", std::nan("")).find("finite"), std::string::npos);
  Parameters p = circuit.parameters;
  EXPECT_THROW(p.set_from_text("nonsense=1"), bcg::Error);
  EXPECT_THROW(p.set_from_text("qL=fast"), bcg::Error);
  EXPECT_THROW(p.set_from_text("qL"), bcg::Error);
  EXPECT_THROW(apply_preset(p, "hfref:100"), bcg::Error);
  EXPECT_THROW(apply_preset(p, "hfmref:10"), bcg::Error);
  p.set_from_text("qL=4.712");
  EXPECT_EQ(p.get("qL"), 4.712);
}

TEST(ModelInput, SolverFailureNamesTimeAndCvodeMessage) {
  SimulationConfig config;
  config.rtol = 1e-300;  // beyond double precision: CVODE refuses at the first step
  config.atol = 1e-300;
  try {
    simulate(default_circuit(), default_circuit().parameters, config);
    FAIL() << "no error";
  } catch (const bcg::Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("t = "), std::string::npos) << what;
    EXPECT_NE(what.find("CVODE"), std::string::npos) << what;
  }
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(ModelNetlist, ErrorsNameFileLineAndKey) {
  const std::string text(default_circuit_text());
  auto error = [](const std::string& toml) {
    try {
      parse_circuit(toml, "mine.toml");
    } catch (const bcg::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string bad_node = error(replaced(text, "to = \"aortic_arch\"", "to = \"aortic_ark\""));
  EXPECT_NE(bad_node.find("mine.toml:"), std::string::npos) << bad_node;
  EXPECT_NE(bad_node.find("aortic_ark"), std::string::npos) << bad_node;
  const std::string bad_term = error(replaced(text, "resistance = \"RL + R1 + R2a\"", "resistance = \"RL + R1 + R2x\""));
  EXPECT_NE(bad_term.find("R2x"), std::string::npos) << bad_term;
  EXPECT_NE(error(replaced(text, "kind = \"valve\"", "kind = \"diode\"")).find("diode"), std::string::npos);
  EXPECT_NE(error(replaced(text, "inductance = \"L3\"", "inductanse = \"L3\"")).find("inductanse"), std::string::npos);
  EXPECT_NE(error(replaced(text, "C9 = { value = 20.0", "C9 = { value = -20.0")).find("C9"), std::string::npos);
  EXPECT_NE(error("[parameters\n").find("mine.toml:1"), std::string::npos);
}

// A vessel added in a few lines: a compliant side branch off the thoracic aorta
// that drains into the veins. It must run, conserve volume and take up blood.
TEST(ModelNetlist, AddingAVesselIsAFewLinesOfToml) {
  std::string text(default_circuit_text());
  text = replaced(text, "rho_b = {", "Carm = { value = 0.05, unit = \"ml/mmHg\", meaning = \"arm arteries\" }\n"
                                     "Rarm = { value = 8.0, unit = \"mmHg s/ml\", meaning = \"arm resistance\" }\nrho_b = {");
  text += "\n[[nodes]]\nname = \"arm\"\nkind = \"capacitor\"\ncapacitance = \"Carm\"\ninitial_pressure_mmHg = 70.0\n"
          "[[branches]]\nname = \"thoracic_arm\"\nkind = \"resistor\"\nfrom = \"thoracic_aorta\"\nto = \"arm\"\nresistance = \"Rarm\"\n"
          "[[branches]]\nname = \"arm_veins\"\nkind = \"resistor\"\nfrom = \"arm\"\nto = \"veins\"\nresistance = \"Rarm\"\n";
  const Circuit circuit = parse_circuit(text, "with_arm.toml");
  ASSERT_EQ(circuit.nodes.size(), 16u);
  const Simulation sim = simulate(circuit, circuit.parameters);
  EXPECT_LT(sim.metrics.volume_drift, 1e-6);
  const auto& arm = sim.volume_ml[15];
  // Mean arm pressure sits between the thoracic aorta's and the veins' (a resistive divider).
  const auto range = sim.last_cycle();
  double p_arm = 0, p_aorta = 0, p_veins = 0;
  for (std::size_t i = range.first; i < range.first + range.count; ++i) {
    p_arm += arm[i] / 0.05;
    p_aorta += sim.pressure_mmHg[3][i];
    p_veins += sim.pressure_mmHg[8][i];
  }
  EXPECT_LT(p_arm, p_aorta);
  EXPECT_GT(p_arm, p_veins);
  EXPECT_NEAR(p_arm, 0.5 * (p_aorta + p_veins), 0.05 * p_arm);
}

}  // namespace
