#include <sstream>

#include "commands.hpp"

namespace bcg::tools {

void RecordingOptions::add_to(CLI::App& command) {
  command.add_option("--channels", channels,
                     "Comma-separated names for channels the file leaves unnamed (WAV, FLAC)");
  command.add_option("--fs", fs_hz, "Sample rate in Hz, for files that do not give one");
  command.add_option("--format", format, "Force a reader: csv, labchart-text, mat, sound, edf");
  command.add_option("--time-unit", time_unit, "Unit of a time column whose header names none (s or ms)")
      ->check(CLI::IsMember({"s", "ms"}));
  command.add_flag("--resample-irregular", resample_irregular,
                   "Interpolate an irregular time column onto a regular grid instead of refusing it");
}

acquisition::ReadOptions RecordingOptions::read_options() const {
  acquisition::ReadOptions options;
  options.fs_hz = fs_hz;
  options.format = format;
  options.time_unit = time_unit;
  options.resample_irregular = resample_irregular;
  std::stringstream list(channels);
  for (std::string name; std::getline(list, name, ',');) {
    if (name.empty()) fail_usage("--channels '" + channels + "'", "an empty name", "names separated by commas");
    options.channel_names.push_back(name);
  }
  return options;
}

}  // namespace bcg::tools
