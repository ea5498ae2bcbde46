// bcg report RECORDING: process, simulate and compare in one run, and write
// the model-versus-measurement report with every file behind it.
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

#include "bcg/compare/report.hpp"
#include "bcg/compare/sources.hpp"
#include "commands.hpp"
#include "comparison.hpp"
#include "model_options.hpp"
#include "output_dir.hpp"
#include "process_run.hpp"

namespace bcg::tools {
namespace {

struct ReportArgs {
  std::string file;
  RecordingOptions recording;
  PipelineOptions pipeline;
  SimulatedSideOptions simulated;
  std::vector<std::string> sets;  // dsp.KEY=VALUE to the pipeline, the rest to the model
  std::optional<double> mass_kg;
  std::string out;
  bool force = false;
};

std::string file_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream all;
  all << in.rdbuf();
  return all.str();
}

double subject_mass(const ReportArgs& args, const acquisition::Recording& recording) {
  if (args.mass_kg) return *args.mass_kg;
  if (recording.metadata.subject_mass_kg) return *recording.metadata.subject_mass_kg;
  fail_usage(args.file, "no subject mass in the recording",
             "--mass-kg M (f_A = M a; the paper's subject: 78 kg in its methods, 87 kg in its results)");
}

void run_report(ReportArgs args) {
  prepare_threads_for_reading();
  for (const auto& assignment : args.sets)
    (assignment.rfind("dsp.", 0) == 0 ? args.pipeline.sets : args.simulated.model.sets).push_back(assignment);
  DspSettings settings;
  dsp::PipelineConfig config = args.pipeline.pipeline_config(settings);
  config.keep_waveforms = true;  // the report draws every kept beat
  const std::filesystem::path input = args.file;
  StagedOutput out(args.out, args.force);

  auto read_options = args.recording.read_options();
  read_options.checksum = true;
  const auto recording = acquisition::read(input, read_options);
  const auto measured = dsp::run(recording, config);
  const double cycle_s = double(measured.overall.acc.size()) * measured.overall.dt_s;
  const auto side = simulated_side(args.simulated, config.bandpass, cycle_s, measured.median_beat_s);
  // A template in unknown units is compared by shape: it is not multiplied by a mass.
  const double mass = measured.calibrated ? subject_mass(args, recording) : args.mass_kg.value_or(0.0);
  const compare::Cycle measured_cycle =
      measured.calibrated ? compare::measured_cycle(measured.overall, mass)
                          : compare::Cycle{measured.overall.dt_s, measured.overall.acc, measured.overall.vel,
                                           measured.overall.disp};
  const auto comparison = compare::compare(measured_cycle, side.cycle);

  write_process_outputs(out.path(), input, recording, measured, config, settings);
  const auto parameters = args.simulated.model.parameters(side.circuit);
  write_simulation_csv(out.path() / "simulation.csv", *side.simulation);
  write_text_file(out.path() / "metrics.json", metrics_json(side.simulation->metrics).dump(2) + "\n");
  write_parameters_toml(out.path() / "parameters.toml", side.circuit, parameters, model::SimulationConfig{});
  write_comparison(out.path(), comparison);

  compare::ReportInput in;
  in.recording = &recording;
  in.acc_channel = recording.channel(config.acc_channel).name;
  in.reference_channel = config.reference.kind == dsp::ReferenceKind::peaks
                             ? settings.peaks_file
                             : recording.channel(config.reference_channel).name;
  in.measured = &measured;
  in.mass_kg = mass;
  in.circuit = &side.circuit;
  in.simulation = &*side.simulation;
  in.comparison = &comparison;
  in.provenance = {BCG_VERSION, command_line(), recording.sha256,
                   settings.to_toml(config) + "\n" + file_text(out.path() / "parameters.toml")};
  write_text_file(out.path() / "report.html", compare::report_html(in));
  out.commit();
  std::printf("report: %s\n", (std::filesystem::path(args.out) / "report.html").c_str());
}

void add_report_command(CLI::App& root) {
  auto args = std::make_shared<ReportArgs>();
  auto* cmd = root.add_subcommand(
      "report", "Process a recording, simulate the model, compare them, and write DIR/report.html with every "
                "file behind it");
  cmd->add_option("file", args->file, "Recording (CSV/TSV, LabChart text or MAT, WAV/FLAC, EDF)")->required();
  args->recording.add_to(*cmd);
  args->pipeline.add_to(*cmd, /*with_set=*/false);
  cmd->add_option("--set", args->sets, "dsp.KEY=VALUE for the pipeline, NAME=VALUE for a model parameter");
  cmd->add_option("--circuit", args->simulated.model.circuit_file, "Netlist TOML instead of the built-in circuit");
  cmd->add_option("--preset", args->simulated.model.preset, "hfref:PCT or hfpef:PCT (section IV-C)");
  cmd->add_flag("--fit-heart-rate", args->simulated.fit_heart_rate,
                "Run the model at Tc = the measured median beat length instead of its own Tc");
  cmd->add_option("--mass-kg", args->mass_kg, "The subject's mass in kg (default: the recording's, if it has one)");
  add_output_folder_options(*cmd, args->out, args->force);
  cmd->callback([args] { run_report(*args); });
}

}  // namespace

BCG_COMMAND(70, "report", add_report_command);

}  // namespace bcg::tools
