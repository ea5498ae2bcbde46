// A study as a lab waits for it: `bcg batch` over 100 ten-minute 4-channel
// 1 kHz FLAC recordings (processing only), as whole runs on 1 and on 2
// threads (goals: under 30 s on this 2-core machine; 2 threads at least 1.7
// times faster than 1). The recordings (100 seeds of `bcg synth`, 440 MB)
// are made once, two at a time; BCG_BENCH_BATCH_DIR=DIR keeps them in DIR
// between runs. Counters: recordings_per_s and peak_rss_MB (the child's ru_maxrss).
//   build/bin/bench_batch --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "bench/child_process.hpp"

namespace {

namespace fs = std::filesystem;

constexpr int recordings = 100;

using bcg::bench::run_child;

struct StudyInputs {
  fs::path dir;
  bool kept = false, ready = false;
  StudyInputs() {
    if (const char* d = std::getenv("BCG_BENCH_BATCH_DIR")) dir = d, kept = true;
    else dir = fs::temp_directory_path() / ("bcg-bench-batch-" + std::to_string(::getpid()));
    fs::create_directories(dir / "recordings");
    std::ofstream manifest(dir / "manifest.csv");
    manifest << "file,subject,session\n";
    std::vector<std::string> missing;
    for (int i = 0; i < recordings; ++i) {
      const std::string name = "recordings/r" + std::to_string(i) + ".flac";
      manifest << name << ",s" << i / 10 << ",night" << i % 10 << "\n";
      if (!fs::exists(dir / name)) missing.push_back(name);
    }
    manifest.close();
    bool ok = true;
    std::vector<std::thread> makers;
    for (int t = 0; t < 2; ++t)
      makers.emplace_back([&, t] {
        for (std::size_t k = std::size_t(t); k < missing.size(); k += 2) {
          const std::string seed = missing[k].substr(12, missing[k].size() - 17);  // recordings/rN.flac
          if (run_child({BCG_EXECUTABLE, "synth", "--out", (dir / missing[k]).string(), "--minutes", "10", "--seed",
                   std::to_string(100 + std::stoi(seed))}).exit_code != 0)
            ok = false;
        }
      });
    for (auto& m : makers) m.join();
    ready = ok;
  }
  ~StudyInputs() {
    std::error_code ec;
    if (!kept) fs::remove_all(dir, ec);
  }
};

const StudyInputs& inputs() {
  static const StudyInputs made;
  return made;
}

void BM_Batch100Recordings10min(benchmark::State& state) {
  const StudyInputs& in = inputs();
  if (!in.ready) {
    state.SkipWithError("bcg synth failed");
    return;
  }
  const fs::path study = in.dir / ("study-" + std::to_string(state.range(0)));
  double peak = 0;
  for (auto _ : state) {
    fs::remove_all(study);
    const auto finished = run_child({BCG_EXECUTABLE, "batch", (in.dir / "manifest.csv").string(), "--out", study.string(),
                               "--threads", std::to_string(state.range(0))});
    if (finished.exit_code != 0) {
      state.SkipWithError("bcg batch failed");
      break;
    }
    state.SetIterationTime(finished.seconds);
    peak = std::max(peak, finished.peak_rss_mb);
  }
  state.counters["recordings_per_s"] =
      benchmark::Counter(double(recordings) * double(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["peak_rss_MB"] = peak;
}
BENCHMARK(BM_Batch100Recordings10min)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime()
    ->Iterations(1);

}  // namespace
