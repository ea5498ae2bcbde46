// bcg simulate / parameters / circuit as a user runs them.
#include <cmath>
#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support.hpp"

namespace {

using bcg::test::read_text;
using bcg::test::run_bcg;
using bcg::test::ScratchDir;
namespace fs = std::filesystem;

std::vector<std::string> split(const std::string& line, char sep = ',') {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string cell; std::getline(in, cell, sep);) out.push_back(cell);
  return out;
}

TEST(ModelCli, SimulateWritesCsvMetricsAndParameters) {
  ScratchDir dir;
  const auto run = run_bcg({"simulate", "--out", (dir / "sim").string(), "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto metrics = nlohmann::json::parse(read_text(dir / "sim" / "metrics.json"));
  EXPECT_EQ(nlohmann::json::parse(run.out), metrics);
  // Exactly the documented keys.
  std::vector<std::string> keys;
  for (const auto& [key, value] : metrics.items()) keys.push_back(key);
  EXPECT_EQ(keys, (std::vector<std::string>{"LV", "RV", "aorta", "cycles", "volume_drift"}));
  for (const char* side : {"LV", "RV"})
    for (const char* key : {"EDV", "ESV", "SV", "EF", "CO", "EDP"}) EXPECT_TRUE(metrics[side].contains(key)) << side << key;
  EXPECT_EQ(metrics["cycles"], 8);
  EXPECT_NEAR(metrics["LV"]["SV"].get<double>(), 88.2, 0.02 * 88.2);  // Table 2
  EXPECT_NEAR(metrics["LV"]["EF"].get<double>(),
              100 * metrics["LV"]["SV"].get<double>() / metrics["LV"]["EDV"].get<double>(), 1e-9);

  std::stringstream csv(read_text(dir / "sim" / "simulation.csv"));
  std::string line;
  std::getline(csv, line);
  const auto header = split(line);
  ASSERT_EQ(header.size(), 1u + 15 + 16 + 15 + 6);
  EXPECT_EQ(header[0], "time_s");
  EXPECT_EQ(header[1], "V_L_ml");
  EXPECT_EQ(header[10], "V_R_ml");
  EXPECT_EQ(header[1 + 15 + 16 + 1], "P_asc_aorta_mmHg");
  const std::vector<std::string> bcg_columns(header.end() - 6, header.end());
  EXPECT_EQ(bcg_columns, (std::vector<std::string>{"fD_g_cm", "fV_g_cm_s", "fA_dyne", "fV_exact_g_cm_s",
                                                   "fA_exact_dyne", "fA_filtered_dyne"}));
  std::size_t rows = 0;
  double filtered_sum = 0, filtered_peak = 0, raw_peak = 0;
  while (std::getline(csv, line)) {
    const auto cells = split(line);
    ASSERT_EQ(cells.size(), header.size());
    if (rows == 0) {
      EXPECT_EQ(std::stod(cells[0]), 0.0);
    }
    const double f = std::stod(cells.back());
    filtered_sum += f;
    filtered_peak = std::max(filtered_peak, std::abs(f));
    raw_peak = std::max(raw_peak, std::abs(std::stod(cells[cells.size() - 4])));
    ++rows;
  }
  EXPECT_EQ(rows, 800u);  // one cycle of 0.8 s at 1 ms
  // A band-pass removes the mean (0 Hz) of the periodic cycle and tames the jumps' spikes.
  EXPECT_LT(std::abs(filtered_sum / rows), 1e-6 * filtered_peak);
  EXPECT_GT(filtered_peak, 0.0);
  EXPECT_LT(filtered_peak, raw_peak);

  const std::string parameters = read_text(dir / "sim" / "parameters.toml");
  EXPECT_NE(parameters.find("qL = 6.283185307179586"), std::string::npos);
  EXPECT_NE(parameters.find("R13b = 0.003751"), std::string::npos);
}

TEST(ModelCli, ParametersFileRepeatsARun) {
  ScratchDir dir;
  ASSERT_EQ(run_bcg({"simulate", "--set", "qL=4.712", "--set", "ELD=0.05", "--out", (dir / "a").string()}).exit_code, 0);
  const auto again = run_bcg({"simulate", "--parameters", (dir / "a" / "parameters.toml").string(), "--out",
                              (dir / "b").string()});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(read_text(dir / "a" / "metrics.json"), read_text(dir / "b" / "metrics.json"));
  const auto changed = nlohmann::json::parse(read_text(dir / "a" / "metrics.json"));
  const auto base = run_bcg({"simulate", "--out", (dir / "c").string(), "--json"});
  EXPECT_NE(nlohmann::json::parse(base.out)["LV"]["SV"], changed["LV"]["SV"]);
}

TEST(ModelCli, SteadySaysHowManyCycles) {
  ScratchDir dir;
  const auto run = run_bcg({"simulate", "--steady", "--out", (dir / "s").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto metrics = nlohmann::json::parse(read_text(dir / "s" / "metrics.json"));
  EXPECT_NE(run.out.find("periodic after " + std::to_string(metrics["cycles"].get<int>()) + " cycles"), std::string::npos)
      << run.out;
}

TEST(ModelCli, CircuitPrintsTheBuiltInNetlistWhichRunsAsAFile) {
  ScratchDir dir;
  const auto printed = run_bcg({"circuit"});
  ASSERT_EQ(printed.exit_code, 0);
  EXPECT_EQ(printed.out, read_text(fs::path(BCG_SOURCE_DIR) / "model" / "circuits" / "default.toml"));
  bcg::test::write_text(dir / "mine.toml", printed.out);
  const auto a = run_bcg({"simulate", "--circuit", (dir / "mine.toml").string(), "--out", (dir / "a").string(), "--json"});
  const auto b = run_bcg({"simulate", "--out", (dir / "b").string(), "--json"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
}

TEST(ModelCli, ParametersListsValueUnitMeaning) {
  const auto run = run_bcg({"parameters", "--json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto list = nlohmann::json::parse(run.out);
  ASSERT_GE(list.size(), 70u);
  bool found = false;
  for (const auto& p : list)
    if (p["name"] == "ELD") {
      found = true;
      EXPECT_EQ(p["value"].get<double>(), 0.04);  // Table 3
      EXPECT_EQ(p["unit"], "mmHg/ml");
      EXPECT_FALSE(p["meaning"].get<std::string>().empty());
    }
  EXPECT_TRUE(found);
  const auto table = run_bcg({"parameters", "--set", "Tc=0.75"});
  EXPECT_NE(table.out.find("0.75"), std::string::npos);
}

TEST(ModelCli, BadInputExitsOneWithoutOutput) {
  ScratchDir dir;
  struct Case { std::vector<std::string> args; std::string mentions; };
  const std::vector<Case> cases{
      {{"--set", "nosuch=1"}, "nosuch"},
      {{"--set", "qL=quick"}, "qL"},
      {{"--set", "R1=-0.1"}, "R1"},
      {{"--set", "C2=0"}, "C2"},
      {{"--set", "L3=0"}, "L3"},
      {{"--set", "Tc=0"}, "Tc"},
      {{"--set", "Tc=inf"}, "Tc"},
      {{"--set", "Ts=0.9"}, "Ts"},
      {{"--set", "Tb=0.05"}, "Ta"},
      {{"--preset", "hfref:120"}, "hfref"},
      {{"--circuit", (dir / "missing.toml").string()}, "missing.toml"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args{"simulate", "--out", (dir / "out").string()};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const auto run = run_bcg(args);
    EXPECT_EQ(run.exit_code, 1) << c.mentions << ": " << run.err;
    EXPECT_NE(run.err.find(c.mentions), std::string::npos) << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_FALSE(fs::exists(dir / "out")) << c.mentions;
  }
  EXPECT_EQ(run_bcg({"simulate", "--cycles", "0", "--out", (dir / "out").string()}).exit_code, 2);
  EXPECT_EQ(run_bcg({"simulate"}).exit_code, 2);
}

// Figs. 8-10: the sweep's table and waveforms; its 0 % row is the baseline run.
TEST(ModelCli, SweepWritesTheHeartFailureTable) {
  ScratchDir dir;
  const auto run = run_bcg({"sweep", "--preset", "hfref", "--percent", "0:75:25", "--out", (dir / "sw").string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::stringstream table(read_text(dir / "sw" / "sweep.csv"));
  std::string line;
  std::getline(table, line);
  EXPECT_EQ(line, "percent,LV_CO_l_min,LV_SV_ml,LV_EDP_mmHg,LV_EF_percent,RV_EDP_mmHg,PA_EDP_mmHg,cycles");
  std::vector<std::vector<double>> rows;
  while (std::getline(table, line)) {
    std::vector<double> row;
    for (const auto& cell : split(line)) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  ASSERT_EQ(rows.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(rows[i][0], 25.0 * static_cast<double>(i));
  for (std::size_t i = 1; i < 4; ++i) {
    EXPECT_LT(rows[i][1], rows[i - 1][1]);  // CO falls
    EXPECT_LT(rows[i][2], rows[i - 1][2]);  // SV falls
    EXPECT_GT(rows[i][3], rows[i - 1][3]);  // LV EDP rises
    EXPECT_GT(rows[i][6], rows[i - 1][6]);  // pulmonary-artery EDP rises
  }
  const auto base = run_bcg({"simulate", "--out", (dir / "base").string(), "--json"});
  const auto metrics = nlohmann::json::parse(base.out);
  EXPECT_DOUBLE_EQ(rows[0][2], metrics["LV"]["SV"].get<double>());
  EXPECT_DOUBLE_EQ(rows[0][5], metrics["RV"]["EDP"].get<double>());

  std::stringstream waves(read_text(dir / "sw" / "waveforms.csv"));
  std::getline(waves, line);
  const auto header = split(line);
  ASSERT_EQ(header.size(), 1u + 4 * 3);
  EXPECT_EQ(header[1], "fD_g_cm_0pct");
  EXPECT_EQ(header[12], "fA_dyne_75pct");
  std::size_t count = 0;
  while (std::getline(waves, line)) ++count;
  EXPECT_EQ(count, 800u);
  EXPECT_EQ(run_bcg({"sweep", "--preset", "hfxx", "--out", (dir / "bad").string()}).exit_code, 2);
  EXPECT_EQ(run_bcg({"sweep", "--preset", "hfref", "--percent", "0:120:40", "--out", (dir / "bad").string()}).exit_code, 1);
  EXPECT_FALSE(fs::exists(dir / "bad"));
}

}  // namespace
