// The circuit's equations, assembled from the netlist the way Modelica and
// svZeroDSolver do: one residual row per node (KCL) and per branch whose flow
// is an unknown (KVL), written as M(sigma) y' - A(sigma, a) y - b(sigma, a) = 0
// (Appendix A). Each element kind gives its own terms (elements/, one file
// per kind); this file adds them up and solves each valve configuration
// once (elements/registry.hpp says why that holds, and what a nonlinear
// element would need instead).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <vector>

#include "bcg/model/circuit.hpp"
#include "elements/element.hpp"

namespace bcg::model::detail {

/// The circuit with every element value evaluated.
struct CompiledCircuit {
  std::vector<CompiledNode> nodes;
  std::vector<CompiledBranch> branches;
  std::vector<std::size_t> chambers;       ///< node indices of the activations a_c, in order
  std::vector<double> activation_rates;    ///< q per activation
  std::vector<std::size_t> valves;         ///< branch indices
  std::size_t state_size = 0;              ///< nodes + branches whose flow is an unknown
  double period = 0, systole = 0, rise = 0, fall = 0, blood_density = 0;
  std::vector<double> initial_state;
};

/// Validates the parameters and evaluates every element.
CompiledCircuit compile(const Circuit& circuit, const Parameters& parameters);

/// Eq. (activ): a = (tanh(q (t_m - Ta)) - tanh(q (t_m - Tb))) / 2 for t_m < Ts, else 0.
double activation(double phase_s, double q, const CompiledCircuit& c);
/// a and da/dt at once (the same tanh), as the recorder needs them.
void activation_and_rate(double phase_s, double q, const CompiledCircuit& c, double& a, double& rate);
/// Bit i of open_valves: valve i conducts.
Assembly assemble(const CompiledCircuit& c, std::uint32_t open_valves);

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
