// The report, end to end: `bcg synth` -> `bcg report`, then read by headless
// Chromium as a user's browser would: no console errors, a page that is not
// blank, and every section there.
#include <gtest/gtest.h>
#include <png.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "support.hpp"

namespace fs = std::filesystem;
using bcg::test::chromium;
using bcg::test::chromium_flags;
using bcg::test::run_shell;

namespace {

// Fraction of pixels that are not (near) white, read with libpng.
double inked_fraction(const fs::path& png_path) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, png_path.c_str())) return -1;
  image.format = PNG_FORMAT_RGB;
  std::vector<unsigned char> pixels(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr)) return -1;
  std::size_t inked = 0;
  for (std::size_t i = 0; i + 2 < pixels.size(); i += 3)
    if (pixels[i] < 235 || pixels[i + 1] < 235 || pixels[i + 2] < 235) ++inked;
  return double(inked) / double(pixels.size() / 3);
}

}  // namespace

class Report : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scratch_ = new bcg::test::ScratchDir();
    const auto recording = scratch_->path() / "synthetic.wav";
    synth_ = bcg::test::run_bcg({"synth", "--out", recording.string(), "--minutes", "2", "--seed", "7"});
    if (synth_.exit_code == 0)
      report_ = bcg::test::run_bcg({"report", recording.string(), "--mass-kg", "78", "--epoch-s", "60", "--out",
                                    (scratch_->path() / "report").string()});
  }
  static void TearDownTestSuite() { delete scratch_; }
  static fs::path dir() { return scratch_->path() / "report"; }

  static bcg::test::ScratchDir* scratch_;
  static bcg::test::RunResult synth_, report_;
};
bcg::test::ScratchDir* Report::scratch_ = nullptr;
bcg::test::RunResult Report::synth_, Report::report_;

TEST_F(Report, WritesTheReportAndTheFilesBehindIt) {
  ASSERT_EQ(synth_.exit_code, 0) << synth_.err;
  ASSERT_EQ(report_.exit_code, 0) << report_.err;
  for (const char* name : {"report.html", "comparison.json", "comparison_cycles.csv", "summary.json", "template.csv",
                           "beats.csv", "config.toml", "simulation.csv", "metrics.json"})
    EXPECT_TRUE(fs::exists(dir() / name)) << name;
  EXPECT_NE(report_.out.find((dir() / "report.html").string()), std::string::npos) << report_.out;
  // Nothing but the finished folder is left beside the recording and its two companions.
  std::vector<std::string> entries;
  for (const auto& e : fs::directory_iterator(scratch_->path())) entries.push_back(e.path().filename().string());
  std::sort(entries.begin(), entries.end());
  EXPECT_EQ(entries, (std::vector<std::string>{"report", "synthetic.wav", "synthetic.wav.json",
                                               "synthetic.wav.true-template.csv"}));
}

TEST_F(Report, FindsTheShiftThatTheSynthesisUsed) {
  ASSERT_EQ(report_.exit_code, 0) << report_.err;
  // synth's pulse peaks the transit delay after each beat's onset (the
  // model's cycle start); beats are cut at pulse peaks and each stretched to
  // 0.8 s, so the delay appears scaled by 0.8 s / the median beat.
  std::ifstream sidecar(scratch_->path() / "synthetic.wav.json");
  const double delay_s = nlohmann::json::parse(sidecar)["pulse_transit_delay_s"].get<double>();
  std::ifstream summary_in(dir() / "summary.json");
  const auto summary = nlohmann::json::parse(summary_in);
  const double expected_ms = 1000 * delay_s * 0.8 / summary["median_beat_s"].get<double>();
  std::ifstream in(dir() / "comparison.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_NEAR(j["shift_ms"].get<double>(), expected_ms, 5.0);
  EXPECT_NEAR(j["fA"]["amplitude_ratio"].get<double>(), 1.0, 0.1);  // same mass both ways
}

TEST_F(Report, IsSelfContained) {
  ASSERT_EQ(report_.exit_code, 0) << report_.err;
  const std::string html = bcg::test::read_text(dir() / "report.html");
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org"));  // only SVG namespaces
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("<img"), std::string::npos);
  for (const char* id : {"recording", "beats", "template", "comparison", "model", "epochs", "provenance"})
    EXPECT_NE(html.find(std::string("<section id=\"") + id + "\""), std::string::npos) << id;
  std::size_t figures = 0;
  for (auto at = html.find("<svg"); at != std::string::npos; at = html.find("<svg", at + 1)) ++figures;
  EXPECT_EQ(figures, 10u);
}

TEST_F(Report, CountsEveryFateTheReadmeNames) {
  ASSERT_EQ(report_.exit_code, 0) << report_.err;
  const std::string html = bcg::test::read_text(dir() / "report.html");
  for (const char* fate : {"too_short", "too_long", "missing", "clipped", "amplitude", "low_correlation", "large_lag"})
    EXPECT_NE(html.find(std::string("dropped: ") + fate), std::string::npos) << fate;
}

TEST_F(Report, RendersInHeadlessChromiumWithoutConsoleErrors) {
  ASSERT_EQ(report_.exit_code, 0) << report_.err;
  const auto browser = chromium();
  if (!browser) GTEST_SKIP() << "chromium is not installed (Debian package chromium): browser check skipped";
  bcg::test::ScratchDir profile;
  const auto shot = profile.path() / "shot.png";
  const std::string url = "file://" + fs::absolute(dir() / "report.html").string();
  const auto run = run_shell("timeout 120 " + *browser + chromium_flags(profile.path() / "profile") +
                             " --enable-logging=stderr --v=0 --window-size=1100,5000 --screenshot=" + shot.string() +
                             " " + url);
  ASSERT_TRUE(fs::exists(shot)) << run.out;
  EXPECT_EQ(run.out.find(":CONSOLE"), std::string::npos) << run.out;
  const double inked = inked_fraction(shot);
  EXPECT_GT(inked, 0.02) << "the page looks blank";

  const auto dom = run_shell("timeout 120 " + *browser + chromium_flags(profile.path() / "profile2") +
                             " --dump-dom " + url);
  for (const char* heading : {"Recording", "Beats", "Template", "Model versus measurement", "Simulator", "Epochs",
                              "Provenance"})
    EXPECT_NE(dom.out.find(std::string(">") + heading + "</h2>"), std::string::npos) << heading;
}

TEST_F(Report, ComparesTheSynthesisWithTheModelThatMadeIt) {
  ASSERT_EQ(report_.exit_code, 0) << report_.err;
  std::ifstream in(dir() / "comparison.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_GE(j["fA"]["correlation"].get<double>(), 0.95);
}
