#include "elements/capacitor.hpp"

#include <array>

namespace bcg::model::detail {
namespace {
constexpr std::array<ValueKey, 1> keys{capacitance_key};
constexpr std::array<std::string_view, 1> refused{"viscosity"};
}  // namespace

std::span<const ValueKey> Capacitor::values() const { return keys; }
std::span<const std::string_view> Capacitor::other_keys() const { return refused; }

void Capacitor::read_others(const ElementTable& table, Node&) const {
  if (table.contains("viscosity"))
    table.fail("viscosity", "'viscosity' on a linear capacitor", "kind = \"viscoelastic\" for a wall viscosity");
}

NodeLaw Capacitor::compile(std::span<const double> values, const Node& node) const {
  return capacitor_law(values[0], node);
}

NodeLaw capacitor_law(double capacitance, const Node& node) {
  NodeLaw out;
  out.law.elastance = 1.0 / capacitance;
  // Table 5 lists capacitor nodes as pressures: V = C P.
  out.initial_volume = node.initial_is_volume ? node.initial_value : capacitance * node.initial_value;
  return out;
}

}  // namespace bcg::model::detail
