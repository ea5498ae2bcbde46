// What the readers share: loading, locations, time columns, channel names.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

#include "readers.hpp"

namespace bcg::acquisition::detail {

std::string where(const std::filesystem::path& path, std::size_t line) {
  return line ? path.string() + ":" + std::to_string(line) : path.string();
}

std::string load_file(const std::filesystem::path& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status))
    fail_data(path.string(), "no such file", "a readable recording");
  if (std::filesystem::is_directory(status))
    fail_data(path.string(), "a directory", "a recording file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail_data(path.string(), "a file that cannot be opened for reading", "a readable recording");
  std::string bytes;
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  if (size > 0) {
    bytes.resize(std::size_t(size));
    in.seekg(0);
    in.read(bytes.data(), size);
    bytes.resize(std::size_t(in.gcount()));  // the file may have shrunk meanwhile
  } else {
    // Not seekable (a pipe): read to the end.
    in.clear();
    std::ostringstream all;
    all << in.rdbuf();
    bytes = all.str();
  }
  if (bytes.empty()) fail_data(path.string(), "an empty file", "a recording");
  return bytes;
}

double rate_from_times(const std::vector<double>& t, const std::filesystem::path& path,
                       std::size_t first_line) {
  if (t.size() < 2)
    fail_data(where(path, first_line), std::to_string(t.size()) + " time value(s)",
              "at least two samples to give the rate");
  std::vector<double> steps(t.size() - 1);
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    steps[i] = t[i + 1] - t[i];
    if (!(steps[i] > 0))
      fail_data(where(path, first_line + i + 1),
                "time " + std::to_string(t[i + 1]) + " s after " + std::to_string(t[i]) + " s",
                "times that increase");
  }
  std::vector<double> sorted = steps;
  auto mid = sorted.begin() + std::ptrdiff_t(sorted.size() / 2);
  std::nth_element(sorted.begin(), mid, sorted.end());
  const double step = *mid;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    if (std::abs(steps[i] - step) > 0.01 * step) {
      char found[160];
      std::snprintf(found, sizeof found, "a time step of %.9g s (from %.9g s to %.9g s)", steps[i],
                    t[i], t[i + 1]);
      char expected[160];
      std::snprintf(expected, sizeof expected,
                    "a regular sampling: every step within 1 %% of the median %.9g s", step);
      fail_data(where(path, first_line + i + 1), found, expected);
    }
  }
  // The mean step over the whole column is the better estimate once regular.
  return double(t.size() - 1) / (t.back() - t.front());
}

void name_channel(Channel& channel, std::string_view name) {
  channel.name = std::string(name);
  auto [base, unit] = split_unit_suffix(name);
  if (!unit.empty()) {
    if (channel.unit.empty()) channel.unit = unit;
    if (std::find(channel.aliases.begin(), channel.aliases.end(), base) == channel.aliases.end())
      channel.aliases.push_back(base);
  }
}

void check_recording(const Recording& recording) {
  const auto file = recording.source.string();
  if (recording.channels.empty()) fail_data(file, "no channels", "at least one signal channel");
  std::set<std::string> names;
  for (const auto& c : recording.channels) {
    if (c.samples.empty()) fail_data(file, "channel '" + c.name + "' with no samples", "samples");
    if (!(c.rate_hz > 0) || !std::isfinite(c.rate_hz))
      fail_data(file, "channel '" + c.name + "' with rate " + std::to_string(c.rate_hz) + " Hz",
                "a positive sample rate (give one with --fs)");
    if (!names.insert(c.name).second)
      fail_data(file, "two channels named '" + c.name + "'", "unique channel names");
  }
}

}  // namespace bcg::acquisition::detail
