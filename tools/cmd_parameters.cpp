// bcg parameters: every parameter of the circuit with value, unit and meaning.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "model_options.hpp"

namespace bcg::tools {
namespace {

struct ParametersArgs {
  ModelOptions model;
  bool json = false;
};

void run_parameters(const ParametersArgs& args) {
  const model::Circuit circuit = args.model.circuit();
  const model::Parameters parameters = args.model.parameters(circuit);
  if (args.json) {
    nlohmann::ordered_json out = nlohmann::ordered_json::array();
    for (const auto& p : parameters.items) {
      out.push_back({{"name", p.name}, {"value", p.value}, {"unit", p.unit}, {"meaning", p.meaning}});
      if (p.has_range()) out.back()["range"] = {p.range_low, p.range_high};  // a fit's default bounds
    }
    std::cout << out.dump(2) << '\n';
    return;
  }
  std::size_t name_width = 4, unit_width = 4;
  for (const auto& p : parameters.items) {
    name_width = std::max(name_width, p.name.size());
    unit_width = std::max(unit_width, p.unit.size());
  }
  const int nw = static_cast<int>(name_width), uw = static_cast<int>(unit_width);
  std::printf("%-*s  %-16s  %-*s  %-21s  %s\n", nw, "name", "value", uw, "unit", "range (fit bounds)", "meaning");
  for (const auto& p : parameters.items) {
    char range[64] = "";
    if (p.has_range()) std::snprintf(range, sizeof range, "%.4g-%.4g", p.range_low, p.range_high);
    std::printf("%-*s  %-16.10g  %-*s  %-21s  %s\n", nw, p.name.c_str(), p.value, uw, p.unit.c_str(), range,
                p.meaning.c_str());
  }
}

void add_parameters_command(CLI::App& root) {
  auto args = std::make_shared<ParametersArgs>();
  auto* cmd = root.add_subcommand("parameters", "List every model parameter with value, unit, physiological range and meaning");
  args->model.add_to(*cmd);
  cmd->add_flag("--json", args->json, "Print JSON instead of a table");
  cmd->callback([args] { run_parameters(*args); });
}

}  // namespace

BCG_COMMAND(41, "parameters", add_parameters_command);

}  // namespace bcg::tools
