// bcg sweep: the heart-failure study of section IV-C. For each percentage, the
// preset (hfref: qL lowered; hfpef: ELD raised) is run to its last cycle; the
// table of Figs. 8 and 9 and the BCG waveforms of Fig. 10 are written.
#include <charconv>
#include <cmath>
#include <exception>
#include <memory>

#include "bcg/error.hpp"
#include "commands.hpp"
#include "model_options.hpp"
#include "output_dir.hpp"
#include "parallel.hpp"

namespace bcg::tools {
namespace {

struct SweepArgs {
  ModelOptions model;
  std::string preset;
  std::string percent = "0:75:25";
  int cycles = 8;
  bool steady = false;
  int threads = 0;
  std::string out;
  bool force = false;
};

double parse_percent(const std::string& text, const std::string& spec) {
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v))
    fail_usage("--percent " + spec, "'" + text + "'", "START:STOP:STEP in percent, such as 0:75:25");
  return v;
}

// "0:75:25" -> 0, 25, 50, 75 (STOP included); "40" -> 40.
std::vector<double> percent_steps(const std::string& spec) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  for (std::size_t colon; (colon = spec.find(':', begin)) != std::string::npos; begin = colon + 1)
    parts.push_back(spec.substr(begin, colon - begin));
  parts.push_back(spec.substr(begin));
  if (parts.size() == 1) return {parse_percent(parts[0], spec)};
  if (parts.size() != 3) fail_usage("--percent " + spec, "a malformed range", "START:STOP:STEP, such as 0:75:25");
  const double start = parse_percent(parts[0], spec), stop = parse_percent(parts[1], spec),
               step = parse_percent(parts[2], spec);
  if (step <= 0 || stop < start)
    fail_usage("--percent " + spec, "a range that never reaches STOP", "STEP > 0 and START <= STOP");
  std::vector<double> steps;
  const auto count = static_cast<long>(std::floor((stop - start) / step + 1e-9));
  if (count > 10000) fail_usage("--percent " + spec, std::to_string(count + 1) + " steps", "at most 10001");
  for (long i = 0; i <= count; ++i) steps.push_back(start + static_cast<double>(i) * step);
  return steps;
}

std::string number_text(double v) {
  char buffer[32];
  return std::string(buffer, std::to_chars(buffer, buffer + sizeof buffer, v).ptr);
}

void run_sweep(const SweepArgs& args) {
  if (args.preset != "hfref" && args.preset != "hfpef")
    fail_usage("--preset", "'" + args.preset + "'", "hfref (qL lowered) or hfpef (ELD raised)");
  const std::vector<double> steps = percent_steps(args.percent);
  const model::Circuit circuit = args.model.circuit();
  const model::Parameters base = args.model.parameters(circuit);
  model::SimulationConfig config;
  config.cycles = args.cycles;
  config.steady = args.steady;
  config.keep_only_last_cycle = true;  // the sweep writes each run's last cycle
  std::vector<model::Parameters> parameters(steps.size(), base);
  for (std::size_t i = 0; i < steps.size(); ++i) {
    model::apply_preset(parameters[i], args.preset + ":" + number_text(steps[i]));
    circuit.validate(parameters[i]);
  }
  StagedOutput out(args.out, args.force);

  // One simulation per step, spread over the cores (each run has its own SUNDIALS context).
  std::vector<model::Simulation> runs(steps.size());
  std::vector<std::exception_ptr> errors(steps.size());
  {
    Progress progress("sweep", steps.size());
    parallel_for(steps.size(), worker_count(args.threads), [&](std::size_t i) {
      try {
        runs[i] = model::simulate(circuit, parameters[i], config);
      } catch (...) {
        errors[i] = std::current_exception();  // reported in step order below
      }
      progress.step();
    });
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);

  std::string table = "percent,LV_CO_l_min,LV_SV_ml,LV_EDP_mmHg,LV_EF_percent,RV_EDP_mmHg,PA_EDP_mmHg,cycles\n";
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const auto& m = runs[i].metrics;
    for (double v : {steps[i], m.left.CO, m.left.SV, m.left.EDP, m.left.EF, m.right.EDP, m.pulmonary_artery_EDP})
      table += number_text(v) + ",";
    table += std::to_string(m.cycles) + "\n";
  }
  write_text_file(out.path() / "sweep.csv", table);

  // Fig. 10: f_D, f_V, f_A over the last cycle of each step, time from the cycle's start.
  std::string waves = "time_s";
  for (double p : steps)
    for (const char* column : {"fD_g_cm", "fV_g_cm_s", "fA_dyne"}) waves += std::string(",") + column + "_" + number_text(p) + "pct";
  waves += "\n";
  const auto range = runs[0].last_cycle();
  for (std::size_t r = 0; r < range.count; ++r) {
    waves += number_text(static_cast<double>(r) * runs[0].dt);
    for (const auto& sim : runs) {
      const std::size_t j = sim.last_cycle().first + r;
      waves += "," + number_text(sim.fD_g_cm[j]) + "," + number_text(sim.fV_g_cm_s[j]) + "," + number_text(sim.fA_dyne[j]);
    }
    waves += "\n";
  }
  write_text_file(out.path() / "waveforms.csv", waves);
  write_parameters_toml(out.path() / "parameters.toml", circuit, base, config);
  out.commit();
}

void add_sweep_command(CLI::App& root) {
  auto args = std::make_shared<SweepArgs>();
  auto* cmd = root.add_subcommand(
      "sweep", "Heart-failure sweep of section IV-C: DIR/sweep.csv (Figs. 8, 9) and DIR/waveforms.csv (Fig. 10)");
  cmd->add_option("--preset", args->preset, "hfref (qL lowered by each percentage) or hfpef (ELD raised)")->required();
  cmd->add_option("--percent", args->percent, "START:STOP:STEP in percent, STOP included")->capture_default_str();
  auto* cycles = cmd->add_option("--cycles", args->cycles, "Cardiac cycles per run")->check(CLI::PositiveNumber);
  cmd->add_flag("--steady", args->steady, "Run each step until periodic")->excludes(cycles);
  args->model.add_to(*cmd, /*with_preset=*/false);
  cmd->add_option("--threads", args->threads, "Worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
  add_output_folder_options(*cmd, args->out, args->force);
  cmd->callback([args] { run_sweep(*args); });
}

}  // namespace

BCG_COMMAND(43, "sweep", add_sweep_command);

}  // namespace bcg::tools
