// What `bcg process` and `bcg report` share: the pipeline's options (config
// file, --acc, --ref, --ref-kind, --epoch-s, --set) and the files a processed
// recording leaves: template.csv, beats.csv, summary.json, config.toml, epochs/.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bcg/dsp.hpp"
#include "commands.hpp"
#include "dsp_config.hpp"

namespace bcg::tools {

struct PipelineOptions {
  std::string config_file, acc, ref, ref_kind;
  std::optional<double> epoch_s;
  std::vector<std::string> sets;

  /// with_set false leaves --set to the caller (bcg report routes it).
  void add_to(CLI::App& command, bool with_set = true);
  /// Defaults, then --config, then each --set, then the flags. `settings`
  /// keeps what the config cannot (the peaks file) for writing it back.
  dsp::PipelineConfig pipeline_config(DspSettings& settings) const;
};

/// Writes the outputs of `bcg process` for `result` into `dir`; the input's
/// checksum is the recording's (read with ReadOptions::checksum).
void write_process_outputs(const std::filesystem::path& dir, const std::filesystem::path& input,
                           const acquisition::Recording& recording, const dsp::TemplateResult& result,
                           const dsp::PipelineConfig& config, const DspSettings& settings);

}  // namespace bcg::tools
