// The closed-loop model's speed: 8 cycles of the paper's circuit (the issue
// asks for < 5 ms on one core) as every command runs them, keeping the last
// cycle; the same with all 6401 samples of 50 series recorded (2.6 MB of
// fresh memory a run, whose page faults cost about as much as the
// integration on a virtual machine); and the whole `bcg simulate` process.
//   build/bin/bench_model --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "bcg/model/circuit.hpp"
#include "bcg/model/simulate.hpp"

extern char** environ;

namespace {

void BM_Simulate8CyclesRecordingEverySample(benchmark::State& state) {
  const auto& circuit = bcg::model::default_circuit();
  bcg::model::SimulationConfig config;
  bcg::model::SolverStats stats;
  for (auto _ : state) {
    auto sim = bcg::model::simulate(circuit, circuit.parameters, config);
    stats = sim.stats;
    benchmark::DoNotOptimize(sim.metrics.left.SV);
  }
  state.counters["steps"] = static_cast<double>(stats.steps);
  state.counters["rhs"] = static_cast<double>(stats.rhs_evaluations);
  state.counters["jacobians"] = static_cast<double>(stats.jacobian_evaluations);
  state.counters["restarts"] = static_cast<double>(stats.restarts);
}
BENCHMARK(BM_Simulate8CyclesRecordingEverySample)->Unit(benchmark::kMillisecond);

// The same 8 cycles as bcg simulate, sweep, compare and a study run them:
// only the last cycle, which is what they write, is kept.
void BM_Simulate8CyclesKeepingTheLast(benchmark::State& state) {
  const auto& circuit = bcg::model::default_circuit();
  bcg::model::SimulationConfig config;
  config.keep_only_last_cycle = true;
  for (auto _ : state) benchmark::DoNotOptimize(bcg::model::simulate(circuit, circuit.parameters, config).metrics.left.SV);
}
BENCHMARK(BM_Simulate8CyclesKeepingTheLast)->Unit(benchmark::kMillisecond);

void BM_SimulateSteady(benchmark::State& state) {
  const auto& circuit = bcg::model::default_circuit();
  bcg::model::SimulationConfig config;
  config.steady = true;
  for (auto _ : state) benchmark::DoNotOptimize(bcg::model::simulate(circuit, circuit.parameters, config).metrics.cycles);
}
BENCHMARK(BM_SimulateSteady)->Unit(benchmark::kMillisecond);

// `bcg simulate --out DIR` as a process: start-up, simulation and writing its three files.
void BM_SimulateCommand(benchmark::State& state) {
  const auto out = std::filesystem::temp_directory_path() / ("bcg-bench-model-" + std::to_string(::getpid()));
  std::string program = BCG_EXECUTABLE, command = "simulate", flag = "--out", dir = out.string(), force = "--force";
  char* argv[] = {program.data(), command.data(), flag.data(), dir.data(), force.data(), nullptr};
  for (auto _ : state) {
    pid_t pid = 0;
    int status = 0;
    if (posix_spawn(&pid, program.c_str(), nullptr, nullptr, argv, environ) != 0 || waitpid(pid, &status, 0) < 0 ||
        !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      state.SkipWithError("bcg simulate failed");
      break;
    }
  }
  std::error_code ec;
  std::filesystem::remove_all(out, ec);
}
BENCHMARK(BM_SimulateCommand)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
