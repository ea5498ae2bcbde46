#include "elements/resistor.hpp"

#include <array>
#include <utility>

namespace bcg::model::detail {
namespace {
constexpr std::array<ValueKey, 1> keys{resistance_key};
}  // namespace

std::span<const ValueKey> Resistor::values() const { return keys; }

void Resistor::stamp(const CompiledBranch& b, std::span<const CompiledNode> nodes, bool, Assembly& s) const {
  stamp_resistive_flow(b, nodes, b.values[0], s);
}

double Resistor::flow(const CompiledBranch& b, bool, const double*, const double* pressure) const {
  return resistive_flow(b, b.values[0], pressure);
}

void stamp_resistive_flow(const CompiledBranch& b, std::span<const CompiledNode> nodes, double resistance,
                          Assembly& s) {
  // Node rows (KCL): + outflow, - inflow.
  for (const auto& [node, sign] : {std::pair{b.from, 1.0}, std::pair{b.to, -1.0}}) {
    nodes[b.from].law.stamp(s, node, sign / resistance, b.from);
    nodes[b.to].law.stamp(s, node, -sign / resistance, b.to);
  }
}

double resistive_flow(const CompiledBranch& b, double resistance, const double* pressure) {
  return (pressure[b.from] - pressure[b.to]) / resistance;
}

}  // namespace bcg::model::detail
