// bcg batch and bcg export as a lab runs them: a manifest of nine recordings
// (six good, one cut short, one missing, one not a recording) into one study;
// resuming, finished and interrupted; threads, MPI ranks and shards giving
// the same rows; and the manifests and folders a study refuses.
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bcg/build.hpp"
#include "support.hpp"

namespace {

using bcg::test::on_path;
using bcg::test::read_text;
using bcg::test::run_bcg;
using bcg::test::run_program;
using bcg::test::ScratchDir;
using bcg::test::write_text;
namespace fs = std::filesystem;

using Row = std::map<std::string, std::string>;

// RFC 4180 rows (the config column spans lines), each cell by its header's name.
std::vector<Row> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> records(1, std::vector<std::string>(1));
  bool quoted = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') records.back().back() += '"', ++i;
      else if (c == '"') quoted = false;
      else records.back().back() += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      records.back().emplace_back();
    } else if (c == '\n') {
      records.emplace_back(1);
    } else {
      records.back().back() += c;
    }
  }
  if (records.back().size() == 1 && records.back()[0].empty()) records.pop_back();
  std::vector<Row> rows;
  for (std::size_t r = 1; r < records.size(); ++r) {
    Row row;
    for (std::size_t c = 0; c < records[0].size() && c < records[r].size(); ++c) row[records[0][c]] = records[r][c];
    rows.push_back(row);
  }
  return rows;
}

std::string exported(const fs::path& study, const std::string& table) {
  const auto run = run_bcg({"export", study.string(), "--table", table});
  EXPECT_EQ(run.exit_code, 0) << run.err;
  return run.out;
}

// Every table a recording fills, as exported: what "the same rows" means.
std::string all_rows(const fs::path& study) {
  std::string all;
  for (const char* table : {"recordings", "beats", "epochs", "templates"})
    all += std::string("== ") + table + "\n" + exported(study, table);
  return all;
}

std::size_t count_in(const fs::path& db_path, const char* sql) {
  sqlite3* db = nullptr;
  std::size_t n = 0;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(db, 2000);
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db, sql, -1, &s, nullptr) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW)
      n = std::size_t(sqlite3_column_int64(s, 0));
    sqlite3_finalize(s);
  }
  sqlite3_close(db);
  return n;
}

void execute(const fs::path& db_path, const char* sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
}

void synth(const fs::path& file, int seed, double tc_s, double minutes) {
  const auto run = run_bcg({"synth", "--out", file.string(), "--minutes", std::to_string(minutes), "--seed",
                            std::to_string(seed), "--set", "Tc=" + std::to_string(tc_s)});
  ASSERT_EQ(run.exit_code, 0) << run.err;
}

// The true heart rate of a synthetic recording: 60 / the median interval of its beat onsets.
double true_heart_rate(const fs::path& file) {
  const auto sidecar = nlohmann::json::parse(read_text(file.string() + ".json"));
  std::vector<double> onsets = sidecar["beat_onsets_s"].get<std::vector<double>>(), rr;
  for (std::size_t i = 1; i < onsets.size(); ++i) rr.push_back(onsets[i] - onsets[i - 1]);
  std::sort(rr.begin(), rr.end());
  const double median = rr.size() % 2 ? rr[rr.size() / 2] : (rr[rr.size() / 2 - 1] + rr[rr.size() / 2]) / 2;
  return 60.0 / median;
}

struct Good {
  const char* file;
  const char* subject;
  const char* session;
  int seed;
  double tc_s;
};
// Three subjects over several nights, at heart rates from 60 to 86 bpm.
const Good good[] = {{"s01/night1.flac", "s01", "night1", 1, 0.8},  {"s01/night2.flac", "s01", "night2", 2, 0.9},
                     {"s01/night3.flac", "s01", "night3", 3, 0.95},  {"s02/night1.flac", "s02", "night1", 4, 0.7},
                     {"s02/night2.flac", "s02", "night2", 5, 0.75}, {"s03/night1.flac", "s03", "night1", 6, 1.0}};

class Batch : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir;
    const fs::path data = dir() / "data";
    fs::create_directories(data / "s01");
    fs::create_directories(data / "s02");
    fs::create_directories(data / "s03");
    for (const auto& g : good) synth(data / g.file, g.seed, g.tc_s, 2.0);
    // Cut short: half of a good file's bytes, with its sidecar (so its channels keep their names).
    const std::string whole = read_text(data / "s01/night1.flac");
    write_text(data / "s02/night3.flac", whole.substr(0, whole.size() / 2));
    fs::copy_file(data / "s01/night1.flac.json", data / "s02/night3.flac.json");
    write_text(data / "s03/notes.csv", "this is,not,a recording\nbut the notes,of,a night\n");
    std::string manifest = "file,subject,session,mass_kg\n";
    for (const auto& g : good) manifest += std::string(g.file) + "," + g.subject + "," + g.session + ",\n";
    manifest += "s02/night3.flac,s02,night3,\ns03/night2.flac,s03,night2,\ns03/notes.csv,s03,night3,81\n";
    write_text(data / "manifest.csv", manifest);
  }
  static void TearDownTestSuite() { delete dir_; }
  static const fs::path& dir() { return dir_->path(); }
  static fs::path manifest() { return dir() / "data" / "manifest.csv"; }

  // One study of the manifest; cached per set of options (the tests compare runs of it).
  static const fs::path& study(const std::vector<std::string>& options) {
    std::string key;
    for (const auto& o : options) key += o + " ";
    auto& path = studies_[key];
    if (path.empty()) {
      path = dir() / ("study" + std::to_string(studies_.size()));
      std::vector<std::string> args{"batch", manifest().string(), "--out", path.string(), "--epoch-s", "30"};
      args.insert(args.end(), options.begin(), options.end());
      const auto run = run_bcg(args);
      EXPECT_EQ(run.exit_code, 0) << run.err;
      EXPECT_NE(run.out.find("6 ok, 3 failed"), std::string::npos) << run.out;
    }
    return path;
  }

 private:
  static inline ScratchDir* dir_ = nullptr;
  static inline std::map<std::string, fs::path> studies_;
};

TEST_F(Batch, NineRecordingsGiveNineRowsSixOkAndThreeFailedWithTheirReasons) {
  const fs::path& s = study({"--threads", "2"});
  const auto recordings = parse_csv(exported(s, "recordings"));
  ASSERT_EQ(recordings.size(), 9u);
  for (std::size_t i = 0; i < 6; ++i) {
    SCOPED_TRACE(good[i].file);
    const Row& r = recordings[i];
    EXPECT_EQ(r.at("file"), good[i].file);
    EXPECT_EQ(r.at("manifest_row"), std::to_string(i));
    EXPECT_EQ(r.at("subject"), good[i].subject);
    EXPECT_EQ(r.at("session"), good[i].session);
    EXPECT_EQ(r.at("status"), "ok");
    EXPECT_EQ(r.at("reason"), "");
    EXPECT_EQ(r.at("sha256").size(), 64u);
    EXPECT_EQ(r.at("mass_kg"), "78");  // the synthetic recordings' own (their sidecar)
    EXPECT_NEAR(std::stod(r.at("duration_s")), 120.0, 0.5);
    const double truth = true_heart_rate(dir() / "data" / good[i].file);
    EXPECT_NEAR(std::stod(r.at("heart_rate_bpm")), truth, 1.0) << "true " << truth;
    EXPECT_GT(std::stoi(r.at("beats_kept")), 0.7 * std::stod(r.at("duration_s")) / good[i].tc_s);
    EXPECT_EQ("bcg " + r.at("software_version") + "\n", run_bcg({"--version"}).out);
  }
  EXPECT_EQ(recordings[6].at("status"), "failed");
  EXPECT_NE(recordings[6].at("reason").find("cut short"), std::string::npos) << recordings[6].at("reason");
  EXPECT_EQ(recordings[6].at("sha256").size(), 64u);  // it could be read, not processed
  EXPECT_EQ(recordings[7].at("status"), "failed");
  EXPECT_NE(recordings[7].at("reason").find("no such file"), std::string::npos) << recordings[7].at("reason");
  EXPECT_EQ(recordings[7].at("sha256"), "");
  EXPECT_EQ(recordings[8].at("status"), "failed");
  EXPECT_EQ(recordings[8].at("mass_kg"), "81");
  EXPECT_NE(recordings[8].at("reason").find("notes.csv"), std::string::npos) << recordings[8].at("reason");
  // The reason is the message bcg process prints for the same file.
  for (std::size_t i = 6; i < 9; ++i) {
    const auto process = run_bcg({"process", (dir() / "data" / recordings[i].at("file")).string(), "--out",
                                  (dir() / "process-failed").string()});
    EXPECT_EQ(process.exit_code, 1);
    EXPECT_EQ("bcg: " + recordings[i].at("reason") + "\n", process.err);
  }

  // Epochs: the whole recording (-1) and four 30 s windows per ok recording; none for failed ones.
  const auto epochs = parse_csv(exported(s, "epochs"));
  ASSERT_EQ(epochs.size(), 6u * 5);
  for (std::size_t i = 0; i < 6; ++i) {
    SCOPED_TRACE(good[i].file);
    const double truth = true_heart_rate(dir() / "data" / good[i].file);
    for (int e = -1; e < 4; ++e) {
      const Row& row = epochs[i * 5 + std::size_t(e + 1)];
      EXPECT_EQ(row.at("file"), good[i].file);
      EXPECT_EQ(row.at("epoch"), std::to_string(e));
      if (e >= 0) {
        EXPECT_DOUBLE_EQ(std::stod(row.at("start_s")), 30.0 * e);
      }
      EXPECT_NEAR(std::stod(row.at("heart_rate_bpm")), truth, 2.5);
      EXPECT_GT(std::stod(row.at("J_amp")), std::stod(row.at("K_amp")));
      EXPECT_DOUBLE_EQ(std::stod(row.at("JK_amp")), std::stod(row.at("J_amp")) - std::stod(row.at("K_amp")));
    }
  }
  // Templates: one per epoch row, each the template bcg process writes for the same recording.
  EXPECT_EQ(count_in(s / "study.sqlite", "SELECT COUNT(*) FROM templates"), 6u * 5);
  const fs::path processed = dir() / "processed";
  ASSERT_EQ(run_bcg({"process", (dir() / "data" / good[2].file).string(), "--epoch-s", "30", "--out",
                     processed.string()}).exit_code, 0);
  std::vector<Row> expected = parse_csv(read_text(processed / "template.csv"));
  std::vector<Row> stored;
  for (const auto& row : parse_csv(exported(s, "templates")))
    if (row.at("file") == good[2].file && row.at("epoch") == "-1") stored.push_back(row);
  ASSERT_EQ(stored.size(), expected.size());
  for (std::size_t k = 0; k < stored.size(); ++k) {
    EXPECT_DOUBLE_EQ(std::stod(stored[k].at("t_s")), std::stod(expected[k].at("t_s")));
    EXPECT_DOUBLE_EQ(std::stod(stored[k].at("acc")), std::stod(expected[k].at("acc_m_s2")));
    EXPECT_DOUBLE_EQ(std::stod(stored[k].at("disp")), std::stod(expected[k].at("disp_m")));
  }
  // Beats: every detected beat of the ok recordings, as beats.csv has them.
  const auto beats = parse_csv(exported(s, "beats"));
  std::size_t of_third = 0;
  for (const auto& b : beats) of_third += b.at("file") == good[2].file;
  EXPECT_EQ(of_third, parse_csv(read_text(processed / "beats.csv")).size());
}

TEST_F(Batch, WaveFeaturesAreTheOnesBcgReportFindsForTheSameTemplate) {
  const fs::path& s = study({"--threads", "2"});
  const fs::path report = dir() / "report";
  const auto run = run_bcg({"report", (dir() / "data" / good[0].file).string(), "--out", report.string()});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto waves = nlohmann::json::parse(read_text(report / "comparison.json"))["waves"]["measured"];
  Row whole;
  for (const auto& row : parse_csv(exported(s, "epochs")))
    if (row.at("file") == good[0].file && row.at("epoch") == "-1") {
      whole = row;
    }
  ASSERT_FALSE(whole.empty());
  const double dyne_per_unit = 78.0 * 1000 * 100;  // f_A = M a: g x cm/s^2
  const double j_s = std::stod(whole.at("J_t_s"));
  for (const char* w : {"J", "K", "L", "M"}) {
    SCOPED_TRACE(w);
    ASSERT_TRUE(waves[w].is_object());
    // comparison.json gives each wave's time from J.
    EXPECT_NEAR(1000 * (std::stod(whole.at(std::string(w) + "_t_s")) - j_s), waves[w]["t_ms"].get<double>(), 1e-6);
    EXPECT_NEAR(dyne_per_unit * std::stod(whole.at(std::string(w) + "_amp")), waves[w]["amplitude"].get<double>(),
                1e-6 * std::abs(waves[w]["amplitude"].get<double>()));
  }
}

TEST_F(Batch, ResumingAFinishedStudyRedoesNothing) {
  const fs::path& s = study({"--threads", "2"});
  const std::string before = all_rows(s);
  const auto run = run_bcg({"batch", manifest().string(), "--out", s.string(), "--epoch-s", "30", "--resume"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("6 ok, 3 failed (0 processed now, 9 already in the study)"), std::string::npos) << run.out;
  EXPECT_EQ(all_rows(s), before);
  // Other settings are another processing: every recording again, the rows replaced.
  const fs::path copy = dir() / "resume-other-settings";
  fs::create_directories(copy);
  fs::copy_file(s / "study.sqlite", copy / "study.sqlite");
  const auto other = run_bcg({"batch", manifest().string(), "--out", copy.string(), "--epoch-s", "60", "--resume"});
  ASSERT_EQ(other.exit_code, 0) << other.err;
  EXPECT_NE(other.out.find("(9 processed now, 9 of them again as their file or settings changed, 0 already"),
            std::string::npos)
      << other.out;
  EXPECT_EQ(count_in(copy / "study.sqlite", "SELECT COUNT(*) FROM epochs"), 6u * 3);
}

TEST_F(Batch, ThreadsMpiRanksAndMergedShardsGiveTheSameRows) {
  const std::string one = all_rows(study({"--threads", "1"}));
  EXPECT_EQ(all_rows(study({"--threads", "2"})), one);

  // Two shards, as two tasks of a job array, then merged.
  const fs::path sharded = dir() / "sharded";
  for (const char* shard : {"1/2", "0/2"}) {
    const auto run = run_bcg({"batch", manifest().string(), "--out", sharded.string(), "--epoch-s", "30", "--shard",
                              shard, "--threads", "1"});
    ASSERT_EQ(run.exit_code, 0) << run.err;
  }
  EXPECT_TRUE(fs::exists(sharded / "shards" / "0.sqlite"));
  EXPECT_TRUE(fs::exists(sharded / "shards" / "1.sqlite"));
  EXPECT_FALSE(fs::exists(sharded / "study.sqlite"));
  EXPECT_EQ(count_in(sharded / "shards" / "0.sqlite", "SELECT COUNT(*) FROM recordings"), 5u);  // rows 0, 2, 4, 6, 8
  const auto merge = run_bcg({"batch", "merge", sharded.string()});
  ASSERT_EQ(merge.exit_code, 0) << merge.err;
  EXPECT_NE(merge.out.find("2 shards merged; 6 ok, 3 failed"), std::string::npos) << merge.out;
  EXPECT_EQ(all_rows(sharded), one);
  // Merging again changes nothing.
  ASSERT_EQ(run_bcg({"batch", "merge", sharded.string()}).exit_code, 0);
  EXPECT_EQ(all_rows(sharded), one);
  // A shard of another schema version: refused, the study left as it was.
  const std::string merged = read_text(sharded / "study.sqlite");
  fs::copy_file(sharded / "shards" / "1.sqlite", dir() / "shard-1.sqlite");
  execute(sharded / "shards" / "1.sqlite", "UPDATE schema_version SET version = 2");
  const auto refused = run_bcg({"batch", "merge", sharded.string()});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("1.sqlite: found a study of schema version 2"), std::string::npos) << refused.err;
  EXPECT_EQ(read_text(sharded / "study.sqlite"), merged);
  EXPECT_FALSE(fs::exists(sharded / ".study.sqlite.merging"));
  fs::copy_file(dir() / "shard-1.sqlite", sharded / "shards" / "1.sqlite", fs::copy_options::overwrite_existing);

  const auto mpirun = on_path("mpirun");
  if (!mpirun) GTEST_SKIP() << "mpirun is not on PATH (Debian openmpi-bin): the MPI part skipped";
  if (run_bcg({"sensitivity", "--help"}).out.find("built with MPI") == std::string::npos)
    GTEST_SKIP() << "this bcg was built without MPI: the MPI part skipped";
  const fs::path ranks = dir() / "ranks";
  const std::string suppressions = std::string(BCG_SOURCE_DIR) + "/tests/lsan-openmpi.supp";
  const auto ran = run_program({*mpirun, "--oversubscribe", "--allow-run-as-root", "-x",
                                "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:fast_unwind_on_malloc=0", "-x",
                                "LSAN_OPTIONS=suppressions=" + suppressions, "-np", "2", BCG_EXECUTABLE, "batch",
                                manifest().string(), "--out", ranks.string(), "--epoch-s", "30", "--threads", "1"});
  ASSERT_EQ(ran.exit_code, 0) << ran.out << ran.err;
  EXPECT_NE(ran.out.find("6 ok, 3 failed"), std::string::npos) << ran.out << ran.err;
  EXPECT_EQ(all_rows(ranks), one);
}

TEST_F(Batch, AStudyStoppedBySigtermThenResumedHoldsTheRowsOfAnUninterruptedOne) {
  // A longer study: twenty copies of the good recordings, one at a time, so that the signal lands mid-way.
  const fs::path data = dir() / "data";
  for (int copy = 0; copy < 4; ++copy) {
    const fs::path folder = data / ("copy" + std::to_string(copy));
    fs::create_directories(folder / "s01"), fs::create_directories(folder / "s02"), fs::create_directories(folder / "s03");
    for (const auto& g : good)
      if (!fs::exists(folder / g.file)) {
        fs::copy_file(data / g.file, folder / g.file);
        fs::copy_file(data / (std::string(g.file) + ".json"), folder / (std::string(g.file) + ".json"));
      }
  }
  std::string manifest_text = "file,subject,session\n";
  for (int copy = 0; copy < 4; ++copy)
    for (const auto& g : good)
      manifest_text += "copy" + std::to_string(copy) + "/" + g.file + "," + g.subject + "," + g.session + "\n";
  write_text(data / "long.csv", manifest_text);
  const std::vector<std::string> base{BCG_EXECUTABLE, "batch", (data / "long.csv").string(), "--epoch-s", "30",
                                      "--threads", "1", "--out"};

  const fs::path whole = dir() / "long-whole";
  auto args = base;
  args.push_back(whole.string());
  const auto uninterrupted = run_program(args);
  ASSERT_EQ(uninterrupted.exit_code, 0) << uninterrupted.err;

  const fs::path cut = dir() / "long-cut";
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    std::vector<std::string> storage = base;
    storage.push_back(cut.string());
    for (auto& a : storage) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1), ::dup2(null, 2);
    ::execv(BCG_EXECUTABLE, argv.data());
    ::_exit(127);
  }
  ASSERT_GT(pid, 0);
  // Wait until a few recordings are in, then stop it as a scheduler would.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (count_in(cut / "study.sqlite", "SELECT COUNT(*) FROM recordings") < 3 &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 143) << "the study finished before the signal: make it longer";
  const std::size_t kept = count_in(cut / "study.sqlite", "SELECT COUNT(*) FROM recordings");
  EXPECT_GE(kept, 3u);
  EXPECT_LT(kept, 24u);
  // Whole recordings only: every ok recording has its epochs and templates.
  EXPECT_EQ(count_in(cut / "study.sqlite", "SELECT COUNT(*) FROM templates"), 5 * kept);

  args = base;
  args.push_back(cut.string());
  args.push_back("--resume");
  const auto resumed = run_program(args);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.out.find("(" + std::to_string(24 - kept) + " processed now"), std::string::npos) << resumed.out;
  EXPECT_EQ(all_rows(cut), all_rows(whole));
}

TEST_F(Batch, CompareFitAndReportsGiveWhatBcgReportAndBcgFitGiveForEachRecording) {
  if (bcg::built_with_address_sanitizer) GTEST_SKIP() << "fits are too slow under AddressSanitizer";
  const fs::path data = dir() / "data";
  // One recording with its mass, one whose sidecar gives none.
  auto sidecar = nlohmann::json::parse(read_text(data / "s02/night1.flac.json"));
  sidecar.erase("mass_kg");
  fs::create_directories(data / "nomass");
  fs::copy_file(data / "s02/night1.flac", data / "nomass/night1.flac", fs::copy_options::overwrite_existing);
  write_text(data / "nomass/night1.flac.json", sidecar.dump());
  write_text(data / "model.csv", "file,subject,session\ns01/night1.flac,s01,night1\nnomass/night1.flac,s04,night1\n");
  const fs::path s = dir() / "model-study";
  const auto run = run_bcg({"batch", (data / "model.csv").string(), "--out", s.string(), "--compare", "--fit", "qL",
                            "--reports"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("1 ok, 1 failed"), std::string::npos) << run.out;
  const auto recordings = parse_csv(exported(s, "recordings"));
  ASSERT_EQ(recordings.size(), 2u);
  EXPECT_NE(recordings[1].at("reason").find("no subject mass"), std::string::npos) << recordings[1].at("reason");

  const fs::path report = dir() / "model-report";
  ASSERT_EQ(run_bcg({"report", (data / "s01/night1.flac").string(), "--out", report.string()}).exit_code, 0);
  const auto comparison = nlohmann::json::parse(read_text(report / "comparison.json"));
  const auto compared = parse_csv(exported(s, "comparisons"));
  ASSERT_EQ(compared.size(), 1u);
  EXPECT_EQ(compared[0].at("by_shape"), "0");
  EXPECT_NEAR(1000 * std::stod(compared[0].at("shift_s")), comparison["shift_ms"].get<double>(), 1e-9);
  for (const char* signal : {"fA", "fV", "fD"})
    for (const char* metric : {"correlation", "rmse", "amplitude_ratio"})
      EXPECT_NEAR(std::stod(compared[0].at(std::string(signal) + "_" + metric)),
                  comparison[signal][metric].get<double>(), 1e-9 * std::abs(comparison[signal][metric].get<double>()))
          << signal << " " << metric;

  const fs::path fitted = dir() / "model-fit";
  const auto fit_run = run_bcg({"fit", (data / "s01/night1.flac").string(), "--params", "qL", "--out", fitted.string()});
  ASSERT_EQ(fit_run.exit_code, 0) << fit_run.err;
  const auto fit = nlohmann::json::parse(read_text(fitted / "fit.json"));
  const auto fits = parse_csv(exported(s, "fits"));
  ASSERT_EQ(fits.size(), 1u);
  EXPECT_EQ(fits[0].at("parameter"), "qL");
  EXPECT_NEAR(std::stod(fits[0].at("value")), fit["parameters"]["qL"]["value"].get<double>(), 1e-6);
  EXPECT_EQ(fits[0].at("converged"), fit["converged"].get<bool>() ? "1" : "0");

  // Its own report, linked from the cohort page; none for the failed one.
  EXPECT_TRUE(fs::exists(s / "reports" / "s01__night1.flac" / "report.html"));
  EXPECT_TRUE(fs::exists(s / "reports" / "s01__night1.flac" / "comparison.json"));
  EXPECT_FALSE(fs::exists(s / "reports" / "nomass__night1.flac"));
  const std::string page = read_text(s / "report.html");
  EXPECT_NE(page.find("href=\"reports/s01__night1.flac/report.html\""), std::string::npos);
}

// The bundled recordings, each with its own settings in its row, give what
// bcg process gives with the same settings as options.
TEST(BatchReal, EachRowsSettingsReachItsRecordingAsBcgProcessOptionsDo) {
  const fs::path samples = fs::path(BCG_SOURCE_DIR) / "samples";
  ScratchDir dir;
  write_text(dir / "manifest.csv",
             "file,subject,session,acc,ref,ref_kind,ref_file,time_unit\n" +
                 (samples / "dorsoventral-left-1.mat").string() + ",pvdf,1,bcg,ecg,ecg,,\n" +
                 (samples / "senssmarttech/10_18-12-33_acc.csv").string() + ",sst,1,az,carotid_880nm,pulse," +
                 (samples / "senssmarttech/10_18-12-33_ppg.csv").string() + ",ms\n" +
                 (samples / "synthetic-10min.flac").string() + ",synth,1,,,,,\n");
  const auto run = run_bcg({"batch", (dir / "manifest.csv").string(), "--out", (dir / "study").string(),
                            "--resample-irregular"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("3 ok, 0 failed"), std::string::npos) << run.out;
  const auto rows = parse_csv(exported(dir / "study", "recordings"));
  ASSERT_EQ(rows.size(), 3u);
  const std::vector<std::vector<std::string>> options = {
      {"--acc", "bcg", "--ref", "ecg", "--ref-kind", "ecg"},
      {"--acc", "az", "--ref", "carotid_880nm", "--ref-kind", "pulse", "--time-unit", "ms", "--ref-file",
       (samples / "senssmarttech/10_18-12-33_ppg.csv").string(), "--resample-irregular"},
      {}};
  for (std::size_t i = 0; i < 3; ++i) {
    SCOPED_TRACE(rows[i].at("file"));
    std::vector<std::string> args{"process", rows[i].at("file"), "--out", (dir / ("p" + std::to_string(i))).string()};
    args.insert(args.end(), options[i].begin(), options[i].end());
    const auto p = run_bcg(args);
    ASSERT_EQ(p.exit_code, 0) << p.err;
    const auto summary = nlohmann::json::parse(read_text(dir / ("p" + std::to_string(i)) / "summary.json"));
    EXPECT_EQ(rows[i].at("status"), "ok");
    EXPECT_EQ(rows[i].at("sha256"), summary["input"]["sha256"].get<std::string>());
    EXPECT_EQ(std::stoul(rows[i].at("beats_detected")), summary["beats"]["detected"].get<std::size_t>());
    EXPECT_EQ(std::stoul(rows[i].at("beats_kept")), summary["beats"]["kept"].get<std::size_t>());
    EXPECT_DOUBLE_EQ(std::stod(rows[i].at("heart_rate_bpm")), summary["heart_rate_bpm"].get<double>());
    EXPECT_EQ(rows[i].at("reference_kind"), summary["reference"]["kind"].get<std::string>());
  }
  EXPECT_NE(rows[1].at("ref_sha256"), "");
}

struct Refusal {
  const char* name;
  std::string manifest;
  int exit_code;
  const char* message;
};

TEST_F(Batch, BadManifestsAreRefusedWithOneMessageAndNothingWritten) {
  const std::vector<Refusal> cases = {
      {"no file column", "subject,session\ns01,n1\n", 1, "no column 'file'"},
      {"duplicate rows", "file,subject\ns01/night1.flac,a\ns01/./night1.flac,b\n", 1,
       "line 3: found the recording 's01/./night1.flac' again (first at line 2)"},
      {"unknown column", "file,subjct\ns01/night1.flac,a\n", 1, "an unknown column 'subjct'"},
      {"short row", "file,subject,session\ns01/night1.flac,a\n", 1, "line 2: found 2 cells; expected 3"},
      {"bad mass", "file,mass_kg\ns01/night1.flac,heavy\n", 1, "column mass_kg: found 'heavy'"},
      {"bad reference kind", "file,ref_kind\ns01/night1.flac,ppg\n", 1, "column ref_kind: found 'ppg'"},
      {"empty channel name", "file,channels\ns01/night1.flac,\"a,,b\"\n", 1, "line 2: found --channels 'a,,b': an empty name"},
      {"empty", "", 1, "an empty manifest"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path m = dir() / "data" / "bad.csv";
    write_text(m, c.manifest);
    const fs::path out = dir() / "refused";
    const auto run = run_bcg({"batch", m.string(), "--out", out.string()});
    EXPECT_EQ(run.exit_code, c.exit_code) << run.err;
    EXPECT_NE(run.err.find(c.message), std::string::npos) << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_FALSE(fs::exists(out));
  }
  const auto missing = run_bcg({"batch", (dir() / "data" / "absent.csv").string(), "--out", (dir() / "refused").string()});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_FALSE(fs::exists(dir() / "refused"));
}

TEST_F(Batch, StudiesThatCannotRunAreRefusedAndLeftAsTheyWere) {
  const fs::path& s = study({"--threads", "2"});
  const std::string before = read_text(s / "study.sqlite");
  // A study already there, without --resume.
  auto run = run_bcg({"batch", manifest().string(), "--out", s.string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("a study already there"), std::string::npos) << run.err;
  EXPECT_EQ(read_text(s / "study.sqlite"), before);

  // A study of another schema version.
  const fs::path other = dir() / "other-version";
  fs::create_directories(other);
  fs::copy_file(s / "study.sqlite", other / "study.sqlite");
  execute(other / "study.sqlite", "UPDATE schema_version SET version = 99");
  const std::string tampered = read_text(other / "study.sqlite");
  run = run_bcg({"batch", manifest().string(), "--out", other.string(), "--resume"});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("found a study of schema version 99; expected schema version 1"), std::string::npos) << run.err;
  EXPECT_EQ(read_text(other / "study.sqlite"), tampered);
  EXPECT_EQ(run_bcg({"export", other.string(), "--table", "recordings"}).exit_code, 1);

  // Not a database at all.
  const fs::path junk = dir() / "junk-study";
  fs::create_directories(junk);
  write_text(junk / "study.sqlite", "not a database, just text that is long enough to be read as a header......");
  run = run_bcg({"batch", manifest().string(), "--out", junk.string(), "--resume"});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;

  // A folder that cannot be made: a file where its parent should be.
  write_text(dir() / "a-file", "x");
  run = run_bcg({"batch", manifest().string(), "--out", (dir() / "a-file" / "study").string()});
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("a folder that cannot be made"), std::string::npos) << run.err;

  // Usage errors: exit 2, nothing made.
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"batch", manifest().string(), "--out", (dir() / "u").string(), "--shard", "2/2"},
           {"batch", manifest().string(), "--out", (dir() / "u").string(), "--shard", "x"},
           {"batch", manifest().string()},
           {"batch", manifest().string(), "--out", (dir() / "u").string(), "--set", "dsp.no_such_key=1"},
           {"batch", manifest().string(), "--out", (dir() / "u").string(), "--fit", "qL,nope"},
           {"export", s.string(), "--table", "nope"}}) {
    run = run_bcg(args);
    EXPECT_EQ(run.exit_code, 2) << args.back() << ": " << run.err;
    EXPECT_FALSE(fs::exists(dir() / "u"));
  }
}

TEST_F(Batch, ExportWritesEachTableAsCsvAndTheSchemaIsPrinted) {
  const fs::path& s = study({"--threads", "2"});
  const fs::path csv = dir() / "recordings.csv";
  ASSERT_EQ(run_bcg({"export", s.string(), "--table", "recordings", "--csv", csv.string()}).exit_code, 0);
  EXPECT_EQ(read_text(csv), exported(s, "recordings"));
  EXPECT_EQ(exported(s / "study.sqlite", "recordings"), exported(s, "recordings"));
  const auto schema = run_bcg({"batch", "--schema"});
  ASSERT_EQ(schema.exit_code, 0);
  for (const char* table : {"recordings", "beats", "epochs", "templates", "comparisons", "fits", "schema_version"})
    EXPECT_NE(schema.out.find(std::string("CREATE TABLE ") + table + " ("), std::string::npos) << table;
  // The printed schema makes the same tables as a study has.
  const fs::path fresh = dir() / "from-schema.sqlite";
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(fresh.c_str(), &db), SQLITE_OK);
  EXPECT_EQ(sqlite3_exec(db, schema.out.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);
  EXPECT_EQ(count_in(fresh, "SELECT COUNT(*) FROM sqlite_schema WHERE type = 'table'"),
            count_in(s / "study.sqlite", "SELECT COUNT(*) FROM sqlite_schema WHERE type = 'table'"));
}

}  // namespace
