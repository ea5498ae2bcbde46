// acquisition: the LabChart text export reader. Each test writes a file in
// the layout LabChart exports (the header lines of the public examples, e.g.
// phys2bids' and labchart_txt_parser's sample files) from known values, and
// checks they come back exactly. The start time's expected value is the
// exporter's own text beside the ExcelDateTime number.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "bcg/acquisition.hpp"
#include "readers.hpp"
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

double value(std::size_t i, std::size_t channel) {
  return std::cos(0.21 * double(i) * double(channel + 1)) * std::pow(10.0, double(channel) - 1.0);
}

std::string header(const std::string& interval, const std::string& excel_days, const std::string& date_text) {
  return "Interval=\t" + interval + "\nExcelDateTime=\t" + excel_days + "\t" + date_text +
         "\nTimeFormat=\tStartOfBlock\nDateFormat=\t\nChannelTitle=\tacc_y\tpulse\tBP\n"
         "Range=\t2.000 V\t500.0 mV\t50.0 mmHg\nUnitName=\t*\tV\tmmHg\n"
         "TopValue=\t*\t*\t56.44\nBottomValue=\t*\t*\t-0.09\n";
}

// Rows of a block: the time in the block (first row `t0`), three channels,
// comments on the rows given.
std::string rows(std::size_t first, std::size_t count, double t0, double interval,
                 const std::vector<std::pair<std::size_t, std::string>>& comments = {}) {
  std::string text;
  for (std::size_t i = first; i < first + count; ++i) {
    text += full(t0 + double(i - first) * interval);
    for (std::size_t c = 0; c < 3; ++c) {
      text += c == 1 ? "\t            " : "\t";  // LabChart pads some columns
      text += full(value(i, c));
    }
    for (const auto& [row, comment] : comments)
      if (row == i) {
        text += '\t';
        text += comment;
      }
    text += '\n';
  }
  return text;
}

}  // namespace

TEST(LabChartText, OneBlockWithUnitsRangesStartTimeAndComments) {
  ScratchDir dir;
  const std::size_t n = 300;
  write_text(dir / "rest.txt", header("0.001 s", "4.3749464322749809e+04", "10/11/19 11:08:37.485584") +
                                   rows(0, n, 432.0, 0.001, {{10, "#* start of rest"}, {250, "#2 probe moved"}}));
  const auto rec = acq::read(dir / "rest.txt");
  EXPECT_EQ(rec.format, "labchart-text");
  ASSERT_EQ(rec.channels.size(), 3u);
  const char* names[] = {"acc_y", "pulse", "BP"};
  for (std::size_t c = 0; c < 3; ++c) {
    const auto& ch = rec.channels[c];
    EXPECT_EQ(ch.name, names[c]);
    EXPECT_DOUBLE_EQ(ch.rate_hz, 1000.0);
    ASSERT_EQ(ch.samples.size(), n);
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(ch.samples[i], value(i, c)) << c << " " << i;
    EXPECT_EQ(ch.block_starts, std::vector<std::size_t>{0});
  }
  // '*' units take the Range's; a range in mV is +-0.5 V for a channel in V;
  // after a units conversion TopValue/BottomValue bound the channel.
  EXPECT_EQ(rec.channels[0].unit, "V");
  EXPECT_EQ(rec.channels[0].range_min, -2.0);
  EXPECT_EQ(rec.channels[0].range_max, 2.0);
  EXPECT_EQ(rec.channels[1].unit, "V");
  EXPECT_DOUBLE_EQ(*rec.channels[1].range_min, -0.5);
  EXPECT_DOUBLE_EQ(*rec.channels[1].range_max, 0.5);
  EXPECT_EQ(rec.channels[2].unit, "mmHg");
  EXPECT_EQ(rec.channels[2].range_min, -0.09);
  EXPECT_EQ(rec.channels[2].range_max, 56.44);

  EXPECT_EQ(rec.metadata.start_time, "2019-10-11T11:08:37.485584");
  ASSERT_EQ(rec.metadata.comments.size(), 2u);
  EXPECT_EQ(rec.metadata.comments[0].text, "start of rest");
  EXPECT_EQ(rec.metadata.comments[0].channel, "");
  EXPECT_DOUBLE_EQ(rec.metadata.comments[0].time_s, 0.010);
  EXPECT_EQ(rec.metadata.comments[1].text, "probe moved");
  EXPECT_EQ(rec.metadata.comments[1].channel, "pulse");
  EXPECT_DOUBLE_EQ(rec.metadata.comments[1].time_s, 0.250);
}

TEST(LabChartText, BlocksAreConcatenatedPerChannel) {
  ScratchDir dir;
  // 2 ms: 500 Hz. Block 2's times restart at 0; its comment is 125 samples in.
  const std::string text = header("2 ms", "4.5855649139942347e+04", "07/17/25 15:34:45.691019") +
                           rows(0, 120, 0.0, 0.002) +
                           header("2 ms", "4.5855650000000000e+04", "07/17/25 15:36:00.000000") +
                           rows(120, 80, 0.0, 0.002, {{125, "#* second block"}});
  write_text(dir / "blocks.txt", text);
  const auto rec = acq::read(dir / "blocks.txt");
  for (std::size_t c = 0; c < 3; ++c) {
    const auto& ch = rec.channels.at(c);
    EXPECT_DOUBLE_EQ(ch.rate_hz, 500.0);
    ASSERT_EQ(ch.samples.size(), 200u);
    for (std::size_t i = 0; i < 200; ++i) ASSERT_EQ(ch.samples[i], value(i, c));
    EXPECT_EQ(ch.block_starts, (std::vector<std::size_t>{0, 120}));
  }
  EXPECT_EQ(rec.metadata.start_time, "2025-07-17T15:34:45.691019");
  EXPECT_EQ(rec.metadata.other.at("blocks"), "2");
  EXPECT_EQ(rec.metadata.other.at("start of block 2"), "2025-07-17T15:36:00.000000");
  ASSERT_EQ(rec.metadata.comments.size(), 1u);
  EXPECT_DOUBLE_EQ(rec.metadata.comments[0].time_s, 125.0 / 500.0);
}

TEST(LabChartText, ExportedWithoutTimeWithMissingValuesAndLatin1Units) {
  ScratchDir dir;
  write_text(dir / "notime.txt",
             "Interval=\t100 \xB5s\nChannelTitle=\t\"Temp\xE9rature\"\tEMG\nRange=\t10.00 \xB5V\t1.000 V\n"
             "UnitName=\t*\t*\n1.5\t2.5\n*\tNaN\n#* electrode check\n-3.25\t\t#* noisy\n");
  const auto rec = acq::read(dir / "notime.txt");
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_EQ(rec.channels[0].name, "Temp\xC3\xA9rature");
  EXPECT_EQ(rec.channels[0].unit, "\xC2\xB5V");
  EXPECT_EQ(rec.channels[0].range_max, 10.0);
  EXPECT_DOUBLE_EQ(rec.channels[0].rate_hz, 10000.0);
  ASSERT_EQ(rec.channels[0].samples.size(), 3u);
  EXPECT_EQ(rec.channels[0].samples[0], 1.5);
  EXPECT_TRUE(std::isnan(rec.channels[0].samples[1]));
  EXPECT_EQ(rec.channels[0].samples[2], -3.25);
  EXPECT_EQ(rec.channels[1].nan_count(), 2u);
  ASSERT_EQ(rec.metadata.comments.size(), 2u);
  EXPECT_EQ(rec.metadata.comments[0].text, "electrode check");
  EXPECT_DOUBLE_EQ(rec.metadata.comments[0].time_s, 2 / 10000.0);  // before the third sample
  EXPECT_EQ(rec.metadata.comments[1].text, "noisy");
}

TEST(LabChartText, ACommentBeforeTheFirstSampleAndABlockWithoutTitles) {
  ScratchDir dir;
  // Block 2 repeats only Interval=: its rows are laid out as block 1's (time first).
  write_text(dir / "short.txt",
             "Interval=\t0.5 s\nChannelTitle=\ta\tb\n#* baseline\n0\t1\t2\n0.5\t3\t4\n"
             "Interval=\t0.5 s\n0\t5\t6\n0.5\t7\n");
  const auto error = read_error(dir / "short.txt");
  expect_mentions(error.what(), {"short.txt:8:", "2 values", "expected 3"});
  write_text(dir / "ok.txt",
             "Interval=\t0.5 s\nChannelTitle=\ta\tb\n#* baseline\n0\t1\t2\n0.5\t3\t4\n"
             "Interval=\t0.5 s\n#* block two\n0\t5\t6\n");
  const auto rec = acq::read(dir / "ok.txt");
  EXPECT_EQ(rec.channels.at(1).samples, (std::vector<double>{2, 4, 6}));
  EXPECT_EQ(rec.channels.at(1).block_starts, (std::vector<std::size_t>{0, 2}));
  ASSERT_EQ(rec.metadata.comments.size(), 2u);
  EXPECT_EQ(rec.metadata.comments[0].text, "baseline");
  EXPECT_DOUBLE_EQ(rec.metadata.comments[0].time_s, 0.0);
  EXPECT_EQ(rec.metadata.comments[1].text, "block two");
  EXPECT_DOUBLE_EQ(rec.metadata.comments[1].time_s, 1.0);  // 2 samples at 2 Hz
}

TEST(LabChartText, WithoutIntervalTheTimeColumnOrFsGivesTheRate) {
  ScratchDir dir;
  write_text(dir / "times.txt", "ChannelTitle=\ta\n0\t1\n0.004\t2\n0.008\t3\n");
  EXPECT_NEAR(acq::read(dir / "times.txt").channels.at(0).rate_hz, 250.0, 1e-9);
  write_text(dir / "values.txt", "ChannelTitle=\ta\tb\n1\t2\n3\t4\n");
  const auto no_rate = read_error(dir / "values.txt");
  EXPECT_EQ(no_rate.exit_code(), 2);
  expect_mentions(no_rate.what(), {"--fs"});
  acq::ReadOptions fs;
  fs.fs_hz = 100;
  EXPECT_EQ(acq::read(dir / "values.txt", fs).channels.at(1).samples, (std::vector<double>{2, 4}));
}

TEST(LabChartText, RecognisedByItsHeaderLines) {
  EXPECT_TRUE(acq::detail::looks_like_labchart_text("Interval=\t0.001 s\nExcelDateTime=\t4.37e+04\n"));
  EXPECT_TRUE(acq::detail::looks_like_labchart_text("\xEF\xBB\xBF\r\nChannelTitle=\tA\r\n"));
  EXPECT_FALSE(acq::detail::looks_like_labchart_text("t,acc\n0,1\n"));
  EXPECT_FALSE(acq::detail::looks_like_labchart_text("# Interval=\t1 s\n"));
  EXPECT_FALSE(acq::detail::looks_like_labchart_text(""));
}

TEST(LabChartText, BadInputNamesTheLineWhatWasFoundAndWhatWasExpected) {
  ScratchDir dir;
  const std::string head = header("0.001 s", "4.3749464322749809e+04", "10/11/19 11:08:37.485584");  // 9 lines
  struct Case {
    const char* name;
    std::string text;
    int exit_code;
    std::vector<std::string> parts;
  };
  const Case cases[] = {
      {"ragged.txt", head + rows(0, 3, 0, 0.001) + "0.003\t1\t2\n", 1,
       {"ragged.txt:13:", "3 values", "expected 4", "line 10"}},
      {"word.txt", head + "0\t1\tabc\t3\n", 1, {"word.txt:10:", "'abc'", "column 3", "'pulse'", "a number"}},
      {"inf.txt", head + "0\t1\t2\t-Inf\n", 1, {"inf.txt:10:", "'-Inf'", "column 4", "finite"}},
      {"badtime.txt", head + "zero\t1\t2\t3\n", 1, {"badtime.txt:10:", "'zero'", "column 1", "time"}},
      {"header.txt", head, 1, {"header.txt:9:", "no rows of samples"}},
      {"rate.txt", head + rows(0, 3, 0, 0.001) + header("0.002 s", "4.4e+04", "") + rows(3, 3, 0, 0.002), 1,
       {"rate.txt:13:", "0.002 s", "block 2", "one rate"}},
      {"twice.txt", "Interval=\t1 ms\nChannelTitle=\tacc\tacc\n0\t1\t2\n", 1, {"twice.txt:2:", "'acc'", "unique"}},
      {"interval.txt", "Interval=\tfast\nChannelTitle=\ta\n0\t1\n", 1, {"interval.txt:1:", "'fast'", "interval"}},
      {"fewer.txt",
       head + rows(0, 2, 0, 0.001) + "Interval=\t0.001 s\nChannelTitle=\tacc_y\tpulse\n0\t1\t2\n", 1,
       {"fewer.txt:13:", "2 channels in block 2", "3 channels"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path file = dir / c.name;
    write_text(file, c.text);
    const bcg::test::FileState before(file);
    const auto error = read_error(file);
    EXPECT_EQ(error.exit_code(), c.exit_code) << error.what();
    for (const auto& part : c.parts) expect_mentions(error.what(), {part});
    expect_info_fails(file, c.exit_code, {c.parts.front()});
    EXPECT_TRUE(before == bcg::test::FileState(file)) << "the input changed";
  }
}

TEST(LabChartText, InfoShowsTheChannelsCommentsAndStart) {
  ScratchDir dir;
  write_text(dir / "r.txt", header("0.001 s", "4.3749464322749809e+04", "10/11/19 11:08:37.485584") +
                                rows(0, 50, 0, 0.001, {{20, "#* cough"}}));
  const bcg::test::FileState before(dir / "r.txt");
  const auto run = bcg::test::run_bcg({"info", (dir / "r.txt").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  expect_mentions(run.out, {"labchart-text", "2019-10-11T11:08:37.485584", "acc_y", "pulse", "BP", "mmHg", "cough"});
  EXPECT_TRUE(before == bcg::test::FileState(dir / "r.txt"));
}
