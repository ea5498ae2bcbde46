// acquisition: the Recording, channel lookup, units, calibration, clipping,
// and the checks every reader shares. The readers have their own test files.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>
#include <random>
#include <algorithm>

#include "bcg/acquisition.hpp"
#include "readers.hpp"
#include "support.hpp"

namespace acq = bcg::acquisition;

namespace {

acq::Channel make_channel(std::string name, std::string unit, std::vector<double> samples,
                          double rate = 1000.0) {
  acq::Channel c;
  acq::detail::name_channel(c, name);
  if (!unit.empty()) c.unit = unit;
  c.samples.assign(samples.begin(), samples.end());
  c.rate_hz = rate;
  return c;
}

}  // namespace

TEST(Error, SaysWhereWhatWasFoundAndWhatWasExpected) {
  const bcg::Error e(bcg::ErrorKind::bad_data, "rec.csv:12", "'abc' in column 3", "a number");
  EXPECT_STREQ(e.what(), "rec.csv:12: found 'abc' in column 3; expected a number");
  EXPECT_EQ(e.exit_code(), 1);
  EXPECT_EQ(bcg::Error(bcg::ErrorKind::usage, "--fs", "-1", "a rate").exit_code(), 2);
}

TEST(UnitSuffix, KnownSuffixesLongestFirst) {
  EXPECT_EQ(acq::split_unit_suffix("acc_y_V"), std::make_pair(std::string("acc_y"), std::string("V")));
  EXPECT_EQ(acq::split_unit_suffix("acc_y_mV"), std::make_pair(std::string("acc_y"), std::string("mV")));
  EXPECT_EQ(acq::split_unit_suffix("a_m_s2"), std::make_pair(std::string("a"), std::string("m/s^2")));
  EXPECT_EQ(acq::split_unit_suffix("bp_mmHg"), std::make_pair(std::string("bp"), std::string("mmHg")));
  EXPECT_EQ(acq::split_unit_suffix("z_g"), std::make_pair(std::string("z"), std::string("g")));
  EXPECT_EQ(acq::split_unit_suffix("pulse"), std::make_pair(std::string("pulse"), std::string()));
  // A bare suffix is a name, not a unit.
  EXPECT_EQ(acq::split_unit_suffix("_V"), std::make_pair(std::string("_V"), std::string()));
}

TEST(Recording, ChannelByNameAliasOrOneBasedIndex) {
  acq::Recording rec;
  rec.source = "r.csv";
  rec.channels.push_back(make_channel("acc_y_V", "", {0, 1}));
  rec.channels.push_back(make_channel("pulse", "", {0, 1, 2}, 500));
  EXPECT_EQ(&rec.channel("acc_y_V"), &rec.channels[0]);
  EXPECT_EQ(&rec.channel("acc_y"), &rec.channels[0]);
  EXPECT_EQ(rec.channels[0].unit, "V");
  EXPECT_EQ(&rec.channel("2"), &rec.channels[1]);
  EXPECT_DOUBLE_EQ(rec.duration_s(), 3.0 / 500.0);
  try {
    (void)rec.channel("3");
    FAIL() << "index 3 of 2 channels was accepted";
  } catch (const bcg::Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
    EXPECT_NE(std::string(e.what()).find("1 'acc_y_V', 2 'pulse'"), std::string::npos) << e.what();
  }
}

TEST(Calibration, VoltsToMetresPerSecondSquaredWithSensitivityAndOffset) {
  // 1000 mV/g: 1.5 V over a 1.0 V zero-g output is 0.5 g = 4.903325 m/s^2.
  const auto ch = make_channel("acc_y_V", "", {1.0, 1.5, 0.8});
  acq::CalibrationConfig config;
  config.zero_g_offset = 1.0;
  const auto a = acq::to_acceleration(ch, config);
  ASSERT_TRUE(a.calibrated);
  EXPECT_EQ(a.unit, "m/s^2");
  EXPECT_NEAR(a.samples[0], 0.0, 1e-15);
  EXPECT_NEAR(a.samples[1], 0.5 * 9.80665, 1e-12);
  EXPECT_NEAR(a.samples[2], -0.2 * 9.80665, 1e-12);

  // 300 mV/g in millivolts, offset the median (1650 mV): 1800 mV is 0.5 g.
  const auto mv = make_channel("acc", "mV", {1650, 1800, 1500});
  acq::CalibrationConfig kionix3v;
  kionix3v.sensitivity_mV_per_g = 300;
  const auto b = acq::to_acceleration(mv, kionix3v);
  EXPECT_NEAR(b.samples[1], 0.5 * 9.80665, 1e-12);
  EXPECT_NEAR(b.samples[2], -0.5 * 9.80665, 1e-12);
}

// The zero-g offset defaults to the median of the finite samples (the upper
// one of an even count): checked against sorting them, on values that crowd
// one histogram bin, repeat, span nearly all of double's range or a
// subnormal one, and mix in NaN and infinities.
TEST(Calibration, DefaultOffsetIsTheMedianOfTheFiniteSamples) {
  std::mt19937_64 random(7);
  std::normal_distribution<double> normal(1.65, 0.01);
  std::vector<std::vector<double>> cases;
  std::vector<double> night(200000);
  for (double& v : night) v = normal(random);
  night[17] = 1e6;  // one far outlier puts nearly everything in one bin
  cases.push_back(night);
  cases.push_back({3.0, 1.0, 2.0, 2.0});
  cases.push_back({4.0, 1.0, 3.0, 2.0});  // even: the upper median, 3
  cases.push_back({2.5, NAN, INFINITY, -INFINITY, 0.5, 1.5});
  cases.push_back({-1.7e308, 1.7e308, 0.25, -0.25, 0.75});
  cases.push_back({4.9e-324, 0.0, 9.9e-324, 4.9e-324});
  cases.push_back({0.1, 0.1, 0.1});
  for (const auto& samples : cases) {
    std::vector<double> finite;
    for (double v : samples)
      if (std::isfinite(v)) finite.push_back(v);
    std::sort(finite.begin(), finite.end());
    const double median = finite[finite.size() / 2];
    acq::CalibrationConfig config;
    config.range_g = 1e300;  // no clipping in the way
    const auto a = acq::to_acceleration(make_channel("acc_V", "", samples), config);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (!std::isfinite(samples[i]) || !std::isfinite((samples[i] - median) * 9.80665)) continue;
      ASSERT_EQ(a.samples[i], (samples[i] - median) * 1.0 * 9.80665) << "case of " << samples.size() << ", sample " << i;
    }
  }
}

TEST(Calibration, GAndMetresPerSecondSquaredAsTheyAreUnknownUnitsKept) {
  EXPECT_NEAR(acq::to_acceleration(make_channel("a_g", "", {0.25})).samples[0], 0.25 * 9.80665, 1e-15);
  EXPECT_EQ(acq::to_acceleration(make_channel("a_m_s2", "", {3.5})).samples[0], 3.5);
  const auto raw = acq::to_acceleration(make_channel("bcg", "", {7.0, -2.0}));
  EXPECT_FALSE(raw.calibrated);
  EXPECT_EQ(raw.unit, "");
  EXPECT_THAT(raw.samples, ::testing::ElementsAre(7.0, -2.0));
}

TEST(Calibration, SamplesAtTheSensorRangeAreClipped) {
  // +-2 g at 1000 mV/g about 0 V: 2.0 V and -2.0 V are at the rail, 1.9 V is not.
  const auto ch = make_channel("acc_V", "", {0.0, 1.9, 2.0, -2.0, 0.1});
  acq::CalibrationConfig config;
  config.zero_g_offset = 0.0;
  const auto a = acq::to_acceleration(ch, config);
  EXPECT_THAT(a.clipped, ::testing::ElementsAre(0, 0, 1, 1, 0));
  EXPECT_DOUBLE_EQ(a.clipped_fraction, 0.4);
}

TEST(Calibration, RefusesNonsenseSensitivity) {
  acq::CalibrationConfig config;
  config.sensitivity_mV_per_g = 0;
  EXPECT_THROW(acq::to_acceleration(make_channel("a_V", "", {1}), config), bcg::Error);
}

TEST(Clipping, FileRangeWhenStated) {
  auto ch = make_channel("p", "V", {0.0, 10.0, -10.0, 9.995, 5.0});
  ch.range_min = -10.0;
  ch.range_max = 10.0;
  // Within 0.1 % of the 20 V span of a limit counts as at it.
  EXPECT_EQ(acq::clipped_samples(ch), (std::vector<std::uint8_t>{0, 1, 1, 1, 0}));
}

TEST(Clipping, FlatRunsAtTheExtremesWithoutAStatedRange) {
  // At 1 kHz a run must last 5 ms (5 samples) at the maximum or minimum.
  std::vector<double> x(100);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::sin(0.3 * double(i));
  for (std::size_t i = 10; i < 16; ++i) x[i] = 1.5;  // 6 samples at the top
  x[40] = x[41] = 1.5;                               // a 2-sample touch: not clipping
  const auto mask = acq::clipped_samples(make_channel("s", "", x));
  std::size_t clipped = 0;
  for (auto m : mask) clipped += m;
  EXPECT_EQ(clipped, 6u);
  EXPECT_EQ(mask[10], 1);
  EXPECT_EQ(mask[40], 0);
  EXPECT_DOUBLE_EQ(acq::clipped_fraction(make_channel("flat", "", std::vector<double>(50, 2.0))), 0.0);
}

// The definition written out plainly: runs of at least 5 samples (5 ms at
// 1 kHz) at the largest or smallest finite value. Random signals with NaN,
// infinities and runs across every block boundary must give the same marks.
std::vector<std::uint8_t> clipped_by_definition(const std::vector<double>& x, std::size_t min_run) {
  double lo = INFINITY, hi = -INFINITY;
  for (double v : x)
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  std::vector<std::uint8_t> mask(x.size(), 0);
  if (!(hi > lo)) return mask;
  for (std::size_t i = 0; i < x.size();) {
    std::size_t j = i + 1;
    while (j < x.size() && x[j] == x[i]) ++j;
    if ((x[i] == lo || x[i] == hi) && j - i >= min_run) std::fill(mask.begin() + long(i), mask.begin() + long(j), 1);
    i = j;
  }
  return mask;
}

TEST(Clipping, RunsAtTheExtremesAmongNonFiniteValuesMatchTheDefinition) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> x(std::size_t(40 + random() % 200));
    for (double& v : x) v = value(random);
    const double top = 1.0 + double(trial % 3), bottom = -1.0 - double(trial % 2);
    for (int runs = 0; runs < 4; ++runs) {
      const std::size_t start = random() % x.size(), length = 1 + random() % 9;
      for (std::size_t i = start; i < std::min(x.size(), start + length); ++i) x[i] = runs % 2 ? top : bottom;
    }
    for (int odd = 0; odd < 3; ++odd) {
      const double specials[] = {NAN, INFINITY, -INFINITY};
      x[random() % x.size()] = specials[odd];
    }
    SCOPED_TRACE("trial " + std::to_string(trial));
    EXPECT_EQ(acq::clipped_samples(make_channel("s", "", x)), clipped_by_definition(x, 5));
  }
}

TEST(TimeColumn, RegularTimesGiveTheRate) {
  std::vector<double> t(1001);
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = 0.25 + double(i) / 250.0;
  EXPECT_NEAR(acq::detail::rate_from_times(t, "x.csv", 2), 250.0, 1e-9);
}

TEST(TimeColumn, GapOrJitterBeyondOnePercentNamesTheLine) {
  std::vector<double> t{0.000, 0.001, 0.002, 0.003, 0.005, 0.006};
  try {
    (void)acq::detail::rate_from_times(t, "x.csv", 2);
    FAIL() << "a gap was accepted";
  } catch (const bcg::Error& e) {
    // Times start on line 2; the step from 0.003 to 0.005 ends on line 6.
    EXPECT_NE(std::string(e.what()).find("x.csv:6"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1 %"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)acq::detail::rate_from_times(std::vector<double>{0.0, 0.001, 0.001}, "x.csv", 2), bcg::Error);
}

TEST(Read, MissingEmptyAndDirectoryAreBadData) {
  bcg::test::ScratchDir dir;
  bcg::test::write_text(dir / "empty.csv", "");
  for (const auto& path : {dir / "none.csv", dir / "empty.csv", dir.path()}) {
    try {
      (void)acq::read(path);
      FAIL() << path << " was read";
    } catch (const bcg::Error& e) {
      EXPECT_EQ(e.exit_code(), 1);
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  }
}

TEST(Read, UnknownForcedFormatOrBadRateIsUsage) {
  bcg::test::ScratchDir dir;
  bcg::test::write_text(dir / "a.csv", "t,x\n0,1\n0.001,2\n");
  acq::ReadOptions options;
  options.format = "xls";
  try {
    (void)acq::read(dir / "a.csv", options);
    FAIL();
  } catch (const bcg::Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
  }
  options.format.clear();
  options.fs_hz = -5;
  EXPECT_THROW((void)acq::read(dir / "a.csv", options), bcg::Error);
}

TEST(Cli, InfoWithoutFileIsUsageAndMissingFileIsBadData) {
  EXPECT_EQ(bcg::test::run_bcg({"info"}).exit_code, 2);
  const auto missing = bcg::test::run_bcg({"info", "/nonexistent/rec.csv"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("/nonexistent/rec.csv"), std::string::npos) << missing.err;
  EXPECT_EQ(missing.out, "");
  EXPECT_EQ(bcg::test::run_bcg({"no-such-command"}).exit_code, 2);
}

// A FIFO written by a second thread: the reader sees a pipe, which it can read once.
std::thread fifo_of(const std::filesystem::path& fifo, const std::filesystem::path& source) {
  if (::mkfifo(fifo.c_str(), 0600) != 0) throw std::runtime_error("mkfifo");
  return std::thread([fifo, bytes = bcg::test::read_text(source)] {
    std::ofstream out(fifo, std::ios::binary);
    out.write(bytes.data(), std::streamsize(bytes.size()));
  });
}

TEST(Checksum, OfTheBytesReadForTextAndOtherFormatsAlike) {
  bcg::test::ScratchDir dir;
  std::string text = "t,x\n";
  for (int i = 0; i < 200000; ++i) text += std::to_string(i) + "e-3," + std::to_string(i % 17) + "\n";  // 2.4 MB
  bcg::test::write_text(dir / "r.csv", text);
  acq::ReadOptions options;
  EXPECT_EQ(acq::read(dir / "r.csv", options).sha256, "");  // not asked
  options.checksum = true;
  EXPECT_EQ(acq::read(dir / "r.csv", options).sha256, acq::file_sha256(dir / "r.csv"));
  const auto mat = std::filesystem::path(BCG_FIXTURE_DIR) / "mat" / "plain_v4_scipy.mat";
  options.fs_hz = 20;
  EXPECT_EQ(acq::read(mat, options).sha256, acq::file_sha256(mat));
}

TEST(Checksum, APipedCsvReadsAsItsFileAndAPipedMatIsRefused) {
  bcg::test::ScratchDir dir;
  std::string text = "t,x,y\n";
  for (int i = 0; i < 3000; ++i) text += std::to_string(i) + "e-3," + std::to_string(i % 17) + ",-0.5\n";
  bcg::test::write_text(dir / "r.csv", text);
  acq::ReadOptions options;
  options.checksum = true;
  std::thread writer = fifo_of(dir / "csv.fifo", dir / "r.csv");
  const auto piped = acq::read(dir / "csv.fifo", options);
  writer.join();
  const auto file = acq::read(dir / "r.csv", options);
  ASSERT_EQ(piped.channels.size(), 2u);  // the header was not lost to the format's guess
  EXPECT_EQ(piped.channel("x").samples, file.channel("x").samples);
  EXPECT_EQ(piped.channel("y").rate_hz, file.channel("y").rate_hz);
  EXPECT_EQ(piped.sha256, file.sha256);

  writer = fifo_of(dir / "piped.mat", std::filesystem::path(BCG_FIXTURE_DIR) / "mat" / "plain_v4_scipy.mat");
  try {
    (void)acq::read(dir / "piped.mat", options);
    ADD_FAILURE() << "a piped MAT file was read";
  } catch (const bcg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("MAT recording from a pipe"), std::string::npos) << e.what();
    EXPECT_EQ(e.exit_code(), 1);
  }
  writer.join();
}

TEST(Checksum, Sha256OfKnownBytes) {
  // FIPS 180-2, appendix B.1: SHA-256("abc").
  bcg::test::ScratchDir dir;
  bcg::test::write_text(dir / "abc", "abc");
  EXPECT_EQ(acq::file_sha256(dir / "abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_THROW((void)acq::file_sha256(dir / "missing"), bcg::Error);
}
