#include "study.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "bcg/compare.hpp"
#include "bcg/compare/sources.hpp"
#include "bcg/error.hpp"
#include "interrupt.hpp"
#include "model_options.hpp"

namespace bcg::tools {
namespace fs = std::filesystem;

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();
const char* const study_layout = "a study.toml written by bcg sensitivity";

// The shortest text that reads back to the same double; NaN as an empty CSV cell.
std::string exact(double v) {
  if (std::isnan(v)) return {};
  char buffer[32];
  return std::string(buffer, std::to_chars(buffer, buffer + sizeof buffer, v).ptr);
}

std::string toml_float(double v) {
  std::string text = exact(v);
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

double peak_to_peak(const std::vector<double>& x) {
  const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
  return x.empty() ? nan : *hi - *lo;
}

}  // namespace

const char* method_name(Method method) { return method == Method::morris ? "morris" : "sobol"; }

const std::vector<std::string>& feature_names() {
  static const std::vector<std::string> names{
      "LV_SV_ml",     "LV_EF_percent", "LV_CO_l_min",  "LV_EDP_mmHg",   "aortic_systolic_mmHg",
      "aortic_diastolic_mmHg", "fD_pp_g_cm", "fV_pp_g_cm_s", "J_dyne", "J_t_s",
      "K_dyne",       "K_t_from_J_s",  "L_dyne",       "L_t_from_J_s"};
  return names;
}

std::vector<double> simulation_features(const model::Simulation& sim) {
  const auto& m = sim.metrics;
  // The BCG as the measurement would see it: through the recording's band-pass.
  const compare::Cycle cycle = compare::simulated_cycle(sim, dsp::BandpassConfig{});
  const compare::Waves waves = compare::annotate_waves(cycle.fA_dyne, cycle.dt_s);
  const compare::Wave &J = waves[1], &K = waves[2], &L = waves[3];
  auto amplitude = [](const compare::Wave& w) { return w.present ? w.amplitude : nan; };
  auto from_J = [&](const compare::Wave& w) { return w.present && J.present ? w.t_from_J_s : nan; };
  return {m.left.SV,
          m.left.EF,
          m.left.CO,
          m.left.EDP,
          m.aortic_systolic,
          m.aortic_diastolic,
          peak_to_peak(cycle.fD_g_cm),
          peak_to_peak(cycle.fV_g_cm_s),
          amplitude(J),
          J.present ? J.t_s : nan,
          amplitude(K),
          from_J(K),
          amplitude(L),
          from_J(L)};
}

StudyDesign study_design(const Study& study) {
  StudyDesign d;
  d.method = study.method;
  if (study.method == Method::morris)
    d.morris = model::morris_design(study.names.size(), study.trajectories, study.levels, study.seed);
  else
    d.sobol = model::saltelli_design(study.names.size(), study.samples, study.skip);
  return d;
}

std::vector<double> run_parameters(const Study& study, const StudyDesign& design, std::size_t run) {
  return model::scale(design.points().point(run), study.bounds);
}

RunResult evaluate_run(const Study& study, std::span<const double> values) {
  try {
    model::Parameters p = study.base;
    for (std::size_t i = 0; i < study.names.size(); ++i) p.set(study.names[i], values[i]);
    study.circuit.validate(p);
    model::SimulationConfig config = study.simulation;
    config.keep_only_last_cycle = true;  // the features are the last cycle's
    return {true, simulation_features(model::simulate(study.circuit, p, config)), {}, {}};
  } catch (const std::exception& e) {
    return {false, {}, e.what(), {}};
  }
}

std::string study_toml(const Study& s) {
  std::ostringstream out;
  out << "# A sensitivity study: `bcg sensitivity --resume DIR` continues it and repeats its numbers.\n"
      << "[study]\nmethod = \"" << method_name(s.method) << "\"\n";
  if (s.method == Method::sobol) out << "samples = " << s.samples << "\nskip = " << s.skip << "\n";
  else out << "trajectories = " << s.trajectories << "\nlevels = " << s.levels << "\n";
  out << "seed = " << s.seed << "\nbootstrap = " << s.bootstrap << "\nconfidence = " << toml_float(s.confidence)
      << "\n\n[simulation]\ncircuit = " << toml_string(s.circuit.name) << "\n";
  if (s.custom_circuit) out << "circuit_file = \"circuit.toml\"\n";
  if (s.simulation.steady)
    out << "steady = true\nsteady_tolerance = " << toml_float(s.simulation.steady_tolerance)
        << "\nmax_cycles = " << s.simulation.max_cycles << "\n";
  else
    out << "cycles = " << s.simulation.cycles << "\n";
  // The tolerance used, not 0 for "the default": a resumed study repeats its numbers.
  out << "rtol = " << toml_float(s.simulation.rtol) << "\natol = " << toml_float(model::effective_atol(s.simulation))
      << "\ndt_s = " << toml_float(s.simulation.dt) << "\n\n";
  out << "# The varied parameters, in the design's column order.\n";
  for (std::size_t i = 0; i < s.names.size(); ++i)
    out << "[[vary]]\nname = " << toml_string(s.names[i]) << "\nlow = " << toml_float(s.bounds[i].low)
        << "\nhigh = " << toml_float(s.bounds[i].high) << "\n";
  out << "\n# Every parameter's value when it is not varied.\n[parameters]\n";
  for (const auto& p : s.base.items) out << p.name << " = " << toml_float(p.value) << "\n";
  return out.str();
}

Study parse_study(const std::string& toml_text, const std::string& where, const std::string& circuit_text) {
  toml::table root;
  try {
    root = toml::parse(toml_text, where);
  } catch (const toml::parse_error& e) {
    fail_data(where + ":" + std::to_string(e.source().begin.line), std::string(e.description()), study_layout);
  }
  auto missing = [&](const std::string& key) -> void { fail_data(where, "no " + key, study_layout); };
  auto integer = [&](const auto& node, const std::string& key, long long min) {
    const auto v = node.template value<long long>();
    if (!v) missing(key + " (an integer)");
    if (*v < min) fail_data(where, key + " = " + std::to_string(*v), key + " >= " + std::to_string(min));
    return *v;
  };
  auto number = [&](const auto& node, const std::string& key) {
    const auto v = node.template value<double>();
    if (!v || !std::isfinite(*v)) missing(key + " (a number)");
    return *v;
  };
  Study s;
  const auto method = root["study"]["method"].value<std::string>();
  if (!method || (*method != "sobol" && *method != "morris")) missing("study.method (\"sobol\" or \"morris\")");
  s.method = *method == "morris" ? Method::morris : Method::sobol;
  if (s.method == Method::sobol) {
    s.samples = static_cast<std::size_t>(integer(root["study"]["samples"], "study.samples", 2));
    s.skip = static_cast<std::size_t>(integer(root["study"]["skip"], "study.skip", 0));
  } else {
    s.trajectories = static_cast<std::size_t>(integer(root["study"]["trajectories"], "study.trajectories", 2));
    s.levels = static_cast<int>(integer(root["study"]["levels"], "study.levels", 2));
  }
  s.seed = static_cast<std::uint64_t>(integer(root["study"]["seed"], "study.seed", 0));
  s.bootstrap = static_cast<std::size_t>(integer(root["study"]["bootstrap"], "study.bootstrap", 0));
  s.confidence = number(root["study"]["confidence"], "study.confidence");

  const auto sim = root["simulation"];
  const auto circuit_file = sim["circuit_file"].value<std::string>();
  s.custom_circuit = circuit_file.has_value();
  s.circuit = s.custom_circuit ? model::parse_circuit(circuit_text, *circuit_file) : model::default_circuit();
  const auto circuit_name = sim["circuit"].value<std::string>();
  if (!circuit_name || *circuit_name != s.circuit.name)
    fail_data(where, "simulation.circuit naming another circuit than " + s.circuit.name,
              "the circuit the study ran (circuit.toml beside it, or the built-in one)");
  s.simulation.steady = sim["steady"].value_or(false);
  if (s.simulation.steady) {
    s.simulation.steady_tolerance = number(sim["steady_tolerance"], "simulation.steady_tolerance");
    s.simulation.max_cycles = static_cast<int>(integer(sim["max_cycles"], "simulation.max_cycles", 1));
  } else {
    s.simulation.cycles = static_cast<int>(integer(sim["cycles"], "simulation.cycles", 1));
  }
  s.simulation.rtol = number(sim["rtol"], "simulation.rtol");
  s.simulation.atol = number(sim["atol"], "simulation.atol");
  s.simulation.dt = number(sim["dt_s"], "simulation.dt_s");

  const toml::array* vary = root["vary"].as_array();
  if (!vary || vary->empty()) missing("[[vary]] tables");
  for (const auto& entry : *vary) {
    const auto name = entry.at_path("name").value<std::string>();
    if (!name) missing("vary.name");
    s.names.push_back(*name);
    s.bounds.push_back({number(entry.at_path("low"), "vary.low"), number(entry.at_path("high"), "vary.high")});
  }
  s.base = s.circuit.parameters;
  const toml::table* values = root["parameters"].as_table();
  if (!values) missing("[parameters]");
  for (const auto& [key, node] : *values) {
    const auto v = node.template value<double>();
    if (!v || !s.base.find(key.str()))
      fail_data(where + ":" + std::to_string(node.source().begin.line), "parameters." + std::string(key.str()),
                "a number for a parameter of circuit " + s.circuit.name);
    s.base.set(key.str(), *v);
  }
  return s;
}

void check_study(const Study& s, ErrorKind kind, const std::string& where) {
  auto fail = [&](const std::string& found, const std::string& expected) {
    throw Error(kind, where, found, expected);
  };
  if (s.names.empty()) fail("no parameter to vary", "--params NAME,... or --bounds NAME=LO:HI");
  std::set<std::string> seen;
  for (std::size_t i = 0; i < s.names.size(); ++i) {
    const std::string& name = s.names[i];
    const model::Parameter* p = s.base.find(name);
    if (!p) fail("parameter '" + name + "' unknown to circuit " + s.circuit.name, "a parameter of `bcg parameters`");
    if (!seen.insert(name).second) fail("parameter '" + name + "' twice", "each parameter once");
    const auto [low, high] = s.bounds[i];
    const std::string range = name + " = " + exact(low) + ":" + exact(high);
    if (!std::isfinite(low) || !std::isfinite(high) || !(low < high)) fail("bounds " + range, "LO < HI, both finite");
    // The model's positive parameters (R, C, L, E, timings) lose meaning at zero.
    if (p->value > 0 && low <= 0)
      fail("bounds " + range + " reaching zero for a positive parameter (default " + exact(p->value) + ")", "LO > 0");
    if (p->value < 0 && high >= 0)
      fail("bounds " + range + " reaching zero for a negative parameter (default " + exact(p->value) + ")", "HI < 0");
  }
  if (s.method == Method::sobol) {
    if (s.samples < 8) fail("--samples " + std::to_string(s.samples), "at least 8 base samples for Sobol indices (a power of two, such as 256)");
    if (2 * s.names.size() > 3667) fail(std::to_string(s.names.size()) + " parameters", "at most 1833 for Sobol indices");
  } else {
    if (s.trajectories < 2) fail("--trajectories " + std::to_string(s.trajectories), "at least 2 trajectories for Morris (sigma needs two)");
    if (s.levels < 2 || s.levels % 2 != 0) fail("--levels " + std::to_string(s.levels), "an even number of levels >= 2, such as 4");
  }
  const std::size_t runs = s.method == Method::sobol ? s.samples * (s.names.size() + 2) : s.trajectories * (s.names.size() + 1);
  if (runs > 100'000'000) fail(std::to_string(runs) + " runs", "at most 100000000");
  if (!(s.confidence > 0 && s.confidence < 1)) fail("confidence " + exact(s.confidence), "a level in (0, 1), such as 0.95");
  if (s.bootstrap > 100'000) fail("--bootstrap " + std::to_string(s.bootstrap), "at most 100000 resamples");
  if (s.seed > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
    fail("--seed " + std::to_string(s.seed), "a seed below 2^63");
}

Study read_study(const fs::path& dir) {
  const fs::path toml_path = dir / "study.toml";
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    fail_data(dir.string(), "no folder", "a study folder written by bcg sensitivity --out");
  if (!fs::is_regular_file(toml_path, ec))
    fail_data(dir.string(), "a folder without study.toml", "a study folder written by bcg sensitivity --out");
  auto read = [](const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    if (!in && !in.eof()) fail_data(path.string(), "a file that cannot be read", "a readable file");
    return text.str();
  };
  const std::string text = read(toml_path);
  std::string circuit_text;
  if (text.find("\ncircuit_file = ") != std::string::npos) {
    if (!fs::is_regular_file(dir / "circuit.toml", ec))
      fail_data(dir.string(), "a study of a custom circuit without its circuit.toml", "circuit.toml beside study.toml");
    circuit_text = read(dir / "circuit.toml");
  }
  Study study = parse_study(text, toml_path.string(), circuit_text);
  check_study(study, ErrorKind::bad_data, toml_path.string());
  return study;
}

// ---- runs.csv ----

namespace {

std::string runs_header(const Study& study) {
  std::string h = "run,status";
  for (const auto& n : study.names) h += "," + n;
  for (const auto& f : feature_names()) h += "," + f;
  return h + ",reason\n";
}

// A CSV field in double quotes (quotes doubled), on one line.
std::string quoted_field(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += "\"\"";
    else out += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return out + "\"";
}

std::string run_line(std::size_t run, std::span<const double> values, const RunResult& r) {
  std::string line = std::to_string(run) + (r.ok ? ",ok" : ",failed");
  for (double v : values) line += "," + exact(v);
  for (std::size_t f = 0; f < feature_names().size(); ++f) line += "," + (r.ok ? exact(r.features[f]) : "");
  return line + "," + (r.ok ? "" : quoted_field(r.reason)) + "\n";
}

}  // namespace

RunLog::RunLog(const fs::path& path, const Study& study) : path_(path) {
  std::error_code ec;
  const bool fresh = !fs::exists(path, ec) || fs::file_size(path, ec) == 0;
  file_ = std::fopen(path.c_str(), "ab");
  if (!file_) fail_data(path.string(), "a file that cannot be opened for writing", "a writable study folder");
  if (fresh) {
    const std::string header = runs_header(study);
    if (std::fwrite(header.data(), 1, header.size(), file_) != header.size() || std::fflush(file_) != 0)
      fail_data(path.string(), "a file that cannot be written", "a writable study folder");
  }
}

RunLog::~RunLog() {
  if (file_) std::fclose(file_);
}

void RunLog::append(std::size_t run, std::span<const double> values, const RunResult& result) {
  const std::string line = run_line(run, values, result);
  std::lock_guard lock(mutex_);
  if (std::fwrite(line.data(), 1, line.size(), file_) != line.size() || std::fflush(file_) != 0)
    fail_data(path_.string(), "a file that cannot be written (disk full?)", "a writable study folder");
}

std::map<std::size_t, RunResult> read_finished_runs(const fs::path& path, const Study& study,
                                                    const StudyDesign& design) {
  std::map<std::size_t, RunResult> finished;
  std::error_code ec;
  if (!fs::exists(path, ec)) return finished;  // interrupted before the first run
  std::ifstream in(path, std::ios::binary);
  std::ostringstream all;
  all << in.rdbuf();
  const std::string text = all.str();
  const std::string header = runs_header(study);
  const std::string expected = "runs.csv of this study (" + header.substr(0, header.size() - 1) + ")";
  if (text.empty()) return finished;
  if (text.compare(0, header.size(), header) != 0) {
    if (header.compare(0, text.size(), text) == 0) {  // the header cut short: start afresh
      write_whole(path, "");
      return finished;
    }
    fail_data(path.string() + ":1", "another header", expected);
  }
  const std::size_t values = study.names.size(), features = feature_names().size();
  std::size_t line_start = header.size(), line_number = 1, kept_end = header.size();
  while (line_start < text.size()) {
    ++line_number;
    const std::size_t newline = text.find('\n', line_start);
    if (newline == std::string::npos) break;  // the line being written when the study stopped
    const std::string line = text.substr(line_start, newline - line_start);
    const std::string where = path.string() + ":" + std::to_string(line_number);
    line_start = newline + 1;
    std::vector<std::string> cells;
    std::size_t begin = 0;
    for (std::size_t c = 0; c < 2 + values + features; ++c) {
      const std::size_t comma = line.find(',', begin);
      if (comma == std::string::npos) fail_data(where, "a line with too few columns", expected);
      cells.push_back(line.substr(begin, comma - begin));
      begin = comma + 1;
    }
    std::string reason = line.substr(begin);
    if (reason.size() >= 2 && reason.front() == '"' && reason.back() == '"') {
      std::string unquoted;
      for (std::size_t i = 1; i + 1 < reason.size(); ++i) {
        unquoted += reason[i];
        if (reason[i] == '"') ++i;
      }
      reason = unquoted;
    }
    auto parse = [&](const std::string& cell, const char* what) {
      if (cell.empty()) return nan;
      double v = 0;
      const auto [end, error] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
      if (error != std::errc() || end != cell.data() + cell.size())
        fail_data(where, std::string(what) + " '" + cell + "'", "a number");
      return v;
    };
    std::size_t run = 0;
    const auto [end, error] = std::from_chars(cells[0].data(), cells[0].data() + cells[0].size(), run);
    if (error != std::errc() || end != cells[0].data() + cells[0].size() || run >= design.runs())
      fail_data(where, "run '" + cells[0] + "'", "a run number below " + std::to_string(design.runs()));
    if (cells[1] != "ok" && cells[1] != "failed") fail_data(where, "status '" + cells[1] + "'", "ok or failed");
    const std::vector<double> planned = run_parameters(study, design, run);
    for (std::size_t i = 0; i < values; ++i)
      if (parse(cells[2 + i], "value") != planned[i])
        fail_data(where, "run " + std::to_string(run) + " with " + study.names[i] + " = " + cells[2 + i],
                  exact(planned[i]) + " as the study's design has it (runs.csv of another study?)");
    RunResult r;
    r.ok = cells[1] == "ok";
    if (r.ok)
      for (std::size_t f = 0; f < features; ++f) r.features.push_back(parse(cells[2 + values + f], "feature"));
    else
      r.reason = reason;
    if (!finished.emplace(run, std::move(r)).second)
      fail_data(where, "run " + std::to_string(run) + " a second time", "each run once");
    kept_end = line_start;
  }
  // Drop the cut line so that appending starts on a fresh line.
  if (kept_end < text.size()) write_whole(path, text.substr(0, kept_end));
  return finished;
}

void write_whole(const fs::path& path, const std::string& text) {
  const fs::path temporary = path.parent_path() / ("." + path.filename().string() + ".partial");
  remove_on_interrupt(temporary);
  {
    std::ofstream out(temporary, std::ios::binary);
    out << text;
    out.close();
    if (!out) {
      std::error_code ec;
      fs::remove(temporary, ec);
      keep_on_interrupt(temporary);
      fail_data(path.string(), "a file that cannot be written", "a writable study folder");
    }
  }
  finish_uninterrupted(temporary, [&] { fs::rename(temporary, path); });
}

// ---- indices ----

std::vector<FeatureIndices> study_indices(const Study& study, const StudyDesign& design,
                                          const std::vector<RunResult>& runs) {
  const model::BootstrapConfig bootstrap{study.bootstrap, study.confidence, study.seed};
  std::vector<FeatureIndices> all;
  for (std::size_t f = 0; f < feature_names().size(); ++f) {
    FeatureIndices fi;
    fi.feature = feature_names()[f];
    std::vector<double> y(runs.size(), nan);
    for (std::size_t r = 0; r < runs.size(); ++r)
      if (runs[r].ok) y[r] = runs[r].features[f];
    fi.runs_used = static_cast<std::size_t>(std::count_if(y.begin(), y.end(), [](double v) { return std::isfinite(v); }));
    if (study.method == Method::morris) fi.morris = model::morris_effects(design.morris, y, bootstrap);
    else fi.sobol = model::sobol_indices(design.sobol, y, bootstrap);
    all.push_back(std::move(fi));
  }
  return all;
}

std::string indices_csv(const Study& study, const std::vector<FeatureIndices>& indices) {
  std::string out = study.method == Method::morris ? "feature,parameter,mu,mu_star,sigma,mu_star_conf,effects\n"
                                                   : "feature,parameter,S1,S1_conf,ST,ST_conf,blocks_used\n";
  for (const auto& fi : indices)
    for (std::size_t i = 0; i < study.names.size(); ++i) {
      out += fi.feature + "," + study.names[i];
      if (study.method == Method::morris) {
        const auto& m = fi.morris;
        for (double v : {m.mu[i], m.mu_star[i], m.sigma[i], m.mu_star_conf[i]}) out += "," + exact(v);
        out += "," + std::to_string(m.effects[i]) + "\n";
      } else {
        const auto& s = fi.sobol;
        for (double v : {s.S1[i], s.S1_conf[i], s.ST[i], s.ST_conf[i]}) out += "," + exact(v);
        out += "," + std::to_string(s.blocks_used) + "\n";
      }
    }
  return out;
}

nlohmann::ordered_json indices_json(const Study& study, const std::vector<FeatureIndices>& indices,
                                    const std::vector<RunResult>& runs) {
  nlohmann::ordered_json j;
  j["method"] = method_name(study.method);
  j["runs"] = runs.size();
  nlohmann::ordered_json failures = nlohmann::ordered_json::array();
  for (std::size_t r = 0; r < runs.size(); ++r)
    if (!runs[r].ok) failures.push_back({{"run", r}, {"reason", runs[r].reason}});
  j["failed_runs"] = failures.size();
  auto& parameters = j["parameters"] = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < study.names.size(); ++i)
    parameters.push_back({{"name", study.names[i]}, {"low", study.bounds[i].low}, {"high", study.bounds[i].high}});
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(); };
  auto& features = j["features"] = nlohmann::ordered_json::object();
  for (const auto& fi : indices) {
    nlohmann::ordered_json f;
    f["runs_used"] = fi.runs_used;
    if (study.method == Method::sobol) f["blocks_used"] = fi.sobol.blocks_used;
    for (std::size_t i = 0; i < study.names.size(); ++i) {
      nlohmann::ordered_json p;
      if (study.method == Method::morris) {
        const auto& m = fi.morris;
        p = {{"mu", number(m.mu[i])}, {"mu_star", number(m.mu_star[i])}, {"sigma", number(m.sigma[i])},
             {"mu_star_conf", number(m.mu_star_conf[i])}, {"effects", m.effects[i]}};
      } else {
        const auto& s = fi.sobol;
        p = {{"S1", number(s.S1[i])}, {"S1_conf", number(s.S1_conf[i])}, {"ST", number(s.ST[i])},
             {"ST_conf", number(s.ST_conf[i])}};
      }
      f["indices"][study.names[i]] = p;
    }
    features[fi.feature] = f;
  }
  j["failures"] = failures;
  return j;
}

namespace {

double parse_number(const std::string& text, const std::string& where, const std::string& expected) {
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v))
    fail_usage(where, "'" + text + "'", expected);
  return v;
}

std::vector<std::string> split_names(const std::string& list) {
  std::vector<std::string> names;
  std::size_t begin = 0;
  while (begin <= list.size()) {
    std::size_t comma = list.find(',', begin);
    if (comma == std::string::npos) comma = list.size();
    std::string name = list.substr(begin, comma - begin);
    name.erase(0, name.find_first_not_of(" \t"));
    name.erase(name.find_last_not_of(" \t") + 1);
    if (name.empty()) fail_usage("--params " + list, "an empty name", "NAME,NAME,... such as qL,ELD,ELS");
    names.push_back(name);
    begin = comma + 1;
  }
  return names;
}

}  // namespace

Study study_from_request(const StudyRequest& a) {
  Study s;
  if (a.method.empty()) fail_usage("bcg sensitivity", "no --method", "--method morris or --method sobol (or --resume DIR)");
  s.method = a.method == "morris" ? Method::morris : Method::sobol;
  if (s.method == Method::morris) {
    if (a.samples) fail_usage("--samples", "--samples with --method morris", "--trajectories R (and --levels P) for Morris");
    s.trajectories = a.trajectories.value_or(10);
    s.levels = a.levels.value_or(4);
  } else {
    if (a.trajectories || a.levels)
      fail_usage("--trajectories/--levels", "a Morris option with --method sobol", "--samples N for Sobol");
    s.samples = a.samples.value_or(256);
    s.skip = 16;  // as SALib: the first points of the sequence are skipped, a power of two >= N
    while (s.skip < s.samples) s.skip *= 2;
  }
  s.seed = a.seed;
  s.bootstrap = a.bootstrap;
  s.confidence = a.confidence;
  s.simulation.cycles = a.cycles;
  s.simulation.steady = a.steady;
  s.circuit = a.model.circuit();
  s.custom_circuit = !a.model.circuit_file.empty();
  s.base = a.model.parameters(s.circuit);

  if (!(a.range_pct > 0)) fail_usage("--range-pct", std::to_string(a.range_pct), "a percentage > 0, such as 20");
  if (!a.params.empty()) s.names = split_names(a.params);
  for (const auto& name : s.names) {
    const model::Parameter* p = s.base.find(name);
    if (!p) fail_usage("--params", "parameter '" + name + "' unknown to circuit " + s.circuit.name,
                       "a parameter of `bcg parameters`");
    const double a1 = p->value * (1 - a.range_pct / 100), a2 = p->value * (1 + a.range_pct / 100);
    s.bounds.push_back({std::min(a1, a2), std::max(a1, a2)});
  }
  for (const auto& spec : a.bounds) {
    const std::string where = "--bounds " + spec;
    const char* layout = "NAME=LO:HI, such as qL=5:7.5";
    const auto equals = spec.find('='), colon = spec.find(':', equals == std::string::npos ? 0 : equals);
    if (equals == std::string::npos || colon == std::string::npos || equals == 0) fail_usage(where, "'" + spec + "'", layout);
    const std::string name = spec.substr(0, equals);
    const model::Bounds b{parse_number(spec.substr(equals + 1, colon - equals - 1), where, layout),
                          parse_number(spec.substr(colon + 1), where, layout)};
    if (!s.base.find(name))
      fail_usage(where, "parameter '" + name + "' unknown to circuit " + s.circuit.name, "a parameter of `bcg parameters`");
    const auto at = std::find(s.names.begin(), s.names.end(), name);
    if (at != s.names.end()) {
      s.bounds[static_cast<std::size_t>(at - s.names.begin())] = b;
    } else {
      s.names.push_back(name);
      s.bounds.push_back(b);
    }
  }
  check_study(s, ErrorKind::usage, "bcg sensitivity");
  if (s.method == Method::sobol && (s.samples & (s.samples - 1)) != 0)
    std::fprintf(stderr, "bcg: warning: --samples %zu is not a power of two; Sobol points are balanced at powers of two\n",
                 s.samples);
  return s;
}

}  // namespace bcg::tools
