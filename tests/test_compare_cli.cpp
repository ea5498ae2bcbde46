// bcg compare as a user runs it: a template of `bcg process` against the
// embedded simulator or a `bcg simulate` folder, and every bad input refused
// with exit 1 and no output folder.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support.hpp"

namespace {

using bcg::test::read_text;
using bcg::test::run_bcg;
using bcg::test::RunResult;
using bcg::test::ScratchDir;
using bcg::test::write_text;
namespace fs = std::filesystem;

// One synthetic recording, processed, and one simulation, shared by the tests.
class CompareCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scratch_ = new ScratchDir();
    const auto recording = (scratch_->path() / "synthetic.flac").string();
    ready_ = run_bcg({"synth", "--out", recording, "--minutes", "2", "--seed", "11"}).exit_code == 0 &&
             run_bcg({"process", recording, "--out", (scratch_->path() / "processed").string()}).exit_code == 0 &&
             run_bcg({"simulate", "--out", (scratch_->path() / "sim").string()}).exit_code == 0;
  }
  static void TearDownTestSuite() { delete scratch_; }
  void SetUp() override { ASSERT_TRUE(ready_) << "synth, process or simulate failed"; }

  static fs::path at(const std::string& name) { return scratch_->path() / name; }
  static std::string template_csv() { return (at("processed") / "template.csv").string(); }

  // A bad input: exit 1, one message naming `clue`, and no output folder.
  static void expect_refused(const std::vector<std::string>& args, const std::string& clue, const fs::path& out) {
    const RunResult run = run_bcg(args);
    EXPECT_EQ(run.exit_code, 1) << run.err;
    EXPECT_NE(run.err.find(clue), std::string::npos) << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_FALSE(fs::exists(out)) << out;
    for (const auto& entry : fs::directory_iterator(out.parent_path()))
      EXPECT_EQ(entry.path().filename().string().find(out.filename().string() + "."), std::string::npos)
          << "left behind: " << entry.path();
  }

  static ScratchDir* scratch_;
  static bool ready_;
};
ScratchDir* CompareCli::scratch_ = nullptr;
bool CompareCli::ready_ = false;

TEST_F(CompareCli, WritesComparisonJsonOfTheDocumentedForm) {
  ScratchDir dir;
  const auto run = run_bcg({"compare", "--template", template_csv(), "--mass-kg", "78", "--out",
                            (dir / "cmp").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto j = nlohmann::json::parse(read_text(dir / "cmp" / "comparison.json"));
  std::vector<std::string> keys;
  for (const auto& [key, value] : j.items()) keys.push_back(key);
  EXPECT_EQ(keys, (std::vector<std::string>{"fA", "fD", "fV", "shift_ms", "waves"}));
  for (const char* signal : {"fA", "fV", "fD"}) {
    std::vector<std::string> metric_keys;
    for (const auto& [key, value] : j[signal].items()) metric_keys.push_back(key);
    for (const char* key : {"correlation", "rmse", "amplitude_ratio"})
      EXPECT_NE(std::find(metric_keys.begin(), metric_keys.end(), key), metric_keys.end()) << signal << key;
  }
  EXPECT_GE(j["fA"]["correlation"].get<double>(), 0.95);
  for (const char* side : {"measured", "simulated"}) {
    ASSERT_TRUE(j["waves"][side]["J"].is_object()) << side;
    EXPECT_EQ(j["waves"][side]["J"]["t_ms"].get<double>(), 0.0) << side;
    for (const char* wave : {"I", "J", "K", "L", "M", "N"}) EXPECT_TRUE(j["waves"][side].contains(wave)) << wave;
  }
  // The aligned cycles behind the figures: one row per template sample.
  std::stringstream csv(read_text(dir / "cmp" / "comparison_cycles.csv"));
  std::string line;
  std::size_t rows = 0;
  std::getline(csv, line);
  EXPECT_EQ(line, "t_s,fA_measured_dyne,fA_simulated_dyne,fV_measured_g_cm_s,fV_simulated_g_cm_s,"
                  "fD_measured_g_cm,fD_simulated_g_cm");
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 800u);
}

TEST_F(CompareCli, ASimulateFolderGivesWhatTheEmbeddedRunGives) {
  ScratchDir dir;
  ASSERT_EQ(run_bcg({"compare", "--template", template_csv(), "--mass-kg", "78", "--out", (dir / "a").string()})
                .exit_code,
            0);
  const auto run = run_bcg({"compare", "--template", template_csv(), "--mass-kg", "78", "--simulation",
                            at("sim").string(), "--out", (dir / "b").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto a = nlohmann::json::parse(read_text(dir / "a" / "comparison.json"));
  const auto b = nlohmann::json::parse(read_text(dir / "b" / "comparison.json"));
  EXPECT_EQ(a["shift_ms"], b["shift_ms"]);
  // simulation.csv holds 17 significant digits: the same numbers, to rounding.
  for (const char* signal : {"fA", "fV", "fD"})
    EXPECT_NEAR(a[signal]["correlation"].get<double>(), b[signal]["correlation"].get<double>(), 1e-9) << signal;
}

TEST_F(CompareCli, MassScalesTheForcesAndNotTheirShape) {
  ScratchDir dir;
  for (const char* mass : {"60", "90"})
    ASSERT_EQ(run_bcg({"compare", "--template", template_csv(), "--mass-kg", mass, "--out",
                       (dir / mass).string()})
                  .exit_code,
              0);
  const auto light = nlohmann::json::parse(read_text(dir / "60" / "comparison.json"));
  const auto heavy = nlohmann::json::parse(read_text(dir / "90" / "comparison.json"));
  EXPECT_NEAR(heavy["fA"]["amplitude_ratio"].get<double>() / light["fA"]["amplitude_ratio"].get<double>(), 1.5,
              1e-9);
  EXPECT_NEAR(heavy["fA"]["correlation"].get<double>(), light["fA"]["correlation"].get<double>(), 1e-12);
}

TEST_F(CompareCli, FitHeartRateRunsTheModelAtTheMedianBeat) {
  ScratchDir dir;
  // A processed folder whose summary says the beats were 1.0 s long.
  fs::copy(at("processed"), dir / "slow");
  auto summary = nlohmann::json::parse(read_text(dir / "slow" / "summary.json"));
  summary["median_beat_s"] = 1.0;
  write_text(dir / "slow" / "summary.json", summary.dump());
  const auto slow = (dir / "slow" / "template.csv").string();
  const auto fitted =
      run_bcg({"compare", "--template", slow, "--mass-kg", "78", "--fit-heart-rate", "--out", (dir / "a").string()});
  ASSERT_EQ(fitted.exit_code, 0) << fitted.err;
  EXPECT_NE(fitted.out.find("model Tc 1.000 s"), std::string::npos) << fitted.out;
  const auto own = run_bcg({"compare", "--template", slow, "--mass-kg", "78", "--out", (dir / "b").string()});
  ASSERT_EQ(own.exit_code, 0) << own.err;
  EXPECT_NE(own.out.find("model Tc 0.800 s"), std::string::npos) << own.out;
  // The synthesis beat at 0.8 s: the model at 1.0 s, squeezed to the template's cycle, fits it worse.
  const auto a = nlohmann::json::parse(read_text(dir / "a" / "comparison.json"));
  const auto b = nlohmann::json::parse(read_text(dir / "b" / "comparison.json"));
  EXPECT_LT(a["fA"]["correlation"].get<double>(), b["fA"]["correlation"].get<double>());
  // Fitting needs a model to re-run.
  const auto both = run_bcg({"compare", "--template", slow, "--mass-kg", "78", "--fit-heart-rate", "--simulation",
                             at("sim").string(), "--out", (dir / "c").string()});
  EXPECT_EQ(both.exit_code, 2) << both.err;
  EXPECT_FALSE(fs::exists(dir / "c"));
}

TEST_F(CompareCli, AbsurdMassIsRefused) {
  ScratchDir dir;
  for (const char* mass : {"0", "-70", "19", "301"})
    expect_refused({"compare", "--template", template_csv(), "--mass-kg", mass, "--out", (dir / "cmp").string()},
                   "mass", dir / "cmp");
}

TEST_F(CompareCli, ATemplateOfAnotherLayoutIsRefused) {
  ScratchDir dir;
  write_text(dir / "other.csv", "t_s,x,y\n0,1,2\n0.001,2,3\n0.002,3,4\n");
  expect_refused({"compare", "--template", (dir / "other.csv").string(), "--mass-kg", "78", "--out",
                  (dir / "cmp").string()},
                 "acc_m_s2", dir / "cmp");
  write_text(dir / "empty.csv", "");
  expect_refused({"compare", "--template", (dir / "empty.csv").string(), "--mass-kg", "78", "--out",
                  (dir / "cmp").string()},
                 "empty.csv", dir / "cmp");
}

TEST_F(CompareCli, ATemplateOfTheWrongLengthIsRefused) {
  ScratchDir dir;
  // Cut to half a cycle beside the config.toml that says 800 samples.
  fs::create_directory(dir / "cut");
  fs::copy_file(at("processed") / "config.toml", dir / "cut" / "config.toml");
  std::stringstream in(read_text(template_csv()));
  std::string line, cut;
  for (int row = 0; row <= 400 && std::getline(in, line); ++row) cut += line + "\n";
  write_text(dir / "cut" / "template.csv", cut);
  expect_refused({"compare", "--template", (dir / "cut" / "template.csv").string(), "--mass-kg", "78", "--out",
                  (dir / "cmp").string()},
                 "400 rows", dir / "cmp");
  // Without a config beside it, 0.4 s is still not shorter than a beat can be; 0.2 s is.
  fs::remove(dir / "cut" / "config.toml");
  std::stringstream again(read_text(template_csv()));
  cut.clear();
  for (int row = 0; row <= 200 && std::getline(again, line); ++row) cut += line + "\n";
  write_text(dir / "cut" / "template.csv", cut);
  expect_refused({"compare", "--template", (dir / "cut" / "template.csv").string(), "--mass-kg", "78", "--out",
                  (dir / "cmp").string()},
                 "one beat cycle", dir / "cmp");
}

TEST_F(CompareCli, ASimulationFolderThatDoesNotMatchIsRefused) {
  ScratchDir dir;
  fs::create_directory(dir / "nothing");
  expect_refused({"compare", "--template", template_csv(), "--mass-kg", "78", "--simulation",
                  (dir / "nothing").string(), "--out", (dir / "cmp").string()},
                 "simulation.csv", dir / "cmp");
  // A parameters.toml whose Tc is not the cycle simulation.csv holds.
  fs::copy(at("sim"), dir / "edited");
  std::string parameters = read_text(dir / "edited" / "parameters.toml");
  const auto at_tc = parameters.find("\nTc = 0.8");
  ASSERT_NE(at_tc, std::string::npos);
  parameters.replace(at_tc, 9, "\nTc = 1.0");
  write_text(dir / "edited" / "parameters.toml", parameters);
  expect_refused({"compare", "--template", template_csv(), "--mass-kg", "78", "--simulation",
                  (dir / "edited").string(), "--out", (dir / "cmp").string()},
                 "Tc = 1", dir / "cmp");
  // A CSV that is not a simulation.
  fs::create_directory(dir / "other");
  fs::copy_file(template_csv(), dir / "other" / "simulation.csv");
  expect_refused({"compare", "--template", template_csv(), "--mass-kg", "78", "--simulation",
                  (dir / "other").string(), "--out", (dir / "cmp").string()},
                 "fA_dyne", dir / "cmp");
}

TEST_F(CompareCli, AnExistingOutputIsKeptUnlessForced) {
  ScratchDir dir;
  fs::create_directory(dir / "cmp");
  write_text(dir / "cmp" / "mine.txt", "keep");
  const auto run =
      run_bcg({"compare", "--template", template_csv(), "--mass-kg", "78", "--out", (dir / "cmp").string()});
  EXPECT_NE(run.exit_code, 0);
  EXPECT_EQ(read_text(dir / "cmp" / "mine.txt"), "keep");
  ASSERT_EQ(run_bcg({"compare", "--template", template_csv(), "--mass-kg", "78", "--out", (dir / "cmp").string(),
                     "--force"})
                .exit_code,
            0);
  EXPECT_FALSE(fs::exists(dir / "cmp" / "mine.txt"));
  EXPECT_TRUE(fs::exists(dir / "cmp" / "comparison.json"));
}

TEST_F(CompareCli, ReportWithoutGnuplotLeavesNothing) {
  ScratchDir dir;
  ::setenv("BCG_GNUPLOT", (dir / "no-such-gnuplot").c_str(), 1);
  expect_refused({"report", (at("synthetic.flac")).string(), "--out", (dir / "report").string()}, "gnuplot",
                 dir / "report");
  ::unsetenv("BCG_GNUPLOT");
}

}  // namespace
