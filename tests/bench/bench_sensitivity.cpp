// Speed of a sensitivity study: eight-cycle model runs with their features,
// one after another and over 1 and 2 threads (the issue asks for >= 300 runs
// per second on this 2-core machine and >= 1.8 times the 1-thread rate).
//   build/bin/bench_sensitivity --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// runs_per_s is the counter to read (real time, since threads share it).
#include <benchmark/benchmark.h>

#include "bcg/model/sensitivity.hpp"
#include "parallel.hpp"
#include "study.hpp"

namespace {

using namespace bcg;

// The example study: qL, ELD, ELS, ULO, C9, R7 at +-20 %, Sobol design.
tools::Study example_study() {
  tools::Study s;
  s.method = tools::Method::sobol;
  s.circuit = model::default_circuit();
  s.base = s.circuit.parameters;
  for (const char* name : {"qL", "ELD", "ELS", "ULO", "C9", "R7"}) {
    const double v = s.base.get(name);
    s.names.push_back(name);
    s.bounds.push_back({0.8 * v, 1.2 * v});
  }
  s.samples = 32;
  s.skip = 32;
  return s;
}

void BM_ModelRunAlone(benchmark::State& state) {
  const auto& circuit = model::default_circuit();
  for (auto _ : state) benchmark::DoNotOptimize(model::simulate(circuit, circuit.parameters).metrics.left.SV);
  state.counters["runs_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ModelRunAlone)->Unit(benchmark::kMillisecond);

void BM_RunFeatures(benchmark::State& state) {
  const auto sim = model::simulate(model::default_circuit(), model::default_circuit().parameters);
  for (auto _ : state) benchmark::DoNotOptimize(tools::simulation_features(sim));
}
BENCHMARK(BM_RunFeatures)->Unit(benchmark::kMicrosecond);

// The study's 256 runs (32 base samples x 8) spread over state.range(0) threads.
void BM_StudyRuns(benchmark::State& state) {
  const tools::Study study = example_study();
  const tools::StudyDesign design = tools::study_design(study);
  const auto threads = static_cast<unsigned>(state.range(0));
  std::size_t failed = 0;
  for (auto _ : state) {
    std::vector<tools::RunResult> results(design.runs());
    tools::parallel_for(design.runs(), threads, [&](std::size_t r) {
      results[r] = tools::evaluate_run(study, tools::run_parameters(study, design, r));
    });
    for (const auto& r : results) failed += r.ok ? 0 : 1;
  }
  if (failed) state.SkipWithError("a run failed");
  state.counters["runs_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * design.runs()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StudyRuns)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

}  // namespace
