// Valve: a resistor that conducts only while the pressure pushes forward
// (the four heart valves; Appendix A's sigma).
//
//   Q = sigma (P_from - P_to) / R,   sigma = 1 open, 0 shut
//   drive = P_from - P_to: a shut valve opens when it rises through 0, an
//   open one shuts when it falls through 0 (the integrator's root functions)
//   node rows:  from: ... + Q,  to: ... - Q
//
// Unknowns: none of its own; sigma is its bit of the valve states (the mode).
// Open, its terms are a resistor's; shut, it has none. Its drive is the
// pressure difference by its nodes' laws, with y' = G y + h of the mode put
// in where a law has gamma dV/dt.
//
// Parameters (a sum of parameter names and numbers):
//   resistance  R (mmHg s/ml), > 0
// A circuit has at most 32 valves (the mode is a 32-bit word).
//
//   [[branches]]
//   name = "aortic_valve"
//   kind = "valve"
//   from = "L"
//   to = "asc_aorta"
//   resistance = "RL + R1 + R2a"
#pragma once

#include "elements/element.hpp"

namespace bcg::model::detail {

class Valve final : public BranchElement {
 public:
  std::string_view kind() const override { return "valve"; }
  std::span<const ValueKey> values() const override;
  bool is_valve() const override { return true; }
  void stamp(const CompiledBranch& b, std::span<const CompiledNode> nodes, bool conducting,
             Assembly& s) const override;
  void stamp_drive(const CompiledBranch& b, std::span<const CompiledNode> nodes, std::size_t row,
                   Assembly& s) const override;
  double flow(const CompiledBranch& b, bool conducting, const double* y, const double* pressure) const override;
};

}  // namespace bcg::model::detail
