#include "cohort_page.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>

#include "batch_run.hpp"
#include "bcg/compare/cohort_report.hpp"
#include "commands.hpp"
#include "study.hpp"

namespace bcg::tools {
namespace {
namespace fs = std::filesystem;

// A table's rows as name -> value maps (the study is small next to its recordings).
std::vector<std::map<std::string, Value>> rows_of(const StudyDatabase& db, const char* name) {
  const StudyTable& table = *study_table(name);
  std::vector<std::map<std::string, Value>> rows;
  db.each_row(table, [&](const std::vector<Value>& values) {
    std::map<std::string, Value> row;
    for (std::size_t c = 0; c < values.size(); ++c) row[table.columns[c].name] = values[c];
    rows.push_back(std::move(row));
  });
  return rows;
}

std::string text_of(const std::map<std::string, Value>& row, const char* name) {
  const auto* t = std::get_if<std::string>(&row.at(name));
  return t ? *t : std::string();
}

double number_of(const std::map<std::string, Value>& row, const char* name) {
  const Value& v = row.at(name);
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* i = std::get_if<std::int64_t>(&v)) return double(*i);
  return NAN;
}

// A path as a relative URL: each byte outside the unreserved set percent-encoded.
std::string url_path(const fs::path& relative) {
  std::string out;
  for (unsigned char c : relative.generic_string()) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' || c == '/') {
      out += char(c);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof hex, "%%%02X", c);
      out += hex;
    }
  }
  return out;
}

}  // namespace

void write_cohort_page(const fs::path& dir, const StudyDatabase& db) {
  compare::CohortReport report;
  report.title = "Study " + fs::absolute(dir).lexically_normal().filename().string();
  report.program_version = BCG_VERSION;
  report.command_line = command_line();
  struct Who {
    std::string subject, session;
  };
  std::map<std::string, Who> who;
  std::string unit;
  for (const auto& row : rows_of(db, "recordings")) {
    compare::CohortReport::Recording r;
    r.file = text_of(row, "file");
    r.subject = text_of(row, "subject");
    r.session = text_of(row, "session");
    r.status = text_of(row, "status");
    r.reason = text_of(row, "reason");
    r.duration_s = number_of(row, "duration_s");
    r.heart_rate_bpm = number_of(row, "heart_rate_bpm");
    const double detected = number_of(row, "beats_detected"), kept = number_of(row, "beats_kept");
    r.beats_detected = std::isfinite(detected) ? std::size_t(detected) : 0;
    r.beats_kept = std::isfinite(kept) ? std::size_t(kept) : 0;
    const fs::path own = recording_report_dir(dir / "reports", r.file) / "report.html";
    std::error_code ec;
    if (r.status == "ok" && fs::exists(own, ec)) r.report_link = url_path(own.lexically_relative(dir));
    if (r.status == "ok" && unit.empty()) unit = text_of(row, "unit");
    who[r.file] = {r.subject, r.session};
    report.recordings.push_back(std::move(r));
  }
  if (!unit.empty()) report.unit = unit;
  static const char* const waves[6][2] = {{"I_t_s", "I_amp"}, {"J_t_s", "J_amp"}, {"K_t_s", "K_amp"},
                                          {"L_t_s", "L_amp"}, {"M_t_s", "M_amp"}, {"N_t_s", "N_amp"}};
  for (const auto& row : rows_of(db, "epochs")) {
    compare::CohortReport::Features f;
    f.file = text_of(row, "file");
    f.subject = who[f.file].subject;
    f.session = who[f.file].session;
    f.epoch = int(number_of(row, "epoch"));
    f.start_s = number_of(row, "start_s");
    f.end_s = number_of(row, "end_s");
    const double kept = number_of(row, "beats_kept");
    f.beats_kept = std::isfinite(kept) ? std::size_t(kept) : 0;
    f.heart_rate_bpm = number_of(row, "heart_rate_bpm");
    for (std::size_t w = 0; w < 6; ++w)
      f.wave_t_s[w] = number_of(row, waves[w][0]), f.wave_amplitude[w] = number_of(row, waves[w][1]);
    f.jk_amplitude = number_of(row, "JK_amp");
    report.features.push_back(std::move(f));
  }
  const StudyTable& templates = *study_table("templates");
  db.each_row(templates, [&](const std::vector<Value>& row) {
    // file, epoch, dt_s, samples, waveforms, acc, ...: the whole recording's only.
    if (std::get<std::int64_t>(row[1]) != -1) return;
    compare::CohortReport::Template t;
    t.file = std::get<std::string>(row[0]);
    t.subject = who[t.file].subject;
    t.session = who[t.file].session;
    t.dt_s = std::get<double>(row[2]);
    t.acc = std::get<std::vector<double>>(row[5]);
    report.templates.push_back(std::move(t));
  });
  write_whole(dir / "report.html", compare::cohort_report_html(report));
}

}  // namespace bcg::tools
