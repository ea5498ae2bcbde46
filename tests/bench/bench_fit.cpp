// The work a fit makes a user wait for: `bcg fit` of a 10-minute recording
// as a whole process (read, process, eight starts, intervals, outputs), and
// the fit alone on a template. Counters: model runs per fit.
#include <benchmark/benchmark.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "bcg/compare/fit.hpp"
#include "bcg/compare/sources.hpp"
#include "bcg/model/simulate.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;

int run(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  int status = 0;
  if (posix_spawn(&pid, args.front().c_str(), nullptr, nullptr, argv.data(), environ) != 0 ||
      waitpid(pid, &status, 0) < 0 || !WIFEXITED(status))
    return -1;
  return WEXITSTATUS(status);
}

// `bcg fit REC --params qL,ELS,ELD` of a 10-minute `bcg synth --set` recording (qL -40 %, ELD +50 %).
void BM_FitCommand10min(benchmark::State& state) {
  const auto dir = fs::temp_directory_path() / ("bcg-bench-fit-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string recording = (dir / "rec.flac").string();
  if (run({BCG_EXECUTABLE, "synth", "--out", recording, "--minutes", "10", "--seed", "3", "--set", "qL=3.7699",
           "--set", "ELD=0.06"}) != 0) {
    state.SkipWithError("bcg synth failed");
    return;
  }
  for (auto _ : state)
    if (run({BCG_EXECUTABLE, "fit", recording, "--params", "qL,ELS,ELD", "--out", (dir / "fit").string(), "--force"}) !=
        0) {
      state.SkipWithError("bcg fit failed");
      break;
    }
  std::error_code ec;
  fs::remove_all(dir, ec);
}
BENCHMARK(BM_FitCommand10min)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// compare::fit alone: three parameters, eight starts on two threads, on the
// model's own cycle with 2 % band-limited noise.
void BM_FitThreeParameters(benchmark::State& state) {
  const auto& circuit = bcg::model::default_circuit();
  auto truth = circuit.parameters;
  truth.set("ELS", 1.1);
  bcg::model::SimulationConfig sc;
  sc.keep_only_last_cycle = true;
  const auto cycle = bcg::compare::simulated_cycle(bcg::model::simulate(circuit, truth, sc), {});
  bcg::compare::FitTarget target;
  target.measured = cycle;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> normal;
  double rms = 0;
  for (double v : cycle.fA_dyne) rms += v * v;
  rms = std::sqrt(rms / double(cycle.fA_dyne.size()));
  for (auto& v : target.measured.fA_dyne) v += 0.02 * rms * normal(rng);
  const std::size_t n = cycle.fA_dyne.size();
  target.fA_se.assign(n, 0.02 * rms);
  target.fV_se.assign(n, 1.0);
  target.fD_se.assign(n, 1.0);
  target.beats = 700;
  target.heart_period_s = 0.8;
  bcg::compare::FitConfig config;
  config.parameters = {{"qL"}, {"ELS"}, {"ELD"}};
  config.threads = 2;
  std::size_t evaluations = 0;
  for (auto _ : state) evaluations = bcg::compare::fit(circuit, circuit.parameters, target, config).evaluations;
  state.counters["model_runs"] = double(evaluations);
}
BENCHMARK(BM_FitThreeParameters)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
