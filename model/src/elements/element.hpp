// What every element kind of the netlist provides: the interfaces a node kind
// and a branch kind implement (one header and one .cpp per kind in this
// folder, listed in registry.cpp), and the pieces they share: the pressure
// law of a node and the terms of the residual
//
//   M(sigma) y' - A(sigma, a) y - b(sigma, a) = 0          (Appendix A)
//
// where y holds the nodes' volumes, then the flows of the branches that
// have one as an unknown; sigma are the valve states, a the activations.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "bcg/model/circuit.hpp"

namespace bcg::model::detail {

/// One entry of M, A or b; `activation` >= 0 means "times a_activation(t)".
struct Term {
  std::size_t row = 0, col = 0;
  double value = 0;
  int activation = -1;
};
struct Assembly {
  std::vector<Term> M, A, b;  // b uses row only
};

/// A node's pressure, the one law every node kind is a case of:
///
///   P = E V + gamma dV/dt + a(t) (ES V + U0)
///
/// chamber: E = ED; capacitor: E = 1/C; viscoelastic: E = 1/C and gamma.
struct PressureLaw {
  double elastance = 0;         ///< E (mmHg/ml)
  double viscosity = 0;         ///< gamma (mmHg s/ml)
  int activation = -1;          ///< index of a(t) among the circuit's activations, -1: none
  double active_elastance = 0;  ///< ES (mmHg/ml), times a(t)
  double active_source = 0;     ///< U0 (mmHg), times a(t)

  /// P from the node's volume V, its rate dV/dt and the activations.
  double pressure(double volume, double volume_rate, std::span<const double> activations) const {
    double p = elastance * volume + viscosity * volume_rate;
    if (activation >= 0) p += activations[activation] * (active_elastance * volume + active_source);
    return p;
  }
  /// The same law as terms: adds weight x P of the node whose volume is y[node]
  /// to residual row `row` (P = M y' - A y - b).
  void stamp(Assembly& s, std::size_t row, double weight, std::size_t node) const {
    if (viscosity != 0.0) s.M.push_back({row, node, weight * viscosity, -1});
    s.A.push_back({row, node, -weight * elastance, -1});
    if (activation >= 0) {
      s.A.push_back({row, node, -weight * active_elastance, activation});
      s.b.push_back({row, 0, -weight * active_source, activation});
    }
  }
};

/// A node with every value evaluated. Its unknown is its volume V = y[index];
/// with a y coordinate it adds rho_b y_cm V to f_D (section IV-B, Table 1).
struct CompiledNode {
  PressureLaw law;
  double y_cm = 0;
  bool in_bcg = false;
};

class BranchElement;

/// A branch with every value evaluated.
struct CompiledBranch {
  const BranchElement* element = nullptr;
  std::size_t from = 0, to = 0;
  std::vector<double> values;  ///< in the order of its kind's value keys
  int state = -1;              ///< index of its flow in y, if that is an unknown
  int valve = -1;              ///< its bit in the valve states, if it is a valve
};

/// An element value the netlist gives as an expression: its TOML key, what it
/// is (for errors) and the check validate() makes of it.
struct ValueKey {
  std::string_view key;
  std::string_view what;  ///< e.g. "resistance (mmHg s/ml)"
  bool allow_zero = false;  ///< false: > 0; true: >= 0
};

/// An element's TOML table, for the keys a kind reads itself (errors name file:line).
class ElementTable {
 public:
  virtual bool contains(std::string_view key) const = 0;
  /// The number at `key`, or nothing; throws bcg::Error for a non-finite one.
  virtual std::optional<double> number(std::string_view key) const = 0;
  /// Throws bcg::Error at the line of `key`.
  [[noreturn]] virtual void fail(std::string_view key, std::string found, std::string expected) const = 0;

 protected:
  ~ElementTable() = default;
};

/// What a node kind gives the compiled circuit.
struct NodeLaw {
  PressureLaw law;                        ///< its activation index is set by compile()
  double initial_volume = 0;              ///< ml
  std::optional<double> activation_rate;  ///< q of its own a(t), if it has one
};

/// What every kind reads from the netlist: `Element` is Node or Branch.
template <class Element>
class ElementKind {
 public:
  virtual ~ElementKind() = default;
  /// Its `kind` in the netlist.
  virtual std::string_view kind() const = 0;
  /// The values it reads as expressions, in the order of Element::values.
  virtual std::span<const ValueKey> values() const = 0;
  /// Further keys it accepts, read in read_others().
  virtual std::span<const std::string_view> other_keys() const { return {}; }
  virtual void read_others(const ElementTable&, Element&) const {}
};

/// A node kind. Every node adds the row dV/dt - sum Q_in + sum Q_out = 0 (the
/// branches add the flows); the kind gives its pressure law.
class NodeElement : public ElementKind<Node> {
 public:
  /// Whether its initial state may be a pressure (initial_pressure_mmHg).
  virtual bool takes_initial_pressure() const = 0;
  /// Its law and initial volume from its evaluated values.
  virtual NodeLaw compile(std::span<const double> values, const Node& node) const = 0;
};

/// A branch kind: its terms in the rows of its two nodes (and in a row of its
/// own when its flow is an unknown), and its flow.
class BranchElement : public ElementKind<Branch> {
 public:
  /// Its flow is an unknown of y (initial value Branch::initial_flow_ml_s).
  virtual bool has_flow_state() const { return false; }
  /// It conducts or not by a valve state of its own (a bit of the mode).
  virtual bool is_valve() const { return false; }
  /// Adds its terms to s; `conducting` is its valve state (true for others).
  virtual void stamp(const CompiledBranch& b, std::span<const CompiledNode> nodes, bool conducting,
                     Assembly& s) const = 0;
  /// A valve: adds its drive (positive: it would conduct) as row `row` of s,
  /// in the form of a residual row, drive = M y' - A y - b.
  virtual void stamp_drive(const CompiledBranch&, std::span<const CompiledNode>, std::size_t, Assembly&) const {}
  /// Its flow (ml/s) from y and the node pressures.
  virtual double flow(const CompiledBranch& b, bool conducting, const double* y, const double* pressure) const = 0;
};

}  // namespace bcg::model::detail
