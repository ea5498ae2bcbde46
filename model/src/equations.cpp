#include "equations.hpp"

#include <cmath>

#include <Eigen/Dense>

#include "bcg/error.hpp"
#include "elements/registry.hpp"

namespace bcg::model::detail {

namespace {

std::vector<double> evaluated(const std::vector<ElementValue>& values, const Parameters& parameters) {
  std::vector<double> out;
  for (const auto& value : values) out.push_back(value.expression.evaluate(parameters));
  return out;
}

}  // namespace

CompiledCircuit compile(const Circuit& circuit, const Parameters& parameters) {
  circuit.validate(parameters);  // also: every kind is known and has its values
  CompiledCircuit c;
  c.period = circuit.period.evaluate(parameters);
  c.systole = circuit.systole.evaluate(parameters);
  c.rise = circuit.rise.evaluate(parameters);
  c.fall = circuit.fall.evaluate(parameters);
  c.blood_density = circuit.blood_density.evaluate(parameters);
  for (const auto& node : circuit.nodes) {
    NodeLaw compiled = find_node_element(node.kind)->compile(evaluated(node.values, parameters), node);
    if (compiled.activation_rate) {
      compiled.law.activation = static_cast<int>(c.chambers.size());
      c.chambers.push_back(c.nodes.size());
      c.activation_rates.push_back(*compiled.activation_rate);
    }
    c.initial_state.push_back(compiled.initial_volume);
    c.nodes.push_back({compiled.law, node.y_cm, node.in_bcg});
  }
  std::size_t state = c.nodes.size();
  for (const auto& branch : circuit.branches) {
    CompiledBranch v;
    v.element = find_branch_element(branch.kind);
    v.from = branch.from;
    v.to = branch.to;
    v.values = evaluated(branch.values, parameters);
    if (v.element->has_flow_state()) {
      v.state = static_cast<int>(state++);
      c.initial_state.push_back(branch.initial_flow_ml_s);
    }
    if (v.element->is_valve()) {
      v.valve = static_cast<int>(c.valves.size());
      c.valves.push_back(c.branches.size());
    }
    c.branches.push_back(std::move(v));
  }
  c.state_size = state;
  return c;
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

bool conducts(const CompiledBranch& b, std::uint32_t open_valves) {
  return b.valve < 0 || ((open_valves >> b.valve) & 1u);
}

}  // namespace

Assembly assemble(const CompiledCircuit& c, std::uint32_t open_valves) {
  Assembly s;
  // Each node's row starts with dV_k/dt; the branches add their flows.
  for (std::size_t k = 0; k < c.nodes.size(); ++k) s.M.push_back({k, k, 1.0, -1});
  for (const auto& b : c.branches) b.element->stamp(b, c.nodes, conducts(b, open_valves), s);
  return s;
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
  for (const auto& t : s.A) A[t.activation + 1](t.row, t.col) += t.value;
  for (const auto& t : s.b) b[t.activation](t.row) += t.value;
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
  // A valve's drive, as its element gives it: drive = Mv y' - Av y - bv with
  // y' = G y + h put in, i.e. D_c = Mv G_c - Av_c and d_c = Mv h_c - bv_c.
  const auto valves = static_cast<Eigen::Index>(c.valves.size());
  Assembly drives;
  for (std::size_t v = 0; v < c.valves.size(); ++v) {
    const auto& branch = c.branches[c.valves[v]];
    branch.element->stamp_drive(branch, c.nodes, v, drives);
  }
  auto drive_rows = [&](const Eigen::MatrixXd& G, int activation) {
    Eigen::MatrixXd D = Eigen::MatrixXd::Zero(valves, n);
    for (const auto& t : drives.A)
      if (t.activation == activation) D(t.row, t.col) -= t.value;
    for (const auto& t : drives.M) D.row(t.row) += t.value * G.row(t.col);
    return D;
  };
  auto drive_constants = [&](const Eigen::VectorXd& h, int activation) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(valves);
    for (const auto& t : drives.b)
      if (t.activation == activation) d(t.row) -= t.value;
    for (const auto& t : drives.M) d(t.row) += t.value * h(t.col);
    return d;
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
    mode->d.push_back(entries(drive_constants(hk, static_cast<int>(k))));
  }
  return *modes_.emplace(open_valves, std::move(mode)).first->second;
}

void pressures(const CompiledCircuit& c, std::span<const double> activations, const double* y,
               const double* yp, double* out) {
  for (std::size_t k = 0; k < c.nodes.size(); ++k) out[k] = c.nodes[k].law.pressure(y[k], yp[k], activations);
}

void flows(const CompiledCircuit& c, std::uint32_t open_valves, const double* y, const double* pressure,
           double* out) {
  for (std::size_t i = 0; i < c.branches.size(); ++i) {
    const auto& b = c.branches[i];
    out[i] = b.element->flow(b, conducts(b, open_valves), y, pressure);
  }
}

}  // namespace bcg::model::detail
