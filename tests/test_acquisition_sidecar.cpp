// The JSON sidecar FILE.json beside a recording: names, units, scale and
// offset of its channels, through acquisition::read.
//
// Expected values follow from how the files are built: 16-bit PCM codes k
// written with sf_writef_short read back as k / 2^15 (libsndfile's
// normalisation), so with the sidecar they must be k / 2^15 x scale + offset
// exactly (both factors are powers of two or small binary fractions); a CSV's
// written numbers x must become x x scale + offset.
#include <gtest/gtest.h>
#include <sndfile.h>

#include <cstdint>
#include <vector>

#include "bcg/acquisition.hpp"
#include "support.hpp"

namespace acq = bcg::acquisition;
using bcg::test::ScratchDir;
using bcg::test::write_text;

namespace {

// Two channels of 16-bit codes: channel 0 counts up from -1000, channel 1 down from 3000.
std::filesystem::path write_two_channel_wav(const ScratchDir& dir, std::size_t frames = 2000) {
  const auto path = dir / "rec.wav";
  SF_INFO info{};
  info.samplerate = 1000;
  info.channels = 2;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* file = sf_open(path.c_str(), SFM_WRITE, &info);
  EXPECT_NE(file, nullptr) << sf_strerror(nullptr);
  std::vector<short> codes(frames * 2);
  for (std::size_t i = 0; i < frames; ++i) {
    codes[2 * i] = short(-1000 + int(i));
    codes[2 * i + 1] = short(3000 - int(i));
  }
  EXPECT_EQ(sf_writef_short(file, codes.data(), sf_count_t(frames)), sf_count_t(frames));
  sf_close(file);
  return path;
}

const char* good_sidecar = R"({
  "channels": [
    {"name": "acc_y", "unit": "V", "scale": 2.5, "offset": 0.125},
    {"name": "pulse", "unit": "mV", "scale": -4}
  ],
  "mass_kg": 81.5,
  "sensitivity_mV_per_g": 800,
  "source": "hand-written for a test",
  "seed": 7
})";

bcg::Error read_error(const std::filesystem::path& path, const acq::ReadOptions& options = {}) {
  try {
    (void)acq::read(path, options);
  } catch (const bcg::Error& e) {
    return e;
  }
  ADD_FAILURE() << "no error reading " << path;
  return bcg::Error(bcg::ErrorKind::usage, "", "", "");
}

TEST(Sidecar, NamesUnitsScaleAndOffsetApplyToEverySample) {
  ScratchDir dir;
  const auto wav = write_two_channel_wav(dir);
  write_text(dir / "rec.wav.json", good_sidecar);
  const auto rec = acq::read(wav);
  ASSERT_EQ(rec.channels.size(), 2u);
  const auto& acc = rec.channel("acc_y");
  const auto& pulse = rec.channel("pulse");
  EXPECT_EQ(acc.unit, "V");
  EXPECT_EQ(pulse.unit, "mV");
  ASSERT_EQ(acc.samples.size(), 2000u);
  for (std::size_t i = 0; i < acc.samples.size(); i += 37) {
    EXPECT_DOUBLE_EQ(acc.samples[i], (-1000.0 + double(i)) / 32768.0 * 2.5 + 0.125) << i;
    EXPECT_DOUBLE_EQ(pulse.samples[i], (3000.0 - double(i)) / 32768.0 * -4.0) << i;
  }
  // The file's full scale [-1, 1] maps like the samples (a negative scale swaps the ends).
  ASSERT_TRUE(acc.range_min && acc.range_max);
  EXPECT_DOUBLE_EQ(*acc.range_min, -2.5 + 0.125);
  EXPECT_DOUBLE_EQ(*acc.range_max, 2.5 + 0.125);
  ASSERT_TRUE(pulse.range_min && pulse.range_max);
  EXPECT_DOUBLE_EQ(*pulse.range_min, -4.0);
  EXPECT_DOUBLE_EQ(*pulse.range_max, 4.0);
  EXPECT_EQ(rec.metadata.subject_mass_kg, 81.5);
  EXPECT_EQ(rec.metadata.sensitivity_mV_per_g, 800.0);
  EXPECT_EQ(rec.metadata.other.at("sidecar.source"), "hand-written for a test");
  EXPECT_EQ(rec.metadata.other.at("sidecar.seed"), "7");
}

TEST(Sidecar, AbsentSidecarLeavesTheFileAsItIs) {
  ScratchDir dir;
  const auto rec = acq::read(write_two_channel_wav(dir));
  EXPECT_EQ(rec.channels[0].name, "channel_1");
  EXPECT_EQ(rec.channels[0].unit, "");
  EXPECT_DOUBLE_EQ(rec.channels[0].samples[5], -995.0 / 32768.0);
}

TEST(Sidecar, NamesGivenWithChannelsWinButScaleStillApplies) {
  ScratchDir dir;
  const auto wav = write_two_channel_wav(dir);
  write_text(dir / "rec.wav.json", good_sidecar);
  acq::ReadOptions options;
  options.channel_names = {"front_V", "back"};
  const auto rec = acq::read(wav, options);
  EXPECT_EQ(rec.channels[0].name, "front_V");
  EXPECT_TRUE(rec.channels[0].answers_to("front"));
  EXPECT_DOUBLE_EQ(rec.channels[0].samples[0], -1000.0 / 32768.0 * 2.5 + 0.125);
}

TEST(Sidecar, AppliesToATextRecordingToo) {
  ScratchDir dir;
  write_text(dir / "rec.csv", "time,a,b\n0,1,10\n0.001,2,20\n0.002,3,30\n0.003,4,40\n");
  write_text(dir / "rec.csv.json",
             R"({"channels": [{"name": "acc_y", "unit": "mV", "scale": 0.5}, {"name": "pulse", "offset": -10}]})");
  const auto rec = acq::read(dir / "rec.csv");
  ASSERT_EQ(rec.channels.size(), 2u);
  EXPECT_EQ(rec.channels[0].name, "acc_y");
  EXPECT_EQ(rec.channels[0].unit, "mV");
  EXPECT_DOUBLE_EQ(rec.channels[0].samples[3], 2.0);
  EXPECT_EQ(rec.channels[1].name, "pulse");
  EXPECT_DOUBLE_EQ(rec.channels[1].samples[2], 20.0);
}

TEST(Sidecar, MalformedJsonNamesTheSidecarAndTheLine) {
  ScratchDir dir;
  const auto wav = write_two_channel_wav(dir);
  write_text(dir / "rec.wav.json", "{\n  \"channels\": [\n    {\"name\": \"acc_y\",}\n  ]\n}\n");
  const auto e = read_error(wav);
  EXPECT_EQ(e.kind(), bcg::ErrorKind::bad_data);
  EXPECT_NE(e.where().find("rec.wav.json:3:"), std::string::npos) << e.what();
  EXPECT_NE(e.found().find("malformed JSON"), std::string::npos) << e.what();
}

TEST(Sidecar, WrongChannelCountNamesBothCounts) {
  ScratchDir dir;
  const auto wav = write_two_channel_wav(dir);
  write_text(dir / "rec.wav.json", R"({"channels": [{"name": "a"}, {"name": "b"}, {"name": "c"}]})");
  const auto e = read_error(wav);
  EXPECT_EQ(e.kind(), bcg::ErrorKind::bad_data);
  EXPECT_NE(e.where().find("rec.wav.json: channels"), std::string::npos) << e.what();
  EXPECT_NE(e.found().find("3 entries for a recording of 2 channels"), std::string::npos) << e.what();
}

TEST(Sidecar, NonNumericScaleNamesTheKey) {
  ScratchDir dir;
  const auto wav = write_two_channel_wav(dir);
  write_text(dir / "rec.wav.json", R"({"channels": [{"name": "a"}, {"name": "b", "scale": "4 V"}]})");
  const auto e = read_error(wav);
  EXPECT_EQ(e.kind(), bcg::ErrorKind::bad_data);
  EXPECT_NE(e.where().find("rec.wav.json: channels[1].scale"), std::string::npos) << e.what();
  EXPECT_NE(e.found().find("\"4 V\""), std::string::npos) << e.what();
}

TEST(Sidecar, EveryOtherMistakeNamesItsKey) {
  ScratchDir dir;
  const auto wav = write_two_channel_wav(dir);
  const std::pair<const char*, const char*> cases[] = {
      {R"([1, 2])", "rec.wav.json"},
      {R"({"names": ["a", "b"]})", "rec.wav.json: channels"},
      {R"({"channels": {"a": 1}})", "rec.wav.json: channels"},
      {R"({"channels": [{"name": "a"}, "b"]})", "rec.wav.json: channels[1]"},
      {R"({"channels": [{"unit": "V"}, {"name": "b"}]})", "rec.wav.json: channels[0].name"},
      {R"({"channels": [{"name": "a", "unit": 5}, {"name": "b"}]})", "rec.wav.json: channels[0].unit"},
      {R"({"channels": [{"name": "a", "offset": null}, {"name": "b"}]})", "rec.wav.json: channels[0].offset"},
      {R"({"channels": [{"name": "a", "scale": 0}, {"name": "b"}]})", "rec.wav.json: channels[0].scale"},
      {R"({"channels": [{"name": "a"}, {"name": "a"}]})", "rec.wav"},
      {R"({"channels": [{"name": "a"}, {"name": "b"}], "mass_kg": -3})", "rec.wav.json: mass_kg"},
      {R"({"channels": [{"name": "a"}, {"name": "b"}], "mass_kg": "heavy"})", "rec.wav.json: mass_kg"},
  };
  for (const auto& [text, where] : cases) {
    write_text(dir / "rec.wav.json", text);
    const auto e = read_error(wav);
    EXPECT_EQ(e.kind(), bcg::ErrorKind::bad_data) << text;
    EXPECT_NE(e.where().find(where), std::string::npos) << text << " -> " << e.what();
  }
}

}  // namespace
