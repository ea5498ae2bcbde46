#include "elements/registry.hpp"

#include <array>

#include "elements/capacitor.hpp"
#include "elements/chamber.hpp"
#include "elements/inductor.hpp"
#include "elements/resistor.hpp"
#include "elements/valve.hpp"
#include "elements/viscoelastic.hpp"

namespace bcg::model::detail {
namespace {

const Chamber chamber;
const Capacitor capacitor;
const ViscoelasticCapacitor viscoelastic;
const Resistor resistor;
const Valve valve;
const ResistorInductor inductor;

const std::array<const NodeElement*, 3> node_table{&chamber, &capacitor, &viscoelastic};
const std::array<const BranchElement*, 3> branch_table{&resistor, &valve, &inductor};

template <class Element>
const Element* find(std::span<const Element* const> table, std::string_view kind) {
  for (const Element* element : table)
    if (element->kind() == kind) return element;
  return nullptr;
}

}  // namespace

std::span<const NodeElement* const> node_elements() { return node_table; }
std::span<const BranchElement* const> branch_elements() { return branch_table; }

const NodeElement* find_node_element(std::string_view kind) { return find(node_elements(), kind); }
const BranchElement* find_branch_element(std::string_view kind) { return find(branch_elements(), kind); }

}  // namespace bcg::model::detail
