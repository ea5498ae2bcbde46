// One recording of a study, from its manifest row to its rows in the study
// database: the settings it is processed with, the key that says whether it
// was processed already, and the processing itself.
//
//   auto jobs = recording_jobs(manifest, settings);     // refuses a row whose settings cannot run
//   ModelCycles cycles;                                  // the model's cycle, simulated once
//   RecordingRows rows = process_recording(jobs[i], settings, cycles);  // a failed row, never a throw
#pragma once

#include <cstddef>
#include <filesystem>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "bcg/acquisition.hpp"
#include "bcg/dsp.hpp"
#include "comparison.hpp"
#include "dsp_config.hpp"
#include "manifest.hpp"
#include "study_db.hpp"

namespace bcg::tools {

/// The study's options, the same for every recording.
struct BatchSettings {
  std::string config_file;         ///< --config: a [dsp] table
  std::vector<std::string> sets;   ///< --set dsp.KEY=VALUE
  std::optional<double> epoch_s;   ///< --epoch-s
  bool resample_irregular = false; ///< --resample-irregular
  bool compare = false;            ///< --compare: the comparisons table
  std::string fit_params;          ///< --fit NAME,...: the fits table; empty: none
  std::filesystem::path reports_dir;  ///< --reports: each recording's report.html under it; empty: none
  std::string command_line;        ///< the study's, for the reports' provenance

  /// What of these enters every recording's key besides its [dsp] table.
  std::string key_text() const;
};

/// A manifest row with everything it is processed with.
struct RecordingJob {
  std::size_t manifest_row = 0;
  ManifestRow row;
  dsp::PipelineConfig config;
  DspSettings dsp_settings;
  acquisition::ReadOptions read;
  std::string config_text;     ///< recordings.config
  std::string config_sha256;
};

/// The jobs of every row, with the study's settings and the row's own
/// columns. Refuses the study's settings as a usage Error (--set, --config),
/// and a row's as a data Error naming its line.
std::vector<RecordingJob> recording_jobs(const Manifest& manifest, const BatchSettings& settings);

/// The job's key as its files are now (their bytes hashed; an absent file has none).
ProcessingKey current_key(const RecordingJob& job);

/// The built-in model's band-limited cycle for a template of `cycle_s`
/// seconds and band, simulated once and shared by every thread: the cycle
/// the wave features are aligned to, and --compare's.
class ModelCycles {
 public:
  const SimulatedSide& get(const dsp::BandpassConfig& band, double cycle_s);

 private:
  std::mutex mutex_;
  std::map<std::string, std::shared_future<SimulatedSide>> cycles_;
};

/// Where a recording's own report goes under STUDY/reports/: its manifest
/// name with each folder's slash (and any "..") made part of one folder name.
std::filesystem::path recording_report_dir(const std::filesystem::path& reports_dir, const std::string& file);

/// Reads and processes the recording into its rows in every table. A
/// recording that cannot be read or processed is a row of status `failed`
/// with the reason `bcg process` would print; nothing about it throws.
/// With settings.reports_dir, its report folder is written there too (as
/// `bcg report` writes it); a report that cannot be made fails the recording.
RecordingRows process_recording(const RecordingJob& job, const BatchSettings& settings, ModelCycles& cycles);

}  // namespace bcg::tools
