// Reading MAT files: a LabChart export of an hour at 1 kHz (3 channels, 2
// blocks), plain and compressed, and the real 10 kHz recording when present.
//   build/bin/bench_acquisition_mat --benchmark_repetitions=5
#include <benchmark/benchmark.h>
#include <matio.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "bcg/acquisition.hpp"

namespace {

namespace fs = std::filesystem;

void write_var(mat_t* mat, const char* name, std::size_t rows, std::size_t cols, double* values,
               matio_compression compression) {
  size_t dims[2] = {rows, cols};
  matvar_t* var = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, values, MAT_F_DONT_COPY_DATA);
  Mat_VarWrite(mat, var, compression);
  Mat_VarFree(var);
}

// 3 channels x 2 blocks of 30 min at 1 kHz, in LabChart's layout.
fs::path labchart_hour(matio_compression compression) {
  const fs::path path = fs::temp_directory_path() /
                        (compression == MAT_COMPRESSION_NONE ? "bench_labchart.mat" : "bench_labchart_z.mat");
  if (fs::exists(path)) return path;
  const std::size_t per_block = 1'800'000;
  std::vector<double> data(6 * per_block);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = 1.0 + 0.1 * std::sin(0.01 * double(i));
  std::vector<double> start(6), end(6), rate(6, 1000.0);
  for (std::size_t cell = 0; cell < 6; ++cell) {
    start[cell] = double(cell * per_block + 1);
    end[cell] = double((cell + 1) * per_block);
  }
  mat_t* mat = Mat_CreateVer(path.string().c_str(), nullptr, MAT_FT_MAT5);
  write_var(mat, "data", 1, data.size(), data.data(), compression);
  write_var(mat, "datastart", 3, 2, start.data(), compression);
  write_var(mat, "dataend", 3, 2, end.data(), compression);
  write_var(mat, "samplerate", 3, 2, rate.data(), compression);
  Mat_Close(mat);
  return path;
}

void BM_LabChartHour(benchmark::State& state) {
  const auto path = labchart_hour(state.range(0) ? MAT_COMPRESSION_ZLIB : MAT_COMPRESSION_NONE);
  for (auto _ : state) {
    auto rec = bcg::acquisition::read(path);
    benchmark::DoNotOptimize(rec.channels.data());
  }
  state.SetItemsProcessed(state.iterations() * 6 * 1'800'000);
}
BENCHMARK(BM_LabChartHour)->Arg(0)->Arg(1)->ArgName("compressed")->Unit(benchmark::kMillisecond);

void BM_RealTenKilohertz(benchmark::State& state) {
  const fs::path path = fs::path(BCG_SOURCE_DIR) / ".." / "shared" / "data" / "real" / "dorsoventral-bcg-10khz.mat";
  if (!fs::exists(path)) {
    state.SkipWithError("../shared/data/real is absent");
    return;
  }
  for (auto _ : state) {
    auto rec = bcg::acquisition::read(path);
    benchmark::DoNotOptimize(rec.channels.data());
  }
}
BENCHMARK(BM_RealTenKilohertz)->Unit(benchmark::kMillisecond);

}  // namespace
