// Reading a 10-minute, 4-channel float32 WAV at 1 kHz (2.4 million samples,
// 9.6 MB): the target is under 20 ms. Run
//   build/bin/bench_acquisition_sound --benchmark_repetitions=7 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <sndfile.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "bcg/acquisition.hpp"

namespace {

class TemporaryWav {
 public:
  TemporaryWav(int channels, int rate, double seconds) {
    path_ = std::filesystem::temp_directory_path() / ("bcg-bench-sound-" + std::to_string(::getpid()) + ".wav");
    SF_INFO info{};
    info.samplerate = rate;
    info.channels = channels;
    info.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
    SNDFILE* file = sf_open(path_.c_str(), SFM_WRITE, &info);
    if (!file) throw std::runtime_error("cannot write " + path_.string());
    const auto frames = std::size_t(seconds * rate);
    std::vector<float> x(frames * std::size_t(channels));
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = float(std::sin(0.001 * double(i)));
    sf_writef_float(file, x.data(), sf_count_t(frames));
    sf_close(file);
  }
  ~TemporaryWav() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

void BM_ReadFloatWav_10min_4ch_1kHz(benchmark::State& state) {
  static const TemporaryWav wav(4, 1000, 600.0);
  for (auto _ : state) {
    auto rec = bcg::acquisition::read(wav.path());
    benchmark::DoNotOptimize(rec.channels.data());
  }
  state.SetItemsProcessed(state.iterations() * 4 * 600'000);
}
BENCHMARK(BM_ReadFloatWav_10min_4ch_1kHz)->Unit(benchmark::kMillisecond);

// The same file with ReadOptions::only_channels naming two of its channels:
// every frame is still decoded, only two channels are kept as doubles.
void BM_ReadFloatWav_10min_2of4ch_1kHz(benchmark::State& state) {
  static const TemporaryWav wav(4, 1000, 600.0);
  bcg::acquisition::ReadOptions options;
  options.only_channels = {"channel_2", "channel_4"};
  std::size_t samples = 0;
  for (auto _ : state) {
    auto rec = bcg::acquisition::read(wav.path(), options);
    samples = rec.channels.size() * rec.channels.front().samples.size();
    benchmark::DoNotOptimize(rec.channels.data());
    // Two 4.8 MB vectors fall under glibc's raised mmap threshold and would be
    // served again from pages the last iteration touched; give them back so
    // that each read gets fresh memory, as a program reading once does.
    state.PauseTiming();
    rec = {};
    ::malloc_trim(0);
    state.ResumeTiming();
  }
  state.counters["samples"] = double(samples);
  state.SetItemsProcessed(state.iterations() * 2 * 600'000);
}
BENCHMARK(BM_ReadFloatWav_10min_2of4ch_1kHz)->Unit(benchmark::kMillisecond);

// The floor under the case above: four fresh 600,000-sample vectors, filled.
// On a virtual machine most of the reading time is this first touch of new
// memory (page faults), not decoding; compare the two medians.
void BM_FillFreshVectors_4x600k(benchmark::State& state) {
  for (auto _ : state) {
    std::vector<std::vector<double>> channels(4);
    for (auto& samples : channels) samples.assign(600'000, 1.0);
    benchmark::DoNotOptimize(channels.data());
  }
}
BENCHMARK(BM_FillFreshVectors_4x600k)->Unit(benchmark::kMillisecond);

}  // namespace
