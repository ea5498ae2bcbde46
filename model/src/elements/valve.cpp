#include "elements/valve.hpp"

#include <array>
#include <utility>

#include "elements/resistor.hpp"

namespace bcg::model::detail {
namespace {
constexpr std::array<ValueKey, 1> keys{resistance_key};
}  // namespace

std::span<const ValueKey> Valve::values() const { return keys; }

void Valve::stamp(const CompiledBranch& b, std::span<const CompiledNode> nodes, bool conducting,
                  Assembly& s) const {
  if (conducting) stamp_resistive_flow(b, nodes, b.values[0], s);
}

void Valve::stamp_drive(const CompiledBranch& b, std::span<const CompiledNode> nodes, std::size_t row,
                        Assembly& s) const {
  for (const auto& [node, sign] : {std::pair{b.from, 1.0}, std::pair{b.to, -1.0}})
    nodes[node].law.stamp(s, row, sign, node);
}

double Valve::flow(const CompiledBranch& b, bool conducting, const double*, const double* pressure) const {
  return conducting ? resistive_flow(b, b.values[0], pressure) : 0.0;
}

}  // namespace bcg::model::detail
