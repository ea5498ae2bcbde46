// bcg sensitivity as a user runs it: the study folder, the same numbers with
// 1 thread, 2 threads and 2 MPI ranks, resuming, failed runs, bad input.
// Studies are tiny (a few cycles, a few runs) so that the suite stays fast.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support.hpp"

extern char** environ;

namespace {

using bcg::test::on_path;
using bcg::test::read_text;
using bcg::test::run_program;
using bcg::test::run_bcg;
using bcg::test::ScratchDir;
using bcg::test::write_text;
namespace fs = std::filesystem;

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> cells_of(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) cells.push_back(cell);
  return cells;
}

std::vector<std::string> with(std::vector<std::string> args, const std::vector<std::string>& more) {
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

// Morris over qL, ELS and C15: 3 trajectories of 4 runs, 3 cycles each.
const std::vector<std::string> small_morris{"sensitivity", "--method", "morris", "--params", "qL,ELS,C15",
                                            "--trajectories", "3", "--cycles", "3", "--seed", "11"};
// Sobol over the same: 8 base samples, 40 runs.
const std::vector<std::string> small_sobol{"sensitivity", "--method", "sobol", "--params", "qL,ELS,C15",
                                           "--samples", "8", "--cycles", "3", "--bootstrap", "20"};

nlohmann::json indices(const fs::path& dir) { return nlohmann::json::parse(read_text(dir / "indices.json")); }

TEST(SensitivityCli, MorrisStudyWritesItsFolderAndRanksContractilityAboveCerebralVeinsForEF) {
  ScratchDir dir;
  const auto out = dir / "study";
  const auto run = run_bcg(with(small_morris, {"--out", out.string()}));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const char* file : {"study.toml", "runs.csv", "indices.csv", "indices.json", "report.html"})
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  EXPECT_FALSE(fs::exists(out / "circuit.toml"));  // the built-in circuit is named, not copied

  const auto rows = lines_of(read_text(out / "runs.csv"));
  ASSERT_EQ(rows.size(), 1u + 3 * 4);
  EXPECT_EQ(rows[0].substr(0, 33), "run,status,qL,ELS,C15,LV_SV_ml,LV");
  std::set<int> runs;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto cells = cells_of(rows[i]);
    runs.insert(std::stoi(cells[0]));
    EXPECT_EQ(cells[1], "ok") << rows[i];
  }
  EXPECT_EQ(runs.size(), 12u);
  EXPECT_EQ(*runs.rbegin(), 11);

  const auto j = indices(out);
  EXPECT_EQ(j["method"], "morris");
  EXPECT_EQ(j["runs"], 12);
  EXPECT_EQ(j["failed_runs"], 0);
  ASSERT_EQ(j["features"].size(), 14u);
  // Contractility (qL) and systolic elastance (ELS) set the ejection; the
  // cerebral veins' compliance hardly touches the left ventricle.
  const auto& ef = j["features"]["LV_EF_percent"]["indices"];
  EXPECT_GT(ef["qL"]["mu_star"].get<double>(), 10 * ef["C15"]["mu_star"].get<double>());
  EXPECT_GT(ef["ELS"]["mu_star"].get<double>(), 10 * ef["C15"]["mu_star"].get<double>());
  EXPECT_EQ(ef["qL"]["effects"], 3);
  // Raising contractility raises EF: every effect of qL on EF is positive.
  EXPECT_NEAR(ef["qL"]["mu"].get<double>(), ef["qL"]["mu_star"].get<double>(), 1e-12);

  const auto csv = lines_of(read_text(out / "indices.csv"));
  EXPECT_EQ(csv[0], "feature,parameter,mu,mu_star,sigma,mu_star_conf,effects");
  EXPECT_EQ(csv.size(), 1u + 14 * 3);

  // The report: self-contained, one chart per feature, the ranking.
  const auto html = read_text(out / "report.html");
  std::size_t charts = 0;
  for (auto at = html.find("<svg"); at != std::string::npos; at = html.find("<svg", at + 1)) ++charts;
  EXPECT_EQ(charts, 14u);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_NE(html.find("mu*, largest first"), std::string::npos);
}

TEST(SensitivityCli, OneAndTwoThreadsGiveTheSameIndicesBitForBit) {
  ScratchDir dir;
  const auto one = run_bcg(with(small_sobol, {"--threads", "1", "--out", (dir / "one").string()}));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const auto two = run_bcg(with(small_sobol, {"--threads", "2", "--out", (dir / "two").string()}));
  ASSERT_EQ(two.exit_code, 0) << two.err;
  EXPECT_EQ(read_text(dir / "one" / "indices.csv"), read_text(dir / "two" / "indices.csv"));
  EXPECT_EQ(read_text(dir / "one" / "indices.json"), read_text(dir / "two" / "indices.json"));
  // The same runs, perhaps finished in another order.
  auto a = lines_of(read_text(dir / "one" / "runs.csv")), b = lines_of(read_text(dir / "two" / "runs.csv"));
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.size(), 1u + 8 * 5);
  const auto j = indices(dir / "one");
  EXPECT_EQ(j["method"], "sobol");
  EXPECT_EQ(j["features"]["LV_EF_percent"]["blocks_used"], 8);
}

TEST(SensitivityCli, TwoMpiRanksGiveTheSingleProcessIndices) {
  const auto mpirun = on_path("mpirun");
  if (!mpirun) GTEST_SKIP() << "mpirun is not on PATH (Debian openmpi-bin): MPI test skipped";
  const auto help = run_bcg({"sensitivity", "--help"});
  if (help.out.find("built with MPI") == std::string::npos) GTEST_SKIP() << "this bcg was built without MPI";
  ScratchDir dir;
  const auto single = run_bcg(with(small_sobol, {"--threads", "1", "--out", (dir / "single").string()}));
  ASSERT_EQ(single.exit_code, 0) << single.err;
  // Under the sanitizers, the ranks suppress OpenMPI's own allocations kept to
  // exit; the full unwinder is what lets a suppression see libmpi in the stack
  // (its components are unloaded by then). Without the sanitizers these are inert.
  const std::string suppressions = std::string(BCG_SOURCE_DIR) + "/tests/lsan-openmpi.supp";
  std::vector<std::string> args{*mpirun, "--oversubscribe", "--allow-run-as-root",
                                "-x", "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:fast_unwind_on_malloc=0",
                                "-x", "LSAN_OPTIONS=suppressions=" + suppressions,
                                "-np", "2", BCG_EXECUTABLE};
  args = with(args, with(std::vector<std::string>(small_sobol.begin(), small_sobol.end()),
                         {"--threads", "1", "--out", (dir / "ranks").string()}));
  const auto ran = run_program(args);
  ASSERT_EQ(ran.exit_code, 0) << ran.out << ran.err;
  EXPECT_NE((ran.out + ran.err).find("on 2 ranks"), std::string::npos) << ran.out << ran.err;
  EXPECT_EQ(read_text(dir / "single" / "indices.csv"), read_text(dir / "ranks" / "indices.csv"));
  EXPECT_EQ(read_text(dir / "single" / "indices.json"), read_text(dir / "ranks" / "indices.json"));
  EXPECT_EQ(lines_of(read_text(dir / "ranks" / "runs.csv")).size(), 1u + 8 * 5);
}

// An interrupted study: runs.csv holds some runs and a line cut short.
void interrupt_after(const fs::path& study, std::size_t kept_runs) {
  const auto rows = lines_of(read_text(study / "runs.csv"));
  std::string text;
  for (std::size_t i = 0; i <= kept_runs; ++i) text += rows[i] + "\n";
  text += rows[kept_runs + 1].substr(0, 12);  // no newline: the write the interruption cut
  write_text(study / "runs.csv", text);
  for (const char* file : {"indices.csv", "indices.json", "report.html"}) fs::remove(study / file);
}

TEST(SensitivityCli, ResumeRunsOnlyWhatIsMissingAndGivesTheUninterruptedIndices) {
  ScratchDir dir;
  const auto whole = dir / "whole", resumed = dir / "resumed", marked = dir / "marked";
  ASSERT_EQ(run_bcg(with(small_morris, {"--out", whole.string()})).exit_code, 0);
  fs::copy(whole, resumed);
  fs::copy(whole, marked);
  interrupt_after(resumed, 5);
  const auto run = run_bcg({"sensitivity", "--resume", resumed.string(), "--threads", "2"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(read_text(resumed / "indices.csv"), read_text(whole / "indices.csv"));
  EXPECT_EQ(read_text(resumed / "indices.json"), read_text(whole / "indices.json"));
  const auto rows = lines_of(read_text(resumed / "runs.csv"));
  EXPECT_EQ(rows.size(), 13u);
  std::set<std::string> numbers;
  for (std::size_t i = 1; i < rows.size(); ++i) numbers.insert(cells_of(rows[i])[0]);
  EXPECT_EQ(numbers.size(), 12u);  // each run once: the cut line is gone, its run redone

  // Interrupted while the header was being written.
  const auto early = dir / "early";
  fs::copy(whole, early);
  write_text(early / "runs.csv", read_text(whole / "runs.csv").substr(0, 20));
  ASSERT_EQ(run_bcg({"sensitivity", "--resume", early.string()}).exit_code, 0);
  EXPECT_EQ(read_text(early / "indices.csv"), read_text(whole / "indices.csv"));
  EXPECT_EQ(lines_of(read_text(early / "runs.csv")).size(), 13u);

  // A kept run is read back, not recomputed: mark one, and its value is what the indices see.
  interrupt_after(marked, 5);
  auto kept = lines_of(read_text(marked / "runs.csv"));
  auto cells = cells_of(kept[1]);
  const std::string original_ef = cells[6];  // run,status,qL,ELS,C15,LV_SV_ml,LV_EF_percent
  cells[6] = "1000";
  std::string line;
  for (const auto& c : cells) line += (line.empty() ? "" : ",") + c;
  std::string text = read_text(marked / "runs.csv");
  text.replace(text.find(kept[1]), kept[1].size(), line + (kept[1].back() == ',' ? "," : ""));
  write_text(marked / "runs.csv", text);
  ASSERT_EQ(run_bcg({"sensitivity", "--resume", marked.string()}).exit_code, 0);
  EXPECT_NE(read_text(marked / "runs.csv").find(line), std::string::npos);
  const auto ef_whole = indices(whole)["features"]["LV_EF_percent"]["indices"];
  const auto ef_marked = indices(marked)["features"]["LV_EF_percent"]["indices"];
  EXPECT_NE(ef_whole, ef_marked);
  EXPECT_EQ(indices(whole)["features"]["LV_SV_ml"], indices(marked)["features"]["LV_SV_ml"]);
  EXPECT_NE(original_ef, "1000");
}

// A real SIGINT in the middle of a study: exit 130, the finished runs kept in
// the study folder, and --resume completes it with every run exactly once.
TEST(SensitivityCli, SigintMidStudyKeepsTheFinishedRunsForResume) {
  ScratchDir dir;
  const auto study = dir / "study";
  // 16 base samples over 3 parameters: 80 runs, a few seconds on one thread.
  std::vector<std::string> args{BCG_EXECUTABLE, "sensitivity", "--method", "sobol", "--params", "qL,ELS,C15",
                                "--samples", "16", "--cycles", "3", "--threads", "1", "--out", study.string()};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 2, (dir / "stderr.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, args[0].c_str(), &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  // Wait (up to a minute) for two finished runs below the header, then interrupt.
  int status = 0;
  bool exited = false;
  for (int tick = 0; tick < 12000; ++tick) {
    if (fs::exists(study / "runs.csv") && lines_of(read_text(study / "runs.csv")).size() >= 3) break;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      break;
    }
    ::usleep(5000);
  }
  ASSERT_FALSE(exited) << "the study ended before it could be interrupted: " << read_text(dir / "stderr.txt");
  ::kill(pid, SIGINT);
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 130) << read_text(dir / "stderr.txt");
  EXPECT_FALSE(fs::exists(study / "indices.csv"));  // no result that looks whole
  const auto kept = lines_of(read_text(study / "runs.csv"));
  ASSERT_GE(kept.size(), 3u);
  EXPECT_LT(kept.size(), 81u);
  for (const auto& entry : fs::directory_iterator(dir.path()))
    EXPECT_TRUE(entry.path() == study || entry.path().filename() == "stderr.txt") << "left behind: " << entry.path();

  const auto run = run_bcg({"sensitivity", "--resume", study.string(), "--threads", "2"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto rows = lines_of(read_text(study / "runs.csv"));
  std::set<std::string> numbers;
  for (std::size_t i = 1; i < rows.size(); ++i) numbers.insert(cells_of(rows[i])[0]);
  EXPECT_EQ(numbers.size(), 80u);
  EXPECT_EQ(rows.size(), 81u);  // each run once
  // The runs finished before the signal are kept as they were.
  for (std::size_t i = 1; i + 1 < kept.size(); ++i)
    EXPECT_NE(std::find(rows.begin(), rows.end(), kept[i]), rows.end()) << kept[i];
  EXPECT_TRUE(fs::exists(study / "indices.csv"));
}

TEST(SensitivityCli, AFailedRunIsRecordedWithItsReasonAndLeftOut) {
  ScratchDir dir;
  // Ts >= Tc = 0.8 s is no cardiac cycle: those runs fail validation; the study goes on.
  const auto out = dir / "study";
  const auto run = run_bcg({"sensitivity", "--method", "morris", "--params", "qL", "--bounds", "Ts=0.3:0.9",
                            "--trajectories", "4", "--cycles", "2", "--out", out.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto rows = lines_of(read_text(out / "runs.csv"));
  ASSERT_EQ(rows.size(), 1u + 4 * 3);
  ASSERT_EQ(cells_of(rows[0])[3], "Ts");
  int failed = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto cells = cells_of(rows[i]);
    const bool too_long = std::stod(cells[3]) >= 0.8;
    EXPECT_EQ(cells[1], too_long ? "failed" : "ok") << rows[i];
    if (too_long) {
      ++failed;
      EXPECT_NE(rows[i].find("Ts < Tc"), std::string::npos) << rows[i];
    }
  }
  ASSERT_GT(failed, 0);  // the design reaches Ts = 0.9 (levels 0.3, 0.5, 0.7, 0.9)
  const auto j = indices(out);
  EXPECT_EQ(j["failed_runs"], failed);
  EXPECT_EQ(j["failures"].size(), static_cast<std::size_t>(failed));
  EXPECT_NE(run.err.find(std::to_string(failed) + " of 12 runs failed"), std::string::npos) << run.err;
  // Effects that need a failed run are left out; the rest still count.
  const auto& ef = j["features"]["LV_EF_percent"]["indices"];
  EXPECT_LT(ef["Ts"]["effects"].get<int>() + ef["qL"]["effects"].get<int>(), 8);
  EXPECT_GT(ef["qL"]["effects"].get<int>(), 0);
}

struct BadInput {
  std::vector<std::string> args;
  int exit_code;
  std::string message;
};

TEST(SensitivityCli, RefusesBadInputWithOneMessageAndWritesNothing) {
  ScratchDir dir;
  const std::string out = (dir / "never").string();
  const std::vector<std::string> morris{"sensitivity", "--method", "morris", "--out", out};
  const std::vector<std::string> sobol{"sensitivity", "--method", "sobol", "--out", out};
  const std::vector<BadInput> cases{
      {with(morris, {"--params", "qL,NOPE"}), 2, "parameter 'NOPE' unknown"},
      {with(morris, {"--params", "qL,qL"}), 2, "parameter 'qL' twice"},
      {with(morris, {"--bounds", "qL=7:5"}), 2, "expected LO < HI"},
      {with(morris, {"--bounds", "qL=6:6"}), 2, "expected LO < HI"},
      {with(morris, {"--bounds", "ELS=-1:2"}), 2, "reaching zero for a positive parameter"},
      {with(morris, {"--params", "ELS", "--range-pct", "150"}), 2, "reaching zero for a positive parameter"},
      {with(morris, {"--bounds", "qL=five:7"}), 2, "NAME=LO:HI"},
      {with(morris, {"--bounds", "qL"}), 2, "NAME=LO:HI"},
      {with(morris, {"--params", "qL", "--trajectories", "1"}), 2, "at least 2 trajectories"},
      {with(morris, {"--params", "qL", "--levels", "3"}), 2, "an even number of levels"},
      {with(morris, {"--params", "qL", "--samples", "64"}), 2, "--trajectories R"},
      {with(sobol, {"--params", "qL,ELS", "--samples", "4"}), 2, "at least 8 base samples"},
      {with(sobol, {"--params", "qL", "--trajectories", "4"}), 2, "--samples N for Sobol"},
      {with(sobol, {"--params", "qL", "--samples", "8", "--confidence", "1.5"}), 2, "a level in (0, 1)"},
      {with(sobol, {}), 2, "no parameter to vary"},
      {{"sensitivity", "--params", "qL", "--out", out}, 2, "no --method"},
      {{"sensitivity", "--method", "morris", "--params", "qL"}, 2, "neither --out nor --resume"},
  };
  for (const auto& c : cases) {
    const auto run = run_bcg(c.args);
    std::string command;
    for (const auto& a : c.args) command += a + " ";
    EXPECT_EQ(run.exit_code, c.exit_code) << command << "\n" << run.err;
    EXPECT_NE(run.err.find(c.message), std::string::npos) << command << "\n" << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << command << "\n" << run.err;
    EXPECT_FALSE(fs::exists(out)) << command;
  }
  // Nothing beside the folder either (no staging folder left behind).
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(SensitivityCli, ResumeRefusesAFolderThatIsNotThisStudy) {
  ScratchDir dir;
  fs::create_directory(dir / "empty");
  auto run = run_bcg({"sensitivity", "--resume", (dir / "empty").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("without study.toml"), std::string::npos) << run.err;
  run = run_bcg({"sensitivity", "--resume", (dir / "missing").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_FALSE(fs::exists(dir / "missing"));

  // study.toml damaged.
  fs::create_directory(dir / "damaged");
  write_text(dir / "damaged" / "study.toml", "[study]\nmethod = \"sobol\"\nsamples = 'x'\n");
  run = run_bcg({"sensitivity", "--resume", (dir / "damaged").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("study.samples"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("a study.toml written by bcg sensitivity"), std::string::npos) << run.err;

  // runs.csv of another study (other parameters) beside this study's study.toml.
  ASSERT_EQ(run_bcg(with(small_morris, {"--out", (dir / "a").string()})).exit_code, 0);
  ASSERT_EQ(run_bcg({"sensitivity", "--method", "morris", "--params", "qL,ELS,C15", "--trajectories", "3", "--cycles",
                     "3", "--seed", "12", "--out", (dir / "b").string()})
                .exit_code,
            0);
  const std::string b_indices = read_text(dir / "b" / "indices.csv");
  fs::copy_file(dir / "a" / "runs.csv", dir / "b" / "runs.csv", fs::copy_options::overwrite_existing);
  run = run_bcg({"sensitivity", "--resume", (dir / "b").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("runs.csv of another study"), std::string::npos) << run.err;
  EXPECT_EQ(read_text(dir / "b" / "indices.csv"), b_indices);  // left as it was
  // And --resume takes everything from the folder.
  run = run_bcg({"sensitivity", "--resume", (dir / "a").string(), "--samples", "8"});
  EXPECT_EQ(run.exit_code, 2);
}

TEST(SensitivityCli, MpiAskedForWithoutMpiBuiltInIsRefused) {
  const auto help = run_bcg({"sensitivity", "--help"});
  if (help.out.find("built without MPI") == std::string::npos) GTEST_SKIP() << "this bcg was built with MPI";
  ScratchDir dir;
  const auto run = run_bcg(with(small_morris, {"--mpi", "--out", (dir / "s").string()}));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("built without MPI"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir / "s"));
}

}  // namespace
