// bcg filter RECORDING --channel NAME --out FILE.csv: one channel band-passed
// exactly as `bcg process` does (scipy's butter + sosfiltfilt), in the
// channel's own unit, for checking against other tools.
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include "bcg/dsp/filter.hpp"
#include "commands.hpp"
#include "dsp_config.hpp"

namespace bcg::tools {
namespace {

struct FilterArgs {
  std::string file, channel, config_file, out;
  RecordingOptions recording;
  std::vector<std::string> sets;
  bool force = false;
};

void run_filter(const FilterArgs& args) {
  prepare_threads_for_reading();
  namespace fs = std::filesystem;
  dsp::PipelineConfig config;
  DspSettings settings;
  if (!args.config_file.empty()) settings.load_file(args.config_file, config);
  for (const auto& assignment : args.sets) settings.apply_set(assignment, config);
  const fs::path out = args.out;
  std::error_code ec;
  if (fs::exists(out, ec)) {
    if (fs::equivalent(out, args.file, ec)) fail_usage("--out " + args.out, "the input file", "a new file");
    if (!args.force) fail_usage("--out " + args.out, "a file that already exists", "a new file, or --force");
  }
  const auto recording = acquisition::read(args.file, args.recording.read_options());
  const auto& channel = recording.channel(args.channel);
  if (!(channel.rate_hz > 0)) fail_data(args.file, "channel '" + channel.name + "' without a rate", "a sample rate (--fs)");
  const auto y = dsp::bandpass(channel.samples, channel.rate_hz, config.bandpass);

  // Written beside the target and renamed: the file appears whole or not at all.
  fs::path partial = out;
  partial += ".partial-" + std::to_string(::getpid());
  {
    std::ofstream file(partial, std::ios::binary);
    if (!file) fail_data(partial.string(), "a file that cannot be created", "a writable place for the output");
    file << "t_s," << channel.name << '\n';
    // Shortest round-trip text: full double precision.
    char line[80];
    for (std::size_t i = 0; i < y.size(); ++i) {
      char* end = std::to_chars(line, line + 32, double(i) / channel.rate_hz).ptr;
      *end++ = ',';
      end = std::to_chars(end, line + 78, y[i]).ptr;
      *end++ = '\n';
      file.write(line, end - line);
    }
    if (!file) {
      fs::remove(partial, ec);
      fail_data(partial.string(), "a write error", "room to write the filtered channel");
    }
  }
  fs::rename(partial, out, ec);
  if (ec) {
    fs::remove(partial, ec);
    fail_data(out.string(), "a file that cannot be written", "a writable place for the output");
  }
}

void add_filter_command(CLI::App& root) {
  auto args = std::make_shared<FilterArgs>();
  auto* cmd = root.add_subcommand("filter", "One channel band-passed as bcg process does, as CSV (t_s,<name>)");
  cmd->add_option("file", args->file, "Recording")->required();
  args->recording.add_to(*cmd);
  cmd->add_option("--channel", args->channel, "Channel to filter (name, alias or 1-based index)")->required();
  cmd->add_option("--config", args->config_file, "TOML file with a [dsp] table");
  cmd->add_option("--set", args->sets, "dsp.KEY=VALUE: low_hz, high_hz, filter_order, zero_phase");
  cmd->add_option("--out", args->out, "Output CSV file")->required();
  cmd->add_flag("--force", args->force, "Replace an existing output file");
  cmd->callback([args] { run_filter(*args); });
}

}  // namespace

BCG_COMMAND(25, "filter", add_filter_command);

}  // namespace bcg::tools
