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

std::string read_text_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream all;
  all << in.rdbuf();
  return all.str();
}

void write_text_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) fail_data(path.string(), "a file that cannot be written", "a writable output folder");
}

std::vector<NamedColumn> simulation_columns(const model::Simulation& sim) {
  const auto range = sim.last_cycle();
  auto last_cycle = [&](const std::vector<double>& series) {
    const auto first = series.begin() + static_cast<std::ptrdiff_t>(range.first);
    return std::vector<double>(first, first + static_cast<std::ptrdiff_t>(range.count));
  };
  std::vector<NamedColumn> columns;
  std::vector<double> time(range.count);
  for (std::size_t r = 0; r < range.count; ++r) time[r] = static_cast<double>(r) * sim.dt;
  columns.push_back({"time_s", std::move(time)});
  for (std::size_t n = 0; n < sim.node_names.size(); ++n)
    columns.push_back({"V_" + sim.node_names[n] + "_ml", last_cycle(sim.volume_ml[n])});
  for (std::size_t b = 0; b < sim.branch_names.size(); ++b)
    columns.push_back({"Q_" + sim.branch_names[b] + "_ml_s", last_cycle(sim.flow_ml_s[b])});
  for (std::size_t n = 0; n < sim.node_names.size(); ++n)
    columns.push_back({"P_" + sim.node_names[n] + "_mmHg", last_cycle(sim.pressure_mmHg[n])});
  columns.push_back({"fD_g_cm", last_cycle(sim.fD_g_cm)});
  columns.push_back({"fV_g_cm_s", last_cycle(sim.fV_g_cm_s)});
  columns.push_back({"fA_dyne", last_cycle(sim.fA_dyne)});
  columns.push_back({"fV_exact_g_cm_s", last_cycle(sim.fV_exact_g_cm_s)});
  columns.push_back({"fA_exact_dyne", last_cycle(sim.fA_exact_dyne)});
  columns.push_back({"fA_filtered_dyne", filtered_last_cycle_fA(sim)});
  return columns;
}

void write_simulation_csv(const std::filesystem::path& path, const model::Simulation& sim) {
  const auto columns = simulation_columns(sim);
  std::string out;
  for (const auto& c : columns) out += (out.empty() ? "" : ",") + c.name;
  out += '\n';
  // Written 64 KiB at a time: a fresh process faults in every page of a
  // buffer as large as the file (0.75 MB), and page faults are slow here.
  std::ofstream file(path, std::ios::binary);
  constexpr std::size_t block = std::size_t(1) << 16;
  out.reserve(block + 32 * columns.size());
  const std::size_t rows = columns.front().values.size();
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (c) out += ',';
      append_number(out, columns[c].values[r]);
    }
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
