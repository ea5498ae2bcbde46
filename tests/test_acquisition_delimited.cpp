// acquisition: the CSV/TSV reader. Expected values are the ones each test
// writes into its file (exact round trips through %.17g), closed forms
// (a line interpolates onto itself), and numpy.interp fixtures made by
// tests/fixtures/text/make_text_fixtures.py.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "bcg/acquisition.hpp"
#include "support.hpp"
#include "text_reader_checks.hpp"

namespace acq = bcg::acquisition;
namespace fs = std::filesystem;
using bcg::test::expect_info_fails;
using bcg::test::full;
using bcg::test::expect_mentions;
using bcg::test::read_error;
using bcg::test::ScratchDir;
using bcg::test::write_text;

namespace {

// A deterministic signal with all 17 digits in use.
double sample_value(std::size_t i, std::size_t channel) {
  return std::sin(0.37 * double(i) + double(channel)) * (1.0 + double(channel)) + 1e-3 * double(i % 7);
}

nlohmann::json load_json(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST(Delimited, RoundTripIsExactAndTheTimeColumnGivesTheRate) {
  ScratchDir dir;
  const double rate = 250.0;
  std::string text = "t,acc_y_V,acc [g],bp (mmHg),ppg\n";
  const std::size_t n = 500;
  for (std::size_t i = 0; i < n; ++i) {
    text += full(double(i) / rate);
    for (std::size_t c = 0; c < 4; ++c) {
      text += ',';
      text += full(sample_value(i, c));
    }
    text += '\n';
  }
  write_text(dir / "r.csv", text);
  const auto rec = acq::read(dir / "r.csv");
  EXPECT_EQ(rec.format, "csv");
  ASSERT_EQ(rec.channels.size(), 4u);
  for (std::size_t c = 0; c < 4; ++c) {
    const auto& ch = rec.channels[c];
    EXPECT_NEAR(ch.rate_hz, rate, 1e-9);
    ASSERT_EQ(ch.samples.size(), n);
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(ch.samples[i], sample_value(i, c)) << c << " " << i;
    EXPECT_EQ(ch.block_starts, std::vector<std::size_t>{0});
  }
  // Names as written; units from suffixes and brackets; both names answer.
  EXPECT_EQ(rec.channels[0].name, "acc_y_V");
  EXPECT_EQ(rec.channels[0].unit, "V");
  EXPECT_EQ(&rec.channel("acc_y"), &rec.channels[0]);
  EXPECT_EQ(rec.channels[1].name, "acc [g]");
  EXPECT_EQ(rec.channels[1].unit, "g");
  EXPECT_EQ(&rec.channel("acc"), &rec.channels[1]);
  EXPECT_EQ(rec.channels[2].unit, "mmHg");
  EXPECT_EQ(&rec.channel("bp"), &rec.channels[2]);
  EXPECT_EQ(rec.channels[3].name, "ppg");
  EXPECT_EQ(rec.channels[3].unit, "");
  EXPECT_DOUBLE_EQ(rec.duration_s(), double(n) / rate);
}

TEST(Delimited, EveryDelimiterIsSniffed) {
  ScratchDir dir;
  struct Case {
    const char* name;
    std::string text;
    std::string delimiter;
  };
  const Case cases[] = {
      {"comma.csv", "time,a,b\n0,1.5,-2\n0.01,2.5,-3\n0.02,3.5,-4\n", "comma"},
      {"tab.tsv", "time\ta\tb\n0\t1.5\t-2\n0.01\t2.5\t-3\n0.02\t3.5\t-4\n", "tab"},
      // European Excel: ';' between fields because ',' is the decimal point.
      {"semicolon.csv", "time;a;b\n0;1,5;-2\n0,01;2,5;-3\n0,02;3,5;-4\n", "semicolon"},
      {"spaces.txt", "  time    a   b\n 0   1.5  -2\n0.01 2.5 -3\n   0.02\t3.5  -4  \n", "whitespace"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    write_text(dir / c.name, c.text);
    const auto rec = acq::read(dir / c.name);
    EXPECT_EQ(rec.metadata.other.at("delimiter"), c.delimiter);
    ASSERT_EQ(rec.channels.size(), 2u);
    EXPECT_EQ(rec.channels[0].name, "a");
    EXPECT_EQ(rec.channels[0].samples, (std::vector<double>{1.5, 2.5, 3.5}));
    EXPECT_EQ(rec.channels[1].samples, (std::vector<double>{-2, -3, -4}));
    EXPECT_NEAR(rec.channels[0].rate_hz, 100.0, 1e-9);
  }
}

TEST(Delimited, TimeUnitFromTheHeaderOrTheOption) {
  ScratchDir dir;
  // Steps of 2 in the column's unit: 500 Hz in ms, 0.5 MHz in us, 0.5 Hz in s.
  const std::pair<std::string, double> headers[] = {
      {"time_ms", 500.0}, {"t [ms]", 500.0}, {"T_MS", 500.0}, {"time (us)", 5e5}, {"\"Time (s)\"", 0.5},
      {"t_s", 0.5},       {"timestamp_ms", 500.0}};
  for (const auto& [header, rate] : headers) {
    SCOPED_TRACE(header);
    write_text(dir / "t.csv", header + ",x\n10,1\n12,2\n14,3\n16,4\n");
    acq::ReadOptions ms;
    ms.time_unit = "ms";  // a header's own unit wins over the option
    for (const auto& options : {acq::ReadOptions{}, ms}) {
      const auto rec = acq::read(dir / "t.csv", options);
      ASSERT_EQ(rec.channels.size(), 1u);
      EXPECT_EQ(rec.channels[0].name, "x");
      EXPECT_NEAR(rec.channels[0].rate_hz, rate, rate * 1e-12);
    }
  }
  // A bare column is in seconds unless told otherwise.
  write_text(dir / "bare.csv", "t,x\n0,1\n0.004,2\n0.008,3\n");
  EXPECT_NEAR(acq::read(dir / "bare.csv").channels[0].rate_hz, 250.0, 1e-9);
  write_text(dir / "bare_ms.csv", "t,x\n0,1\n4,2\n8,3\n");
  acq::ReadOptions ms;
  ms.time_unit = "ms";
  EXPECT_NEAR(acq::read(dir / "bare_ms.csv", ms).channels[0].rate_hz, 250.0, 1e-9);
  // Not time columns: "temp" and "t_core" are signals, so --fs gives the rate.
  write_text(dir / "temp.csv", "temp,t_core\n36.5,37.0\n36.6,37.1\n");
  acq::ReadOptions fs;
  fs.fs_hz = 2.0;
  const auto rec = acq::read(dir / "temp.csv", fs);
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_EQ(rec.channels[1].name, "t_core");
  EXPECT_EQ(rec.channels[1].rate_hz, 2.0);
}

TEST(Delimited, BomCrlfQuotesCommentsAndTrailingEmptyLines) {
  ScratchDir dir;
  write_text(dir / "excel.csv",
             "\xEF\xBB\xBF# exported by a logger\r\n# second note\r\n"
             "\"time_ms\",\"acc, raw [mV]\",\"say \"\"hi\"\"\"\r\n"
             "0,\"1.25\",3\r\n1,-2.5e-3,4\r\n# a note among the rows\r\n2,+7,5\r\n\r\n\r\n  \r\n");
  const auto rec = acq::read(dir / "excel.csv");
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_EQ(rec.channels[0].name, "acc, raw [mV]");
  EXPECT_EQ(rec.channels[0].unit, "mV");
  EXPECT_EQ(&rec.channel("acc, raw"), &rec.channels[0]);
  EXPECT_EQ(rec.channels[1].name, "say \"hi\"");
  EXPECT_EQ(rec.channels[0].samples, (std::vector<double>{1.25, -2.5e-3, 7}));
  EXPECT_EQ(rec.channels[1].samples, (std::vector<double>{3, 4, 5}));
  EXPECT_NEAR(rec.channels[0].rate_hz, 1000.0, 1e-9);
}

TEST(Delimited, OldMacLineEndsAndATrailingDelimiter) {
  ScratchDir dir;
  write_text(dir / "mac.csv", "t,a\r0,1\r0.5,2\r1,3");
  EXPECT_EQ(acq::read(dir / "mac.csv").channels[0].samples, (std::vector<double>{1, 2, 3}));
  write_text(dir / "trailing.csv", "t,a,b,\n0,1,2,\n1,3,4,\n");
  const auto rec = acq::read(dir / "trailing.csv");
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_EQ(rec.channels[1].samples, (std::vector<double>{2, 4}));
}

TEST(Delimited, MissingValuesAreNaNAndCounted) {
  ScratchDir dir;
  write_text(dir / "gaps.csv", "t,a,b\n0,NaN,1\n0.1,nan,\n0.2,3,NA\n0.3,4,-nan\n");
  const auto rec = acq::read(dir / "gaps.csv");
  EXPECT_EQ(rec.channels[0].nan_count(), 2u);
  EXPECT_EQ(rec.channels[1].nan_count(), 3u);
  EXPECT_EQ(rec.channels[0].samples[2], 3.0);
  const auto run = bcg::test::run_bcg({"info", (dir / "gaps.csv").string(), "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto info = nlohmann::json::parse(run.out);
  EXPECT_EQ(info["channels"][0]["nan"], 2);
  EXPECT_EQ(info["channels"][1]["nan"], 3);
  EXPECT_EQ(info["channels"][1]["samples"], 4);
}

TEST(Delimited, HeaderlessColumnsTakeTheGivenNamesAndRate) {
  ScratchDir dir;
  write_text(dir / "bare.txt", "1.5,2\n2.5,3\n3.5,4\n");
  acq::ReadOptions options;
  options.fs_hz = 1000;
  options.channel_names = {"acc_x_V", "pulse"};
  const auto rec = acq::read(dir / "bare.txt", options);
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_EQ(rec.channels[0].unit, "V");
  EXPECT_EQ(rec.channels[1].name, "pulse");
  EXPECT_EQ(rec.channels[0].samples, (std::vector<double>{1.5, 2.5, 3.5}));
  EXPECT_EQ(read_error(dir / "bare.txt").exit_code(), 2);  // no rate
}

TEST(Delimited, AnAliasNeverHidesAnotherChannelsName) {
  ScratchDir dir;
  write_text(dir / "a.csv", "t,acc_V,acc,ppg_V,ppg [V]\n0,1,2,3,4\n1,1,2,3,4\n");
  const auto rec = acq::read(dir / "a.csv");
  EXPECT_EQ(rec.channel("acc").samples[0], 2.0);
  EXPECT_EQ(rec.channel("acc_V").samples[0], 1.0);
  EXPECT_TRUE(rec.channels[2].aliases.empty());  // "ppg" would name two channels
  EXPECT_TRUE(rec.channels[3].aliases.empty());
}

TEST(Delimited, IrregularTimesAreRefusedUnlessResampled) {
  ScratchDir dir;
  // x = 3 + 2 t on irregular times: linear interpolation gives 3 + 2 t on the grid too.
  const std::vector<double> t{0.0, 0.0101, 0.0199, 0.0302, 0.04, 0.0498, 0.06};
  std::string text = "time_s,x_V\n";
  for (double ti : t) {
    text += full(ti);
    text += ',';
    text += full(3 + 2 * ti);
    text += '\n';
  }
  write_text(dir / "jitter.csv", text);
  const auto refused = read_error(dir / "jitter.csv");
  EXPECT_EQ(refused.exit_code(), 1);
  expect_mentions(refused.what(), {"jitter.csv:4:", "1 %"});  // the step from 0.0101 to 0.0199 ends on line 4

  acq::ReadOptions options;
  options.resample_irregular = true;
  const auto rec = acq::read(dir / "jitter.csv", options);
  const auto& x = rec.channels.at(0);
  EXPECT_NEAR(x.rate_hz, 6 / 0.06, 1e-9);
  ASSERT_EQ(x.samples.size(), t.size());
  for (std::size_t k = 0; k < t.size(); ++k) EXPECT_NEAR(x.samples[k], 3 + 2 * (0.01 * double(k)), 1e-13) << k;
  expect_mentions(rec.metadata.other.at("resampled"), {"interpolated linearly", "100 Hz"});

  // A regular column is left as it is, flag or not.
  write_text(dir / "regular.csv", "t,x\n0,5\n0.5,7\n1,6\n");
  EXPECT_EQ(acq::read(dir / "regular.csv", options).channels[0].samples, (std::vector<double>{5, 7, 6}));
  EXPECT_EQ(acq::read(dir / "regular.csv", options).metadata.other.count("resampled"), 0u);
}

TEST(Delimited, ResamplingMatchesNumpyInterp) {
  const fs::path fixtures = fs::path(BCG_FIXTURE_DIR) / "text";
  const auto expected = load_json(fixtures / "irregular_sine_expected.json");
  acq::ReadOptions options;
  options.resample_irregular = true;
  const auto rec = acq::read(fixtures / "irregular_sine.csv", options);
  for (const char* name : {"a_V", "b_V"}) {
    const auto& ch = rec.channel(name);
    EXPECT_NEAR(ch.rate_hz, expected["rate_hz"].get<double>(), 1e-9);
    const auto values = expected[name].get<std::vector<double>>();
    ASSERT_EQ(ch.samples.size(), values.size());
    for (std::size_t k = 0; k < values.size(); ++k) EXPECT_NEAR(ch.samples[k], values[k], 1e-12) << name << k;
  }
}

TEST(Delimited, TheRealSensSmartTechFilesReadInMillisecondsWhenResampled) {
  BCG_REQUIRE_REAL_DATA(real);
  const auto expected = load_json(fs::path(BCG_FIXTURE_DIR) / "text" / "senssmarttech_expected.json");
  for (const char* name : {"10_18-12-33_acc.csv", "10_18-12-33_ppg.csv"}) {
    SCOPED_TRACE(name);
    const fs::path file = real / "senssmarttech" / name;
    const bcg::test::FileState before(file);
    acq::ReadOptions options;
    options.time_unit = "ms";
    options.resample_irregular = true;
    const auto rec = acq::read(file, options);
    const auto& e = expected[name];
    const auto indices = e["indices"].get<std::vector<std::size_t>>();
    for (const auto& [channel, values] : e["channels"].items()) {
      const auto& ch = rec.channel(channel);
      EXPECT_EQ(ch.samples.size(), e["samples"].get<std::size_t>());
      EXPECT_NEAR(ch.rate_hz, e["rate_hz"].get<double>(), 1e-9);
      for (std::size_t j = 0; j < indices.size(); ++j)
        EXPECT_NEAR(ch.samples.at(indices[j]), values[j].get<double>(), 1e-9) << channel << " " << indices[j];
    }
    // Without resampling the jitter is refused; without the unit, the hint names --time-unit.
    options.resample_irregular = false;
    expect_mentions(read_error(file, options).what(), {"1 %", "median"});
    const auto hint = read_error(file);
    EXPECT_EQ(hint.exit_code(), 2);
    expect_mentions(hint.what(), {"--time-unit ms", "'t'"});
    expect_info_fails(file, 1, {file.string(), "1 %"}, {"--time-unit", "ms"});
    expect_info_fails(file, 2, {"--time-unit ms"});
    EXPECT_TRUE(before == bcg::test::FileState(file));
  }
}

TEST(Delimited, BadInputNamesTheLineWhatWasFoundAndWhatWasExpected) {
  ScratchDir dir;
  struct Case {
    const char* name;
    std::string text;
    int exit_code;
    std::vector<std::string> parts;
  };
  std::string late_nul = "t,a\n";
  for (int i = 0; late_nul.size() < 5000; ++i) late_nul += std::to_string(i) + ",1\n";
  const std::size_t nul_offset = late_nul.size() + 5;  // after "9999,"
  late_nul += "9999,";
  late_nul += '\0';
  late_nul += "\n";
  const Case cases[] = {
      {"word.csv", "t,acc,ppg\n0,1,2\n1,2,2\n2,abc,2\n", 1, {"word.csv:4:", "'abc'", "column 2", "'acc'", "a number"}},
      {"inf.csv", "t,acc\n0,1\n1,inf\n", 1, {"inf.csv:3:", "'inf'", "column 2", "finite"}},
      {"huge.csv", "t,acc\n0,1\n1,-1e999\n", 1, {"huge.csv:3:", "'-1e999'", "finite"}},
      {"ragged.csv", "t,a,b\n0,1,2\n1,2\n", 1, {"ragged.csv:3:", "2 fields", "expected 3 fields"}},
      {"header.csv", "# only\ntime,acc\n\n", 1, {"header.csv:2:", "no rows of samples"}},
      {"comments.csv", "# a\n\n# b\n", 1, {"comments.csv", "header row"}},
      {"gap.csv", "t,a\n0,1\n1,1\n2,1\n4,1\n", 1, {"gap.csv:5:", "1 %"}},
      {"backwards.csv", "t,a\n0,1\n1,1\n0.5,1\n", 1, {"backwards.csv:4:", "increase"}},
      {"twice.csv", "t,acc,acc\n0,1,2\n1,1,2\n", 1, {"twice.csv:1:", "'acc'", "columns 2 and 3", "unique"}},
      {"unnamed.csv", "t,,b\n0,1,2\n1,1,2\n", 1, {"unnamed.csv:1:", "column 2", "a name"}},
      {"notime.csv", "t,a\n0,1\n,2\n", 1, {"notime.csv:3:", "no time", "column 1"}},
      {"onlytime.csv", "time\n0\n1\n", 1, {"onlytime.csv:1:", "only a time column"}},
      {"nofs.csv", "acc,ppg\n1,2\n3,4\n", 2, {"nofs.csv:1:", "no time column", "--fs"}},
      {"slow.csv", "t,acc\n0,1\n2,2\n4,3\n", 2, {"slow.csv:1:", "0.5 Hz", "--time-unit ms"}},
      {"late_nul.csv", late_nul, 1, {"late_nul.csv:", "NUL", "offset " + std::to_string(nul_offset)}},
      {"utf16.csv", std::string("\xFF\xFEt\0,\0a\0", 8), 1, {"utf16.csv:1:", "UTF-16"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path file = dir / c.name;
    write_text(file, c.text);
    const bcg::test::FileState before(file);
    acq::ReadOptions csv;
    csv.format = "csv";  // the UTF-16 file would otherwise go to the sound reader
    const auto error = read_error(file, csv);
    EXPECT_EQ(error.exit_code(), c.exit_code) << error.what();
    for (const auto& part : c.parts) expect_mentions(error.what(), {part});
    const std::vector<std::string> extra = c.name == std::string("utf16.csv") ? std::vector<std::string>{"--format", "csv"}
                                                                              : std::vector<std::string>{};
    expect_info_fails(file, c.exit_code, {c.parts.front()}, extra);
    EXPECT_TRUE(before == bcg::test::FileState(file)) << "the input changed";
  }
}

// What the line-counting pass does not change: a NUL past the first 64 KiB
// is still found before the header's own checks; the room reserved follows
// the rows the bytes can hold, not the lines, so a wide file of blank lines
// reads; a decimal-comma number too long for the general rules is refused
// with or without spaces around it.
TEST(Delimited, LongHeadsBlankLinesAndLongCommaNumbers) {
  ScratchDir dir;
  std::string comments;
  for (int i = 0; i < 20000; ++i) comments += "# x\n";
  constexpr char nul_comment[] = "# \0 bin\n", nul_header[] = "t\0,t\0\n0,1\n";
  write_text(dir / "nul.csv", comments + std::string(nul_comment, sizeof nul_comment - 1));
  expect_mentions(read_error(dir / "nul.csv", {}).what(), {"a NUL byte at offset " + std::to_string(comments.size() + 2)});
  write_text(dir / "nul_header.csv", comments + std::string(nul_header, sizeof nul_header - 1));
  expect_mentions(read_error(dir / "nul_header.csv", {}).what(), {"a NUL byte"});

  std::string wide = "t";
  for (int c = 1; c < 1000; ++c) wide += ",c" + std::to_string(c);
  wide += "\n0";
  for (int c = 1; c < 1000; ++c) wide += ",1";
  wide += "\n0.001";
  for (int c = 1; c < 1000; ++c) wide += ",2";
  wide += std::string(4'000'000, '\n');
  write_text(dir / "wide.csv", wide);
  const auto rec = acq::read(dir / "wide.csv");
  ASSERT_EQ(rec.channels.size(), 999u);
  EXPECT_EQ(rec.channels[998].samples, (std::vector<double>{1, 2}));

  const std::string long_comma = "1,5e" + std::string(70, '0') + "1";
  for (const std::string& field : {long_comma, " " + long_comma}) {
    write_text(dir / "comma.csv", "t;a\n0;" + field + "\n1;2\n");
    const auto error = read_error(dir / "comma.csv");
    expect_mentions(error.what(), {"comma.csv:2", "with a decimal comma or point"});
  }
}

TEST(Delimited, BinaryForcedAsCsvAndBadOptions) {
  ScratchDir dir;
  write_text(dir / "blob.csv", std::string("t,a\n0,1\n\0\x01\x02", 11));
  acq::ReadOptions csv;
  csv.format = "csv";
  expect_mentions(read_error(dir / "blob.csv", csv).what(), {"blob.csv:3:", "NUL", "offset 8"});
  // Missing and empty files, even when forced to this reader.
  write_text(dir / "empty.csv", "");
  for (const char* name : {"missing.csv", "empty.csv"}) {
    const auto error = read_error(dir / name, csv);
    EXPECT_EQ(error.exit_code(), 1);
    expect_mentions(error.what(), {(dir / name).string()});
    expect_info_fails(dir / name, 1, {(dir / name).string()}, {"--format", "csv"});
  }
  write_text(dir / "ok.csv", "t,a\n0,1\n1,2\n");
  acq::ReadOptions odd;
  odd.time_unit = "fortnight";
  EXPECT_EQ(read_error(dir / "ok.csv", odd).exit_code(), 2);
}

TEST(Delimited, ReadingLeavesTheFileAsItWas) {
  ScratchDir dir;
  write_text(dir / "keep.csv", "\xEF\xBB\xBFtime_ms;acc_V\r\n0;1,5\r\n1;2,5\r\n");
  const bcg::test::FileState before(dir / "keep.csv");
  EXPECT_EQ(acq::read(dir / "keep.csv").channels[0].samples, (std::vector<double>{1.5, 2.5}));
  EXPECT_EQ(bcg::test::run_bcg({"info", (dir / "keep.csv").string()}).exit_code, 0);
  EXPECT_TRUE(before == bcg::test::FileState(dir / "keep.csv"));
  EXPECT_EQ(fs::directory_iterator(dir.path())->path().filename(), "keep.csv");  // nothing written beside it
}

// A file of more than 1 MiB of rows is parsed in parts of 512 KiB, two at
// once (three parts here); rows, values and the lines errors name must be
// those of one pass. The lines are
// counted here as the file is written.
class LargeCsv {
 public:
  // 30,000 rows at 1 kHz, a comment or a blank line every 997 rows.
  LargeCsv() {
    text_ = "t,acc_y_V,pulse\n";
    line_ = 1;
    for (std::size_t i = 0; i < rows; ++i) {
      if (i % 997 == 500) add_line(i % 2 ? "# marker" : "");
      add_line(full(double(i) / 1000.0) + "," + full(sample_value(i, 0)) + "," + full(sample_value(i, 1)));
      row_line_.push_back(line_);
    }
  }
  static constexpr std::size_t rows = 30'000;
  std::string text_;
  std::vector<std::size_t> row_line_;  // the line of each row

  // The text with rows replaced: {row index, new text of its line}.
  std::string with_rows(const std::vector<std::pair<std::size_t, std::string>>& replacements) const {
    std::string text = text_;
    for (auto it = replacements.rbegin(); it != replacements.rend(); ++it) {  // later rows first
      const std::size_t begin = offset_of_line(row_line_[it->first]);
      text.replace(begin, text_.find('\n', begin) - begin, it->second);
    }
    return text;
  }
  std::string with_row(std::size_t i, const std::string& row) const { return with_rows({{i, row}}); }

 private:
  void add_line(const std::string& line) {
    text_ += line + "\n";
    ++line_;
  }
  std::size_t offset_of_line(std::size_t line) const {
    std::size_t offset = 0;
    for (std::size_t l = 1; l < line; ++l) offset = text_.find('\n', offset) + 1;
    return offset;
  }
  std::size_t line_ = 0;
};

TEST(Delimited, ALargeFileReadsInPartsAsInOnePass) {
  ScratchDir dir;
  const LargeCsv csv;
  ASSERT_GT(csv.text_.size(), std::size_t(1) << 20);
  write_text(dir / "big.csv", csv.text_);
  const auto rec = acq::read(dir / "big.csv");
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_NEAR(rec.channels[0].rate_hz, 1000.0, 1e-6);
  for (std::size_t c = 0; c < 2; ++c) {
    ASSERT_EQ(rec.channels[c].samples.size(), LargeCsv::rows);
    for (std::size_t i = 0; i < LargeCsv::rows; ++i) ASSERT_EQ(rec.channels[c].samples[i], sample_value(i, c)) << i;
  }
}

TEST(Delimited, ALargeFileNamesTheLineOfTheFirstBadRowInAnyPart) {
  ScratchDir dir;
  const LargeCsv csv;
  const std::size_t early = 1234, middle = LargeCsv::rows / 2, late = LargeCsv::rows - 1234;
  const auto line = [&](std::size_t row) { return "big.csv:" + std::to_string(csv.row_line_[row]) + ":"; };
  struct Case {
    std::string text;
    std::vector<std::string> parts;
  };
  const Case cases[] = {
      {csv.with_row(late, "29.000,abc,1"), {line(late), "'abc'", "column 2"}},
      {csv.with_row(late, "29.000,1"), {line(late), "2 fields"}},
      {csv.with_row(early, "1.234,1,xyz"), {line(early), "'xyz'", "column 3"}},
      {csv.with_row(late, ",1,2"), {line(late), "no time"}},
      {csv.with_row(late, std::string("29.000,1\0,2", 11)), {line(late), "a NUL byte"}},
      {csv.with_row(late, full((double(late) + 0.5) / 1000.0) + ",1,2"), {line(late), "1 %"}},
      {csv.with_row(middle, "15.000,1,middle"), {line(middle), "'middle'", "column 3"}},
      // Bad rows in several parts: the first one in the file is named.
      {csv.with_rows({{early, "1.234,early,1"}, {late, "29.000,late,1"}}), {line(early), "'early'"}},
      {csv.with_rows({{middle, "15.000,middle,1"}, {late, "29.000,late,1"}}), {line(middle), "'middle'"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.parts.front() + " " + c.parts[1]);
    write_text(dir / "big.csv", c.text);
    const auto error = read_error(dir / "big.csv", {});
    EXPECT_EQ(error.exit_code(), 1);
    for (const auto& part : c.parts) expect_mentions(error.what(), {part});
  }
}

// Samples in the forms files carry, plain and not: each must read as glibc's
// strtod reads its text (correctly rounded), bit for bit, whether the row is
// all plain numbers or not, in a small file (one pass) and a large one (in
// parts).
TEST(Delimited, EverySampleReadsAsStrtodReadsItsText) {
  const std::vector<std::string> forms = {
      "%.17g", "%.8g", "%.3f", "%.10f", "%e", "%.15E", "%.0f", "%g",
  };
  const std::vector<std::string> special = {
      "-0", "0", "5.", ".5", "-.25", "1e22", "1e23", "-1e-22", "9007199254740993", "9007199254740992",
      "123456789012345678901234", "0.000000000000000000000000012345", "4.9e-324", "1e-400",
      "1.7976931348623157e308", "00012.5000", "1E5", "2e+3", "3.0e-0", "1234567890123456789",
      "12345678901234567890", "0.1", "0.30000000000000004",
      // Around the 16-character fields read in one register: 15 and 16
      // digits, with and without a point; 2^53 and past it; 17 characters.
      "1234567890123456", "123456789012345.6", ".123456789012345", "-9.99999999999999", "0000000000000000",
      "1234567.890123456", "-.0", "9007199254740991.", "900719925474099.3", "1.", "-0.000000000000001",
      "986.5452293525111", "-9482.463022877763",  // 16 digits and a point: double(digits) / 1e13 rounds twice
  };
  // Fields only the general rules read: spaces, quotes, a '+', missing values.
  const std::vector<std::string> general = {" 1.5", "2.5 ", "\"3.25\"", "+4", "", "NaN", "NA"};
  std::mt19937_64 rng(20261216);
  std::uniform_real_distribution<double> exponent(-30.0, 30.0);
  std::uniform_int_distribution<std::size_t> pick(0, 1 << 20);
  const auto random_field = [&] {
    const std::size_t kind = pick(rng) % 20;
    if (kind == 0) return special[pick(rng) % special.size()];
    if (kind == 1) return general[pick(rng) % general.size()];
    const double magnitude = std::pow(10.0, exponent(rng)) * (pick(rng) % 2 ? -1.0 : 1.0);
    char text[64];
    std::snprintf(text, sizeof text, forms[pick(rng) % forms.size()].c_str(), magnitude);
    return std::string(text);
  };
  const auto expected_of = [](const std::string& field) {
    std::string text = field;
    text.erase(std::remove(text.begin(), text.end(), '"'), text.end());
    while (!text.empty() && text.front() == ' ') text.erase(text.begin());
    if (text.empty() || text == "NaN" || text == "NA") return std::numeric_limits<double>::quiet_NaN();
    return std::strtod(text.c_str(), nullptr);
  };
  ScratchDir dir;
  for (const std::size_t rows : {std::size_t(2000), std::size_t(60000)}) {
    SCOPED_TRACE(rows);
    std::string text = "t,a,b,c\n";
    std::vector<std::vector<double>> expected(3);
    for (std::size_t i = 0; i < rows; ++i) {
      text += full(double(i) / 1000.0);
      for (std::size_t c = 0; c < 3; ++c) {
        const std::string field = random_field();
        text += "," + field;
        expected[c].push_back(expected_of(field));
      }
      text += i % 3 ? "\n" : "\r\n";
    }
    if (rows > 10000) {
      ASSERT_GT(text.size(), std::size_t(1) << 20);
    }
    write_text(dir / "forms.csv", text);
    const auto rec = acq::read(dir / "forms.csv");
    ASSERT_EQ(rec.channels.size(), 3u);
    for (std::size_t c = 0; c < 3; ++c) {
      ASSERT_EQ(rec.channels[c].samples.size(), rows);
      for (std::size_t i = 0; i < rows; ++i) {
        const double got = rec.channels[c].samples[i], want = expected[c][i];
        if (std::isnan(want)) {
          ASSERT_TRUE(std::isnan(got)) << "row " << i << " column " << c;
        } else {
          ASSERT_EQ(std::memcmp(&got, &want, sizeof got), 0)
              << "row " << i << " column " << c << ": " << got << " for " << want;
        }
      }
    }
  }
}

TEST(Delimited, OnlyTheChannelsAskedForAreKeptAsTheFullReadHasThem) {
  ScratchDir dir;
  write_text(dir / "r.csv", "t,acc_y_V,pulse,resp\n0,1,10,100\n0.001,2,20,200\n0.002,3,30,300\n");
  const auto all = acq::read(dir / "r.csv");
  acq::ReadOptions options;
  options.only_channels = {"resp", "acc_y", "3"};  // an alias, and "resp" twice (by index)
  const auto some = acq::read(dir / "r.csv", options);
  ASSERT_EQ(some.channels.size(), 2u);
  EXPECT_EQ(some.channels[0].name, "acc_y_V");  // file order
  EXPECT_EQ(some.channels[1].name, "resp");
  EXPECT_EQ(some.channels[0].samples, all.channel("acc_y").samples);
  EXPECT_EQ(some.channels[0].unit, "V");
  EXPECT_EQ(some.channels[1].samples, (std::vector<double>{100, 200, 300}));
  EXPECT_EQ(some.channels[1].rate_hz, all.channels[2].rate_hz);
  options.only_channels = {"pulse", "nope"};
  const auto error = read_error(dir / "r.csv", options);
  EXPECT_EQ(error.exit_code(), 2);
  expect_mentions(error.what(), {"no channel 'nope'", "1 'acc_y_V'", "3 'resp'"});
}
