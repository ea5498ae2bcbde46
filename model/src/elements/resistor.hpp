// Resistor: a flow driven by the pressure difference across it, with no
// inertia (Poiseuille; Appendix A).
//
//   Q = (P_from - P_to) / R
//   node rows:  from: ... + Q,  to: ... - Q
//
// Unknowns: none of its own; Q is written in the pressures of its nodes, so
// its terms are (1/R) x (P_from - P_to) in the row of `from` and the negative
// in the row of `to`, each pressure by its node's law (in M, A and b).
//
// Parameters (a sum of parameter names and numbers):
//   resistance  R (mmHg s/ml), > 0
// Positive flow goes from `from` to `to`.
//
//   [[branches]]
//   name = "pulm_capillaries_veins"
//   kind = "resistor"
//   from = "pulm_capillaries"
//   to = "pulm_veins"
//   resistance = "R13a"
#pragma once

#include "elements/element.hpp"

namespace bcg::model::detail {

class Resistor final : public BranchElement {
 public:
  std::string_view kind() const override { return "resistor"; }
  std::span<const ValueKey> values() const override;
  void stamp(const CompiledBranch& b, std::span<const CompiledNode> nodes, bool conducting,
             Assembly& s) const override;
  double flow(const CompiledBranch& b, bool conducting, const double* y, const double* pressure) const override;
};

/// The resistance key, the first value of every branch kind that has a resistance.
inline constexpr ValueKey resistance_key{"resistance", "resistance (mmHg s/ml)", false};

/// Adds +-(P_from - P_to) / R to the rows of b's two nodes.
void stamp_resistive_flow(const CompiledBranch& b, std::span<const CompiledNode> nodes, double resistance,
                          Assembly& s);
/// (P_from - P_to) / R.
double resistive_flow(const CompiledBranch& b, double resistance, const double* pressure);

}  // namespace bcg::model::detail
