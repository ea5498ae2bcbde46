// The circuit's equations, assembled from the netlist the way Modelica and
// svZeroDSolver do: one residual row per node (KCL) and per inductor branch
// (KVL), written as M(sigma) y' - A(sigma, a) y - b(sigma, a) = 0 (Appendix A):
//
//   pressure  chamber       P = (ED + ES a(t)) V + U0 a(t)
//             capacitor     P = V / C
//             viscoelastic  P = V / C + gamma dV/dt
//   flow      resistor      Q = (P_from - P_to) / R
//             valve         Q = sigma (P_from - P_to) / R, sigma = 1 open, 0 shut
//   node k    dV_k/dt - sum Q_in + sum Q_out = 0
//   inductor  P_from - P_to - R Q - L dQ/dt = 0
//
// With the valve states fixed the system is linear in y and y', so each valve
// configuration ("mode") is solved once for y' = G y + h and cached.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <vector>

#include "bcg/model/circuit.hpp"

namespace bcg::model::detail {

/// The circuit with every element value evaluated.
struct CompiledCircuit {
  struct NodeValues {
    double elastic = 0;         ///< 1/C, or ED for a chamber
    double elastic_active = 0;  ///< ES (multiplies a(t))
    double viscous = 0;         ///< gamma
    double source_active = 0;   ///< U0 (multiplies a(t))
    int chamber = -1;           ///< index into chambers, -1 for capacitors
    double y_cm = 0;
    bool in_bcg = false;
  };
  struct BranchValues {
    BranchKind kind = BranchKind::resistor;
    std::size_t from = 0, to = 0;
    double resistance = 0, inductance = 0;
    int state = -1;             ///< index of its flow in y (inductors)
    int valve = -1;             ///< index into valves (valves)
  };
  std::vector<NodeValues> nodes;
  std::vector<BranchValues> branches;
  std::vector<std::size_t> chambers;       ///< node indices
  std::vector<double> activation_rates;    ///< q per chamber
  std::vector<std::size_t> valves;         ///< branch indices
  std::size_t state_size = 0;              ///< nodes + inductor branches
  double period = 0, systole = 0, rise = 0, fall = 0, blood_density = 0;
  std::vector<double> initial_state;
};

/// Validates the parameters and evaluates every element.
CompiledCircuit compile(const Circuit& circuit, const Parameters& parameters);

/// Eq. (activ): a = (tanh(q (t_m - Ta)) - tanh(q (t_m - Tb))) / 2 for t_m < Ts, else 0.
double activation(double phase_s, double q, const CompiledCircuit& c);
/// a and da/dt at once (the same tanh), as the recorder needs them.
void activation_and_rate(double phase_s, double q, const CompiledCircuit& c, double& a, double& rate);
/// t mod Tc, snapped to 0 within rounding of a cycle boundary.
double cycle_phase(double t, double period);

/// One entry of M, A or b; `chamber` >= 0 means "times a_chamber(t)".
struct Term {
  std::size_t row = 0, col = 0;
  double value = 0;
  int chamber = -1;
};
struct Assembly {
  std::vector<Term> M, A, b;  // b uses row only
};
/// Bit i of open_valves: valve i conducts.
Assembly assemble(const CompiledCircuit& c, std::uint32_t open_valves);

/// M y' - A y - b, with a_c the chambers' activations.
std::vector<double> residual(const CompiledCircuit& c, std::uint32_t open_valves,
                             std::span<const double> activations, std::span<const double> y,
                             std::span<const double> yp);

/// y' = (G0 + sum_c a_c G_c) y + sum_c a_c h_c for one valve configuration,
/// and each valve's drive P_from - P_to = (D0 + sum_c a_c D_c) y + sum_c a_c d_c
/// (the root functions). Sparse: G0 has about three entries per row.
struct ModeSystem {
  struct Entry { std::uint32_t row, col; double value; };
  /// A sparse matrix by rows: row i is entries [row_start[i], row_start[i + 1]).
  struct Rows {
    std::vector<std::uint32_t> row_start, columns;
    std::vector<double> values;
    /// out = M x (out has one element per row).
    void multiply(const double* x, double* out) const;
  };
  std::size_t size = 0;                     ///< state size
  Rows G0;
  std::vector<std::vector<Entry>> G;        ///< per chamber
  std::vector<std::vector<Entry>> h;        ///< per chamber, non-zeros (col = 0)
  Rows D0;                                  ///< one row per valve
  std::vector<std::vector<Entry>> D, d;     ///< per chamber (d: col = 0)
  void derivative(std::span<const double> activations, const double* y, double* yp) const;
  /// d(y')/dt at fixed y: sum_c (da_c/dt) (G_c y + h_c).
  void time_derivative(std::span<const double> activation_rates, const double* y, double* out) const;
  /// Jacobian into a column-major dense n x n array (zeroed first).
  void jacobian(std::span<const double> activations, double* column_major, std::size_t n) const;
  /// Every valve's drive P_from - P_to at y (positive: it would conduct).
  void valve_drives(std::span<const double> activations, const double* y, double* out) const;
};

/// Solves each valve configuration once, on first use.
class ModeCache {
 public:
  explicit ModeCache(const CompiledCircuit& c) : circuit_(c) {}
  const ModeSystem& get(std::uint32_t open_valves);

 private:
  const CompiledCircuit& circuit_;
  std::map<std::uint32_t, std::unique_ptr<ModeSystem>> modes_;
};

/// Pressure of every node given y, y' and the activations.
void pressures(const CompiledCircuit& c, std::span<const double> activations, const double* y,
               const double* yp, double* out);
/// Flow of every branch (valves by their state in open_valves).
void flows(const CompiledCircuit& c, std::uint32_t open_valves, const double* y,
           const double* pressure, double* out);

}  // namespace bcg::model::detail
