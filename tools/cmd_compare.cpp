// bcg compare: a template.csv of `bcg process` against the simulator.
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "comparison.hpp"
#include "output_dir.hpp"

namespace bcg::tools {
namespace {

struct CompareArgs {
  std::string template_csv;
  SimulatedSideOptions simulated;
  double mass_kg = 0.0;
  std::string out;
  bool force = false;
};

void run_compare(const CompareArgs& args) {
  prepare_threads_for_reading();
  const std::filesystem::path template_csv(args.template_csv);
  const auto [measured, pipeline] = measured_side(template_csv, args.mass_kg);
  const double cycle_s = double(measured.fA_dyne.size()) * measured.dt_s;
  const auto side = simulated_side(args.simulated, pipeline.bandpass, cycle_s,
                                   args.simulated.fit_heart_rate ? median_beat_beside(template_csv) : std::nullopt);
  const auto comparison = compare::compare(measured, side.cycle);

  StagedOutput out(args.out, args.force);
  write_comparison(out.path(), comparison);
  out.commit();
  std::printf("model Tc %.3f s; shift %.0f ms; f_A correlation %.3f, f_V %.3f, f_D %.3f; written to %s\n",
              side.period_s, 1000 * comparison.shift_s, comparison.fA.correlation, comparison.fV.correlation,
              comparison.fD.correlation, args.out.c_str());
}

void add_compare_command(CLI::App& root) {
  auto args = std::make_shared<CompareArgs>();
  auto* cmd = root.add_subcommand("compare",
                                  "Compare a template.csv with the simulated BCG; write DIR/comparison.json and "
                                  "DIR/comparison_cycles.csv");
  cmd->add_option("--template", args->template_csv, "template.csv written by bcg process")->required();
  args->simulated.add_to(*cmd, /*with_simulation_dir=*/true);
  cmd->add_option("--mass-kg", args->mass_kg, "The subject's mass in kg (f_A = M a)")->required();
  add_output_folder_options(*cmd, args->out, args->force);
  cmd->callback([args] { run_compare(*args); });
}

}  // namespace

BCG_COMMAND(60, "compare", add_compare_command);

}  // namespace bcg::tools
