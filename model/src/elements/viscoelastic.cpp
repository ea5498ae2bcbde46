#include "elements/viscoelastic.hpp"

#include <array>

#include "elements/capacitor.hpp"

namespace bcg::model::detail {
namespace {
enum Value { capacitance, viscosity };
constexpr std::array<ValueKey, 2> keys{{capacitance_key, {"viscosity", "wall viscosity gamma (mmHg s/ml)", true}}};
}  // namespace

std::span<const ValueKey> ViscoelasticCapacitor::values() const { return keys; }

NodeLaw ViscoelasticCapacitor::compile(std::span<const double> v, const Node& node) const {
  NodeLaw out = capacitor_law(v[capacitance], node);
  out.law.viscosity = v[viscosity];
  return out;
}

}  // namespace bcg::model::detail
