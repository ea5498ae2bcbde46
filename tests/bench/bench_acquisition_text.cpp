// Reading text recordings: 10 minutes at 1 kHz, a time column and 4 channels,
// as CSV at full precision (%.17g, 55 MB) and at the precision exports
// usually carry (time in ms steps, 8 significant digits: about 28 MB), and as
// a LabChart text export.
//   build/bin/bench_acquisition_text --benchmark_repetitions=7 --benchmark_report_aggregates_only=true
// The CSV target is under 100 ms for the 28 MB case. Files over 1 MiB of rows
// are parsed on two threads, so a machine busy with other work shows it here.
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "bcg/acquisition.hpp"

namespace fs = std::filesystem;

namespace {

constexpr std::size_t rows = 600'000;  // 10 min at 1 kHz

// The files, written once into a temporary folder removed at exit.
class TextFiles {
 public:
  TextFiles() : dir_(fs::temp_directory_path() / ("bcg-bench-text-" + std::to_string(::getpid()))) {
    fs::create_directories(dir_);
    write(csv(), "t,acc_x_V,acc_y_V,acc_z_V,pulse_V\n", ',');
    write(csv_exported(), "t,acc_x_V,acc_y_V,acc_z_V,pulse_V\n", ',', "%.3f", "%.8g");
    write(labchart(),
          "Interval=\t0.001 s\nExcelDateTime=\t4.3749464322749809e+04\t10/11/19 11:08:37.485584\n"
          "TimeFormat=\tStartOfBlock\nDateFormat=\t\nChannelTitle=\tacc_x\tacc_y\tacc_z\tpulse\n"
          "Range=\t2.000 V\t2.000 V\t2.000 V\t10.000 V\nUnitName=\t*\t*\t*\t*\n",
          '\t');
  }
  ~TextFiles() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path csv() const { return dir_ / "ten_minutes.csv"; }
  fs::path csv_exported() const { return dir_ / "ten_minutes_exported.csv"; }
  fs::path labchart() const { return dir_ / "ten_minutes.txt"; }

 private:
  static void write(const fs::path& path, const char* header, char delimiter, const char* time_format = "%.17g",
                    const char* sample_format = "%.17g") {
    std::FILE* out = std::fopen(path.c_str(), "wb");
    if (!out) return;
    std::fputs(header, out);
    for (std::size_t i = 0; i < rows; ++i) {
      const double t = double(i) / 1000.0;
      std::fprintf(out, time_format, t);
      for (int c = 0; c < 4; ++c) {
        std::fputc(delimiter, out);
        std::fprintf(out, sample_format, 1.65 + 0.3 * std::sin(7.3 * t + c) + 1e-4 * std::cos(311.0 * t));
      }
      std::fputc('\n', out);
    }
    std::fclose(out);
  }
  fs::path dir_;
};

const TextFiles& files() {
  static const TextFiles once;
  return once;
}

void read_file(benchmark::State& state, const fs::path& path) {
  std::size_t samples = 0;
  for (auto _ : state) {
    const auto rec = bcg::acquisition::read(path);
    samples = rec.channels.front().samples.size();
    benchmark::DoNotOptimize(rec.channels.back().samples.data());
  }
  state.counters["MB"] = double(fs::file_size(path)) / 1e6;
  state.counters["rows"] = double(samples);
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(fs::file_size(path)));
}

void BM_read_csv_10min_5col_1kHz(benchmark::State& state) { read_file(state, files().csv()); }
void BM_read_csv_exported_10min_5col_1kHz(benchmark::State& state) { read_file(state, files().csv_exported()); }
void BM_read_labchart_text_10min_5col_1kHz(benchmark::State& state) { read_file(state, files().labchart()); }

}  // namespace

BENCHMARK(BM_read_csv_10min_5col_1kHz)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_read_csv_exported_10min_5col_1kHz)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_read_labchart_text_10min_5col_1kHz)->Unit(benchmark::kMillisecond);
