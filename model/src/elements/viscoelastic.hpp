// Viscoelastic capacitor: a compliant vessel whose wall also resists the rate
// of its stretch (Appendix A, nodes 2 to 6 and 14).
//
//   P = V / C + gamma dV/dt
//   dV/dt = sum Q_in - sum Q_out   (its row)
//
// Unknown: V (ml), its volume. Its pressure enters the rows of the branches
// at it: weight w x P adds -w / C to A and w gamma to M at its volume's
// column, so its pressure depends on the flows through it (the aortic valve
// opens when P_L exceeds P_2 including gamma dV2/dt).
//
// Parameters (each a sum of parameter names and numbers):
//   capacitance  C (ml/mmHg), > 0
//   viscosity    gamma (mmHg s/ml), >= 0
// Initial state: initial_pressure_mmHg (V = C P) or initial_volume_ml. With
// y_cm it adds rho_b y_cm V to f_D.
//
//   [[nodes]]
//   name = "asc_aorta"
//   kind = "viscoelastic"
//   capacitance = "C2"
//   viscosity = "gamma2"
//   y_cm = -2
//   initial_pressure_mmHg = 73.5486
#pragma once

#include "elements/element.hpp"

namespace bcg::model::detail {

class ViscoelasticCapacitor final : public NodeElement {
 public:
  std::string_view kind() const override { return "viscoelastic"; }
  std::span<const ValueKey> values() const override;
  bool takes_initial_pressure() const override { return true; }
  NodeLaw compile(std::span<const double> values, const Node& node) const override;
};

}  // namespace bcg::model::detail
