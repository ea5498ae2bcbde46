// A study's manifest: one row per recording, as a lab keeps it in a
// spreadsheet (CSV, a header row first).
//
//   file,subject,session,mass_kg
//   nights/s01_n1.flac,s01,night1,81.5
//
// `file` is required and relative to the manifest's folder; the other
// columns are optional, and an empty cell means `bcg process`'s default.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace bcg::tools {

/// Every column a manifest may have, `file` first.
inline constexpr const char* manifest_columns[] = {"file",    "subject", "session",  "mass_kg",  "acc",      "ref",
                                                    "ref_kind", "ref_file", "channels", "time_unit", "fs"};

struct ManifestRow {
  std::size_t line = 0;         ///< 1-based line of the manifest where the row starts
  std::string file;             ///< as written: the recording's name in the study
  std::filesystem::path path;   ///< `file` from the manifest's folder
  std::string subject, session;
  std::optional<double> mass_kg;
  std::string acc, ref, ref_kind;
  std::string ref_file;               ///< as written; empty: none
  std::filesystem::path ref_path;     ///< `ref_file` from the manifest's folder
  std::string channels, time_unit;
  std::optional<double> fs_hz;
};

struct Manifest {
  std::filesystem::path path;
  std::string sha256;           ///< of its bytes
  std::vector<ManifestRow> rows;
};

/// The manifest in `text`, read from `path` (whose folder the files are
/// relative to, and which messages name). Refuses, as a data Error naming
/// the line: no `file` column, an unknown or repeated column, a row with
/// more or fewer cells than the header, an empty `file`, the same file
/// twice, a quote left open, and cells that are not what their column holds
/// (mass_kg 20-300, fs a positive rate, ref_kind pulse/ecg/peaks/none,
/// time_unit s/ms). Cells are trimmed of spaces; blank lines are skipped; a
/// UTF-8 byte-order mark and CRLF line ends are accepted; the separator is
/// the header's first comma, tab or semicolon.
Manifest parse_manifest(std::string_view text, const std::filesystem::path& path);

}  // namespace bcg::tools
