// bcg synth: the synthetic recording, its sidecar and its true template.
//
// Where the expected numbers come from:
//  - channels, units, rate and length: the documented layout (1 kHz, acc_x,
//    acc_y, acc_z, pulse in V, minutes x 60,000 frames); gravity on z is
//    +1 g = 1 V at 1000 mV/g (the sensor's closed form), 0 V on x and y;
//  - the true template: recomputed here from the model and the paper's
//    a = f_A / M (dyne / g = cm/s^2), read from the pulse-transit delay the
//    sidecar states, so the CSV is checked against its definition;
//  - the template the dsp pipeline (what `bcg process` runs) recovers from
//    the recording: correlation >= 0.95 with the true one, at zero shift
//    (within 10 ms), with its amplitude (within 15 %);
//  - the mains hum: a DFT bin at 50 Hz must show the documented 1 mV;
//  - FLAC against WAV: the same volts within half a 24-bit step of 4 V full
//    scale plus float32 rounding;
//  - determinism: two runs give identical bytes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include <nlohmann/json.hpp>

#include "bcg/acquisition.hpp"
#include "bcg/dsp.hpp"
#include "bcg/dsp/filter.hpp"
#include "bcg/model/circuit.hpp"
#include "bcg/model/simulate.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
namespace acq = bcg::acquisition;
using bcg::test::read_text;
using bcg::test::run_bcg;
using bcg::test::ScratchDir;

namespace {

std::vector<double> read_template_csv(const fs::path& path) {
  std::istringstream in(read_text(path));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t_s,acc_m_s2");
  std::vector<double> acc;
  std::size_t k = 0;
  while (std::getline(in, line)) {
    const auto comma = line.find(',');
    EXPECT_NEAR(std::stod(line.substr(0, comma)), double(k++) / 1000.0, 1e-12);
    acc.push_back(std::stod(line.substr(comma + 1)));
  }
  return acc;
}

double mean(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v;
  return s / double(x.size());
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double ma = mean(a), mb = mean(b);
  double ab = 0, aa = 0, bb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - ma) * (b[i] - mb);
    aa += (a[i] - ma) * (a[i] - ma);
    bb += (b[i] - mb) * (b[i] - mb);
  }
  return ab / std::sqrt(aa * bb);
}

// The circular shift s (samples, in (-n/2, n/2]) maximising sum a[i] b[i + s].
long best_circular_shift(const std::vector<double>& a, const std::vector<double>& b) {
  const long n = long(a.size());
  long best = 0;
  double best_value = -INFINITY;
  for (long s = -n / 2 + 1; s <= n / 2; ++s) {
    double v = 0;
    for (long i = 0; i < n; ++i) v += a[std::size_t(i)] * b[std::size_t(((i + s) % n + n) % n)];
    if (v > best_value) best_value = v, best = s;
  }
  return best;
}

double rms(const std::vector<double>& x) {
  const double m = mean(x);
  double s = 0;
  for (double v : x) s += (v - m) * (v - m);
  return std::sqrt(s / double(x.size()));
}

double median(std::span<const double> samples) {
  std::vector<double> x(samples.begin(), samples.end());
  std::nth_element(x.begin(), x.begin() + std::ptrdiff_t(x.size() / 2), x.end());
  return x[x.size() / 2];
}

nlohmann::json read_json(const fs::path& path) { return nlohmann::json::parse(read_text(path)); }

// One 4-minute recording shared by the tests that only read it.
class SynthRecording : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir;
    const auto result = run_bcg({"synth", "--out", (*dir_ / "rec.flac").string(), "--minutes", "4", "--seed", "3",
                                 "--mass-kg", "70"});
    ASSERT_EQ(result.exit_code, 0) << result.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path file(const std::string& name) { return *dir_ / name; }
  static ScratchDir* dir_;
};
ScratchDir* SynthRecording::dir_ = nullptr;

TEST_F(SynthRecording, ReadsBackWithTheDocumentedChannelsUnitsRateAndLength) {
  const auto rec = acq::read(file("rec.flac"));
  ASSERT_EQ(rec.channels.size(), 4u);
  const char* names[] = {"acc_x", "acc_y", "acc_z", "pulse"};
  for (std::size_t c = 0; c < 4; ++c) {
    EXPECT_EQ(rec.channels[c].name, names[c]);
    EXPECT_EQ(rec.channels[c].unit, "V");
    EXPECT_EQ(rec.channels[c].rate_hz, 1000.0);
    EXPECT_EQ(rec.channels[c].samples.size(), 240000u);
  }
  EXPECT_DOUBLE_EQ(rec.duration_s(), 240.0);
  // Lying on the bed: gravity on z only, 1 g = 1 V at 1000 mV/g.
  EXPECT_NEAR(median(rec.channel("acc_z").samples), 1.0, 0.005);
  EXPECT_NEAR(median(rec.channel("acc_x").samples), 0.0, 0.005);
  EXPECT_NEAR(median(rec.channel("acc_y").samples), 0.0, 0.005);
  EXPECT_EQ(rec.metadata.subject_mass_kg, 70.0);
  EXPECT_EQ(rec.metadata.sensitivity_mV_per_g, 1000.0);
  // 24-bit FLAC at 4 V full scale: the file's range is +-4 V.
  ASSERT_TRUE(rec.channels[1].range_max);
  EXPECT_DOUBLE_EQ(*rec.channels[1].range_max, 4.0);
}

TEST_F(SynthRecording, TrueTemplateIsTheModelsBandLimitedFaOverMassFromThePulseDelay) {
  const auto sidecar = read_json(file("rec.flac.json"));
  EXPECT_EQ(sidecar["true_template"], "rec.flac.true-template.csv");
  const double delay = sidecar["pulse_transit_delay_s"].get<double>();
  EXPECT_GE(delay, 0.25);
  EXPECT_LE(delay, 0.30);

  const auto& circuit = bcg::model::default_circuit();
  const auto sim = bcg::model::simulate(circuit, circuit.parameters);
  const auto range = sim.last_cycle();
  ASSERT_EQ(range.count, 800u);
  const std::vector<double> cycle(sim.fA_dyne.begin() + std::ptrdiff_t(range.first),
                                  sim.fA_dyne.begin() + std::ptrdiff_t(range.first + range.count));
  const auto band_limited = bcg::dsp::bandpass_periodic(cycle, 1000.0);
  const double mass_g = 70.0 * 1000.0;

  const auto acc = read_template_csv(file("rec.flac.true-template.csv"));
  ASSERT_EQ(acc.size(), 800u);
  double peak = 0;
  for (double v : band_limited) peak = std::max(peak, std::abs(v / mass_g / 100.0));
  for (std::size_t k = 0; k < 800; ++k) {
    const double x = (double(k) / 1000.0 + delay) * 1000.0;  // cycle samples from the cycle's start
    const auto i = std::size_t(std::floor(x));
    const double frac = x - std::floor(x);
    const double fA = band_limited[i % 800] * (1 - frac) + band_limited[(i + 1) % 800] * frac;
    EXPECT_NEAR(acc[k], fA / mass_g / 100.0, 1e-9 * peak) << k;
  }
}

TEST_F(SynthRecording, ThePipelineRecoversTheTrueTemplateAtZeroShift) {
  const auto rec = acq::read(file("rec.flac"));
  const auto result = bcg::dsp::run(rec, bcg::dsp::PipelineConfig{});
  const auto truth = read_template_csv(file("rec.flac.true-template.csv"));
  ASSERT_EQ(result.overall.acc.size(), truth.size());
  EXPECT_EQ(result.unit, "m/s^2");
  const double r = correlation(result.overall.acc, truth);
  const long shift = best_circular_shift(truth, result.overall.acc);
  const double amplitude = rms(result.overall.acc) / rms(truth);
  RecordProperty("correlation", std::to_string(r));
  RecordProperty("shift_samples", std::to_string(shift));
  RecordProperty("rms_ratio", std::to_string(amplitude));
  RecordProperty("kept_beats", std::to_string(result.overall.count));
  EXPECT_GE(r, 0.95);
  EXPECT_LE(std::abs(shift), 10);
  EXPECT_NEAR(amplitude, 1.0, 0.15);
  EXPECT_NEAR(result.median_beat_s, 0.8, 0.02);  // the model's Tc: 75 bpm

  // Motion bursts are tens of times the BCG: no beat inside one is averaged.
  const auto sidecar = read_json(file("rec.flac.json"));
  ASSERT_GE(sidecar["motion_bursts"].size(), 1u);
  for (const auto& burst : sidecar["motion_bursts"]) {
    const double start = burst["start_s"].get<double>() + 0.5;
    const double end = start + burst["length_s"].get<double>() - 1.0;
    for (const auto& beat : result.beats)
      if (beat.start_s < end && beat.end_s > start) {
        EXPECT_NE(beat.status, bcg::dsp::BeatStatus::kept) << "beat at " << beat.start_s << " s";
      }
  }
}

TEST_F(SynthRecording, MainsHumHasTheDocumentedAmplitude) {
  const auto rec = acq::read(file("rec.flac"));
  const auto& x = rec.channel("acc_x").samples;
  // DFT bin at exactly 50 Hz (240 s holds whole cycles): amplitude 2 |X| / N.
  double re = 0, im = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double angle = 2 * std::numbers::pi * 50.0 * double(i) / 1000.0;
    re += x[i] * std::cos(angle);
    im += x[i] * std::sin(angle);
  }
  EXPECT_NEAR(2 * std::hypot(re, im) / double(x.size()), 0.001, 0.0001);
}

TEST(Synth, SameSeedGivesIdenticalBytesAndAnotherSeedDoesNot) {
  ScratchDir dir;
  for (const char* name : {"a.flac", "b.flac", "a.wav", "b.wav"})
    ASSERT_EQ(run_bcg({"synth", "--out", (dir / name).string(), "--minutes", "0.5"}).exit_code, 0) << name;
  ASSERT_EQ(run_bcg({"synth", "--out", (dir / "c.flac").string(), "--minutes", "0.5", "--seed", "2"}).exit_code, 0);
  for (const char* ext : {"flac", "wav"}) {
    const std::string a = std::string("a.") + ext, b = std::string("b.") + ext;
    EXPECT_EQ(read_text(dir / a), read_text(dir / b)) << ext;
    EXPECT_EQ(read_text(dir / (a + ".true-template.csv")), read_text(dir / (b + ".true-template.csv")));
    auto ja = read_json(dir / (a + ".json")), jb = read_json(dir / (b + ".json"));
    for (const char* key : {"command", "true_template"}) ja.erase(key), jb.erase(key);  // name the output file
    EXPECT_EQ(ja, jb);
  }
  EXPECT_NE(read_text(dir / "a.flac"), read_text(dir / "c.flac"));
  EXPECT_NE(read_json(dir / "a.flac.json")["pulse_transit_delay_s"],
            read_json(dir / "c.flac.json")["pulse_transit_delay_s"]);
}

TEST(Synth, FlacAndWavHoldTheSameVolts) {
  ScratchDir dir;
  ASSERT_EQ(run_bcg({"synth", "--out", (dir / "r.flac").string(), "--minutes", "0.5"}).exit_code, 0);
  ASSERT_EQ(run_bcg({"synth", "--out", (dir / "r.wav").string(), "--minutes", "0.5"}).exit_code, 0);
  const auto flac = acq::read(dir / "r.flac"), wav = acq::read(dir / "r.wav");
  ASSERT_EQ(flac.channels.size(), wav.channels.size());
  EXPECT_EQ(wav.format, "sound/WAV");
  EXPECT_FALSE(wav.channels[0].range_max);  // float32 has no full scale
  const double half_step = 0.5 * 4.0 / 8388608.0;
  for (std::size_t c = 0; c < flac.channels.size(); ++c) {
    ASSERT_EQ(flac.channels[c].samples.size(), 30000u);
    ASSERT_EQ(wav.channels[c].samples.size(), 30000u);
    double worst = 0;
    for (std::size_t i = 0; i < 30000; ++i) {
      const double w = wav.channels[c].samples[i];
      worst = std::max(worst, std::abs(flac.channels[c].samples[i] - w) - 6e-8 * std::abs(w));
    }
    EXPECT_LE(worst, half_step * (1 + 1e-9)) << flac.channels[c].name;
  }
}

TEST(Synth, RefusesToOverwriteUnlessForced) {
  ScratchDir dir;
  const auto out = (dir / "r.wav").string();
  ASSERT_EQ(run_bcg({"synth", "--out", out, "--minutes", "0.2"}).exit_code, 0);
  const std::string before = read_text(out);
  auto again = run_bcg({"synth", "--out", out, "--minutes", "0.2", "--seed", "9"});
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(again.err.find("already exists"), std::string::npos) << again.err;
  EXPECT_EQ(read_text(out), before);
  // Only the sidecar left from an earlier run also blocks.
  fs::remove(out);
  EXPECT_EQ(run_bcg({"synth", "--out", out, "--minutes", "0.2"}).exit_code, 2);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(run_bcg({"synth", "--out", out, "--minutes", "0.2", "--seed", "9", "--force"}).exit_code, 0);
  EXPECT_NE(read_text(out), before);
  EXPECT_EQ(read_json(out + ".json")["seed"], 9);
}

TEST(Synth, BadOptionsAreUsageErrorsAndLeaveNothing) {
  ScratchDir dir;
  const auto out = (dir / "r.flac").string();
  const std::vector<std::vector<std::string>> cases = {
      {"synth", "--out", out, "--minutes", "0"},
      {"synth", "--out", out, "--minutes", "-1"},
      {"synth", "--out", out, "--minutes", "121"},
      {"synth", "--out", out, "--minutes", "nan"},
      {"synth", "--out", out, "--mass-kg", "0"},
      {"synth", "--out", out, "--seed", "abc"},
      {"synth", "--out", (dir / "r.mp3").string()},
      {"synth", "--out", (dir / "missing" / "r.flac").string()},
      {"synth"},
  };
  for (const auto& args : cases) {
    const auto result = run_bcg(args);
    EXPECT_EQ(result.exit_code, 2) << args.back() << ": " << result.err;
    EXPECT_FALSE(result.err.empty());
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(Synth, SampleInSamplesIsWhatTheDocumentedCommandMakes) {
  const fs::path samples = fs::path(BCG_SOURCE_DIR) / "samples";
  const auto committed = acq::read(samples / "synthetic-10min.flac");
  ASSERT_EQ(committed.channels.size(), 4u);
  EXPECT_DOUBLE_EQ(committed.duration_s(), 600.0);
  ScratchDir dir;
  const auto out = dir / "synthetic-10min.flac";
  const auto result = run_bcg({"synth", "--out", out.string()});  // the defaults: 10 min, seed 1, 78 kg
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto fresh = acq::read(out);
  for (std::size_t c = 0; c < 4; ++c) EXPECT_EQ(fresh.channels[c].samples, committed.channels[c].samples) << c;
  EXPECT_EQ(read_text(samples / "synthetic-10min.flac.true-template.csv"),
            read_text(dir / "synthetic-10min.flac.true-template.csv"));
  EXPECT_EQ(read_json(samples / "synthetic-10min.flac.json"), read_json(dir / "synthetic-10min.flac.json"));
}

}  // namespace
