#include "model_options.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include <toml++/toml.h>

#include "bcg/dsp/filter.hpp"
#include "bcg/error.hpp"

namespace bcg::tools {

void ModelOptions::add_to(CLI::App& command, bool with_preset) {
  command.add_option("--circuit", circuit_file, "Netlist TOML to run instead of the built-in circuit (see `bcg circuit`)");
  command.add_option("--parameters", parameters_file, "parameters.toml of an earlier run: its values replace the defaults");
  command.add_option("--set", sets, "NAME=VALUE: set one parameter (repeatable), e.g. --set qL=4.712")->take_all();
  if (with_preset)
    command.add_option("--preset", preset, "hfref:PCT lowers qL by PCT %; hfpef:PCT raises ELD by PCT % (section IV-C)");
}

model::Circuit ModelOptions::circuit() const {
  return circuit_file.empty() ? model::default_circuit() : model::load_circuit(circuit_file);
}

model::Parameters ModelOptions::parameters(const model::Circuit& circuit) const {
  model::Parameters p = circuit.parameters;
  if (!parameters_file.empty()) {
    toml::table root;
    try {
      root = toml::parse_file(parameters_file);
    } catch (const toml::parse_error& e) {
      fail_data(parameters_file + ":" + std::to_string(e.source().begin.line), std::string(e.description()),
                "a parameters.toml as bcg simulate writes it");
    }
    const toml::table* table = root["parameters"].as_table();
    if (!table) fail_data(parameters_file, "no [parameters] table", "a parameters.toml as bcg simulate writes it");
    for (const auto& [key, node] : *table) {
      const auto value = node.value<double>();
      const std::string where = parameters_file + ":" + std::to_string(node.source().begin.line);
      if (!value) fail_data(where, "parameter " + std::string(key.str()) + " that is not a number", "a number");
      if (!p.find(key.str()))
        fail_data(where, "parameter " + std::string(key.str()) + " unknown to circuit " + circuit.name,
                  "a parameter of the circuit (see `bcg parameters`)");
      p.set(key.str(), *value);
    }
  }
  if (!preset.empty()) model::apply_preset(p, preset);
  for (const auto& assignment : sets) p.set_from_text(assignment);
  circuit.validate(p);
  return p;
}

nlohmann::ordered_json metrics_json(const model::Metrics& m) {
  auto ventricle = [](const model::VentricleMetrics& v) {
    nlohmann::ordered_json j;
    j["EDV"] = v.EDV;
    j["ESV"] = v.ESV;
    j["SV"] = v.SV;
    j["EF"] = v.EF;
    j["CO"] = v.CO;
    j["EDP"] = v.EDP;
    return j;
  };
  nlohmann::ordered_json j;
  j["LV"] = ventricle(m.left);
  j["RV"] = ventricle(m.right);
  j["aorta"] = {{"systolic", m.aortic_systolic}, {"diastolic", m.aortic_diastolic}, {"mean", m.aortic_mean}};
  j["cycles"] = m.cycles;
  j["volume_drift"] = m.volume_drift;
  return j;
}

std::vector<double> filtered_last_cycle_fA(const model::Simulation& sim) {
  const auto range = sim.last_cycle();
  const auto first = sim.fA_dyne.begin() + static_cast<std::ptrdiff_t>(range.first);
  const std::vector<double> cycle(first, first + static_cast<std::ptrdiff_t>(range.count));
  return dsp::bandpass_periodic(cycle, 1.0 / sim.dt);
}

namespace {
void append_number(std::string& out, double v) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, v);  // shortest exact round trip
  out.append(buffer, result.ptr);
}
}  // namespace

void write_text_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) fail_data(path.string(), "a file that cannot be written", "a writable output folder");
}

void write_simulation_csv(const std::filesystem::path& path, const model::Simulation& sim) {
  const auto range = sim.last_cycle();
  const auto filtered = filtered_last_cycle_fA(sim);
  std::string out = "time_s";
  for (const auto& n : sim.node_names) out += ",V_" + n + "_ml";
  for (const auto& b : sim.branch_names) out += ",Q_" + b + "_ml_s";
  for (const auto& n : sim.node_names) out += ",P_" + n + "_mmHg";
  out += ",fD_g_cm,fV_g_cm_s,fA_dyne,fV_exact_g_cm_s,fA_exact_dyne,fA_filtered_dyne\n";
  // Written 64 KiB at a time: a fresh process faults in every page of a
  // buffer as large as the file (0.75 MB), and page faults are slow here.
  std::ofstream file(path, std::ios::binary);
  constexpr std::size_t block = std::size_t(1) << 16;
  out.reserve(block + 32 * (2 * sim.node_names.size() + sim.branch_names.size() + 7));
  for (std::size_t r = 0; r < range.count; ++r) {
    const std::size_t i = range.first + r;
    append_number(out, static_cast<double>(r) * sim.dt);
    auto column = [&](double v) {
      out += ',';
      append_number(out, v);
    };
    for (const auto& v : sim.volume_ml) column(v[i]);
    for (const auto& q : sim.flow_ml_s) column(q[i]);
    for (const auto& p : sim.pressure_mmHg) column(p[i]);
    column(sim.fD_g_cm[i]);
    column(sim.fV_g_cm_s[i]);
    column(sim.fA_dyne[i]);
    column(sim.fV_exact_g_cm_s[i]);
    column(sim.fA_exact_dyne[i]);
    column(filtered[r]);
    out += '\n';
    if (out.size() >= block) {
      file.write(out.data(), std::streamsize(out.size()));
      out.clear();
    }
  }
  file.write(out.data(), std::streamsize(out.size()));
  file.close();
  if (!file) fail_data(path.string(), "a file that cannot be written", "a writable output folder");
}

void write_parameters_toml(const std::filesystem::path& path, const model::Circuit& circuit,
                           const model::Parameters& parameters, const model::SimulationConfig& config) {
  std::ostringstream out;
  out << "# The parameters of this run (circuit " << circuit.name << "); bcg simulate --parameters reads it back.\n";
  out << "[simulation]\n";
  out << "circuit = \"" << circuit.name << "\"\n";
  if (config.steady) out << "steady = true\n";
  else out << "cycles = " << config.cycles << "\n";
  auto number = [](double v) {
    std::string text;
    append_number(text, v);
    if (text.find_first_of(".eEn") == std::string::npos) text += ".0";  // a TOML float
    return text;
  };
  out << "rtol = " << number(config.rtol) << "\natol = " << number(model::effective_atol(config))
      << "  # ml, ml/s\ndt_s = " << number(config.dt)
      << "\n\n[parameters]\n";
  for (const auto& p : parameters.items)
    out << p.name << " = " << number(p.value) << "  # " << p.unit << ": " << p.meaning << "\n";
  write_text_file(path, out.str());
}

}  // namespace bcg::tools
