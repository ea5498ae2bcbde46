// bcg sensitivity: which parameters move the BCG (the paper's stated next
// step, section V). Morris screening or Sobol indices over chosen parameter
// ranges; every run's features in DIR/runs.csv as runs finish, the indices
// in DIR/indices.csv and DIR/indices.json, the charts in DIR/report.html,
// and DIR/study.toml to continue or repeat the study.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <thread>

#include "bcg/compare/sensitivity_report.hpp"
#include "bcg/error.hpp"
#include "commands.hpp"
#include "distributed.hpp"
#include "interrupt.hpp"
#include "model_options.hpp"
#include "output_dir.hpp"
#include "parallel.hpp"
#include "study.hpp"

namespace bcg::tools {
namespace {
namespace fs = std::filesystem;

struct SensitivityArgs : StudyRequest {
  int threads = 0;
  bool mpi = false;
  std::string out, resume;
  bool force = false;
};

compare::SensitivityReport report_of(const Study& study, const std::vector<FeatureIndices>& indices,
                                     const std::vector<RunResult>& runs, const std::string& toml) {
  compare::SensitivityReport r;
  r.method = method_name(study.method);
  r.parameters = study.names;
  for (const auto& b : study.bounds) r.low.push_back(b.low), r.high.push_back(b.high);
  for (const auto& fi : indices) {
    compare::SensitivityReport::Feature f;
    f.name = fi.feature;
    f.runs_used = fi.runs_used;
    if (study.method == Method::morris) {
      f.first = fi.morris.mu_star;
      f.first_conf = fi.morris.mu_star_conf;
      f.second = fi.morris.sigma;
      f.second_conf.assign(f.second.size(), std::nan(""));
    } else {
      f.first = fi.sobol.S1;
      f.first_conf = fi.sobol.S1_conf;
      f.second = fi.sobol.ST;
      f.second_conf = fi.sobol.ST_conf;
    }
    r.features.push_back(std::move(f));
  }
  r.runs = runs.size();
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (!runs[i].ok && r.failed_runs++ < 5) r.failures.push_back("run " + std::to_string(i) + ": " + runs[i].reason);
  r.program_version = BCG_VERSION;
  r.command_line = command_line();
  r.study_toml = toml;
  return r;
}

void run_sensitivity(const SensitivityArgs& args) {
  Ranks ranks(args.mpi);
  Study study;
  fs::path dir;
  std::map<std::size_t, RunResult> finished;
  std::string setup;  // study.toml, a NUL, circuit.toml: what every rank needs
  std::unique_ptr<RunLog> log;
  if (ranks.rank() == 0) {
    try {
      if (!args.resume.empty()) {
        dir = args.resume;
        study = read_study(dir);
        finished = read_finished_runs(dir / "runs.csv", study, study_design(study));
      } else {
        const Study asked = study_from_request(args);
        // Run what study.toml says, read back, so that a resumed study runs the very same numbers.
        study = parse_study(study_toml(asked), "study.toml", asked.circuit.source_text);
        dir = args.out;
        StagedOutput out(dir, args.force);
        write_text_file(out.path() / "study.toml", study_toml(study));
        if (study.custom_circuit) write_text_file(out.path() / "circuit.toml", study.circuit.source_text);
        out.commit();
      }
      setup = study_toml(study) + '\0' + (study.custom_circuit ? study.circuit.source_text : std::string());
      log = std::make_unique<RunLog>(dir / "runs.csv", study);  // before the ranks start waiting for work
    } catch (const Error& e) {
      ranks.agree(e.exit_code());
      throw;
    } catch (...) {
      ranks.agree(1);
      throw;
    }
  }
  ranks.agree(0);
  setup = ranks.share(setup);
  if (ranks.rank() != 0) {
    const auto nul = setup.find('\0');
    study = parse_study(setup.substr(0, nul), "study.toml", setup.substr(nul + 1));
  }
  const StudyDesign design = study_design(study);

  // Every core by default, shared among the ranks on one machine.
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const unsigned threads = args.threads > 0 ? static_cast<unsigned>(args.threads)
                                            : std::max(1u, cores / static_cast<unsigned>(std::max(1, ranks.local_size())));
  std::vector<RunResult> runs(ranks.rank() == 0 ? design.runs() : 0);
  std::vector<std::size_t> pending;
  std::unique_ptr<Progress> progress;
  if (ranks.rank() == 0) {
    for (auto& [run, result] : finished) runs[run] = std::move(result);
    for (std::size_t r = 0; r < design.runs(); ++r)
      if (!finished.count(r)) pending.push_back(r);
    progress = std::make_unique<Progress>("sensitivity", design.runs(), finished.size());
  }
  ranks.run(
      pending, threads,
      [&](std::size_t run) { return evaluate_run(study, run_parameters(study, design, run)); },
      [&](std::size_t run, const RunResult& result) {
        log->append(run, run_parameters(study, design, run), result);
        runs[run] = result;
        progress->step();
      });
  if (ranks.rank() != 0) return;
  progress.reset();
  log.reset();

  const auto indices = study_indices(study, design, runs);
  const std::string toml = study_toml(study);
  const std::string html = compare::sensitivity_report_html(report_of(study, indices, runs, toml));
  write_whole(dir / "indices.csv", indices_csv(study, indices));
  write_whole(dir / "indices.json", indices_json(study, indices, runs).dump(2) + "\n");
  write_whole(dir / "report.html", html);
  const auto failed = static_cast<std::size_t>(std::count_if(runs.begin(), runs.end(), [](const RunResult& r) { return !r.ok; }));
  if (failed > 0)
    std::fprintf(stderr, "bcg: warning: %zu of %zu runs failed and were left out of the indices (reasons in %s)\n",
                 failed, runs.size(), (dir / "runs.csv").c_str());
  std::printf("sensitivity: %s, %zu runs (%zu failed) on %d rank%s x %u thread%s: %s\n", method_name(study.method),
              runs.size(), failed, ranks.size(), ranks.size() == 1 ? "" : "s", threads, threads == 1 ? "" : "s",
              (dir / "report.html").c_str());
}

void add_sensitivity_command(CLI::App& root) {
  auto args = std::make_shared<SensitivityArgs>();
  auto* cmd = root.add_subcommand(
      "sensitivity",
      "Sensitivity of the BCG and the hemodynamics to model parameters (Morris or Sobol): DIR/runs.csv, "
      "indices.csv, indices.json, report.html, study.toml");
  auto* method = cmd->add_option("--method", args->method, "morris (screening) or sobol (variance-based indices)")
                     ->check(CLI::IsMember({"morris", "sobol"}));
  auto* params = cmd->add_option("--params", args->params, "Parameters to vary, comma-separated, e.g. qL,ELD,ELS,ULO,C9,R7");
  auto* range = cmd->add_option("--range-pct", args->range_pct, "Vary each by +-PCT % of its value (unless --bounds)")
                    ->capture_default_str();
  auto* bounds = cmd->add_option("--bounds", args->bounds, "NAME=LO:HI: the range of one parameter (repeatable)")->take_all();
  auto* samples = cmd->add_option("--samples", args->samples, "Sobol: base samples N (runs: N x (k + 2); default 256)");
  auto* trajectories = cmd->add_option("--trajectories", args->trajectories, "Morris: trajectories R (runs: R x (k + 1); default 10)");
  auto* levels = cmd->add_option("--levels", args->levels, "Morris: grid levels P, even (default 4)");
  auto* seed = cmd->add_option("--seed", args->seed, "Seed of the Morris design and of the bootstrap")->capture_default_str();
  auto* bootstrap = cmd->add_option("--bootstrap", args->bootstrap, "Bootstrap resamples for the confidence intervals")
                        ->capture_default_str();
  auto* confidence = cmd->add_option("--confidence", args->confidence, "Confidence level of the intervals")->capture_default_str();
  auto* cycles = cmd->add_option("--cycles", args->cycles, "Cardiac cycles per run")->check(CLI::PositiveNumber)->capture_default_str();
  auto* steady = cmd->add_flag("--steady", args->steady, "Run each parameter set until periodic")->excludes(cycles);
  args->model.add_to(*cmd);
  cmd->add_option("--threads", args->threads, "Worker threads per process (default: all cores, shared by the ranks on a machine)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--mpi", args->mpi,
                std::string("Require MPI (it is used anyway when started by mpirun or srun); this bcg was built ") +
                    (mpi_built_in() ? "with MPI" : "without MPI"));
  auto* out = cmd->add_option("--out", args->out, "Study folder to create (must not exist, unless --force)");
  auto* force = cmd->add_flag("--force", args->force, "Replace an existing folder once the new study folder is set up");
  auto* resume = cmd->add_option("--resume", args->resume,
                                 "Continue the interrupted study in DIR: its finished runs are kept, the rest are run");
  for (CLI::Option* o : {method, params, range, bounds, samples, trajectories, levels, seed, bootstrap, confidence, cycles,
                         steady, out, force})
    resume->excludes(o);
  for (const char* name : {"--circuit", "--parameters", "--set", "--preset"}) resume->excludes(cmd->get_option(name));
  cmd->callback([args, out, resume] {
    if (out->count() == 0 && resume->count() == 0)
      fail_usage("bcg sensitivity", "neither --out nor --resume", "--out DIR for a new study or --resume DIR");
    run_sensitivity(*args);
  });
}

}  // namespace

BCG_COMMAND(46, "sensitivity", add_sensitivity_command);

}  // namespace bcg::tools
