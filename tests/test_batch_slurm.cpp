// samples/slurm/batch_array.sbatch run as a two-task job array on a one-node
// Slurm cluster (tests/slurm/local_cluster.sh, Debian's slurm-wlm and munge):
// its two shards, joined by `bcg batch merge`, are the study that one
// `bcg batch` run makes of the same manifest. Skipped where the cluster
// cannot start (the reason is in the skip message).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "support.hpp"

extern char** environ;

namespace {
namespace fs = std::filesystem;
using bcg::test::read_text;
using bcg::test::run_bcg;
using bcg::test::run_program;
using bcg::test::RunResult;
using bcg::test::ScratchDir;
using bcg::test::write_text;

const fs::path source_dir = BCG_SOURCE_DIR;
const fs::path cluster_script = source_dir / "tests" / "slurm" / "local_cluster.sh";
const fs::path array_script = source_dir / "samples" / "slurm" / "batch_array.sbatch";

// local_cluster.sh's "cannot start here" (automake's skip code).
constexpr int cannot_start = 77;
constexpr double script_timeout_s = 60;  // start and stop: the script's own waits add up to less
// The two tasks take seconds; sbatch --wait looks at the job at growing
// intervals, up to half a minute apart, so it may see the end that late.
constexpr double job_timeout_s = 90;

// This process's environment without what would point Slurm's commands at
// another cluster or change what sbatch asks for, plus `extra`.
std::vector<std::string> environment_for_slurm(const std::vector<std::string>& extra) {
  std::vector<std::string> environment;
  for (char** entry = environ; *entry; ++entry) {
    const std::string variable = *entry;
    bool slurms = false;
    for (const char* prefix : {"SLURM_", "SBATCH_", "SALLOC_", "SRUN_", "SQUEUE_", "SINFO_"})
      slurms = slurms || variable.rfind(prefix, 0) == 0;
    if (!slurms) environment.push_back(variable);
  }
  environment.insert(environment.end(), extra.begin(), extra.end());
  return environment;
}

std::string described(const RunResult& run) {
  return "exit code " + std::to_string(run.exit_code) + "\nstdout:\n" + run.out + "\nstderr:\n" + run.err;
}

// The cluster of local_cluster.sh in `dir`, stopped when the object goes,
// whatever the test did meanwhile.
class LocalSlurmCluster {
 public:
  explicit LocalSlurmCluster(fs::path dir) : dir_(std::move(dir)) {
    const auto began = std::chrono::steady_clock::now();
    // This process as the owner: a test killed for its time leaves no cluster behind.
    start_ = run_program({"bash", cluster_script.string(), "start", dir_.string(), std::to_string(::getpid())},
                         environment_for_slurm({}), script_timeout_s);
    start_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  }
  ~LocalSlurmCluster() {
    const auto stop = run_program({"bash", cluster_script.string(), "stop", dir_.string()}, environment_for_slurm({}),
                                  script_timeout_s);
    if (stop.exit_code != 0) ADD_FAILURE() << "local_cluster.sh stop: " << described(stop);
  }
  LocalSlurmCluster(const LocalSlurmCluster&) = delete;
  LocalSlurmCluster& operator=(const LocalSlurmCluster&) = delete;

  const RunResult& start() const { return start_; }
  double start_seconds() const { return start_seconds_; }
  std::string slurm_conf() const { return "SLURM_CONF=" + (dir_ / "slurm.conf").string(); }

 private:
  fs::path dir_;
  RunResult start_;
  double start_seconds_ = 0;
};

// Every table of a study, as `bcg export` writes it.
std::vector<std::pair<std::string, std::string>> tables_of(const fs::path& study) {
  std::vector<std::pair<std::string, std::string>> tables;
  for (const char* table : {"recordings", "beats", "epochs", "templates"}) {
    const auto exported = run_bcg({"export", study.string(), "--table", table});
    EXPECT_EQ(exported.exit_code, 0) << "bcg export " << study << " --table " << table << ": " << described(exported);
    tables.emplace_back(table, exported.out);
  }
  return tables;
}

std::size_t lines_of(const std::string& text) { return std::size_t(std::count(text.begin(), text.end(), '\n')); }

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST(BatchSlurm, TheArrayJobsMergedShardsAreTheStudyOfOneRun) {
  ScratchDir scratch;
  LocalSlurmCluster cluster(scratch / "cluster");
  if (cluster.start().exit_code == cannot_start) GTEST_SKIP() << cluster.start().err;
  ASSERT_EQ(cluster.start().exit_code, 0) << "local_cluster.sh start: " << described(cluster.start());
  std::cout << "the cluster came up in " << cluster.start_seconds() << " s\n";

  // Three recordings of one and two minutes, each of its own seed.
  const fs::path recordings = scratch / "recordings";
  fs::create_directories(recordings);
  const std::vector<std::pair<std::string, std::string>> made{{"a.flac", "1"}, {"b.flac", "2"}, {"c.flac", "1"}};
  std::string manifest_text = "file,subject\n";
  int seed = 21;
  for (const auto& [file, minutes] : made) {
    const auto synth = run_bcg({"synth", "--out", (recordings / file).string(), "--minutes", minutes, "--seed",
                                std::to_string(seed++)});
    ASSERT_EQ(synth.exit_code, 0) << described(synth);
    manifest_text += file + ",subject-" + file.substr(0, 1) + "\n";
  }
  const fs::path manifest = recordings / "manifest.csv";
  write_text(manifest, manifest_text);

  // The sample script as a lab would submit it, its array cut to two tasks of one core each.
  const fs::path sharded = scratch / "sharded";
  const auto began = std::chrono::steady_clock::now();
  const auto job = run_program({"sbatch", "--array=0-1", "--cpus-per-task=1", "--wait", "--export=ALL",
                                "--chdir=" + scratch.path().string(),
                                "--output=" + (scratch / "job-%A_%a.out").string(), array_script.string()},
                               environment_for_slurm({cluster.slurm_conf(), "MANIFEST=" + manifest.string(),
                                                      "STUDY=" + sharded.string(), "BCG=" + std::string(BCG_EXECUTABLE)}),
                               job_timeout_s);
  std::cout << "the job array took "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count() << " s\n";
  std::string job_output;
  for (const auto& entry : fs::directory_iterator(scratch.path()))
    if (entry.path().filename().string().rfind("job-", 0) == 0)
      job_output += "--- " + entry.path().filename().string() + ":\n" + read_text(entry.path());
  ASSERT_EQ(job.exit_code, 0) << "sbatch: " << described(job) << job_output;
  EXPECT_TRUE(fs::is_regular_file(sharded / "shards" / "0.sqlite")) << job_output;
  EXPECT_TRUE(fs::is_regular_file(sharded / "shards" / "1.sqlite")) << job_output;

  const auto merge = run_bcg({"batch", "merge", sharded.string()});
  ASSERT_EQ(merge.exit_code, 0) << "bcg batch merge: " << described(merge);

  const fs::path direct = scratch / "direct";
  const auto one_run = run_bcg({"batch", manifest.string(), "--out", direct.string(), "--threads", "2"});
  ASSERT_EQ(one_run.exit_code, 0) << "bcg batch: " << described(one_run);

  const auto expected = tables_of(direct);
  const auto merged = tables_of(sharded);
  // A row per recording, each ok: the equality below is not of two empty studies.
  EXPECT_EQ(occurrences(expected.at(0).second, ",ok,"), made.size()) << expected.at(0).second;
  EXPECT_GT(lines_of(expected.at(1).second), 1u + made.size()) << "beats:\n" << expected.at(1).second;
  for (std::size_t t = 0; t < expected.size(); ++t)
    EXPECT_EQ(merged.at(t).second, expected.at(t).second) << "table " << expected.at(t).first;
}
