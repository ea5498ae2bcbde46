// A lumped circuit as data: named parameters with units, nodes and branches.
//
//   bcg::model::Circuit circuit = bcg::model::default_circuit();   // the paper's
//   bcg::model::Parameters p = circuit.parameters;                  // Table 3
//   p.set("qL", 4.712);                                             // by name
//   bcg::model::apply_preset(p, "hfpef:50");                        // ELD + 50 %
//   auto other = bcg::model::load_circuit("two_element.toml");
//
// The netlist format is documented at the top of model/circuits/default.toml
// (the paper's circuit, compiled into the program). Reading checks every name
// and reference; parameter values are checked by validate().
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace bcg::model {

struct Parameter {
  std::string name;
  double value = 0.0;
  std::string unit;     ///< e.g. "mmHg s/ml"
  std::string meaning;  ///< one line for `bcg parameters`
  /// The physiological range a fit searches by default (`range = [lo, hi]`
  /// in the netlist); both 0 when the netlist gives none.
  double range_low = 0.0, range_high = 0.0;
  bool has_range() const { return range_low < range_high; }
};

/// Parameters by name, in the circuit file's order.
class Parameters {
 public:
  std::vector<Parameter> items;

  /// The parameter called `name`, or nullptr.
  const Parameter* find(std::string_view name) const;
  /// Its value; throws bcg::Error (bad data) for an unknown name.
  double get(std::string_view name) const;
  /// Sets it; throws bcg::Error (bad data) for an unknown name or a non-finite value.
  void set(std::string_view name, double value);
  /// Parses "NAME=VALUE" (as --set gives it) and sets it.
  void set_from_text(std::string_view assignment);
};

/// An element value: a sum of parameters and numbers ("RL + R1 + R2a").
struct Expression {
  std::string text;
  std::vector<std::string> names;  ///< parameters summed
  double constant = 0.0;           ///< numbers summed
  double evaluate(const Parameters& parameters) const;
};

/// An element value as the netlist gives it: its key and its expression.
struct ElementValue {
  std::string key;  ///< e.g. "capacitance"
  Expression expression;
};

// The element kinds, their keys and equations: model/src/elements/ (one file
// per kind, listed in registry.cpp) and the top of model/circuits/default.toml.
struct Node {
  std::string name;
  std::string kind = "capacitor";    ///< "chamber", "capacitor" or "viscoelastic"
  std::vector<ElementValue> values;  ///< in the order of its kind's keys
  bool in_bcg = false;               ///< has a y coordinate (Table 1)
  double y_cm = 0.0;
  bool initial_is_volume = false;    ///< chambers: ml; capacitors: mmHg (volume = C P)
  double initial_value = 0.0;
};

struct Branch {
  std::string name;
  std::string kind = "resistor";     ///< "resistor", "valve" or "inductor" (a resistor-inductor)
  std::size_t from = 0, to = 0;      ///< node indices; positive flow goes from -> to
  std::vector<ElementValue> values;  ///< in the order of its kind's keys
  double initial_flow_ml_s = 0.0;    ///< a flow that is an unknown (inductor)
};

struct Circuit {
  std::string name;
  std::string description;
  std::string source_text;          ///< the TOML it was read from
  Parameters parameters;            ///< defaults
  std::vector<Node> nodes;
  std::vector<Branch> branches;
  Expression period, systole, rise, fall;  ///< activation timing: Tc, Ts, Ta, Tb
  Expression blood_density;
  // Node indices the metrics use; pulmonary_artery may be absent (npos).
  std::size_t left_ventricle = 0, right_ventricle = 0, aorta = 0;
  std::size_t pulmonary_artery = static_cast<std::size_t>(-1);

  /// Index of the node called `name`, or npos.
  std::size_t node_index(std::string_view name) const;
  /// Checks values against physics (finite; R, C, L, Tc, rho_b > 0; gamma, E, U >= 0;
  /// Ts < Tc, Ta < Tb) and throws bcg::Error naming the first offending parameter.
  void validate(const Parameters& parameters) const;
};

/// The paper's circuit (model/circuits/default.toml, compiled in).
const Circuit& default_circuit();
/// Its TOML text, as `bcg circuit` prints it.
std::string_view default_circuit_text();
/// Reads a netlist; `where` names it in errors.
Circuit parse_circuit(std::string_view toml_text, const std::string& where);
Circuit load_circuit(const std::filesystem::path& path);

/// Section IV-C: "hfref:PCT" lowers qL by PCT %, "hfpef:PCT" raises ELD by PCT %.
void apply_preset(Parameters& parameters, std::string_view spec);

}  // namespace bcg::model
