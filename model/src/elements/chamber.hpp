// Chamber: a heart chamber of time-varying elastance (Appendix A, nodes 1 and 10).
//
//   P = (ED + ES a(t)) V + U0 a(t)
//   a(t) = (tanh(q (t_m - Ta)) - tanh(q (t_m - Tb))) / 2 for t_m < Ts, else 0   (Eq. (activ))
//   dV/dt = sum Q_in - sum Q_out                                                  (its row)
//
// t_m is the time since the cycle began; Ts, Ta, Tb are the circuit's
// [activation] timing, q the chamber's own steepness, so each chamber has an
// activation a(t) of its own.
//
// Unknown: V (ml), its volume. Its pressure enters the rows of the branches
// at it: weight w x P adds -w (ED + ES a) to A at its volume's column and
// -w U0 a to b.
//
// Parameters (each a sum of parameter names and numbers):
//   diastolic_elastance  ED (mmHg/ml), >= 0
//   systolic_elastance   ES (mmHg/ml), >= 0
//   source               U0 (mmHg), >= 0
//   activation_rate      q (1), > 0
// Initial state: initial_volume_ml. With y_cm it adds rho_b y_cm V to f_D.
//
//   [[nodes]]
//   name = "L"
//   kind = "chamber"
//   diastolic_elastance = "ELD"
//   systolic_elastance = "ELS"
//   source = "ULO"
//   activation_rate = "qL"
//   y_cm = 0.5
//   initial_volume_ml = 71.27
#pragma once

#include "elements/element.hpp"

namespace bcg::model::detail {

class Chamber final : public NodeElement {
 public:
  std::string_view kind() const override { return "chamber"; }
  std::span<const ValueKey> values() const override;
  bool takes_initial_pressure() const override { return false; }
  NodeLaw compile(std::span<const double> values, const Node& node) const override;
};

}  // namespace bcg::model::detail
