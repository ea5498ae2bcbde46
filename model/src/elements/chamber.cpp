#include "elements/chamber.hpp"

#include <array>

namespace bcg::model::detail {
namespace {
enum Value { diastolic_elastance, systolic_elastance, source, activation_rate };
constexpr std::array<ValueKey, 4> keys{{
    {"diastolic_elastance", "elastance (mmHg/ml)", true},
    {"systolic_elastance", "elastance (mmHg/ml)", true},
    {"source", "source pressure (mmHg)", true},
    {"activation_rate", "activation steepness", false},
}};
}  // namespace

std::span<const ValueKey> Chamber::values() const { return keys; }

NodeLaw Chamber::compile(std::span<const double> v, const Node& node) const {
  NodeLaw out;
  out.law.elastance = v[diastolic_elastance];
  out.law.active_elastance = v[systolic_elastance];
  out.law.active_source = v[source];
  out.initial_volume = node.initial_value;
  out.activation_rate = v[activation_rate];
  return out;
}

}  // namespace bcg::model::detail
