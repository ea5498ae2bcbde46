// bcg._bcg.simulate and bcg._bcg.parameters: the model as `bcg simulate` and
// `bcg parameters` run it.
#include <pybind11/stl.h>

#include "convert.hpp"
#include "handles.hpp"
#include "model_options.hpp"

namespace bcg::python {
namespace {

tools::ModelOptions model_options(const std::string& circuit_file, const std::string& parameters_file,
                                  const std::vector<std::string>& sets, const std::string& preset) {
  tools::ModelOptions options;
  options.circuit_file = circuit_file;
  options.parameters_file = parameters_file;
  options.sets = sets;
  options.preset = preset;
  return options;
}

SimulationHandle simulate(const tools::ModelOptions& options, int cycles, bool steady, double dt, double rtol,
                          double atol) {
  if (cycles < 1) fail_argument("cycles", std::to_string(cycles), "a positive number of cycles");
  if (!(atol >= 0)) fail_argument("atol", std::to_string(atol), "0 (the default, 10 x rtol) or a positive tolerance");
  py::gil_scoped_release unlocked;
  SimulationHandle h{options.circuit(), {}, {}, {}, 0.0};
  h.parameters = options.parameters(h.circuit);
  h.config.cycles = cycles;
  h.config.steady = steady;
  h.config.dt = dt;
  h.config.rtol = rtol;
  h.config.atol = atol;
  h.config.keep_only_last_cycle = true;  // as bcg simulate: simulation.csv is the last cycle
  const auto start = std::chrono::steady_clock::now();
  h.simulation = model::simulate(h.circuit, h.parameters, h.config);
  h.engine_seconds = seconds_since(start);
  return h;
}

py::list parameters(const tools::ModelOptions& options) {
  model::Circuit circuit;
  model::Parameters values;
  {
    py::gil_scoped_release unlocked;
    circuit = options.circuit();
    values = options.parameters(circuit);
  }
  py::list out;
  for (const auto& p : values.items) {
    py::dict d;
    d["name"] = p.name;
    d["value"] = p.value;
    d["unit"] = p.unit;
    d["meaning"] = p.meaning;
    if (p.has_range()) d["range"] = py::make_tuple(p.range_low, p.range_high);
    out.append(d);
  }
  return out;
}

}  // namespace

void add_model(py::module_& m) {
  py::class_<tools::ModelOptions>(m, "_ModelOptions");
  m.def("model_options", &model_options, py::arg("circuit"), py::arg("parameters"), py::arg("sets"),
        py::arg("preset"), "--circuit, --parameters, --set NAME=VALUE..., --preset (empty: not given).");

  py::class_<SimulationHandle>(m, "_Simulation", "A model run (see bcg.Simulation).")
      .def_property_readonly("series",
                             [](const SimulationHandle& h) { return columns_dict(tools::simulation_columns(h.simulation)); })
      .def_property_readonly("metrics",
                             [](const SimulationHandle& h) { return to_python(tools::metrics_json(h.simulation.metrics)); })
      .def_property_readonly("parameters",
                             [](const SimulationHandle& h) {
                               py::dict d;
                               for (const auto& p : h.parameters.items) d[py::str(p.name)] = p.value;
                               return d;
                             })
      .def_property_readonly("circuit_name", [](const SimulationHandle& h) { return h.circuit.name; })
      .def_property_readonly("dt_s", [](const SimulationHandle& h) { return h.simulation.dt; })
      .def_property_readonly("engine_seconds", [](const SimulationHandle& h) { return h.engine_seconds; })
      .def_property_readonly("period_s",
                             [](const SimulationHandle& h) { return h.circuit.period.evaluate(h.parameters); })
      .def_property_readonly("stats", [](const SimulationHandle& h) {
        const auto& s = h.simulation.stats;
        py::dict d;
        d["steps"] = s.steps;
        d["rhs_evaluations"] = s.rhs_evaluations;
        d["jacobian_evaluations"] = s.jacobian_evaluations;
        d["error_test_failures"] = s.error_test_failures;
        d["valve_switches"] = s.valve_switches;
        d["restarts"] = s.restarts;
        return d;
      });

  m.def("simulate", &simulate, py::arg("model"), py::arg("cycles"), py::arg("steady"), py::arg("dt"), py::arg("rtol"),
        py::arg("atol"), "bcg simulate (see bcg.simulate).");
  m.def("parameters", &parameters, py::arg("model"), "bcg parameters --json (see bcg.parameters).");
}

}  // namespace bcg::python
