#include "manifest.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <iterator>
#include <map>

#include "bcg/acquisition.hpp"
#include "bcg/error.hpp"

namespace bcg::tools {
namespace {

struct RawRow {
  std::size_t line = 0;
  std::vector<std::string> cells;
};

std::string trimmed(std::string_view cell) {
  const auto first = cell.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  return std::string(cell.substr(first, cell.find_last_not_of(" \t") - first + 1));
}

std::string at_line(const std::filesystem::path& path, std::size_t line) {
  return path.string() + " line " + std::to_string(line);
}

// RFC 4180 records: quoted cells may hold separators, doubled quotes and
// line breaks. `line` counts physical lines, so messages point where an editor does.
std::vector<RawRow> records(std::string_view text, char separator, const std::filesystem::path& path) {
  std::vector<RawRow> rows;
  RawRow row;
  std::string cell;
  bool quoted = false, was_quoted = false, any = false;
  std::size_t line = 1;
  row.line = 1;
  auto end_cell = [&] {
    row.cells.push_back(was_quoted ? cell : trimmed(cell));
    cell.clear();
    was_quoted = false;
  };
  auto end_row = [&] {
    end_cell();
    const bool blank = row.cells.size() == 1 && row.cells[0].empty() && !any;
    if (!blank) rows.push_back(std::move(row));
    row = RawRow{};
    any = false;
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') cell += '"', ++i;
        else quoted = false;
      } else {
        if (c == '\n') ++line;
        cell += c;
      }
      continue;
    }
    if (c == '"') {
      if (!trimmed(cell).empty() || was_quoted)
        fail_data(at_line(path, line), "a quote inside an unquoted cell", "a cell quoted from its start (\"...\")");
      cell.clear();
      quoted = was_quoted = any = true;
    } else if (c == separator) {
      end_cell();
      any = true;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      end_row();
      row.line = ++line;
    } else if (c == '\0') {
      fail_data(at_line(path, line), "a NUL byte", "a text file (CSV)");
    } else {
      if (was_quoted && c != ' ' && c != '\t')
        fail_data(at_line(path, line), "text after a quoted cell's closing quote", "a separator or the end of the line");
      if (!was_quoted) cell += c;
      any = any || (c != ' ' && c != '\t');
    }
  }
  if (quoted) fail_data(at_line(path, row.line), "a quote left open at the end of the file", "a closing quote");
  end_row();
  return rows;
}

double number_in(const std::string& cell, const std::string& where, const char* expected) {
  double value = 0;
  const char* end = cell.data() + cell.size();
  const auto [stop, ec] = std::from_chars(cell.data(), end, value);
  if (ec != std::errc() || stop != end || !std::isfinite(value)) fail_data(where, "'" + cell + "'", expected);
  return value;
}

}  // namespace

Manifest parse_manifest(std::string_view text, const std::filesystem::path& path) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  const auto header_end = text.find_first_of("\r\n");
  const std::string_view header = text.substr(0, header_end);
  char separator = ',';
  if (const auto at = header.find_first_of(",\t;"); at != std::string_view::npos) separator = header[at];
  const std::vector<RawRow> rows = records(text, separator, path);
  if (rows.empty()) fail_data(path.string(), "an empty manifest", "a header row naming the columns (file,subject,...)");

  const RawRow& names = rows.front();
  std::map<std::string, std::size_t> column;
  for (std::size_t c = 0; c < names.cells.size(); ++c) {
    const std::string& name = names.cells[c];
    const auto known = std::find_if(std::begin(manifest_columns), std::end(manifest_columns),
                                    [&](const char* k) { return name == k; });
    std::string all;
    for (const char* k : manifest_columns) all += (all.empty() ? "" : ", ") + std::string(k);
    if (known == std::end(manifest_columns))
      fail_data(at_line(path, names.line) + ", column " + std::to_string(c + 1),
                name.empty() ? "a column without a name" : "an unknown column '" + name + "'", "the columns " + all);
    if (!column.emplace(name, c).second)
      fail_data(at_line(path, names.line), "the column '" + name + "' twice", "each column once");
  }
  if (!column.count("file"))
    fail_data(at_line(path, names.line), "no column 'file'",
              "a header row with a 'file' column (each recording's path, relative to the manifest's folder)");

  Manifest manifest;
  manifest.path = path;
  manifest.sha256 = acquisition::text_sha256(text);
  const std::filesystem::path folder = path.parent_path();
  std::map<std::filesystem::path, std::size_t> seen;  // normalised path -> line
  for (std::size_t r = 1; r < rows.size(); ++r) {
    const RawRow& raw = rows[r];
    const std::string where = at_line(path, raw.line);
    if (raw.cells.size() != names.cells.size())
      fail_data(where, std::to_string(raw.cells.size()) + " cells",
                std::to_string(names.cells.size()) + ", one per column of the header");
    auto cell = [&](const char* name) -> const std::string& {
      static const std::string none;
      const auto it = column.find(name);
      return it == column.end() ? none : raw.cells[it->second];
    };
    auto in_column = [&](const char* name) { return where + ", column " + name; };
    ManifestRow row;
    row.line = raw.line;
    row.file = cell("file");
    if (row.file.empty()) fail_data(in_column("file"), "an empty cell", "the recording's path");
    row.path = (folder / row.file).lexically_normal();
    if (const auto [it, fresh] = seen.emplace(row.path, raw.line); !fresh)
      fail_data(where, "the recording '" + row.file + "' again (first at line " + std::to_string(it->second) + ")",
                "each recording once");
    row.subject = cell("subject");
    row.session = cell("session");
    if (const auto& mass = cell("mass_kg"); !mass.empty()) {
      row.mass_kg = number_in(mass, in_column("mass_kg"), "a body mass in kg, 20 to 300");
      if (*row.mass_kg < 20 || *row.mass_kg > 300)
        fail_data(in_column("mass_kg"), "'" + mass + "'", "a body mass in kg, 20 to 300");
    }
    row.acc = cell("acc");
    row.ref = cell("ref");
    row.ref_kind = cell("ref_kind");
    if (!row.ref_kind.empty() && row.ref_kind != "pulse" && row.ref_kind != "ecg" && row.ref_kind != "peaks" &&
        row.ref_kind != "none")
      fail_data(in_column("ref_kind"), "'" + row.ref_kind + "'", "pulse, ecg, peaks or none (empty: pulse)");
    row.ref_file = cell("ref_file");
    if (!row.ref_file.empty()) row.ref_path = (folder / row.ref_file).lexically_normal();
    row.channels = cell("channels");
    row.time_unit = cell("time_unit");
    if (!row.time_unit.empty() && row.time_unit != "s" && row.time_unit != "ms")
      fail_data(in_column("time_unit"), "'" + row.time_unit + "'", "s or ms (empty: as the file says)");
    if (const auto& fs = cell("fs"); !fs.empty()) {
      row.fs_hz = number_in(fs, in_column("fs"), "a sample rate in Hz");
      if (!(*row.fs_hz > 0)) fail_data(in_column("fs"), "'" + fs + "'", "a positive sample rate in Hz");
    }
    manifest.rows.push_back(std::move(row));
  }
  if (manifest.rows.empty())
    fail_data(path.string(), "a header and no recordings", "one row per recording after the header");
  return manifest;
}

}  // namespace bcg::tools
