// Each element kind of the netlist (model/src/elements/) against its equation
// written out here: a small circuit with that element, its assembled residual
// M y' - A y - b, the mode's y' = G y + h, its pressures and flows at random
// states; and its keys read from a netlist, other kinds' keys refused.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bcg/error.hpp"
#include "bcg/model/circuit.hpp"
#include "equations.hpp"
#include "test_model_residual.hpp"

namespace {

using namespace bcg::model;
using bcg::test::assembled_residual;

// The values the small circuits below give their parameters.
constexpr double ED = 0.04, ES = 1.375, U0 = 50.0, q = 6.283185307179586;
constexpr double Ca = 0.5, Cb = 2.0, Cv = 0.12, gamma_v = 0.08, R = 0.1, L = 0.004;

// A netlist around `elements`: the activation timing of Table 3 and a chamber
// "L" (ED, ES, U0, q) that the roles name; `elements` adds nodes and branches.
std::string netlist(const std::string& elements) {
  return "[activation]\nperiod = \"Tc\"\nsystole = \"Ts\"\nrise = \"Ta\"\nfall = \"Tb\"\n"
         "[bcg]\nblood_density = \"rho\"\n"
         "[roles]\nleft_ventricle = \"L\"\nright_ventricle = \"L\"\naorta = \"L\"\n"
         "[parameters]\nTc = { value = 0.8 }\nTs = { value = 0.4 }\nTa = { value = 0.08 }\nTb = { value = 0.45 }\n"
         "rho = { value = 1.05 }\nED = { value = 0.04 }\nES = { value = 1.375 }\nU0 = { value = 50.0 }\n"
         "q = { value = 6.283185307179586 }\nCa = { value = 0.5 }\nCb = { value = 2.0 }\nCv = { value = 0.12 }\n"
         "gv = { value = 0.08 }\nR = { value = 0.1 }\nL = { value = 0.004 }\n"
         "[[nodes]]\nname = \"L\"\nkind = \"chamber\"\ndiastolic_elastance = \"ED\"\nsystolic_elastance = \"ES\"\n"
         "source = \"U0\"\nactivation_rate = \"q\"\ny_cm = 0.5\ninitial_volume_ml = 100.0\n" +
         elements;
}

const std::string capacitor_a = "[[nodes]]\nname = \"a\"\nkind = \"capacitor\"\ncapacitance = \"Ca\"\ninitial_pressure_mmHg = 70.0\n";
const std::string capacitor_b = "[[nodes]]\nname = \"b\"\nkind = \"capacitor\"\ncapacitance = \"Cb\"\ninitial_volume_ml = 30.0\n";
const std::string viscoelastic_v =
    "[[nodes]]\nname = \"v\"\nkind = \"viscoelastic\"\ncapacitance = \"Cv\"\nviscosity = \"gv\"\ninitial_pressure_mmHg = 60.0\n";
std::string branch(const std::string& kind, const std::string& from, const std::string& to,
                   const std::string& more = "") {
  return "[[branches]]\nname = \"" + from + "_" + to + "\"\nkind = \"" + kind + "\"\nfrom = \"" + from +
         "\"\nto = \"" + to + "\"\nresistance = \"R\"\n" + more;
}

detail::CompiledCircuit compiled(const std::string& elements) {
  const Circuit circuit = parse_circuit(netlist(elements), "elements.toml");
  return detail::compile(circuit, circuit.parameters);
}

// Random volumes, rates and an activation (the same draws for every test).
struct State {
  std::vector<double> y, yp;
  double a = 0;
};
std::vector<State> random_states(std::size_t size) {
  std::mt19937 rng(20190501);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<State> states(50);
  for (auto& s : states) {
    for (std::size_t i = 0; i < size; ++i) s.y.push_back(200 * unit(rng));
    for (std::size_t i = 0; i < size; ++i) s.yp.push_back(400 * unit(rng) - 200);
    s.a = unit(rng);
  }
  return states;
}

void expect_near_all(const std::vector<double>& ours, const std::vector<double>& expected, const char* what) {
  ASSERT_EQ(ours.size(), expected.size()) << what;
  for (std::size_t i = 0; i < ours.size(); ++i)
    EXPECT_NEAR(ours[i], expected[i], 1e-12 * (1 + std::abs(expected[i]))) << what << " row " << i;
}

std::vector<double> pressures(const detail::CompiledCircuit& c, const State& s) {
  std::vector<double> p(c.nodes.size());
  detail::pressures(c, std::vector<double>{s.a}, s.y.data(), s.yp.data(), p.data());
  return p;
}
std::vector<double> flows(const detail::CompiledCircuit& c, std::uint32_t open, const State& s) {
  std::vector<double> q(c.branches.size());
  detail::flows(c, open, s.y.data(), pressures(c, s).data(), q.data());
  return q;
}
std::vector<double> derivative(detail::ModeCache& modes, std::uint32_t open, const State& s) {
  std::vector<double> yp(s.y.size());
  modes.get(open).derivative(std::vector<double>{s.a}, s.y.data(), yp.data());
  return yp;
}

// P = (ED + ES a) V + U0 a, with a(t) of its own steepness q.
TEST(ModelElements, ChamberPressureWithItsActivation) {
  const auto c = compiled(capacitor_a + branch("resistor", "L", "a"));
  ASSERT_EQ(c.chambers, std::vector<std::size_t>{0});
  ASSERT_EQ(c.activation_rates, std::vector<double>{q});
  EXPECT_EQ(c.initial_state[0], 100.0);
  EXPECT_TRUE(c.nodes[0].in_bcg);
  EXPECT_EQ(c.nodes[0].y_cm, 0.5);
  for (const auto& s : random_states(2)) {
    const double PL = (ED + ES * s.a) * s.y[0] + U0 * s.a, Pa = s.y[1] / Ca, Q = (PL - Pa) / R;
    expect_near_all(pressures(c, s), {PL, Pa}, "pressure");
    expect_near_all(assembled_residual(c, 0, std::vector<double>{s.a}, s.y, s.yp), {s.yp[0] + Q, s.yp[1] - Q},
                    "residual");
  }
  // Eq. (activ) at the start of systole with Table 3's timing.
  EXPECT_NEAR(detail::activation(0.0, q, c), (std::tanh(q * -0.08) - std::tanh(q * -0.45)) / 2, 1e-15);
  EXPECT_EQ(detail::activation(0.4, q, c), 0.0);
}

// P = V / C; its initial pressure is a volume C P.
TEST(ModelElements, CapacitorPressureAndInitialVolume) {
  const auto c = compiled(capacitor_a + capacitor_b + branch("resistor", "a", "b"));
  EXPECT_NEAR(c.initial_state[1], Ca * 70.0, 1e-15);
  EXPECT_EQ(c.initial_state[2], 30.0);
  EXPECT_FALSE(c.nodes[1].in_bcg);
  for (const auto& s : random_states(3)) {
    const auto p = pressures(c, s);
    EXPECT_NEAR(p[1], s.y[1] / Ca, 1e-12 * p[1]);
    EXPECT_NEAR(p[2], s.y[2] / Cb, 1e-12 * p[2]);
  }
}

// P = V / C + gamma dV/dt: between a chamber and it, Q = (P_L - P_v) / R with
// dV_v/dt = Q, so Q = (P_L - V_v / C) / (R + gamma).
TEST(ModelElements, ViscoelasticPressureDependsOnItsRate) {
  const auto c = compiled(viscoelastic_v + branch("resistor", "L", "v"));
  EXPECT_NEAR(c.initial_state[1], Cv * 60.0, 1e-15);
  detail::ModeCache modes(c);
  for (const auto& s : random_states(2)) {
    const double PL = (ED + ES * s.a) * s.y[0] + U0 * s.a, Pv = s.y[1] / Cv + gamma_v * s.yp[1];
    expect_near_all(pressures(c, s), {PL, Pv}, "pressure");
    const double Q = (PL - Pv) / R;
    expect_near_all(assembled_residual(c, 0, std::vector<double>{s.a}, s.y, s.yp), {s.yp[0] + Q, s.yp[1] - Q},
                    "residual");
    const double flow = (PL - s.y[1] / Cv) / (R + gamma_v);
    expect_near_all(derivative(modes, 0, s), {-flow, flow}, "y'");
  }
}

// Q = (P_from - P_to) / R, out of `from` and into `to`.
TEST(ModelElements, ResistorFlowFollowsThePressureDifference) {
  const auto c = compiled(capacitor_a + capacitor_b + branch("resistor", "a", "b"));
  ASSERT_EQ(c.state_size, 3u);
  detail::ModeCache modes(c);
  for (const auto& s : random_states(3)) {
    const double Q = (s.y[1] / Ca - s.y[2] / Cb) / R;
    expect_near_all(flows(c, 0, s), {Q}, "flow");
    expect_near_all(assembled_residual(c, 0, std::vector<double>{s.a}, s.y, s.yp),
                    {s.yp[0], s.yp[1] + Q, s.yp[2] - Q}, "residual");
    expect_near_all(derivative(modes, 0, s), {0.0, -Q, Q}, "y'");
  }
}

// Q = sigma (P_from - P_to) / R; its drive P_from - P_to decides sigma. Into a
// viscoelastic node the drive depends on the valve's own flow: open, it is
// (P_L - V/C) R / (R + gamma); shut, P_L - V/C.
TEST(ModelElements, ValveConductsOnlyWhenOpenAndDrivesItsRoot) {
  const auto c = compiled(capacitor_a + branch("valve", "L", "a"));
  ASSERT_EQ(c.valves, std::vector<std::size_t>{0});
  detail::ModeCache modes(c);
  const auto v = compiled(viscoelastic_v + branch("valve", "L", "v"));
  detail::ModeCache viscous_modes(v);
  for (const auto& s : random_states(2)) {
    const double PL = (ED + ES * s.a) * s.y[0] + U0 * s.a, Q = (PL - s.y[1] / Ca) / R;
    expect_near_all(flows(c, 1, s), {Q}, "open flow");
    expect_near_all(flows(c, 0, s), {0.0}, "shut flow");
    expect_near_all(derivative(modes, 1, s), {-Q, Q}, "open y'");
    expect_near_all(derivative(modes, 0, s), {0.0, 0.0}, "shut y'");
    expect_near_all(assembled_residual(c, 0, std::vector<double>{s.a}, s.y, s.yp), s.yp, "shut residual");
    const std::vector<double> activations{s.a};
    for (std::uint32_t open : {0u, 1u}) {
      double drive = 0;
      modes.get(open).valve_drives(activations, s.y.data(), &drive);
      EXPECT_NEAR(drive, PL - s.y[1] / Ca, 1e-12 * (1 + std::abs(drive))) << open;
      viscous_modes.get(open).valve_drives(activations, s.y.data(), &drive);
      const double elastic = PL - s.y[1] / Cv, expected = open ? elastic * R / (R + gamma_v) : elastic;
      EXPECT_NEAR(drive, expected, 1e-12 * (1 + std::abs(expected))) << open;
    }
  }
}

// L dQ/dt = P_from - P_to - R Q, with Q an unknown after the volumes.
TEST(ModelElements, ResistorInductorRowAndFlowState) {
  const auto c = compiled(capacitor_a + capacitor_b +
                          branch("inductor", "a", "b", "inductance = \"L\"\ninitial_flow_ml_s = 2.5\n"));
  ASSERT_EQ(c.state_size, 4u);
  EXPECT_EQ(c.initial_state[3], 2.5);
  detail::ModeCache modes(c);
  for (const auto& s : random_states(4)) {
    const double Q = s.y[3], Pa = s.y[1] / Ca, Pb = s.y[2] / Cb;
    expect_near_all(flows(c, 0, s), {Q}, "flow");
    expect_near_all(assembled_residual(c, 0, std::vector<double>{s.a}, s.y, s.yp),
                    {s.yp[0], s.yp[1] + Q, s.yp[2] - Q, Pa - Pb - R * Q - L * s.yp[3]}, "residual");
    expect_near_all(derivative(modes, 0, s), {0.0, -Q, Q, (Pa - Pb - R * Q) / L}, "y'");
  }
  const Circuit without_flow = parse_circuit(netlist(capacitor_a + branch("inductor", "L", "a", "inductance = \"L\"\n")), "x.toml");
  EXPECT_EQ(without_flow.branches[0].initial_flow_ml_s, 0.0);
}

std::string error(const std::string& elements) {
  try {
    parse_circuit(netlist(elements), "elements.toml");
  } catch (const bcg::Error& e) {
    return e.found() + "; expected " + e.expected();
  }
  return "no error";
}

TEST(ModelElementKeys, EachKindReadsItsValues) {
  const Circuit circuit = parse_circuit(
      netlist(capacitor_a + viscoelastic_v + branch("resistor", "a", "v") + branch("valve", "L", "a") +
              branch("inductor", "v", "L", "inductance = \"L + 0.001\"\n")),
      "elements.toml");
  auto keys = [](const std::vector<ElementValue>& values) {
    std::string list;
    for (const auto& v : values) list += v.key + "=" + v.expression.text + " ";
    return list;
  };
  ASSERT_EQ(circuit.nodes.size(), 3u);
  EXPECT_EQ(circuit.nodes[0].kind, "chamber");
  EXPECT_EQ(keys(circuit.nodes[0].values), "diastolic_elastance=ED systolic_elastance=ES source=U0 activation_rate=q ");
  EXPECT_EQ(circuit.nodes[1].kind, "capacitor");
  EXPECT_EQ(keys(circuit.nodes[1].values), "capacitance=Ca ");
  EXPECT_EQ(circuit.nodes[2].kind, "viscoelastic");
  EXPECT_EQ(keys(circuit.nodes[2].values), "capacitance=Cv viscosity=gv ");
  ASSERT_EQ(circuit.branches.size(), 3u);
  EXPECT_EQ(circuit.branches[0].kind, "resistor");
  EXPECT_EQ(circuit.branches[1].kind, "valve");
  EXPECT_EQ(keys(circuit.branches[1].values), "resistance=R ");
  EXPECT_EQ(circuit.branches[2].kind, "inductor");
  EXPECT_EQ(keys(circuit.branches[2].values), "resistance=R inductance=L + 0.001 ");
  EXPECT_NEAR(circuit.branches[2].values[1].expression.evaluate(circuit.parameters), L + 0.001, 1e-15);
}

TEST(ModelElementKeys, EachKindRefusesOtherKindsKeys) {
  EXPECT_EQ(error("[[nodes]]\nname = \"x\"\nkind = \"chamber\"\ncapacitance = \"Ca\"\n"),
            "unknown key 'capacitance'; expected one of name, kind, diastolic_elastance, systolic_elastance, "
            "source, activation_rate, y_cm, initial_volume_ml");
  EXPECT_EQ(error("[[nodes]]\nname = \"x\"\nkind = \"capacitor\"\ncapacitance = \"Ca\"\nviscosity = \"gv\"\n"
                  "initial_pressure_mmHg = 1.0\n"),
            "'viscosity' on a linear capacitor; expected kind = \"viscoelastic\" for a wall viscosity");
  EXPECT_EQ(error("[[nodes]]\nname = \"x\"\nkind = \"viscoelastic\"\ncapacitance = \"Cv\"\nsource = \"U0\"\n"),
            "unknown key 'source'; expected one of name, kind, capacitance, viscosity, y_cm, "
            "initial_pressure_mmHg, initial_volume_ml");
  EXPECT_EQ(error("[[nodes]]\nname = \"x\"\nkind = \"viscoelastic\"\ncapacitance = \"Cv\"\ninitial_volume_ml = 1.0\n"),
            "no 'viscosity'; expected a 'viscosity' string");
  EXPECT_EQ(error(capacitor_a + branch("resistor", "L", "a", "inductance = \"L\"\n")),
            "unknown key 'inductance'; expected one of name, kind, from, to, resistance");
  EXPECT_EQ(error(capacitor_a + branch("valve", "L", "a", "initial_flow_ml_s = 1.0\n")),
            "unknown key 'initial_flow_ml_s'; expected one of name, kind, from, to, resistance");
  EXPECT_EQ(error(capacitor_a + branch("inductor", "L", "a", "inductance = \"L\"\ny_cm = 1.0\n")),
            "unknown key 'y_cm'; expected one of name, kind, from, to, resistance, inductance, initial_flow_ml_s");
  EXPECT_EQ(error("[[nodes]]\nname = \"x\"\nkind = \"chamber\"\ndiastolic_elastance = \"ED\"\n"
                  "systolic_elastance = \"ES\"\nsource = \"U0\"\nactivation_rate = \"q\"\ninitial_pressure_mmHg = 1.0\n"),
            "unknown key 'initial_pressure_mmHg'; expected one of name, kind, diastolic_elastance, "
            "systolic_elastance, source, activation_rate, y_cm, initial_volume_ml");
  EXPECT_EQ(error("[[nodes]]\nname = \"x\"\nkind = \"inductor\"\n"),
            "kind = \"inductor\"; expected \"chamber\", \"capacitor\" or \"viscoelastic\"");
  EXPECT_EQ(error(branch("capacitor", "L", "L")),
            "kind = \"capacitor\"; expected \"resistor\", \"valve\" or \"inductor\"");
}

TEST(ModelElementKeys, EachKindChecksItsValues) {
  auto invalid = [](const std::string& elements, const char* name, double value) {
    const Circuit circuit = parse_circuit(netlist(elements), "elements.toml");
    Parameters p = circuit.parameters;
    p.set(name, value);
    try {
      circuit.validate(p);
    } catch (const bcg::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string with_a = capacitor_a + branch("resistor", "L", "a");
  const std::string with_v = viscoelastic_v + branch("resistor", "L", "v");
  EXPECT_EQ(invalid(with_a, "ES", -1),
            "parameter ES (node L): found ES = -1; expected a non-negative elastance (mmHg/ml)");
  EXPECT_EQ(invalid(with_a, "q", 0),
            "parameter q (node L): found q = 0; expected a positive activation steepness");
  EXPECT_EQ(invalid(with_a, "Ca", 0),
            "parameter Ca (node a): found Ca = 0; expected a positive capacitance (ml/mmHg)");
  EXPECT_EQ(invalid(with_v, "gv", -0.5),
            "parameter gv (node v): found gv = -0.5; expected a non-negative wall viscosity gamma (mmHg s/ml)");
  EXPECT_EQ(invalid(with_v, "gv", 0), "no error");
  EXPECT_EQ(invalid(capacitor_a + branch("valve", "L", "a"), "R", -2),
            "parameter R (branch L_a): found R = -2; expected a positive resistance (mmHg s/ml)");
  EXPECT_EQ(invalid(capacitor_a + branch("inductor", "L", "a", "inductance = \"L\"\n"), "L", 0),
            "parameter L (branch L_a): found L = 0; expected a positive inductance (mmHg s^2/ml)");
}

}  // namespace
