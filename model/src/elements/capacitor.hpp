// Capacitor: a linear compliance, a vessel segment or a bed of them (Appendix A).
//
//   P = V / C
//   dV/dt = sum Q_in - sum Q_out   (its row)
//
// Unknown: V (ml), its volume. Its pressure enters the rows of the branches
// at it: weight w x P adds -w / C to A at its volume's column.
//
// Parameters (a sum of parameter names and numbers):
//   capacitance  C (ml/mmHg), > 0
// Initial state: initial_pressure_mmHg (V = C P, as Table 5 lists them) or
// initial_volume_ml. With y_cm it adds rho_b y_cm V to f_D. A wall viscosity
// makes it kind = "viscoelastic"; 'viscosity' here is refused.
//
//   [[nodes]]
//   name = "veins"
//   kind = "capacitor"
//   capacitance = "C9"
//   initial_pressure_mmHg = 3.3268
#pragma once

#include "elements/element.hpp"

namespace bcg::model::detail {

class Capacitor final : public NodeElement {
 public:
  std::string_view kind() const override { return "capacitor"; }
  std::span<const ValueKey> values() const override;
  std::span<const std::string_view> other_keys() const override;
  void read_others(const ElementTable& table, Node& node) const override;
  bool takes_initial_pressure() const override { return true; }
  NodeLaw compile(std::span<const double> values, const Node& node) const override;
};

/// The capacitance key, shared by the kinds that are a capacitor and more.
inline constexpr ValueKey capacitance_key{"capacitance", "capacitance (ml/mmHg)", false};

/// P = V / C, with the initial volume from a pressure (V = C P) or a volume.
NodeLaw capacitor_law(double capacitance, const Node& node);

}  // namespace bcg::model::detail
