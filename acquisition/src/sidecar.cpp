// The JSON sidecar beside a recording (FILE.json for FILE, e.g.
// "night.flac.json"): it names the channels of a file that cannot name them
// itself (a WAV or FLAC file), gives their units, and maps the stored values
// to physical ones:
//
//   {"channels": [{"name": "acc_y", "unit": "V", "scale": 4.0, "offset": 0.0}, ...],
//    "mass_kg": 78, "sensitivity_mV_per_g": 1000, "source": "...", ...}
//
// value = stored x scale + offset (an integer-PCM file stores [-1, 1), so
// scale is the full scale in `unit`). "channels" is required, one entry per
// channel in file order; in an entry "name" is required, "unit" (default: as
// read), "scale" (1) and "offset" (0) are optional. "mass_kg" and
// "sensitivity_mV_per_g" fill the metadata; every other top-level string,
// number or boolean is kept in metadata.other as "sidecar.KEY".
#include <cmath>
#include <system_error>

#include <nlohmann/json.hpp>

#include "readers.hpp"

namespace bcg::acquisition::detail {
namespace {

using nlohmann::json;

std::string describe(const json& value) {
  switch (value.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "a boolean " + value.dump();
    case json::value_t::string: return "a string " + value.dump();
    case json::value_t::array: return "an array";
    case json::value_t::object: return "an object";
    default: return "the number " + value.dump();
  }
}

// 1-based line and column of a byte offset, for a JSON syntax error.
std::string line_and_column(std::string_view text, std::size_t byte) {
  std::size_t line = 1, column = 1;
  for (std::size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') ++line, column = 1;
    else ++column;
  }
  return std::to_string(line) + ":" + std::to_string(column);
}

double finite_number(const json& entry, const char* key, double fallback, const std::string& where_key,
                     const char* meaning) {
  const auto found = entry.find(key);
  if (found == entry.end()) return fallback;
  if (!found->is_number() || !std::isfinite(found->get<double>()))
    fail_data(where_key, describe(*found), std::string("a finite number (") + meaning + ")");
  return found->get<double>();
}

void apply(Recording& recording, const json& root, const std::string& file, const ReadOptions& options) {
  if (!root.is_object()) fail_data(file, describe(root) + " at the top level", "a JSON object with \"channels\"");
  const auto channels = root.find("channels");
  if (channels == root.end()) fail_data(file + ": channels", "no \"channels\" key", "an array naming each channel");
  if (!channels->is_array())
    fail_data(file + ": channels", describe(*channels), "an array naming each channel");
  if (channels->size() != recording.channels.size())
    fail_data(file + ": channels",
              std::to_string(channels->size()) + " entries for a recording of " +
                  std::to_string(recording.channels.size()) + " channels",
              "one entry per channel, in file order");

  for (std::size_t c = 0; c < recording.channels.size(); ++c) {
    const json& entry = (*channels)[c];
    const std::string at = file + ": channels[" + std::to_string(c) + "]";
    if (!entry.is_object()) fail_data(at, describe(entry), "an object {\"name\", \"unit\", \"scale\", \"offset\"}");
    const auto name = entry.find("name");
    if (name == entry.end() || !name->is_string() || name->get<std::string>().empty())
      fail_data(at + ".name", name == entry.end() ? "no \"name\"" : describe(*name), "the channel's name, a string");
    const auto unit = entry.find("unit");
    if (unit != entry.end() && !unit->is_string())
      fail_data(at + ".unit", describe(*unit), "a unit such as \"V\", a string");
    const double scale = finite_number(entry, "scale", 1.0, at + ".scale", "physical units per stored unit");
    const double offset = finite_number(entry, "offset", 0.0, at + ".offset", "physical value at a stored 0");
    if (scale == 0) fail_data(at + ".scale", "0", "a non-zero scale");

    Channel& channel = recording.channels[c];
    if (options.channel_names.empty()) {  // names given with --channels win
      channel.aliases.clear();
      name_channel(channel, name->get<std::string>());
    }
    if (unit != entry.end()) channel.unit = unit->get<std::string>();
    if (scale != 1.0 || offset != 0.0) {
      for (double& v : channel.samples) v = v * scale + offset;
      auto map = [&](std::optional<double>& bound) {
        if (bound) bound = *bound * scale + offset;
      };
      map(channel.range_min);
      map(channel.range_max);
      if (scale < 0) std::swap(channel.range_min, channel.range_max);
    }
  }

  const double mass = finite_number(root, "mass_kg", NAN, file + ": mass_kg", "the subject's mass in kg");
  if (!std::isnan(mass)) {
    if (!(mass > 0)) fail_data(file + ": mass_kg", std::to_string(mass), "a positive mass in kg");
    recording.metadata.subject_mass_kg = mass;
  }
  const double sensitivity =
      finite_number(root, "sensitivity_mV_per_g", NAN, file + ": sensitivity_mV_per_g", "mV per g");
  if (!std::isnan(sensitivity)) {
    if (!(sensitivity > 0))
      fail_data(file + ": sensitivity_mV_per_g", std::to_string(sensitivity), "a positive sensitivity in mV/g");
    recording.metadata.sensitivity_mV_per_g = sensitivity;
  }
  for (const auto& [key, value] : root.items()) {
    if (key == "channels" || key == "mass_kg" || key == "sensitivity_mV_per_g") continue;
    if (value.is_string()) recording.metadata.other["sidecar." + key] = value.get<std::string>();
    else if (value.is_primitive() && !value.is_null()) recording.metadata.other["sidecar." + key] = value.dump();
  }
  recording.metadata.other["sidecar"] = file;
}

}  // namespace

std::filesystem::path sidecar_path(const std::filesystem::path& recording) {
  std::filesystem::path sidecar = recording;
  sidecar += ".json";
  return sidecar;
}

void apply_sidecar(Recording& recording, const std::filesystem::path& path, const ReadOptions& options) {
  const auto sidecar = sidecar_path(path);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(sidecar, ec)) return;
  const FileBytes bytes = load_file(sidecar);
  const std::string_view text = bytes.view();
  const std::string file = sidecar.string();
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    // e.what() repeats the position; the byte offset is enough to locate it.
    std::string message = e.what();
    if (const auto colon = message.rfind(": "); colon != std::string::npos) message = message.substr(colon + 2);
    fail_data(file + ":" + line_and_column(text, e.byte > 0 ? e.byte - 1 : 0), "malformed JSON (" + message + ")",
              "a JSON sidecar {\"channels\": [{\"name\", \"unit\", \"scale\", \"offset\"}, ...]}");
  } catch (const json::exception& e) {  // such as a number beyond double's range (1e3008)
    std::string message = e.what();
    if (const auto bracket = message.find("] "); bracket != std::string::npos) message = message.substr(bracket + 2);
    fail_data(file, "JSON it cannot hold (" + message + ")",
              "a JSON sidecar with numbers a double can hold {\"channels\": [{\"name\", \"unit\", \"scale\", \"offset\"}, ...]}");
  }
  apply(recording, root, file, options);
}

}  // namespace bcg::acquisition::detail
