// The recordings users wait longest for, as whole `bcg process` runs: an
// 8-hour 4-channel 1 kHz FLAC night (goal: under 4 s, at most 300 MB of
// peak resident memory) and a 2-hour 2-channel 10 kHz WAV (at most 400 MB),
// both made by `bcg synth` once, in a folder of their own (about 300 MB on
// disk, 30 s to make). Counters: peak_rss_MB, the child's ru_maxrss.
//   build/bin/bench_nights --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
// BCG_BENCH_NIGHTS_DIR=DIR keeps the recordings in DIR between runs.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bench/child_process.hpp"

namespace {

namespace fs = std::filesystem;

using bcg::bench::run_child;

// The folder of the recordings: BCG_BENCH_NIGHTS_DIR, kept; else a temporary
// one, made once for all repetitions and removed at exit.
struct RecordingsDir {
  fs::path path;
  bool kept = false;
  RecordingsDir() {
    if (const char* dir = std::getenv("BCG_BENCH_NIGHTS_DIR")) path = dir, kept = true;
    else path = fs::temp_directory_path() / ("bcg-bench-nights-" + std::to_string(::getpid()));
  }
  ~RecordingsDir() {
    std::error_code ec;
    if (!kept) fs::remove_all(path, ec);
  }
};

const fs::path& recordings_dir() {
  static const RecordingsDir dir;
  return dir.path;
}

// The recording at dir/name, made by `bcg synth` with `args` unless it is there.
bool ensure_recording(const fs::path& dir, const std::string& name, std::vector<std::string> args) {
  fs::create_directories(dir);
  if (fs::exists(dir / name)) return true;
  std::vector<std::string> command = {BCG_EXECUTABLE, "synth", "--out", (dir / name).string()};
  command.insert(command.end(), args.begin(), args.end());
  return run_child(command).exit_code == 0;
}

void process_whole(benchmark::State& state, const std::string& name, const std::vector<std::string>& synth_args) {
  const fs::path& dir = recordings_dir();
  if (!ensure_recording(dir, name, synth_args)) {
    state.SkipWithError("bcg synth failed");
    return;
  }
  double peak = 0;
  for (auto _ : state) {
    const auto finished = run_child({BCG_EXECUTABLE, "process", (dir / name).string(), "--out", (dir / "out").string(),
                               "--force"});
    if (finished.exit_code != 0) {
      state.SkipWithError("bcg process failed");
      break;
    }
    state.SetIterationTime(finished.seconds);
    peak = std::max(peak, finished.peak_rss_mb);
  }
  state.counters["peak_rss_MB"] = peak;
}

void BM_ProcessNight8h_Flac4ch_1kHz(benchmark::State& state) {
  process_whole(state, "night-8h.flac", {"--minutes", "480", "--seed", "3"});
}
BENCHMARK(BM_ProcessNight8h_Flac4ch_1kHz)->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(1);

void BM_Process2h_Wav2ch_10kHz(benchmark::State& state) {
  process_whole(state, "two-hours-10khz.wav", {"--minutes", "120", "--seed", "4", "--rate-hz", "10000", "--only",
                                               "acc_y,pulse"});
}
BENCHMARK(BM_Process2h_Wav2ch_10kHz)->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(1);

}  // namespace
