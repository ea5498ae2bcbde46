// Resistor-inductor: a flow with inertia, a vessel segment's blood mass
// (Appendix A, Q3 to Q9 and Q12 to Q15).
//
//   L dQ/dt = P_from - P_to - R Q                  (its own row)
//   node rows:  from: ... + Q,  to: ... - Q
//
// Unknown: Q (ml/s), its flow, an entry of y after the nodes' volumes (in the
// order of the branches). Its terms: -1 and +1 in A at Q's column in the rows
// of `from` and `to`; in its own row, P_from - P_to by its nodes' laws, R in
// A and -L in M at Q's column (the row reads P_from - P_to - R Q - L dQ/dt).
//
// Parameters (each a sum of parameter names and numbers):
//   resistance  R (mmHg s/ml), > 0
//   inductance  L (mmHg s^2/ml), > 0
// Initial state: initial_flow_ml_s (0 if absent).
//
//   [[branches]]
//   name = "asc_aorta_arch"
//   kind = "inductor"
//   from = "asc_aorta"
//   to = "aortic_arch"
//   resistance = "R2b + R3a"
//   inductance = "L3"
//   initial_flow_ml_s = 1.68
#pragma once

#include "elements/element.hpp"

namespace bcg::model::detail {

class ResistorInductor final : public BranchElement {
 public:
  std::string_view kind() const override { return "inductor"; }
  std::span<const ValueKey> values() const override;
  std::span<const std::string_view> other_keys() const override;
  void read_others(const ElementTable& table, Branch& branch) const override;
  bool has_flow_state() const override { return true; }
  void stamp(const CompiledBranch& b, std::span<const CompiledNode> nodes, bool conducting,
             Assembly& s) const override;
  double flow(const CompiledBranch& b, bool conducting, const double* y, const double* pressure) const override;
};

}  // namespace bcg::model::detail
