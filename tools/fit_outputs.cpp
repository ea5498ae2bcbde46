#include "fit_outputs.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "bcg/acquisition.hpp"
#include "bcg/error.hpp"
#include "dsp_config.hpp"
#include "model_options.hpp"

namespace bcg::tools {
namespace {

nlohmann::json read_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  auto j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) fail_data(path.string(), "no JSON object", "a summary.json of bcg process");
  return j;
}

}  // namespace

double checked_mass(double mass_kg) {
  if (!(mass_kg >= 20.0 && mass_kg <= 300.0))
    fail_usage("--mass-kg", std::to_string(mass_kg), "a body mass of 20 to 300 kg");
  return mass_kg;
}

compare::FitTarget fit_target_from_template(const std::filesystem::path& csv, std::optional<double> mass_kg,
                                            std::vector<std::string> signals) {
  const auto dir = csv.parent_path();
  dsp::PipelineConfig pipeline;
  if (std::filesystem::exists(dir / "config.toml")) DspSettings{}.load_file(dir / "config.toml", pipeline);
  const auto summary_path = dir / "summary.json";
  if (!std::filesystem::exists(summary_path))
    fail_data(csv.string(), "no summary.json beside it", "the folder bcg process wrote (its heart rate and beats)");
  const auto summary = read_json(summary_path);
  if (!summary.contains("median_beat_s") || !summary["median_beat_s"].is_number() || !summary.contains("template") ||
      !summary["template"].contains("waveforms") || !summary["template"]["waveforms"].is_number_unsigned())
    fail_data(summary_path.string(), "no median_beat_s or template.waveforms", "a summary.json written by bcg process");
  acquisition::ReadOptions options;
  options.format = "csv";
  const auto table = acquisition::read(csv, options);
  auto column = [&](std::initializer_list<const char*> names) -> std::vector<double> {
    for (const char* name : names)
      for (const auto& c : table.channels)
        if (c.name == name) return {c.samples.begin(), c.samples.end()};
    fail_data(csv.string(), "no column " + std::string(*names.begin()),
              "a template.csv of bcg process (t_s,acc_m_s2,acc_sd_m_s2,vel_m_s,disp_m)");
  };
  const bool shape_only = std::any_of(table.channels.begin(), table.channels.end(),
                                      [](const auto& c) { return c.name == "acc_raw"; });
  const auto acc = column({"acc_m_s2", "acc_raw"});
  const auto sd = column({"acc_sd_m_s2", "acc_sd_raw"});
  const auto vel = column({"vel_m_s", "vel_raw_s"});
  const auto disp = column({"disp_m", "disp_raw_s2"});
  for (const auto* series : {&acc, &sd, &vel, &disp})
    for (double v : *series)
      if (!std::isfinite(v)) fail_data(csv.string(), "a sample that is not a finite number", "a template.csv of bcg process");
  const compare::Cycle si{1.0 / table.channels.front().rate_hz, acc, vel, disp};
  const double mass = shape_only ? 0.0
                      : mass_kg ? checked_mass(*mass_kg)
                                     : (fail_usage("--mass-kg", "no subject mass for a template in m/s^2",
                                                   "--mass-kg M (f_A = M a)"),
                                        0.0);
  return compare::fit_target(si, sd, summary["template"]["waveforms"].get<std::size_t>(),
                             summary["median_beat_s"].get<double>(), mass, shape_only, std::move(signals),
                             pipeline.bandpass);
}

namespace {

double parse_bound(const std::string& text, const std::string& where) {
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v))
    fail_usage(where, "'" + text + "'", "a number");
  return v;
}

void write_cycles(const std::filesystem::path& path, const compare::FitTarget& target, const compare::FitResult& fit) {
  const char* unit = target.shape_only ? "raw" : nullptr;
  auto name = [&](const char* signal, const char* which, const char* si_unit) {
    return std::string(signal) + "_" + which + "_" + (unit ? unit : si_unit);
  };
  std::string csv = "t_s";
  for (const auto& [signal, u] : {std::pair{"fA", "dyne"}, {"fV", "g_cm_s"}, {"fD", "g_cm"}})
    for (const char* which : {"measured", "fitted", "initial"}) csv += "," + name(signal, which, u);
  csv += '\n';
  const auto& m = target.measured;
  const auto& f = fit.fitted_cycle;
  const auto& i = fit.initial_cycle;
  auto put = [&](double v) {
    char buffer[32];
    csv += ',';
    csv.append(buffer, std::to_chars(buffer, buffer + sizeof buffer, v).ptr);
  };
  auto value = [](const std::vector<double>& x, std::size_t k) {
    return k < x.size() ? x[k] : std::numeric_limits<double>::quiet_NaN();
  };
  for (std::size_t k = 0; k < m.fA_dyne.size(); ++k) {
    char buffer[32];
    csv.append(buffer, std::to_chars(buffer, buffer + sizeof buffer, double(k) * m.dt_s).ptr);
    for (const auto* s : {&m.fA_dyne, &f.fA_dyne, &i.fA_dyne, &m.fV_g_cm_s, &f.fV_g_cm_s, &i.fV_g_cm_s, &m.fD_g_cm,
                          &f.fD_g_cm, &i.fD_g_cm})
      put(value(*s, k));
    csv += '\n';
  }
  write_text_file(path, csv);
}

}  // namespace

std::vector<std::string> split_commas(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

std::vector<compare::FittedParameterSpec> fit_parameter_specs(const std::string& names_option,
                                                              const std::string& names,
                                                              const std::vector<std::string>& bounds) {
  std::vector<compare::FittedParameterSpec> specs;
  for (const auto& name : split_commas(names)) specs.push_back({name, 0.0, 0.0});
  if (specs.empty()) fail_usage(names_option, "'" + names + "'", "NAME[,NAME...], e.g. qL,ELS,ELD");
  std::set<std::string> bounded;
  for (const auto& b : bounds) {
    const auto eq = b.find('='), colon = b.find(':', eq == std::string::npos ? 0 : eq);
    if (eq == std::string::npos || colon == std::string::npos)
      fail_usage("--bounds", "'" + b + "'", "NAME=LOW:HIGH");
    const std::string name = b.substr(0, eq);
    auto it = std::find_if(specs.begin(), specs.end(), [&](const auto& s) { return s.name == name; });
    if (it == specs.end())
      fail_usage("--bounds " + b, "bounds for " + name, "a parameter named in " + names_option);
    if (!bounded.insert(name).second) fail_usage("--bounds", name + " twice", "one --bounds per parameter");
    it->low = parse_bound(b.substr(eq + 1, colon - eq - 1), "--bounds " + b);
    it->high = parse_bound(b.substr(colon + 1), "--bounds " + b);
    if (it->low == 0.0 && it->high == 0.0) fail_usage("--bounds " + b, "0:0", "LOW:HIGH with LOW < HIGH");
  }
  return specs;
}

compare::FitConfig fit_config(const std::string& names_option, const std::string& names,
                              const std::vector<std::string>& bounds, std::size_t starts,
                              std::size_t max_iterations, std::size_t threads) {
  compare::FitConfig config;
  config.parameters = fit_parameter_specs(names_option, names, bounds);
  config.threads = threads;
  if (starts < 1) fail_usage("--starts", "0", "at least 1");
  config.starts = starts;
  if (max_iterations < 1) fail_usage("--max-iterations", "0", "at least 1");
  config.max_iterations = max_iterations;
  return config;
}

void write_fit_outputs(const std::filesystem::path& dir, const compare::FitTarget& target,
                       const compare::FitResult& fit) {
  write_text_file(dir / "fit.json", compare::fit_json(fit));
  write_cycles(dir / "fit_cycles.csv", target, fit);
}

}  // namespace bcg::tools
