// The element kinds of the netlist, by the name its `kind` key gives them.
//
// Adding an element kind:
//   1. Write elements/<kind>.hpp and .cpp: a class deriving from NodeElement
//      or BranchElement (element.hpp) that lists its TOML keys with their
//      checks, reads any other key it takes, and gives its equations (a node:
//      its PressureLaw; a branch: its terms in M, A, b and its flow). Its
//      header comment states its equations, unknowns, parameters and a TOML
//      snippet, as the others do.
//   2. Add one instance to the table in registry.cpp (the order there is the
//      order error messages list the kinds in).
//   3. Add a test to tests/test_model_elements.cpp: its terms against its
//      equation written out independently, and its netlist keys read and
//      refused.
// The netlist reader, validate(), the assembly, the mode solver and the
// recorder need no change.
//
// Modes: with the valve states fixed, every element above is linear in y and
// y', so each valve configuration ("mode") is one linear system
// M y' = A(a) y + b(a), solved once for y' = (G0 + sum_c a_c G_c) y +
// sum_c a_c h_c (a_c the chambers' activations; likewise the valves' drives,
// the root functions of the integrator) and cached by ModeCache; between
// valve switches the integrator only evaluates that sparse form.
//
// A nonlinear element (a compliance whose P(V) is not a line, a valve whose
// resistance depends on the pressure across it) does not fit that: its terms
// depend on y, so there is no G to cache per mode. It would need the solver
// to evaluate the residual F(t, y, y') itself at every call and to take its
// Jacobian dF/dy (and dF/dy' where M depends on y) into the Newton iteration
// of the implicit steps, i.e. an element interface that adds its residual
// and its Jacobian entries at a state, rather than constant terms.
#pragma once

#include <span>
#include <string_view>

#include "elements/element.hpp"

namespace bcg::model::detail {

/// Every node kind and branch kind, in the order error messages list them.
std::span<const NodeElement* const> node_elements();
std::span<const BranchElement* const> branch_elements();

/// The kind called `kind`, or nullptr.
const NodeElement* find_node_element(std::string_view kind);
const BranchElement* find_branch_element(std::string_view kind);

}  // namespace bcg::model::detail
