// The cohort page of a sleep study the size a lab runs: 30 subjects of 10 nights, each night 8 h in 16
// epochs of 30 min. Run build/bin/bench_cohort_report (configure with -DBCG_BUILD_BENCHMARKS=ON).
// Counters: the page's size in MB and its figures (one gnuplot run draws them all).
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <string>

#include "bcg/compare/cohort_report.hpp"

namespace {

using bcg::compare::CohortReport;

CohortReport sleep_study(int subjects, int nights, int epochs) {
  CohortReport r;
  r.title = "sleep study";
  for (int s = 0; s < subjects; ++s)
    for (int n = 0; n < nights; ++n) {
      const std::string subject = "S" + std::to_string(s + 1), session = "2024-03-" + std::to_string(10 + n);
      const std::string file = subject + "_" + session + ".edf";
      const double night_s = 8 * 3600.0;
      r.recordings.push_back({file, subject, session, "ok", "", night_s, 60, 30000, 28000, file + "/report.html"});
      for (int e = -1; e < epochs; ++e) {
        CohortReport::Features f;
        f.file = file, f.subject = subject, f.session = session, f.epoch = e;
        f.start_s = e < 0 ? 0 : e * night_s / epochs;
        f.end_s = e < 0 ? night_s : f.start_s + night_s / epochs;
        f.heart_rate_bpm = 60 + 5 * std::sin(e + s + n);
        f.wave_t_s = {0.14, 0.20, 0.26, 0.33, 0.40, 0.47};
        f.wave_amplitude = {-0.02, 0.05 + 0.01 * std::cos(0.3 * e + n), -0.04, 0.02, -0.01, 0.01};
        f.jk_amplitude = f.wave_amplitude[1] - f.wave_amplitude[2];
        r.features.push_back(f);
      }
      CohortReport::Template t{file, subject, session, 0.001, std::vector<double>(800)};
      for (std::size_t i = 0; i < t.acc.size(); ++i)
        t.acc[i] = (1 + 0.1 * n) * std::sin(2 * std::numbers::pi * double(i) / 800 + 0.05 * s);
      r.templates.push_back(std::move(t));
    }
  return r;
}

void BM_CohortPage(benchmark::State& state) {
  const auto study = sleep_study(int(state.range(0)), int(state.range(1)), 16);
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::string html = bcg::compare::cohort_report_html(study);
    bytes = html.size();
    benchmark::DoNotOptimize(html.data());
  }
  state.counters["page_MB"] = double(bytes) / 1e6;
  state.counters["figures"] = double(5 * state.range(0));
}
BENCHMARK(BM_CohortPage)->Args({30, 10})->Args({3, 10})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
