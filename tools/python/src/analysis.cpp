// bcg._bcg.compare_*, fit and sensitivity: the measured template against the
// model as `bcg compare`, `bcg fit` and `bcg sensitivity` compose them.
#include <tuple>

#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "bcg/compare/fit.hpp"
#include "bcg/compare/sources.hpp"
#include "bcg/helper_task.hpp"
#include "comparison.hpp"
#include "convert.hpp"
#include "fit_outputs.hpp"
#include "handles.hpp"
#include "parallel.hpp"
#include "study.hpp"

namespace bcg::python {
namespace {

/// The simulated side: a simulation run before, a `bcg simulate` folder, or a run of `model`.
tools::SimulatedSide simulated_side(const SimulationHandle* simulation, const std::string& simulation_dir,
                                    const tools::ModelOptions& model, bool fit_heart_rate,
                                    const dsp::BandpassConfig& band, double cycle_s,
                                    std::optional<double> measured_beat_s) {
  if (!simulation) {
    tools::SimulatedSideOptions options{model, simulation_dir, fit_heart_rate};
    return tools::simulated_side(options, band, cycle_s, measured_beat_s);
  }
  if (fit_heart_rate)
    fail_argument("fit_heart_rate", "together with a simulation", "one of them: a given simulation is not re-run");
  if (!model.sets.empty() || !model.preset.empty() || !model.parameters_file.empty() || !model.circuit_file.empty())
    fail_argument("simulation", "together with model parameters, a preset or a circuit",
                  "one of them: a given simulation is not re-run");
  return tools::simulated_side_of(simulation->circuit, simulation->parameters, simulation->simulation, band, cycle_s);
}

using ComparisonOut = std::tuple<py::object, py::dict>;

ComparisonOut comparison_out(const compare::Comparison& c) {
  return {to_python(nlohmann::json::parse(compare::comparison_json(c))), columns_dict(tools::comparison_columns(c))};
}

double subject_mass(std::optional<double> given, std::optional<double> recorded) {
  if (given) return *given;
  if (recorded) return *recorded;
  fail_argument("mass_kg", "no subject mass in the recording", "mass_kg=M (f_A = M a)");
}

ComparisonOut compare_result(const ResultHandle& h, const SimulationHandle* simulation,
                             const std::string& simulation_dir, std::optional<double> mass_kg, bool fit_heart_rate,
                             const tools::ModelOptions& model) {
  compare::Comparison comparison;
  {
    py::gil_scoped_release unlocked;
    const auto& r = h.result;
    const double cycle_s = double(r.overall.acc.size()) * r.overall.dt_s;
    // As `bcg report`: a template in unknown units is compared by shape, not times a mass.
    const compare::Cycle measured =
        r.calibrated ? compare::measured_cycle(r.overall, subject_mass(mass_kg, h.subject_mass_kg))
                     : compare::Cycle{r.overall.dt_s, r.overall.acc, r.overall.vel, r.overall.disp};
    const auto side = simulated_side(simulation, simulation_dir, model, fit_heart_rate, h.config.bandpass, cycle_s,
                                     r.median_beat_s);
    comparison = compare::compare(measured, side.cycle);
  }
  return comparison_out(comparison);
}

ComparisonOut compare_template(const std::filesystem::path& template_csv, const SimulationHandle* simulation,
                               const std::string& simulation_dir, std::optional<double> mass_kg, bool fit_heart_rate,
                               const tools::ModelOptions& model) {
  compare::Comparison comparison;
  {
    py::gil_scoped_release unlocked;
    if (!mass_kg) fail_argument("mass_kg", "no subject mass for a template.csv", "mass_kg=M (f_A = M a)");
    // As `bcg compare --template`.
    const auto [measured, pipeline] = tools::measured_side(template_csv, *mass_kg);
    const double cycle_s = double(measured.fA_dyne.size()) * measured.dt_s;
    const auto side = simulated_side(simulation, simulation_dir, model, fit_heart_rate, pipeline.bandpass, cycle_s,
                                     fit_heart_rate ? tools::median_beat_beside(template_csv) : std::nullopt);
    comparison = compare::compare(measured, side.cycle);
  }
  return comparison_out(comparison);
}

// bcg fit of `target_of()`'s target: the config from the arguments, then the
// fit and the fitted model's run, all without the GIL.
template <class TargetOf>
std::tuple<py::object, SimulationHandle> fit_with(TargetOf target_of, const std::vector<std::string>& names,
                                                  const std::vector<std::tuple<std::string, double, double>>& bounds,
                                                  std::size_t starts, std::size_t max_iterations, std::size_t threads,
                                                  const tools::ModelOptions& model) {
  std::string fit_json;
  SimulationHandle fitted;
  {
    py::gil_scoped_release unlocked;
    compare::FitConfig config;
    for (const auto& name : names) config.parameters.push_back({name, 0.0, 0.0});
    if (config.parameters.empty()) fail_argument("params", "no parameter", "names such as [\"qL\", \"ELS\", \"ELD\"]");
    for (const auto& [name, low, high] : bounds) {
      auto it = std::find_if(config.parameters.begin(), config.parameters.end(),
                             [&](const auto& s) { return s.name == name; });
      if (it == config.parameters.end()) fail_argument("bounds", "bounds for " + name, "a parameter named in params");
      if (low == 0.0 && high == 0.0) fail_argument("bounds " + name, "0:0", "(low, high) with low < high");
      it->low = low;
      it->high = high;
    }
    if (starts < 1) fail_argument("starts", "0", "at least 1");
    if (max_iterations < 1) fail_argument("max_iterations", "0", "at least 1");
    config.starts = starts;
    config.max_iterations = max_iterations;
    config.threads = threads;
    fitted.circuit = model.circuit();
    const auto parameters = model.parameters(fitted.circuit);
    const compare::FitTarget target = target_of();
    const auto result = compare::fit(fitted.circuit, parameters, target, config);
    fit_json = compare::fit_json(result);
    // The fitted model as bcg fit runs it for its simulation.csv and metrics.json.
    fitted.parameters = result.fitted;
    fitted.simulation = model::simulate(fitted.circuit, fitted.parameters, fitted.config);
  }
  return {to_python(nlohmann::json::parse(fit_json)), std::move(fitted)};
}

std::tuple<py::object, SimulationHandle> fit(const ResultHandle& h, const std::vector<std::string>& names,
                                             const std::vector<std::tuple<std::string, double, double>>& bounds,
                                             std::optional<double> mass_kg, const std::vector<std::string>& signals,
                                             std::size_t starts, std::size_t max_iterations, std::size_t threads,
                                             const tools::ModelOptions& model) {
  return fit_with(
      [&] {
        // As `bcg fit RECORDING`: the mass only for a calibrated template.
        const double mass = h.result.calibrated ? subject_mass(mass_kg, h.subject_mass_kg) : 0.0;
        return compare::fit_target(h.result, mass, signals, h.config.bandpass);
      },
      names, bounds, starts, max_iterations, threads, model);
}

// As `bcg fit --template DIR/template.csv`.
std::tuple<py::object, SimulationHandle> fit_template(const std::string& template_csv,
                                                      const std::vector<std::string>& names,
                                                      const std::vector<std::tuple<std::string, double, double>>& bounds,
                                                      std::optional<double> mass_kg,
                                                      const std::vector<std::string>& signals, std::size_t starts,
                                                      std::size_t max_iterations, std::size_t threads,
                                                      const tools::ModelOptions& model) {
  return fit_with([&] { return tools::fit_target_from_template(template_csv, mass_kg, signals); }, names, bounds,
                  starts, max_iterations, threads, model);
}

py::dict runs_dict(const tools::Study& study, const tools::StudyDesign& design,
                   const std::vector<tools::RunResult>& runs) {
  const std::size_t n = runs.size();
  std::vector<double> run(n);
  std::vector<std::vector<double>> values(study.names.size(), std::vector<double>(n));
  std::vector<std::vector<double>> features(tools::feature_names().size(),
                                            std::vector<double>(n, std::numeric_limits<double>::quiet_NaN()));
  py::list status, reason;
  for (std::size_t r = 0; r < n; ++r) {
    run[r] = double(r);
    const auto point = tools::run_parameters(study, design, r);
    for (std::size_t p = 0; p < point.size(); ++p) values[p][r] = point[p];
    for (std::size_t f = 0; f < runs[r].features.size(); ++f) features[f][r] = runs[r].features[f];
    status.append(runs[r].ok ? "ok" : "failed");
    reason.append(runs[r].reason);
  }
  py::dict d;
  py::array_t<std::int64_t> index(static_cast<py::ssize_t>(n));
  for (std::size_t r = 0; r < n; ++r) index.mutable_at(static_cast<py::ssize_t>(r)) = static_cast<std::int64_t>(r);
  d["run"] = index;
  d["status"] = status;
  for (std::size_t p = 0; p < study.names.size(); ++p) d[py::str(study.names[p])] = owning_array(std::move(values[p]));
  for (std::size_t f = 0; f < features.size(); ++f)
    d[py::str(tools::feature_names()[f])] = owning_array(std::move(features[f]));
  d["reason"] = reason;
  return d;
}

std::tuple<py::object, py::dict> sensitivity(const tools::StudyRequest& request, int threads) {
  nlohmann::ordered_json indices;
  tools::Study study;
  std::vector<tools::RunResult> runs;
  std::optional<tools::StudyDesign> design;
  {
    py::gil_scoped_release unlocked;
    const tools::Study asked = tools::study_from_request(request);
    // As `bcg sensitivity`: the study read back from its study.toml, so that its numbers are a resumed study's.
    study = tools::parse_study(tools::study_toml(asked), "study.toml", asked.circuit.source_text);
    design = tools::study_design(study);
    runs.resize(design->runs());
    tools::parallel_for(runs.size(), tools::worker_count(threads), [&](std::size_t run) {
      runs[run] = tools::evaluate_run(study, tools::run_parameters(study, *design, run));
    });
    indices = tools::indices_json(study, tools::study_indices(study, *design, runs), runs);
  }
  return {to_python(indices), runs_dict(study, *design, runs)};
}

tools::StudyRequest study_request(const tools::ModelOptions& model, const std::string& method,
                                  const std::string& params, double range_pct, const std::vector<std::string>& bounds,
                                  std::optional<std::size_t> samples, std::optional<std::size_t> trajectories,
                                  std::optional<int> levels, std::uint64_t seed, std::size_t bootstrap,
                                  double confidence, int cycles, bool steady) {
  if (method != "morris" && method != "sobol") fail_argument("method", "'" + method + "'", "morris or sobol");
  if (cycles < 1) fail_argument("cycles", std::to_string(cycles), "a positive number of cycles");
  tools::StudyRequest r;
  r.model = model;
  r.method = method;
  r.params = params;
  r.range_pct = range_pct;
  r.bounds = bounds;
  r.samples = samples;
  r.trajectories = trajectories;
  r.levels = levels;
  r.seed = seed;
  r.bootstrap = bootstrap;
  r.confidence = confidence;
  r.cycles = cycles;
  r.steady = steady;
  return r;
}

}  // namespace

void add_analysis(py::module_& m) {
  m.def("compare_result", &compare_result, py::arg("result"), py::arg("simulation").none(true),
        py::arg("simulation_dir"), py::arg("mass_kg"), py::arg("fit_heart_rate"), py::arg("model"),
        "A processed recording against the model (see bcg.compare).");
  m.def("compare_template", &compare_template, py::arg("template"), py::arg("simulation").none(true),
        py::arg("simulation_dir"), py::arg("mass_kg"), py::arg("fit_heart_rate"), py::arg("model"),
        "bcg compare --template (see bcg.compare).");
  m.def("fit", &fit, py::arg("result"), py::arg("params"), py::arg("bounds"), py::arg("mass_kg"), py::arg("signals"),
        py::arg("starts"), py::arg("max_iterations"), py::arg("threads"), py::arg("model"),
        "bcg fit on a processed recording (see bcg.fit).");
  m.def("fit_template", &fit_template, py::arg("template_csv"), py::arg("params"), py::arg("bounds"),
        py::arg("mass_kg"), py::arg("signals"), py::arg("starts"), py::arg("max_iterations"), py::arg("threads"),
        py::arg("model"), "bcg fit --template on a template.csv of bcg process (see bcg.fit).");
  py::class_<tools::StudyRequest>(m, "_StudyRequest");
  m.def("study_request", &study_request, py::arg("model"), py::arg("method"), py::arg("params"), py::arg("range_pct"),
        py::arg("bounds"), py::arg("samples"), py::arg("trajectories"), py::arg("levels"), py::arg("seed"),
        py::arg("bootstrap"), py::arg("confidence"), py::arg("cycles"), py::arg("steady"),
        "A study as bcg sensitivity is asked for it.");
  m.def("sensitivity", &sensitivity, py::arg("request"), py::arg("threads"),
        "bcg sensitivity in this process (see bcg.sensitivity).");
}

}  // namespace bcg::python
