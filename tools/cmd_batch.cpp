// bcg batch MANIFEST.csv --out STUDY: every recording of a manifest into one
// SQLite study (STUDY/study.sqlite), one transaction per recording, so a
// study that is stopped holds whole recordings only and --resume finishes
// it. Threads run recordings side by side; MPI ranks share them (rank 0
// alone writes); a Slurm job array writes one shard each (--shard I/N) and
// `bcg batch merge STUDY` joins them. STUDY/report.html shows the cohort.
#include <algorithm>
#include <charconv>
#include <cstdio>
#include <memory>
#include <optional>
#include <set>

#include "batch_run.hpp"
#include "bcg/error.hpp"
#include "cohort_page.hpp"
#include "commands.hpp"
#include "distributed.hpp"
#include "fit_outputs.hpp"
#include "interrupt.hpp"
#include "manifest.hpp"
#include "model_options.hpp"
#include "parallel.hpp"
#include "study.hpp"
#include "study_db.hpp"

namespace bcg::tools {
namespace {
namespace fs = std::filesystem;

struct BatchArgs {
  std::string manifest, out, shard;
  int threads = 0;
  bool resume = false, schema = false, reports = false;
  BatchSettings settings;  // what every recording is processed with
  std::string merge_study;
};

struct Shard {
  std::size_t index = 0, count = 1;
  bool given = false;
};

Shard parse_shard(const std::string& text) {
  Shard shard;
  if (text.empty()) return shard;
  const auto slash = text.find('/');
  auto whole = [](std::string_view part, std::size_t& value) {
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), value);
    return ec == std::errc() && end == part.data() + part.size() && !part.empty();
  };
  if (slash == std::string::npos || !whole(std::string_view(text).substr(0, slash), shard.index) ||
      !whole(std::string_view(text).substr(slash + 1), shard.count) || shard.count == 0 || shard.index >= shard.count)
    fail_usage("--shard " + text, "'" + text + "'",
               "I/N with 0 <= I < N (in a Slurm array: $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT, --array=0-(N-1))");
  shard.given = true;
  return shard;
}

// The folders a new study makes, removed again if it cannot start.
class NewFolders {
 public:
  void make(const fs::path& dir) {
    std::vector<fs::path> missing;
    for (fs::path d = dir; !d.empty() && !fs::exists(d); d = d.parent_path()) {
      missing.push_back(d);
      if (d == d.parent_path()) break;
    }
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec && !fs::is_directory(dir))
      fail_data(dir.string(), "a folder that cannot be made (" + ec.message() + ")", "a writable place for the study");
    made_.insert(made_.end(), missing.begin(), missing.end());
  }
  void keep() { made_.clear(); }
  ~NewFolders() {
    std::error_code ec;
    for (const auto& d : made_) fs::remove(d, ec);  // deepest first; only if still empty
  }

 private:
  std::vector<fs::path> made_;
};

struct Tally {
  std::size_t ok = 0, failed = 0;
};

// The study's recordings of these files (all of them when empty), by status.
Tally tally(const StudyDatabase& db, const std::set<std::string>* files) {
  Tally t;
  const StudyTable& recordings = *study_table("recordings");
  std::size_t file_at = 0, status_at = 0;
  for (std::size_t c = 0; c < recordings.columns.size(); ++c) {
    if (std::string(recordings.columns[c].name) == "file") file_at = c;
    if (std::string(recordings.columns[c].name) == "status") status_at = c;
  }
  db.each_row(recordings, [&](const std::vector<Value>& row) {
    if (files && !files->count(std::get<std::string>(row[file_at]))) return;
    (std::get<std::string>(row[status_at]) == "ok" ? t.ok : t.failed)++;
  });
  return t;
}

void run_batch(const BatchArgs& args) {
  if (args.schema) {
    std::fputs(study_schema_sql().c_str(), stdout);
    return;
  }
  if (args.manifest.empty())
    fail_usage("bcg batch", "no manifest", "bcg batch MANIFEST.csv --out STUDY (or bcg batch merge STUDY)");
  if (args.out.empty()) fail_usage("bcg batch", "no --out", "--out STUDY, the study's folder");
  const Shard shard = parse_shard(args.shard);
  if (args.threads < 0) fail_usage("--threads", std::to_string(args.threads), "0 (every core) or more");
  if (!args.settings.fit_params.empty()) {  // a usage error now, not one per recording
    const compare::FitConfig fit = fit_config("--fit", args.settings.fit_params, {}, 8, 60, 1);
    const ModelOptions model;
    const model::Parameters defaults = model.parameters(model.circuit());
    for (const auto& p : fit.parameters)
      if (!defaults.find(p.name))
        fail_usage("--fit", "unknown parameter '" + p.name + "'", "parameters of the circuit (bcg parameters)");
  }
  BatchSettings settings = args.settings;
  if (args.reports) settings.reports_dir = fs::path(args.out) / "reports";
  settings.command_line = command_line();
  const fs::path study_dir = args.out;
  const fs::path db_path = shard.given ? study_dir / "shards" / (std::to_string(shard.index) + ".sqlite")
                                       : study_dir / "study.sqlite";

  Ranks ranks(false);
  std::string manifest_text;
  std::optional<StudyDatabase> db;
  std::vector<std::size_t> pending;
  std::set<std::string> files;  // this run's share of the manifest
  std::size_t already = 0, changed = 0;
  if (ranks.rank() == 0) {
    try {
      manifest_text = read_text_file(args.manifest);
      const Manifest manifest = parse_manifest(manifest_text, args.manifest);
      const auto jobs = recording_jobs(manifest, settings);
      NewFolders folders;
      if (fs::exists(db_path)) {
        if (!args.resume)
          fail_data(db_path.string(), "a study already there",
                    "a new --out folder, or --resume to finish this study");
        db.emplace(StudyDatabase::open(db_path));
      } else {
        folders.make(db_path.parent_path());
        db.emplace(StudyDatabase::create(db_path));
      }
      run_uninterrupted([&] {
        db->set_info("manifest", fs::absolute(args.manifest).lexically_normal().string());
        db->set_info("manifest_sha256", manifest.sha256);
        db->set_info("recordings", std::to_string(manifest.rows.size()));
        db->set_info("software_version", BCG_VERSION);
        if (shard.given) db->set_info("shard", args.shard);
      });
      folders.keep();
      // A recording the study holds is done if its files hash as they did: a
      // night's gigabytes are hashed on every thread at once.
      const auto done = db->keys();
      std::vector<std::optional<ProcessingKey>> now(jobs.size());
      parallel_for(jobs.size(), worker_count(args.threads), [&](std::size_t i) {
        if (i % shard.count == shard.index && done.count(jobs[i].row.file)) now[i] = current_key(jobs[i]);
      });
      for (std::size_t i = 0; i < jobs.size(); ++i) {
        if (i % shard.count != shard.index) continue;
        files.insert(jobs[i].row.file);
        const auto it = done.find(jobs[i].row.file);
        if (it != done.end() && it->second == now[i]) ++already;
        else pending.push_back(i), changed += it != done.end();
      }
    } catch (const Error& e) {
      ranks.agree(e.exit_code());
      throw;
    }
    ranks.agree(0);
  } else {
    ranks.agree(0);
  }
  manifest_text = ranks.share(manifest_text);
  const auto jobs = recording_jobs(parse_manifest(manifest_text, args.manifest), settings);

  set_interrupt_message("bcg: interrupted; " + db_path.string() +
                        " keeps every recording it finished, whole (run the same command with --resume to finish it)");
  ModelCycles cycles;
  std::optional<Progress> progress;
  if (ranks.rank() == 0) progress.emplace("batch", pending.size());
  ranks.run(
      pending, worker_count(args.threads),
      [&](std::size_t i) {
        RunResult r;
        r.ok = true;
        r.payload = pack_rows(process_recording(jobs[i], settings, cycles));
        return r;
      },
      [&](std::size_t, const RunResult& r) {
        const RecordingRows rows = unpack_rows(r.payload);
        run_uninterrupted([&] { db->write(rows); });
        progress->step();
      });
  if (ranks.rank() != 0) return;
  progress.reset();
  const Tally t = tally(*db, &files);
  if (!shard.given) write_cohort_page(study_dir, *db);
  std::printf("%s: %zu ok, %zu failed (%zu processed now", db_path.c_str(), t.ok, t.failed, pending.size());
  if (changed) std::printf(", %zu of them again as their file or settings changed", changed);
  std::printf(", %zu already in the study)\n", already);
}

// bcg batch merge STUDY: the shards into STUDY/study.sqlite, built beside it
// and renamed over it, so the study is the old one or the merged one.
void run_merge(const std::string& study) {
  const fs::path dir = study;
  const fs::path target = dir / "study.sqlite";
  std::vector<std::pair<std::size_t, fs::path>> shards;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir / "shards", ec)) {
    const std::string stem = entry.path().stem().string();
    std::size_t index = 0;
    const auto [end, parse] = std::from_chars(stem.data(), stem.data() + stem.size(), index);
    if (entry.path().extension() == ".sqlite" && parse == std::errc() && end == stem.data() + stem.size())
      shards.emplace_back(index, entry.path());
  }
  if (shards.empty())
    fail_data((dir / "shards").string(), "no shard (N.sqlite)", "the shards bcg batch --shard I/N wrote");
  std::sort(shards.begin(), shards.end());
  const fs::path staging = dir / ".study.sqlite.merging";
  fs::remove(staging, ec);
  remove_on_interrupt(staging);
  struct Cleanup {
    fs::path path;
    ~Cleanup() {
      std::error_code ec;
      fs::remove(path, ec);
      fs::remove(path.string() + "-journal", ec);
    }
  } cleanup{staging};
  std::optional<StudyDatabase> db;
  if (fs::exists(target)) {
    (void)StudyDatabase::open(target, false);  // refuses another schema version before copying
    fs::copy_file(target, staging, ec);
    if (ec) fail_data(staging.string(), "a file that cannot be written (" + ec.message() + ")", "a writable study folder");
    db.emplace(StudyDatabase::open(staging));
  } else {
    db.emplace(StudyDatabase::create(staging));
  }
  std::map<std::string, ProcessingKey> merged;
  std::size_t expected = 0;
  for (const auto& [index, path] : shards) {
    db->merge(path, merged);
    const StudyDatabase shard = StudyDatabase::open(path, false);
    for (const char* key : {"manifest", "manifest_sha256", "recordings", "software_version"})
      if (auto value = shard.info(key)) db->set_info(key, *value);
    std::size_t rows = 0;
    if (const auto text = shard.info("recordings"); text && std::from_chars(text->data(), text->data() + text->size(), rows).ec == std::errc())
      expected = std::max(expected, rows);
  }
  const Tally t = tally(*db, nullptr);
  db.reset();
  finish_uninterrupted(staging, [&] { fs::rename(staging, target); });
  const StudyDatabase study_db = StudyDatabase::open(target, false);
  write_cohort_page(dir, study_db);
  std::printf("%s: %zu shards merged; %zu ok, %zu failed", target.c_str(), shards.size(), t.ok, t.failed);
  if (expected > t.ok + t.failed) std::printf("; %zu recordings of the manifest in no shard yet", expected - t.ok - t.failed);
  std::printf("\n");
}

void add_batch_command(CLI::App& root) {
  auto args = std::make_shared<BatchArgs>();
  auto* cmd = root.add_subcommand(
      "batch", "Process every recording of a manifest into one SQLite study (STUDY/study.sqlite, STUDY/report.html)");
  cmd->add_option("manifest", args->manifest,
                  "CSV, one row per recording: file (relative to the manifest), and optionally subject, session, "
                  "mass_kg, acc, ref, ref_kind, ref_file, channels, time_unit, fs");
  cmd->add_option("--out", args->out, "The study's folder");
  cmd->add_option("--threads", args->threads, "Recordings processed at once (0: every core)")->capture_default_str();
  cmd->add_flag("--resume", args->resume,
                "Continue the study in --out: recordings whose file and settings are unchanged are not processed again");
  cmd->add_option("--shard", args->shard,
                  "I/N: only the manifest's rows I, I+N, I+2N, ... into STUDY/shards/I.sqlite (a Slurm array task); "
                  "`bcg batch merge STUDY` joins them");
  cmd->add_option("--config", args->settings.config_file, "TOML file with a [dsp] table (keys as --set)");
  cmd->add_option("--epoch-s", args->settings.epoch_s, "Also one template per window of this many seconds");
  cmd->add_option("--set", args->settings.sets, "dsp.KEY=VALUE for every recording");
  cmd->add_flag("--resample-irregular", args->settings.resample_irregular,
                "Interpolate an irregular time column onto a regular grid instead of refusing the recording");
  cmd->add_flag("--compare", args->settings.compare, "Also compare each template with the built-in model (table comparisons)");
  cmd->add_option("--fit", args->settings.fit_params, "Also fit these model parameters to each template, e.g. qL,ELS,ELD (table fits)");
  cmd->add_flag("--reports", args->reports, "Also each recording's report.html under STUDY/reports/, linked from the cohort page");
  cmd->add_flag("--schema", args->schema, "Print the study database's schema (SQL, every column explained) and exit");
  cmd->callback([args, cmd] {
    if (cmd->got_subcommand("merge")) return;
    prepare_threads_for_reading();
    run_batch(*args);
  });
  auto* merge = cmd->add_subcommand("merge", "Join the shards of STUDY (STUDY/shards/*.sqlite) into STUDY/study.sqlite");
  merge->add_option("study", args->merge_study, "The study's folder")->required();
  merge->callback([args] { run_merge(args->merge_study); });
}

}  // namespace

BCG_COMMAND(85, "batch", add_batch_command);

}  // namespace bcg::tools
