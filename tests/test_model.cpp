// The closed-loop model against the paper: Appendix A's M, A, b coded entry
// by entry, Table 2's ventricular figures, section IV-C's trends.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "bcg/error.hpp"
#include "bcg/model/circuit.hpp"
#include "bcg/model/simulate.hpp"
#include "equations.hpp"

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
    const auto ours = detail::residual(compiled, open, activations, y, yp);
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
    EXPECT_NEAR(detail::activation(detail::cycle_phase(t, 0.8), 2 * M_PI, compiled), table_activation(t, 2 * M_PI), 1e-15) << t;
  }
  // DESIGN: a(0) is about 0.26 and a(Ts-) about 0.63 because Tb > Ts.
  EXPECT_NEAR(table_activation(0.0, 2 * M_PI), 0.264, 1e-3);
  EXPECT_NEAR(table_activation(0.4 - 1e-12, 2 * M_PI), 0.63, 1e-2);
  // cycle_phase snaps multiples of Tc computed in floating point to 0.
  EXPECT_EQ(detail::cycle_phase(7 * 0.8, 0.8), 0.0);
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

}  // namespace
