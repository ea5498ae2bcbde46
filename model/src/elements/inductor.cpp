#include "elements/inductor.hpp"

#include <array>
#include <utility>

#include "elements/resistor.hpp"

namespace bcg::model::detail {
namespace {
enum Value { resistance, inductance };
constexpr std::array<ValueKey, 2> keys{{resistance_key, {"inductance", "inductance (mmHg s^2/ml)", false}}};
constexpr std::array<std::string_view, 1> others{"initial_flow_ml_s"};
}  // namespace

std::span<const ValueKey> ResistorInductor::values() const { return keys; }
std::span<const std::string_view> ResistorInductor::other_keys() const { return others; }

void ResistorInductor::read_others(const ElementTable& table, Branch& branch) const {
  branch.initial_flow_ml_s = table.number("initial_flow_ml_s").value_or(0.0);
}

void ResistorInductor::stamp(const CompiledBranch& b, std::span<const CompiledNode> nodes, bool,
                             Assembly& s) const {
  const auto row = static_cast<std::size_t>(b.state);
  // Node rows (KCL): + outflow, - inflow.
  for (const auto& [node, sign] : {std::pair{b.from, 1.0}, std::pair{b.to, -1.0}})
    s.A.push_back({node, row, -sign, -1});
  // Its row (KVL): P_from - P_to - R Q - L dQ/dt.
  nodes[b.from].law.stamp(s, row, 1.0, b.from);
  nodes[b.to].law.stamp(s, row, -1.0, b.to);
  s.A.push_back({row, row, b.values[resistance], -1});
  s.M.push_back({row, row, -b.values[inductance], -1});
}

double ResistorInductor::flow(const CompiledBranch& b, bool, const double* y, const double*) const {
  return y[b.state];
}

}  // namespace bcg::model::detail
