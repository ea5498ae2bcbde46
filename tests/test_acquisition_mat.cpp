// The MAT reader: LabChart "Export MATLAB" files and plain MAT files.
//
// Files are written here with libmatio's write API (independent of the read
// path), in the layout LabChart and MATLAB use; a few by scipy.io.savemat
// (tests/fixtures/make_mat_fixtures.py). Expected values come from the closed
// forms that generated the data, from the real files' README, or from
// scipy.io.loadmat run once on the real files (quoted where used).
#include <gtest/gtest.h>
#include <matio.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <span>
#include <string>
#include <vector>

#include "bcg/acquisition.hpp"
#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using bcg::Error;
using bcg::ErrorKind;
using bcg::acquisition::Recording;
using bcg::acquisition::ReadOptions;
using bcg::test::ScratchDir;

// ---- writing MAT files with libmatio ------------------------------------------

class MatWriter {
 public:
  explicit MatWriter(const fs::path& path, mat_ft version = MAT_FT_MAT5,
                     matio_compression compression = MAT_COMPRESSION_NONE)
      : compression_(compression) {
    mat_ = Mat_CreateVer(path.string().c_str(), nullptr, version);
    if (!mat_) throw std::runtime_error("libmatio cannot create " + path.string());
  }
  ~MatWriter() { Mat_Close(mat_); }
  MatWriter(const MatWriter&) = delete;
  MatWriter& operator=(const MatWriter&) = delete;

  // Column-major values of a rows x cols array.
  template <typename T>
  void numbers(const std::string& name, std::size_t rows, std::size_t cols, std::vector<T> values) {
    size_t dims[2] = {rows, cols};
    write(Mat_VarCreate(name.c_str(), class_of<T>(), type_of<T>(), 2, dims, values.data(), MAT_F_DONT_COPY_DATA));
  }
  void column(const std::string& name, const std::vector<double>& values) { numbers(name, values.size(), 1, values); }
  void scalar(const std::string& name, double value) { numbers<double>(name, 1, 1, {value}); }

  // A char matrix, one row per string, padded with spaces as LabChart does.
  void chars(const std::string& name, const std::vector<std::string>& rows, std::size_t width = 0) {
    for (const auto& r : rows) width = std::max(width, r.size());
    std::vector<char> data(rows.size() * width, ' ');
    for (std::size_t r = 0; r < rows.size(); ++r)
      for (std::size_t c = 0; c < rows[r].size(); ++c) data[r + c * rows.size()] = rows[r][c];
    size_t dims[2] = {rows.size(), width};
    write(Mat_VarCreate(name.c_str(), MAT_C_CHAR, MAT_T_UINT8, 2, dims, data.data(), MAT_F_DONT_COPY_DATA));
  }

  void cell_of_strings(const std::string& name, const std::vector<std::string>& entries) {
    size_t dims[2] = {1, entries.size()};
    matvar_t* cell = Mat_VarCreate(name.c_str(), MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0);
    for (std::size_t i = 0; i < entries.size(); ++i) {
      size_t d[2] = {1, entries[i].size()};
      Mat_VarSetCell(cell, int(i),
                     Mat_VarCreate(nullptr, MAT_C_CHAR, MAT_T_UINT8, 2, d, const_cast<char*>(entries[i].data()), 0));
    }
    write(cell);
  }

  void complex_column(const std::string& name, std::vector<double> re, std::vector<double> im) {
    mat_complex_split_t z{re.data(), im.data()};
    size_t dims[2] = {re.size(), 1};
    write(Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, &z, MAT_F_COMPLEX | MAT_F_DONT_COPY_DATA));
  }

  // An n x 1 sparse column with nonzeros at `rows`.
  void sparse_column(const std::string& name, std::size_t n, std::vector<mat_uint32_t> rows, std::vector<double> values) {
    std::vector<mat_uint32_t> jc{0, mat_uint32_t(rows.size())};
    mat_sparse_t s{};
    s.nzmax = mat_uint32_t(rows.size());
    s.ir = rows.data();
    s.nir = mat_uint32_t(rows.size());
    s.jc = jc.data();
    s.njc = 2;
    s.ndata = mat_uint32_t(values.size());
    s.data = values.data();
    size_t dims[2] = {n, 1};
    write(Mat_VarCreate(name.c_str(), MAT_C_SPARSE, MAT_T_DOUBLE, 2, dims, &s, MAT_F_DONT_COPY_DATA));
  }

 private:
  template <typename T> static matio_classes class_of() {
    if constexpr (std::is_same_v<T, double>) return MAT_C_DOUBLE;
    else if constexpr (std::is_same_v<T, float>) return MAT_C_SINGLE;
    else if constexpr (std::is_same_v<T, std::uint8_t>) return MAT_C_UINT8;
    else if constexpr (std::is_same_v<T, std::uint16_t>) return MAT_C_UINT16;
    else if constexpr (std::is_same_v<T, std::int16_t>) return MAT_C_INT16;
    else return MAT_C_INT32;
  }
  template <typename T> static matio_types type_of() {
    if constexpr (std::is_same_v<T, double>) return MAT_T_DOUBLE;
    else if constexpr (std::is_same_v<T, float>) return MAT_T_SINGLE;
    else if constexpr (std::is_same_v<T, std::uint8_t>) return MAT_T_UINT8;
    else if constexpr (std::is_same_v<T, std::uint16_t>) return MAT_T_UINT16;
    else if constexpr (std::is_same_v<T, std::int16_t>) return MAT_T_INT16;
    else return MAT_T_INT32;
  }
  void write(matvar_t* var) {
    if (!var || Mat_VarWrite(mat_, var, compression_) != 0) throw std::runtime_error("libmatio cannot write");
    Mat_VarFree(var);
  }

  mat_t* mat_ = nullptr;
  matio_compression compression_;
};

std::string file_bytes(const fs::path& path) { return bcg::test::read_text(path); }

// The error reading `path` throws; fails the test when none is thrown.
Error read_error(const fs::path& path, const ReadOptions& options = {}) {
  try {
    (void)bcg::acquisition::read(path, options);
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no bcg::Error reading " << path;
  return Error(ErrorKind::bad_data, "", "", "");
}

std::vector<double> ramp(std::size_t n, double rate, double freq, double amplitude, double offset = 0) {
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = offset + amplitude * std::sin(2 * M_PI * freq * double(i) / rate);
  return v;
}

// MATLAB datenum(2019, 8, 2) = 737639: 719529 (datenum of 1970-01-01) plus
// 18110 days (python: (date(2019,8,2) - date(1970,1,1)).days).
constexpr double datenum_2019_08_02 = 737639.0;

// ---- the LabChart layout --------------------------------------------------------

// Two channels (1000 Hz and 200 Hz), two blocks 65 s apart, as LabChart
// exports them: all of block 1's channels, then block 2's, in one row vector.
struct LabChartExport {
  std::vector<double> accel_b1 = ramp(300, 1000, 5, 0.5, 1.2), pulse_b1 = ramp(60, 200, 1, 40, 80);
  std::vector<double> accel_b2 = ramp(200, 1000, 7, 0.25, 1.1), pulse_b2 = ramp(40, 200, 2, 30, 90);
  bool pulse_in_block2 = true;
  bool single_precision = false;

  void write(const fs::path& path, mat_ft version = MAT_FT_MAT5,
             matio_compression compression = MAT_COMPRESSION_NONE) const {
    std::vector<double> data;
    std::vector<double> start(4), end(4);  // 2 x 2, column-major: (c1,b1) (c2,b1) (c1,b2) (c2,b2)
    auto put = [&](const std::vector<double>& block, std::size_t cell) {
      start[cell] = double(data.size() + 1);
      data.insert(data.end(), block.begin(), block.end());
      end[cell] = double(data.size());
    };
    put(accel_b1, 0);
    put(pulse_b1, 1);
    put(accel_b2, 2);
    if (pulse_in_block2) put(pulse_b2, 3);
    else start[3] = end[3] = -1;

    MatWriter mat(path, version, compression);
    if (single_precision) mat.numbers("data", 1, data.size(), std::vector<float>(data.begin(), data.end()));
    else mat.numbers("data", 1, data.size(), data);
    mat.numbers("datastart", 2, 2, start);
    mat.numbers("dataend", 2, 2, end);
    mat.numbers<double>("samplerate", 2, 2, {1000, 200, 1000, pulse_in_block2 ? 200.0 : 0.0});
    mat.chars("titles", {"Accel Y", "Finger pulse"}, 20);
    mat.chars("unittext", {"V", "mmHg"}, 8);
    mat.numbers<double>("unittextmap", 2, 2, {1, 2, 1, pulse_in_block2 ? 2.0 : -1.0});
    mat.numbers<double>("rangemin", 2, 2, {-2, 0, -2, 0});
    mat.numbers<double>("rangemax", 2, 2, {2, 300, 2, 300});
    // Block 1 at 14:30:15.250, block 2 65 s later.
    const double t1 = datenum_2019_08_02 + (14 * 3600 + 30 * 60 + 15.25) / 86400.0;
    mat.numbers<double>("blocktimes", 1, 2, {t1, t1 + 65.0 / 86400.0});
    mat.numbers<double>("firstsampleoffset", 2, 2, {0, 0, 0, 0});
    mat.numbers<double>("tickrate", 1, 2, {1000, 1000});
    // com rows: channel, block, position [ticks], type, text index.
    mat.numbers<double>("com", 2, 5, {-1, 2, 1, 2, 120, 1500, 1, 1, 1, 2});
    mat.chars("comtext", {"lying still", "cough"}, 16);
  }
};

void expect_samples(std::span<const double> got, const std::vector<double>& expected, std::size_t from) {
  ASSERT_GE(got.size(), from + expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) ASSERT_EQ(got[from + i], expected[i]) << "sample " << from + i;
}

TEST(MatLabChart, EveryFieldRoundTrips) {
  ScratchDir dir;
  const LabChartExport exported;
  exported.write(dir / "export.mat");
  const Recording rec = bcg::acquisition::read(dir / "export.mat");

  EXPECT_EQ(rec.format, "labchart-mat");
  ASSERT_EQ(rec.channels.size(), 2u);
  const auto& accel = rec.channels[0];
  const auto& pulse = rec.channels[1];
  EXPECT_EQ(accel.name, "Accel Y");  // trailing padding trimmed
  EXPECT_EQ(pulse.name, "Finger pulse");
  EXPECT_EQ(accel.unit, "V");
  EXPECT_EQ(pulse.unit, "mmHg");
  EXPECT_DOUBLE_EQ(accel.rate_hz, 1000);
  EXPECT_DOUBLE_EQ(pulse.rate_hz, 200);
  ASSERT_EQ(accel.samples.size(), 500u);
  ASSERT_EQ(pulse.samples.size(), 100u);
  expect_samples(accel.samples, exported.accel_b1, 0);
  expect_samples(accel.samples, exported.accel_b2, 300);
  expect_samples(pulse.samples, exported.pulse_b1, 0);
  expect_samples(pulse.samples, exported.pulse_b2, 60);
  EXPECT_EQ(accel.block_starts, (std::vector<std::size_t>{0, 300}));
  EXPECT_EQ(pulse.block_starts, (std::vector<std::size_t>{0, 60}));
  EXPECT_EQ(accel.range_min, -2.0);
  EXPECT_EQ(accel.range_max, 2.0);
  EXPECT_EQ(pulse.range_min, 0.0);
  EXPECT_EQ(pulse.range_max, 300.0);

  EXPECT_EQ(rec.metadata.start_time, "2019-08-02T14:30:15.250");
  ASSERT_TRUE(rec.metadata.other.count("block_2.start_s"));
  EXPECT_NEAR(std::stod(rec.metadata.other.at("block_2.start_s")), 65.0, 1e-4);  // datenum resolution ~1e-5 s

  ASSERT_EQ(rec.metadata.comments.size(), 2u);
  EXPECT_EQ(rec.metadata.comments[0].text, "lying still");
  EXPECT_EQ(rec.metadata.comments[0].channel, "");  // -1: every channel
  EXPECT_NEAR(rec.metadata.comments[0].time_s, 0.120, 1e-12);  // 120 ticks at 1000/s
  EXPECT_EQ(rec.metadata.comments[1].text, "cough");
  EXPECT_EQ(rec.metadata.comments[1].channel, "Finger pulse");
  EXPECT_NEAR(rec.metadata.comments[1].time_s, 65.0 + 1.5, 1e-4);  // block 2 offset + 1500 ticks
}

TEST(MatLabChart, SinglePrecisionDataAndCompressedV7) {
  ScratchDir dir;
  LabChartExport exported;
  exported.single_precision = true;
  exported.write(dir / "single.mat", MAT_FT_MAT5, MAT_COMPRESSION_ZLIB);
  const Recording rec = bcg::acquisition::read(dir / "single.mat");
  ASSERT_EQ(rec.channels.size(), 2u);
  // Exactly the float values, widened.
  for (std::size_t i = 0; i < exported.accel_b2.size(); ++i)
    ASSERT_EQ(rec.channels[0].samples[300 + i], double(float(exported.accel_b2[i])));
}

TEST(MatLabChart, ReadsV73) {
  ScratchDir dir;
  const LabChartExport exported;
  exported.write(dir / "v73.mat", MAT_FT_MAT73);
  ASSERT_EQ(file_bytes(dir / "v73.mat").substr(512, 4), "\x89HDF");  // HDF5 after MATLAB's user block
  const Recording rec = bcg::acquisition::read(dir / "v73.mat");
  EXPECT_EQ(rec.metadata.other.at("mat_version"), "7.3");
  ASSERT_EQ(rec.channels.size(), 2u);
  expect_samples(rec.channels[1].samples, exported.pulse_b2, 60);
  EXPECT_EQ(rec.channels[1].unit, "mmHg");
  EXPECT_EQ(rec.metadata.comments.at(1).text, "cough");
}

TEST(MatLabChart, ChannelWithoutDataInBlock2) {
  ScratchDir dir;
  LabChartExport exported;
  exported.pulse_in_block2 = false;
  exported.write(dir / "gap.mat");
  const Recording rec = bcg::acquisition::read(dir / "gap.mat");
  ASSERT_EQ(rec.channels.size(), 2u);
  const auto& pulse = rec.channels[1];
  ASSERT_EQ(pulse.samples.size(), 60u);
  expect_samples(pulse.samples, exported.pulse_b1, 0);
  EXPECT_EQ(pulse.block_starts, (std::vector<std::size_t>{0}));
  EXPECT_EQ(pulse.unit, "mmHg");
  EXPECT_EQ(rec.metadata.other.at("Finger pulse.blocks_without_data"), "2");
  EXPECT_EQ(rec.channels[0].block_starts, (std::vector<std::size_t>{0, 300}));
}

TEST(MatLabChart, StartAfterEndMeansNoData) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "empty.mat");
    mat.numbers<double>("data", 1, 6, {1, 2, 3, 4, 5, 6});
    mat.numbers<double>("datastart", 2, 1, {1, 5});
    mat.numbers<double>("dataend", 2, 1, {4, 4});  // channel 2: start 5 > end 4
    mat.numbers<double>("samplerate", 2, 1, {100, 100});
    mat.chars("titles", {"a", "b"});
  }
  const Recording rec = bcg::acquisition::read(dir / "empty.mat");
  ASSERT_EQ(rec.channels.size(), 1u);
  EXPECT_EQ(rec.channels[0].name, "a");
  EXPECT_EQ(rec.channels[0].samples, (std::vector<double>{1, 2, 3, 4}));
  EXPECT_EQ(rec.metadata.other.at("b"), "no data in any block");
}

void write_small_labchart(const fs::path& path, std::vector<double> start, std::vector<double> end,
                          std::size_t end_rows = 2) {
  MatWriter mat(path);
  mat.numbers<double>("data", 1, 8, {1, 2, 3, 4, 5, 6, 7, 8});
  mat.numbers<double>("datastart", 2, 1, start);
  mat.numbers<double>("dataend", end_rows, end.size() / end_rows, end);
  mat.numbers<double>("samplerate", 2, 1, {100, 100});
  mat.chars("titles", {"a", "b"});
}

TEST(MatLabChart, IndicesOutsideDataAreRefused) {
  ScratchDir dir;
  write_small_labchart(dir / "out.mat", {1, 5}, {4, 9});
  const Error e = read_error(dir / "out.mat");
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.where().find("out.mat"), std::string::npos);
  EXPECT_NE(e.found().find("dataend 9"), std::string::npos) << e.what();
  EXPECT_NE(e.found().find("channel 2, block 1"), std::string::npos) << e.what();
  EXPECT_NE(e.expected().find("1..8"), std::string::npos) << e.what();

  write_small_labchart(dir / "zero.mat", {0, 5}, {4, 8});
  EXPECT_NE(read_error(dir / "zero.mat").found().find("datastart 0"), std::string::npos);
}

TEST(MatLabChart, InconsistentSizesAreRefused) {
  ScratchDir dir;
  write_small_labchart(dir / "shape.mat", {1, 5}, {4, 8, 8}, 3);
  const Error e = read_error(dir / "shape.mat");
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.where().find("'dataend'"), std::string::npos) << e.what();
  EXPECT_NE(e.found().find("3x1"), std::string::npos) << e.what();
  EXPECT_NE(e.expected().find("2x1"), std::string::npos) << e.what();

  // titles with a row too few
  {
    MatWriter mat(dir / "titles.mat");
    mat.numbers<double>("data", 1, 8, {1, 2, 3, 4, 5, 6, 7, 8});
    mat.numbers<double>("datastart", 2, 1, {1, 5});
    mat.numbers<double>("dataend", 2, 1, {4, 8});
    mat.numbers<double>("samplerate", 2, 1, {100, 100});
    mat.chars("titles", {"only one"});
  }
  const Error t = read_error(dir / "titles.mat");
  EXPECT_NE(t.where().find("'titles'"), std::string::npos) << t.what();
  EXPECT_NE(t.expected().find("one per channel"), std::string::npos) << t.what();
}

TEST(MatLabChart, BadCommentAndUnitIndicesAreRefused) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "com.mat");
    mat.numbers<double>("data", 1, 4, {1, 2, 3, 4});
    mat.numbers<double>("datastart", 1, 1, {1});
    mat.numbers<double>("dataend", 1, 1, {4});
    mat.numbers<double>("samplerate", 1, 1, {10});
    mat.numbers<double>("com", 1, 5, {1, 1, 2, 1, 3});  // text 3 of 1
    mat.chars("comtext", {"only"});
  }
  const Error c = read_error(dir / "com.mat");
  EXPECT_NE(c.found().find("text index 3"), std::string::npos) << c.what();
  {
    MatWriter mat(dir / "unit.mat");
    mat.numbers<double>("data", 1, 4, {1, 2, 3, 4});
    mat.numbers<double>("datastart", 1, 1, {1});
    mat.numbers<double>("dataend", 1, 1, {4});
    mat.numbers<double>("samplerate", 1, 1, {10});
    mat.chars("unittext", {"V"});
    mat.numbers<double>("unittextmap", 1, 1, {2});
  }
  const Error u = read_error(dir / "unit.mat");
  EXPECT_NE(u.where().find("'unittextmap'"), std::string::npos) << u.what();
}

TEST(MatLabChart, UntitledChannelsTakeLabChartNumbers) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "untitled.mat");
    mat.numbers<double>("data", 1, 4, {1, 2, 3, 4});
    mat.numbers<double>("datastart", 2, 1, {1, 3});
    mat.numbers<double>("dataend", 2, 1, {2, 4});
    mat.numbers<double>("samplerate", 2, 1, {10, 10});
  }
  const Recording rec = bcg::acquisition::read(dir / "untitled.mat");
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_EQ(rec.channels[1].name, "Channel 2");
  EXPECT_EQ(rec.channel("2").samples, (std::vector<double>{3, 4}));
}

// ---- plain MAT files --------------------------------------------------------------

TEST(MatPlain, VectorsOfTheLongestLengthAreChannels) {
  ScratchDir dir;
  const auto x = ramp(400, 250, 3, 1.0);
  {
    MatWriter mat(dir / "plain.mat");
    mat.numbers<std::uint16_t>("Fs", 1, 1, {250});  // integer class, as the real file has
    mat.column("acc_y_V", x);
    mat.numbers<std::int16_t>("counts", 1, 400, std::vector<std::int16_t>(400, -7));  // a row vector
    mat.numbers<std::uint16_t>("peaks", 1, 3, {10, 110, 210});
    mat.chars("date", {"02.08.2019"});
    mat.cell_of_strings("channelNames", {"Accelerometer", "Counter"});
  }
  const Recording rec = bcg::acquisition::read(dir / "plain.mat");
  EXPECT_EQ(rec.format, "mat");
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_EQ(rec.channels[0].name, "acc_y_V");  // not renamed by channelNames
  EXPECT_EQ(rec.channels[0].unit, "V");        // from the name's suffix
  EXPECT_TRUE(rec.channels[0].answers_to("acc_y"));
  EXPECT_EQ(rec.channels[0].samples, x);
  EXPECT_EQ(rec.channels[1].name, "counts");
  EXPECT_EQ(rec.channels[1].samples, std::vector<double>(400, -7.0));
  for (const auto& c : rec.channels) EXPECT_DOUBLE_EQ(c.rate_hz, 250);
  EXPECT_EQ(rec.metadata.other.at("peaks"), "uint16 1x3: 10 110 210");
  EXPECT_EQ(rec.metadata.other.at("date"), "02.08.2019");
  EXPECT_EQ(rec.metadata.other.at("channelNames"), "Accelerometer; Counter");
  EXPECT_EQ(rec.metadata.other.at("rate_from"), "Fs");
}

TEST(MatPlain, RateFromTimeVector) {
  ScratchDir dir;
  std::vector<double> t(500), y = ramp(500, 125, 2, 3);
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = double(i) / 125.0;
  {
    MatWriter mat(dir / "t.mat");
    mat.column("t", t);
    mat.column("y", y);
  }
  const Recording rec = bcg::acquisition::read(dir / "t.mat");
  ASSERT_EQ(rec.channels.size(), 1u);  // the time vector is no channel
  EXPECT_EQ(rec.channels[0].name, "y");
  EXPECT_NEAR(rec.channels[0].rate_hz, 125.0, 1e-9);
  EXPECT_EQ(rec.metadata.other.at("rate_from"), "t");
}

TEST(MatPlain, TimeVectorInMillisecondsAndIrregularTimes) {
  ScratchDir dir;
  std::vector<double> t_ms(200);
  for (std::size_t i = 0; i < t_ms.size(); ++i) t_ms[i] = 4.0 * double(i);  // 250 Hz
  {
    MatWriter mat(dir / "ms.mat");
    mat.column("time", t_ms);
    mat.column("y", ramp(200, 250, 1, 1));
  }
  ReadOptions options;
  options.time_unit = "ms";
  EXPECT_NEAR(bcg::acquisition::read(dir / "ms.mat", options).channels.at(0).rate_hz, 250.0, 1e-9);

  t_ms[100] += 2.0;  // one step of 6 ms, the next of 2 ms
  {
    MatWriter mat(dir / "jitter.mat");
    mat.column("time", t_ms);
    mat.column("y", ramp(200, 250, 1, 1));
  }
  const Error e = read_error(dir / "jitter.mat", options);
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.where().find("variable 'time' element 101"), std::string::npos) << e.what();
}

TEST(MatPlain, NoRateNeedsFs) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "norate.mat");
    mat.column("a", ramp(100, 100, 1, 1));
    mat.column("b", ramp(100, 100, 2, 1));
  }
  const Error e = read_error(dir / "norate.mat");
  EXPECT_EQ(e.kind(), ErrorKind::usage);
  EXPECT_NE(std::string(e.what()).find("--fs"), std::string::npos) << e.what();

  ReadOptions options;
  options.fs_hz = 500;
  const Recording rec = bcg::acquisition::read(dir / "norate.mat", options);
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_DOUBLE_EQ(rec.channels[1].rate_hz, 500);
  EXPECT_EQ(rec.metadata.other.at("rate_from"), "--fs");
}

TEST(MatPlain, MatrixColumnsBecomeChannels) {
  ScratchDir dir;
  std::vector<double> m(3 * 50);  // 50 x 3, column-major: column k holds 100k + i
  for (std::size_t k = 0; k < 3; ++k)
    for (std::size_t i = 0; i < 50; ++i) m[i + k * 50] = double(100 * k + i);
  {
    MatWriter mat(dir / "matrix.mat");
    mat.numbers("acc", 50, 3, m);
    mat.scalar("srate", 50);
  }
  const Recording rec = bcg::acquisition::read(dir / "matrix.mat");
  ASSERT_EQ(rec.channels.size(), 3u);
  EXPECT_EQ(rec.channels[2].name, "acc_3");
  EXPECT_EQ(rec.channels[2].samples[7], 207.0);
  EXPECT_EQ(rec.channels[0].samples[49], 49.0);
}

TEST(MatPlain, ReadsV4AndV73) {
  ScratchDir dir;
  const auto x = ramp(64, 32, 1, 2);
  for (auto [version, name] : {std::pair{MAT_FT_MAT4, "v4.mat"}, std::pair{MAT_FT_MAT73, "v73.mat"}}) {
    {
      MatWriter mat(dir / name, version);
      mat.column("x", x);
      mat.scalar("fs", 32);
    }
    const Recording rec = bcg::acquisition::read(dir / name);
    ASSERT_EQ(rec.channels.size(), 1u) << name;
    EXPECT_EQ(rec.channels[0].samples, x) << name;
    EXPECT_DOUBLE_EQ(rec.channels[0].rate_hz, 32) << name;
  }
}

TEST(MatPlain, NanKeptAndCountedInfRefused) {
  ScratchDir dir;
  auto x = ramp(100, 100, 1, 1);
  x[10] = x[20] = NAN;
  {
    MatWriter mat(dir / "nan.mat");
    mat.column("x", x);
    mat.scalar("fs", 100);
  }
  const Recording rec = bcg::acquisition::read(dir / "nan.mat");
  EXPECT_EQ(rec.channels.at(0).nan_count(), 2u);
  EXPECT_TRUE(std::isnan(rec.channels[0].samples[20]));
  EXPECT_EQ(rec.metadata.other.at("x.nan_count"), "2");

  x[30] = -INFINITY;
  {
    MatWriter mat(dir / "inf.mat");
    mat.column("x", x);
    mat.scalar("fs", 100);
  }
  const Error e = read_error(dir / "inf.mat");
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.where().find("'x'"), std::string::npos) << e.what();
  EXPECT_NE(e.found().find("-Inf at sample 31 (t = 0.3 s)"), std::string::npos) << e.what();
}

// ---- bad input ----------------------------------------------------------------------

TEST(MatBadInput, TruncatedFile) {
  ScratchDir dir;
  for (auto compression : {MAT_COMPRESSION_NONE, MAT_COMPRESSION_ZLIB}) {
    {
      MatWriter mat(dir / "whole.mat", MAT_FT_MAT5, compression);
      mat.column("x", ramp(2000, 100, 1, 1));
      mat.scalar("fs", 100);
    }
    const std::string whole = file_bytes(dir / "whole.mat");
    bcg::test::write_text(dir / "half.mat", whole.substr(0, whole.size() / 2));
    const Error e = read_error(dir / "half.mat");
    EXPECT_EQ(e.kind(), ErrorKind::bad_data);
    EXPECT_NE(e.where().find("half.mat at byte offset 128"), std::string::npos) << e.what();
    EXPECT_NE(e.expected().find("cut short"), std::string::npos) << e.what();
  }
  // Cut inside the 128-byte header.
  {
    MatWriter mat(dir / "whole.mat");
    mat.scalar("fs", 100);
  }
  bcg::test::write_text(dir / "head.mat", file_bytes(dir / "whole.mat").substr(0, 60));
  EXPECT_NE(read_error(dir / "head.mat").found().find("header"), std::string::npos);
}

TEST(MatBadInput, TruncatedV73) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "whole.mat", MAT_FT_MAT73);
    mat.column("x", ramp(4000, 100, 1, 1));
    mat.scalar("fs", 100);
  }
  const std::string whole = file_bytes(dir / "whole.mat");
  bcg::test::write_text(dir / "half.mat", whole.substr(0, whole.size() / 2));
  const Error e = read_error(dir / "half.mat");
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.where().find("half.mat"), std::string::npos) << e.what();
}

// Five bytes of a small v7.3 file changed (found by mutating it): Debian's
// HDF5 1.10 then reads out of bounds inside H5Literate (ASan: SEGV). The
// reader must answer with an Error either way, never crash.
TEST(MatBadInput, DamagedV73IsRefusedNotCrashed) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "v73.mat", MAT_FT_MAT73);
    std::vector<double> x(50);
    std::iota(x.begin(), x.end(), 0.0);
    mat.column("x", x);
    mat.chars("s", {"hello"});
  }
  std::string bytes = file_bytes(dir / "v73.mat");
  const std::pair<std::size_t, char> damage[] = {
      {1375, char(0xF0)}, {1485, char(0xC5)}, {1955, char(0x04)}, {2230, char(0x04)}, {2588, char(0xFF)}};
  if (bytes.size() != 3770 || std::any_of(std::begin(damage), std::end(damage),
                                          [&](const auto& d) { return bytes[d.first] != 0; }))
    GTEST_SKIP() << "this HDF5 lays the file out differently (" << bytes.size() << " bytes)";
  for (const auto& [offset, value] : damage) bytes[offset] = value;
  bcg::test::write_text(dir / "damaged.mat", bytes);
  const Error e = read_error(dir / "damaged.mat");
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.where().find("damaged.mat"), std::string::npos) << e.what();
}

TEST(MatBadInput, NotAMatFile) {
  ScratchDir dir;
  static const char garbage[] = "\x01\x02\x03 this is not MATLAB data \x00\xff";
  bcg::test::write_text(dir / "text.mat", std::string(garbage, sizeof garbage - 1));
  const Error e = read_error(dir / "text.mat");
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.found().find("not a MAT file"), std::string::npos) << e.what();

  // Says MATLAB, then garbage.
  bcg::test::write_text(dir / "fake.mat", "MATLAB 5.0 MAT-file" + std::string(300, 'z'));
  const Error f = read_error(dir / "fake.mat");
  EXPECT_EQ(f.kind(), ErrorKind::bad_data) << f.what();
}

TEST(MatBadInput, NoNumericVector) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "text_only.mat");
    mat.chars("note", {"nothing to see"});
    mat.scalar("fs", 100);
  }
  const Error e = read_error(dir / "text_only.mat");
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.found().find("no numeric vector"), std::string::npos) << e.what();
}

TEST(MatBadInput, DifferentLengthsWithoutMajority) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "lengths.mat");
    mat.column("a", ramp(100, 100, 1, 1));
    mat.column("b", ramp(200, 100, 1, 1));
    mat.scalar("fs", 100);
  }
  const Error e = read_error(dir / "lengths.mat");
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.found().find("a (100)"), std::string::npos) << e.what();
  EXPECT_NE(e.found().find("b (200)"), std::string::npos) << e.what();
}

TEST(MatBadInput, ComplexAndSparse) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "complex.mat");
    mat.complex_column("z", {1, 2, 3, 4}, {0, 1, 0, -1});
    mat.scalar("fs", 100);
  }
  const Error c = read_error(dir / "complex.mat");
  EXPECT_EQ(c.kind(), ErrorKind::bad_data);
  EXPECT_NE(c.where().find("'z'"), std::string::npos) << c.what();
  EXPECT_NE(c.found().find("complex double 4x1"), std::string::npos) << c.what();
  {
    MatWriter mat(dir / "sparse.mat");
    mat.sparse_column("s", 1000, {3, 500}, {1.5, -2});
    mat.scalar("fs", 100);
  }
  const Error s = read_error(dir / "sparse.mat");
  EXPECT_EQ(s.kind(), ErrorKind::bad_data);
  EXPECT_NE(s.found().find("sparse 1000x1"), std::string::npos) << s.what();
}

TEST(MatBadInput, EnormousDeclaredSize) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "small.mat");
    mat.column("x", ramp(10, 100, 1, 1));
    mat.scalar("fs", 100);
  }
  std::string bytes = file_bytes(dir / "small.mat");
  // v5 layout: 128-byte header; miMATRIX tag (8); array flags (8 + 8);
  // dimensions tag (8), then int32 rows at 160 and columns at 164.
  std::int32_t rows = 0;
  std::memcpy(&rows, bytes.data() + 160, 4);
  ASSERT_EQ(rows, 10);
  const std::int32_t huge = 0x7fffffff;
  std::memcpy(bytes.data() + 160, &huge, 4);
  std::memcpy(bytes.data() + 164, &huge, 4);
  bcg::test::write_text(dir / "huge.mat", bytes);
  const Error e = read_error(dir / "huge.mat");
  EXPECT_EQ(e.kind(), ErrorKind::bad_data);
  EXPECT_NE(e.where().find("'x'"), std::string::npos) << e.what();
  EXPECT_NE(e.found().find("2147483647x2147483647"), std::string::npos) << e.what();
  EXPECT_NE(e.expected().find("size the file can hold"), std::string::npos) << e.what();
}

TEST(MatBadInput, InputIsNotModified) {
  ScratchDir dir;
  LabChartExport().write(dir / "keep.mat");
  const std::string before = file_bytes(dir / "keep.mat");
  const auto mtime = fs::last_write_time(dir / "keep.mat");
  (void)bcg::acquisition::read(dir / "keep.mat");
  EXPECT_EQ(file_bytes(dir / "keep.mat"), before);
  EXPECT_EQ(fs::last_write_time(dir / "keep.mat"), mtime);
}

// ---- files written by scipy (tests/fixtures/make_mat_fixtures.py) ----------------------

TEST(MatScipyFixtures, LabChartLayoutFromSavemat) {
  const fs::path file = fs::path(BCG_FIXTURE_DIR) / "mat" / "labchart_scipy.mat";
  const Recording rec = bcg::acquisition::read(file);
  EXPECT_EQ(rec.format, "labchart-mat");
  ASSERT_EQ(rec.channels.size(), 2u);
  // The script's closed forms: channel 1 = 0.001 * k (k = 0..) in mV at 400 Hz,
  // 50 then 30 samples; channel 2 = 10 + k at 100 Hz, 12 then 8 samples.
  const auto& a = rec.channels[0];
  EXPECT_EQ(a.name, "ECG");
  EXPECT_EQ(a.unit, "mV");
  EXPECT_DOUBLE_EQ(a.rate_hz, 400);
  ASSERT_EQ(a.samples.size(), 80u);
  for (std::size_t k = 0; k < 80; ++k) ASSERT_DOUBLE_EQ(a.samples[k], 0.001 * double(k));
  EXPECT_EQ(a.block_starts, (std::vector<std::size_t>{0, 50}));
  const auto& b = rec.channels[1];
  EXPECT_EQ(b.name, "Pressure");
  EXPECT_EQ(b.unit, "mmHg");
  ASSERT_EQ(b.samples.size(), 20u);
  for (std::size_t k = 0; k < 20; ++k) ASSERT_DOUBLE_EQ(b.samples[k], 10.0 + double(k));
  EXPECT_EQ(rec.metadata.start_time, "2020-02-29T23:59:59");
  ASSERT_EQ(rec.metadata.comments.size(), 1u);
  EXPECT_EQ(rec.metadata.comments[0].text, "start");
  EXPECT_EQ(rec.metadata.comments[0].channel, "Pressure");
  EXPECT_NEAR(rec.metadata.comments[0].time_s, 10.0 + 100.0 / 400.0, 1e-4);
}

TEST(MatScipyFixtures, PlainV4FromSavemat) {
  const fs::path file = fs::path(BCG_FIXTURE_DIR) / "mat" / "plain_v4_scipy.mat";
  ReadOptions options;
  options.fs_hz = 20;
  const Recording rec = bcg::acquisition::read(file, options);
  ASSERT_EQ(rec.channels.size(), 2u);
  // The script: u = k^2, w = -k for k = 0..39; no rate in the file.
  for (std::size_t k = 0; k < 40; ++k) {
    ASSERT_DOUBLE_EQ(rec.channel("u").samples[k], double(k * k));
    ASSERT_DOUBLE_EQ(rec.channel("w").samples[k], -double(k));
  }
}

// A v4 file has no file header: each matrix's five int32 size its name and
// values, and libmatio allocates from them. One that claims more than the
// file holds is refused from the claim (the fuzzer's 23-byte file asked for
// a 1 GB name).
TEST(MatBadInput, V4HeaderClaimingMoreThanTheFileIsRefused) {
  ScratchDir dir;
  const std::string v4 = file_bytes(fs::path(BCG_FIXTURE_DIR) / "mat" / "plain_v4_scipy.mat");
  std::string huge_name = v4;
  const std::uint32_t name_bytes = 0x44488900;
  std::memcpy(huge_name.data() + 16, &name_bytes, 4);
  bcg::test::write_text(dir / "name.mat", huge_name);
  const Error name = read_error(dir / "name.mat");
  EXPECT_EQ(name.kind(), ErrorKind::bad_data);
  EXPECT_NE(name.where().find("byte offset 0"), std::string::npos) << name.what();
  EXPECT_NE(name.found().find("1145604352-byte name"), std::string::npos) << name.what();

  std::string cut = v4.substr(0, v4.size() - 8);
  bcg::test::write_text(dir / "cut.mat", cut);
  const Error short_file = read_error(dir / "cut.mat");
  EXPECT_NE(short_file.expected().find("cut short"), std::string::npos) << short_file.what();
}

// ---- the real recordings -------------------------------------------------------------

double sum_of(std::span<const double> v) { return std::accumulate(v.begin(), v.end(), 0.0); }

TEST(MatRealData, DorsoventralLeft1) {
  BCG_REQUIRE_REAL_DATA(real);
  const Recording rec = bcg::acquisition::read(real / "dorsoventral-left-1.mat");
  EXPECT_EQ(rec.format, "mat");
  // README: six signal vectors at 1 kHz, 19,799 samples.
  ASSERT_EQ(rec.channels.size(), 6u);
  for (const char* name : {"bcg", "ecg", "bcg_filtered", "C_coupling", "C_filtered", "imp_env"}) {
    const auto& c = rec.channel(name);
    EXPECT_EQ(c.samples.size(), 19799u) << name;
    EXPECT_DOUBLE_EQ(c.rate_hz, 1000) << name;
  }
  // scipy.io.loadmat on this file, once: sums and first samples.
  EXPECT_NEAR(sum_of(rec.channel("bcg").samples), 113645.57162140858, 1e-7);
  EXPECT_NEAR(sum_of(rec.channel("ecg").samples), -11.156858041352976, 1e-9);
  EXPECT_NEAR(sum_of(rec.channel("imp_env").samples), -1.7327023993215049, 1e-9);
  EXPECT_DOUBLE_EQ(rec.channel("bcg").samples[0], 5.781271444708374);
  EXPECT_DOUBLE_EQ(rec.channel("ecg").samples[2], -0.03179170973228382);
  EXPECT_DOUBLE_EQ(rec.channel("bcg_filtered").samples.back(), -0.0013183097882268008);
  EXPECT_DOUBLE_EQ(rec.channel("C_coupling").samples[1], 1.739057062624848e-13);
  // The 28 R peaks, the filters, the strings: recorded, not channels.
  const auto& other = rec.metadata.other;
  // MATLAB's class is double, stored as uint16 (scipy.io.loadmat shows the
  // storage type unless mat_dtype=True).
  EXPECT_EQ(other.at("peaks_r").rfind("double 1x28: 389 1090 1756", 0), 0u) << other.at("peaks_r");
  EXPECT_NE(other.at("peaks_r").find(" 19440"), std::string::npos);
  EXPECT_EQ(other.at("bcg_filter"), "double 1x2: 0.69999999999999996 12");
  EXPECT_EQ(other.at("date"), "02.08.2019");
  EXPECT_EQ(other.at("channelNames"), "ECG; BCG Raw; BCG; Impedance Raw; Impedance Envelope");
  EXPECT_EQ(other.at("comments").rfind("Left back; aydin", 0), 0u);
  EXPECT_EQ(other.at("rate_from"), "Fs");
  EXPECT_TRUE(other.count("sensors"));
}

TEST(MatRealData, DorsoventralBcg10kHz) {
  BCG_REQUIRE_REAL_DATA(real);
  const Recording rec = bcg::acquisition::read(real / "dorsoventral-bcg-10khz.mat");
  ASSERT_EQ(rec.channels.size(), 2u);  // data and Vref (uint8), both 300,000 long
  const auto& data = rec.channel("data");
  EXPECT_DOUBLE_EQ(data.rate_hz, 10000);
  ASSERT_EQ(data.samples.size(), 300000u);
  EXPECT_DOUBLE_EQ(rec.duration_s(), 30.0);
  // scipy.io.loadmat, once: sum and first sample of data; Vref is 3 throughout.
  EXPECT_NEAR(sum_of(data.samples), 661760.41506939835, 1e-6);
  EXPECT_DOUBLE_EQ(data.samples[0], 0.7104871928489079);
  EXPECT_EQ(rec.channel("Vref").samples, std::vector<double>(300000, 3.0));
}

TEST(MatRealData, SampleCopyReadsTheSame) {
  const fs::path sample = fs::path(BCG_SOURCE_DIR) / "samples" / "dorsoventral-left-1.mat";
  const Recording rec = bcg::acquisition::read(sample);
  EXPECT_NEAR(sum_of(rec.channel("bcg").samples), 113645.57162140858, 1e-7);
}

// ---- through the command ---------------------------------------------------------------

TEST(MatCommand, BadFileIsOneLineAndExitCode1) {
  ScratchDir dir;
  bcg::test::write_text(dir / "bad.mat", "definitely not a MAT file\x01\x02");
  const auto run = bcg::test::run_bcg({"info", (dir / "bad.mat").string()});
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("bad.mat"), std::string::npos) << run.err;
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
}

TEST(MatCommand, MissingRateIsUsageExitCode2) {
  ScratchDir dir;
  {
    MatWriter mat(dir / "norate.mat");
    mat.column("a", ramp(100, 100, 1, 1));
  }
  const auto run = bcg::test::run_bcg({"info", (dir / "norate.mat").string()});
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_NE(run.err.find("--fs"), std::string::npos) << run.err;
}

}  // namespace
