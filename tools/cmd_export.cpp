// bcg export STUDY --table NAME [--csv FILE]: one table of a study as CSV,
// for spreadsheets and for users who do not speak SQL. The templates' BLOBs
// come out as one row per sample (file, epoch, t_s, acc, acc_sd, vel, disp).
#include <charconv>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "bcg/error.hpp"
#include "commands.hpp"
#include "study.hpp"
#include "study_db.hpp"

namespace bcg::tools {
namespace {
namespace fs = std::filesystem;

struct ExportArgs {
  std::string study, table, csv;
};

void append_cell(std::string& out, const Value& v) {
  if (const auto* i = std::get_if<std::int64_t>(&v)) {
    out += std::to_string(*i);
  } else if (const auto* d = std::get_if<double>(&v)) {
    char text[40];
    out.append(text, std::to_chars(text, text + sizeof text, *d).ptr);  // the shortest text that reads back exactly
  } else if (const auto* t = std::get_if<std::string>(&v)) {
    if (t->find_first_of(",\"\r\n") == std::string::npos) {
      out += *t;
    } else {
      out += '"';
      for (char c : *t) out += c == '"' ? std::string("\"\"") : std::string(1, c);
      out += '"';
    }
  }
}

void append_row(std::string& out, const std::vector<Value>& row) {
  for (std::size_t c = 0; c < row.size(); ++c) {
    if (c) out += ',';
    append_cell(out, row[c]);
  }
  out += '\n';
}

std::string table_csv(const StudyDatabase& db, const StudyTable& table) {
  std::string out;
  const bool templates = std::string(table.name) == "templates";
  std::vector<std::string> header;
  if (templates) header = {"file", "epoch", "t_s", "acc", "acc_sd", "vel", "disp"};
  else
    for (const auto& c : table.columns) header.emplace_back(c.name);
  for (std::size_t c = 0; c < header.size(); ++c) out += (c ? "," : "") + header[c];
  out += '\n';
  db.each_row(table, [&](const std::vector<Value>& row) {
    if (!templates) return append_row(out, row);
    // file, epoch, dt_s, samples, waveforms, acc, acc_sd, vel, disp
    const double dt = std::get<double>(row[2]);
    const auto& acc = std::get<std::vector<double>>(row[5]);
    const auto& sd = std::get<std::vector<double>>(row[6]);
    const auto& vel = std::get<std::vector<double>>(row[7]);
    const auto& disp = std::get<std::vector<double>>(row[8]);
    for (std::size_t i = 0; i < acc.size(); ++i)
      append_row(out, {row[0], row[1], double(i) * dt, acc[i], i < sd.size() ? Value(sd[i]) : Value(),
                       i < vel.size() ? Value(vel[i]) : Value(), i < disp.size() ? Value(disp[i]) : Value()});
  });
  return out;
}

void run_export(const ExportArgs& args) {
  const StudyTable* table = study_table(args.table);
  if (!table) {
    std::string names;
    for (const auto& t : study_tables()) names += (names.empty() ? "" : ", ") + std::string(t.name);
    fail_usage("--table", "'" + args.table + "'", "one of the study's tables: " + names);
  }
  fs::path path = args.study;
  if (fs::is_directory(path)) path /= "study.sqlite";
  const StudyDatabase db = StudyDatabase::open(path, false);
  const std::string csv = table_csv(db, *table);
  if (args.csv.empty() || args.csv == "-") {
    if (std::fwrite(csv.data(), 1, csv.size(), stdout) != csv.size() || std::fflush(stdout) != 0)
      fail_data("stdout", "a write error", "room to write the table");
  } else {
    write_whole(args.csv, csv);
  }
}

void add_export_command(CLI::App& root) {
  auto args = std::make_shared<ExportArgs>();
  auto* cmd = root.add_subcommand("export", "One table of a study (bcg batch) as CSV");
  cmd->add_option("study", args->study, "The study's folder (or its study.sqlite)")->required();
  cmd->add_option("--table", args->table,
                  "recordings, beats, epochs, templates (one row per sample), comparisons, fits, study or schema_version")
      ->required();
  cmd->add_option("--csv", args->csv, "The CSV file to write (default: standard output)");
  cmd->callback([args] { run_export(*args); });
}

}  // namespace

BCG_COMMAND(87, "export", add_export_command);

}  // namespace bcg::tools
