// The residual M y' - A y - b of the assembled terms (Appendix A's form), for
// the model tests that compare the netlist's equations with ones written out.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "equations.hpp"

namespace bcg::test {

/// M y' - A y - b with valve i conducting iff bit i of open_valves, a_c the activations.
inline std::vector<double> assembled_residual(const bcg::model::detail::CompiledCircuit& c, std::uint32_t open_valves,
                                              std::span<const double> activations, std::span<const double> y,
                                              std::span<const double> yp) {
  const auto s = bcg::model::detail::assemble(c, open_valves);
  std::vector<double> r(c.state_size, 0.0);
  auto scale = [&](int activation) { return activation < 0 ? 1.0 : activations[activation]; };
  for (const auto& t : s.M) r[t.row] += t.value * yp[t.col];
  for (const auto& t : s.A) r[t.row] -= scale(t.activation) * t.value * y[t.col];
  for (const auto& t : s.b) r[t.row] -= scale(t.activation) * t.value;
  return r;
}

}  // namespace bcg::test
