#include "equations.hpp"

#include <cmath>

#include <Eigen/Dense>

#include "bcg/error.hpp"

namespace bcg::model::detail {

CompiledCircuit compile(const Circuit& circuit, const Parameters& parameters) {
  circuit.validate(parameters);
  CompiledCircuit c;
  c.period = circuit.period.evaluate(parameters);
  c.systole = circuit.systole.evaluate(parameters);
  c.rise = circuit.rise.evaluate(parameters);
  c.fall = circuit.fall.evaluate(parameters);
  c.blood_density = circuit.blood_density.evaluate(parameters);
  for (const auto& node : circuit.nodes) {
    CompiledCircuit::NodeValues v;
    v.in_bcg = node.in_bcg;
    v.y_cm = node.y_cm;
    double initial_volume = node.initial_value;
    if (node.kind == NodeKind::chamber) {
      v.elastic = node.diastolic_elastance.evaluate(parameters);
      v.elastic_active = node.systolic_elastance.evaluate(parameters);
      v.source_active = node.source.evaluate(parameters);
      v.chamber = static_cast<int>(c.chambers.size());
      c.chambers.push_back(c.nodes.size());
      c.activation_rates.push_back(node.activation_rate.evaluate(parameters));
    } else {
      const double capacitance = node.capacitance.evaluate(parameters);
      v.elastic = 1.0 / capacitance;
      if (node.kind == NodeKind::viscoelastic) v.viscous = node.viscosity.evaluate(parameters);
      // Table 5 lists capacitor nodes as pressures: V = C P.
      if (!node.initial_is_volume) initial_volume = capacitance * node.initial_value;
    }
    c.initial_state.push_back(initial_volume);
    c.nodes.push_back(v);
  }
  std::size_t state = c.nodes.size();
  for (const auto& branch : circuit.branches) {
    CompiledCircuit::BranchValues v;
    v.kind = branch.kind;
    v.from = branch.from;
    v.to = branch.to;
    v.resistance = branch.resistance.evaluate(parameters);
    if (branch.kind == BranchKind::inductor) {
      v.inductance = branch.inductance.evaluate(parameters);
      v.state = static_cast<int>(state++);
      c.initial_state.push_back(branch.initial_flow_ml_s);
    }
    if (branch.kind == BranchKind::valve) {
      v.valve = static_cast<int>(c.valves.size());
      c.valves.push_back(c.branches.size());
    }
    c.branches.push_back(v);
  }
  c.state_size = state;
  return c;
}

double cycle_phase(double t, double period) {
  double phase = std::fmod(t, period);
  if (phase < 0) phase += period;
  const double rounding = 1e-12 * std::max(1.0, std::abs(t));
  if (phase <= rounding || period - phase <= rounding) phase = 0.0;
  return phase;
}

double activation(double phase_s, double q, const CompiledCircuit& c) {
  if (phase_s >= c.systole) return 0.0;
  return 0.5 * (std::tanh(q * (phase_s - c.rise)) - std::tanh(q * (phase_s - c.fall)));
}

void activation_and_rate(double phase_s, double q, const CompiledCircuit& c, double& a, double& rate) {
  if (phase_s >= c.systole) {
    a = rate = 0.0;
    return;
  }
  const double ta = std::tanh(q * (phase_s - c.rise));
  const double tb = std::tanh(q * (phase_s - c.fall));
  a = 0.5 * (ta - tb);
  rate = 0.5 * q * ((1.0 - ta * ta) - (1.0 - tb * tb));
}

namespace {

bool conducts(const CompiledCircuit::BranchValues& b, std::uint32_t open_valves) {
  if (b.kind != BranchKind::valve) return true;
  return (open_valves >> b.valve) & 1u;
}

// Adds weight x P_node to residual row `row`.
void add_pressure(Assembly& s, const CompiledCircuit& c, std::size_t row, double weight,
                  std::size_t node) {
  const auto& n = c.nodes[node];
  if (n.viscous != 0.0) s.M.push_back({row, node, weight * n.viscous, -1});
  s.A.push_back({row, node, -weight * n.elastic, -1});
  if (n.chamber >= 0) {
    s.A.push_back({row, node, -weight * n.elastic_active, n.chamber});
    s.b.push_back({row, 0, -weight * n.source_active, n.chamber});
  }
}

}  // namespace

Assembly assemble(const CompiledCircuit& c, std::uint32_t open_valves) {
  Assembly s;
  for (std::size_t k = 0; k < c.nodes.size(); ++k) s.M.push_back({k, k, 1.0, -1});
  for (const auto& b : c.branches) {
    // Node rows (KCL): + outflow, - inflow.
    for (const auto& [node, sign] : {std::pair{b.from, 1.0}, std::pair{b.to, -1.0}}) {
      if (b.kind == BranchKind::inductor) {
        s.A.push_back({node, static_cast<std::size_t>(b.state), -sign, -1});
      } else if (conducts(b, open_valves)) {
        add_pressure(s, c, node, sign / b.resistance, b.from);
        add_pressure(s, c, node, -sign / b.resistance, b.to);
      }
    }
    // Inductor row (KVL): P_from - P_to - R Q - L dQ/dt.
    if (b.kind == BranchKind::inductor) {
      const auto row = static_cast<std::size_t>(b.state);
      add_pressure(s, c, row, 1.0, b.from);
      add_pressure(s, c, row, -1.0, b.to);
      s.A.push_back({row, row, b.resistance, -1});
      s.M.push_back({row, row, -b.inductance, -1});
    }
  }
  return s;
}

std::vector<double> residual(const CompiledCircuit& c, std::uint32_t open_valves,
                             std::span<const double> activations, std::span<const double> y,
                             std::span<const double> yp) {
  const Assembly s = assemble(c, open_valves);
  std::vector<double> r(c.state_size, 0.0);
  auto scale = [&](int chamber) { return chamber < 0 ? 1.0 : activations[chamber]; };
  for (const auto& t : s.M) r[t.row] += t.value * yp[t.col];
  for (const auto& t : s.A) r[t.row] -= scale(t.chamber) * t.value * y[t.col];
  for (const auto& t : s.b) r[t.row] -= scale(t.chamber) * t.value;
  return r;
}

// Rows of about three entries: GCC's in-order vectorised sum costs more than
// it saves there.
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("no-tree-vectorize")))
#endif
void ModeSystem::Rows::multiply(const double* x, double* out) const {
  for (std::size_t i = 0; i + 1 < row_start.size(); ++i) {
    double sum = 0.0;
    for (std::uint32_t k = row_start[i]; k < row_start[i + 1]; ++k) sum += values[k] * x[columns[k]];
    out[i] = sum;
  }
}

namespace {

// out += a (M x) for the entries of M; out += a v for a vector's non-zeros (x = nullptr).
void add_scaled(const std::vector<ModeSystem::Entry>& entries, double a, const double* x, double* out) {
  for (const auto& e : entries) out[e.row] += a * (x ? e.value * x[e.col] : e.value);
}

// out += sum_c a_c (M_c x + v_c): the activation terms of y', of d(y')/dt
// (with da/dt for a) and of the valve drives.
void add_activation_terms(const std::vector<std::vector<ModeSystem::Entry>>& M,
                          const std::vector<std::vector<ModeSystem::Entry>>& v, std::span<const double> a,
                          const double* x, double* out) {
  for (std::size_t c = 0; c < M.size(); ++c) {
    if (a[c] == 0.0) continue;
    add_scaled(M[c], a[c], x, out);
    add_scaled(v[c], a[c], nullptr, out);
  }
}

}  // namespace

void ModeSystem::derivative(std::span<const double> activations, const double* y, double* yp) const {
  G0.multiply(y, yp);
  add_activation_terms(G, h, activations, y, yp);
}

void ModeSystem::time_derivative(std::span<const double> rates, const double* y, double* out) const {
  for (std::size_t i = 0; i < size; ++i) out[i] = 0.0;
  add_activation_terms(G, h, rates, y, out);
}

void ModeSystem::jacobian(std::span<const double> activations, double* column_major, std::size_t n) const {
  for (std::size_t i = 0; i < n * n; ++i) column_major[i] = 0.0;
  for (std::size_t i = 0; i + 1 < G0.row_start.size(); ++i)
    for (std::uint32_t k = G0.row_start[i]; k < G0.row_start[i + 1]; ++k) column_major[G0.columns[k] * n + i] += G0.values[k];
  for (std::size_t c = 0; c < G.size(); ++c) {
    const double a = activations[c];
    if (a == 0.0) continue;
    for (const auto& e : G[c]) column_major[e.col * n + e.row] += a * e.value;
  }
}

void ModeSystem::valve_drives(std::span<const double> activations, const double* y, double* out) const {
  D0.multiply(y, out);
  add_activation_terms(D, d, activations, y, out);
}

const ModeSystem& ModeCache::get(std::uint32_t open_valves) {
  auto found = modes_.find(open_valves);
  if (found != modes_.end()) return *found->second;
  const auto& c = circuit_;
  const auto n = static_cast<Eigen::Index>(c.state_size);
  const std::size_t chambers = c.chambers.size();
  const Assembly s = assemble(c, open_valves);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, n);
  for (const auto& t : s.M) M(t.row, t.col) += t.value;
  std::vector<Eigen::MatrixXd> A(chambers + 1, Eigen::MatrixXd::Zero(n, n));
  std::vector<Eigen::VectorXd> b(chambers, Eigen::VectorXd::Zero(n));
  for (const auto& t : s.A) A[t.chamber + 1](t.row, t.col) += t.value;
  for (const auto& t : s.b) b[t.chamber](t.row) += t.value;
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(M);
  if (!lu.isInvertible())
    fail_data("circuit", "a mass matrix M that is singular in one valve configuration",
              "every node and inductor to have its own derivative");
  auto entries = [](const Eigen::MatrixXd& m) {
    std::vector<ModeSystem::Entry> list;
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      for (Eigen::Index j = 0; j < m.cols(); ++j)
        if (m(i, j) != 0.0) list.push_back({static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j), m(i, j)});
    return list;
  };
  auto rows = [&](const Eigen::MatrixXd& m) {
    ModeSystem::Rows r;
    r.row_start.push_back(0);
    for (const auto& e : entries(m)) {
      while (r.row_start.size() <= e.row) r.row_start.push_back(static_cast<std::uint32_t>(r.columns.size()));
      r.columns.push_back(e.col);
      r.values.push_back(e.value);
    }
    while (r.row_start.size() <= static_cast<std::size_t>(m.rows()))
      r.row_start.push_back(static_cast<std::uint32_t>(r.columns.size()));
    return r;
  };
  // Pressure of node k: elastic y_k + viscous y'_k (+ a_c (ES y_k + U0) in a chamber).
  // A valve's drive is the difference of two of them, with y' = G y + h substituted.
  const auto valves = static_cast<Eigen::Index>(c.valves.size());
  auto drive_rows = [&](const Eigen::MatrixXd& G, int chamber) {
    Eigen::MatrixXd D = Eigen::MatrixXd::Zero(valves, n);
    for (Eigen::Index v = 0; v < valves; ++v) {
      const auto& branch = c.branches[c.valves[static_cast<std::size_t>(v)]];
      for (const auto& [node, sign] : {std::pair{branch.from, 1.0}, std::pair{branch.to, -1.0}}) {
        const auto& values = c.nodes[node];
        const auto k = static_cast<Eigen::Index>(node);
        if (chamber < 0) D(v, k) += sign * values.elastic;
        else if (values.chamber == chamber) D(v, k) += sign * values.elastic_active;
        if (values.viscous != 0.0) D.row(v) += sign * values.viscous * G.row(k);
      }
    }
    return D;
  };
  auto mode = std::make_unique<ModeSystem>();
  mode->size = c.state_size;
  const Eigen::MatrixXd G0 = lu.solve(A[0]);
  mode->G0 = rows(G0);
  mode->D0 = rows(drive_rows(G0, -1));
  // A chamber's matrix holds only its elastance column(s): solve for those
  // (a zero column of A is a zero column of G).
  auto solve_non_zero_columns = [&](const Eigen::MatrixXd& Ak) {
    Eigen::MatrixXd Gk = Eigen::MatrixXd::Zero(n, n);
    for (Eigen::Index j = 0; j < n; ++j)
      if ((Ak.col(j).array() != 0.0).any()) Gk.col(j) = lu.solve(Ak.col(j));
    return Gk;
  };
  for (std::size_t k = 0; k < chambers; ++k) {
    const Eigen::MatrixXd Gk = solve_non_zero_columns(A[k + 1]);
    const Eigen::VectorXd hk = lu.solve(b[k]);
    mode->G.push_back(entries(Gk));
    mode->h.push_back(entries(hk));
    mode->D.push_back(entries(drive_rows(Gk, static_cast<int>(k))));
    Eigen::VectorXd dk = Eigen::VectorXd::Zero(valves);
    for (Eigen::Index v = 0; v < valves; ++v) {
      const auto& branch = c.branches[c.valves[static_cast<std::size_t>(v)]];
      for (const auto& [node, sign] : {std::pair{branch.from, 1.0}, std::pair{branch.to, -1.0}}) {
        const auto& values = c.nodes[node];
        if (values.chamber == static_cast<int>(k)) dk(v) += sign * values.source_active;
        dk(v) += sign * values.viscous * hk(static_cast<Eigen::Index>(node));
      }
    }
    mode->d.push_back(entries(dk));
  }
  return *modes_.emplace(open_valves, std::move(mode)).first->second;
}

void pressures(const CompiledCircuit& c, std::span<const double> activations, const double* y,
               const double* yp, double* out) {
  for (std::size_t k = 0; k < c.nodes.size(); ++k) {
    const auto& n = c.nodes[k];
    double p = n.elastic * y[k] + n.viscous * yp[k];
    if (n.chamber >= 0) p += activations[n.chamber] * (n.elastic_active * y[k] + n.source_active);
    out[k] = p;
  }
}

void flows(const CompiledCircuit& c, std::uint32_t open_valves, const double* y, const double* pressure,
           double* out) {
  for (std::size_t i = 0; i < c.branches.size(); ++i) {
    const auto& b = c.branches[i];
    if (b.kind == BranchKind::inductor)
      out[i] = y[b.state];
    else
      out[i] = conducts(b, open_valves) ? (pressure[b.from] - pressure[b.to]) / b.resistance : 0.0;
  }
}

}  // namespace bcg::model::detail
