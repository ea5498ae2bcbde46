// report.html of a study: the recordings table, then per subject its trends over sessions and its
// grand-average template; tables and inline SVG, no script, no network.
#include "bcg/compare/cohort_report.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>

#include "bcg/compare.hpp"
#include "bcg/compare/figures.hpp"
#include "bcg/error.hpp"
#include "html.hpp"

namespace bcg::compare {
namespace {

using Recording = CohortReport::Recording;
using Features = CohortReport::Features;
using Template = CohortReport::Template;

// Colours that stay apart for the colour-blind (Okabe and Ito).
constexpr const char* whole_colour = "#0072B2";
constexpr const char* epoch_colour = "#E69F00";
constexpr const char* recording_colour = "#8c8c8c";
constexpr std::size_t wave_J = 1;
// At most this many epoch points per recording; more epochs are drawn as medians of consecutive runs of them.
constexpr std::size_t max_epoch_points = 40;
// An epoch's point lies this far either side of its session's tick, by its place in the night.
constexpr double slot_half_width = 0.35;
// A recording's own template drawn through at most this many samples: thirty subjects of ten nights stay a
// page of a few MB, and the thin lines only show the spread.
constexpr std::size_t most_samples_per_thin_line = 200;

// The recordings table's columns of words (file, subject, session, status, reason) read from the left, and
// names are not broken; a table too wide for the page scrolls on its own.
constexpr const char* cohort_style = R"css(
.recordings { overflow-x: auto; }
.recordings td:nth-child(-n+4), .recordings td:last-child, .recordings th:last-child { text-align: left; }
.recordings td:nth-child(-n+3) { white-space: nowrap; }
)css";

bool is_ok(const Recording& r) { return r.status == "ok"; }

// A session's place on a subject's x axis. A recording without a session has a place of its own, named by
// its file, so that two such recordings are not read as one night.
struct Slot {
  bool by_file;
  std::string name;
  bool operator==(const Slot&) const = default;
};
Slot slot_of(const std::string& file, const std::string& session) {
  return session.empty() ? Slot{true, file} : Slot{false, session};
}

struct Subject {
  std::string name;  // empty: the recordings without a subject
  std::vector<const Recording*> recordings;
  std::vector<Slot> slots;  // x = index, in order of first appearance
  std::vector<const Features*> features;
  std::vector<const Template*> templates;

  void add_slot(const std::string& file, const std::string& session) {
    if (std::find(slots.begin(), slots.end(), slot_of(file, session)) == slots.end())
      slots.push_back(slot_of(file, session));
  }
  /// Of a session added before.
  std::size_t slot(const std::string& file, const std::string& session) const {
    return std::size_t(std::find(slots.begin(), slots.end(), slot_of(file, session)) - slots.begin());
  }
};

std::string heading(const Subject& s) { return s.name.empty() ? "Recordings without a subject" : "Subject " + s.name; }
std::string short_name(const Subject& s) { return s.name.empty() ? "(no subject)" : s.name; }

// Subjects in order of first appearance: in the recordings list, then among features and templates (which
// should name no other, but are not lost if they do). Sessions ordered the same way.
std::vector<Subject> subjects_of(const CohortReport& r) {
  std::vector<Subject> subjects;
  std::map<std::string, std::size_t> index;
  auto subject = [&](const std::string& name) -> Subject& {
    const auto [at, added] = index.emplace(name, subjects.size());
    if (added) subjects.push_back(Subject{name, {}, {}, {}, {}});
    return subjects[at->second];
  };
  for (const auto& rec : r.recordings) {
    Subject& s = subject(rec.subject);
    s.recordings.push_back(&rec);
    s.add_slot(rec.file, rec.session);
  }
  for (const auto& f : r.features) {
    Subject& s = subject(f.subject);
    s.features.push_back(&f);
    s.add_slot(f.file, f.session);
  }
  for (const auto& t : r.templates)
    if (!t.acc.empty()) subject(t.subject).templates.push_back(&t);
  return subjects;
}

std::string unit_of(const CohortReport& r) { return r.unit.empty() ? "raw" : r.unit; }

std::string clock_time(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "&ndash;";
  const long total = std::lround(seconds);
  char text[48];
  std::snprintf(text, sizeof text, "%ld:%02ld:%02ld", total / 3600, total / 60 % 60, total % 60);
  return text;
}

// The link must stay on this machine, beside the page: no scheme (a javascript: link would be a script), no
// other host.
void check_relative(const Recording& rec) {
  const std::string& link = rec.report_link;
  const auto colon = link.find(':');
  const auto path_start = link.find_first_of("/?#");
  const bool has_scheme = colon != std::string::npos && (path_start == std::string::npos || colon < path_start);
  if (has_scheme || link.rfind("//", 0) == 0 || link.find('\\') != std::string::npos)
    fail_usage("cohort report, recording " + rec.file, "the report link '" + link + "'",
               "a path relative to the page (write ./" + link + " for a path with a colon)");
}

// ---- figures ---------------------------------------------------------------

struct Trend {
  const char* name;
  std::string unit;
  double scale;  // from the feature's unit to the axis's
  double (*value)(const Features&);
};

std::vector<Trend> trends(const CohortReport& r) {
  return {{"heart rate", "bpm", 1.0, [](const Features& f) { return f.heart_rate_bpm; }},
          {"J amplitude", unit_of(r), 1.0, [](const Features& f) { return f.wave_amplitude[wave_J]; }},
          {"J-K amplitude", unit_of(r), 1.0, [](const Features& f) { return f.jk_amplitude; }},
          {"J time in the cycle", "ms", 1000.0, [](const Features& f) { return f.wave_t_s[wave_J]; }}};
}

// Wide enough for the session names side by side; a subject of many or long names gets full-width figures.
int trend_width(const Subject& s) {
  std::size_t characters = 0;
  for (const auto& slot : s.slots) characters += slot.name.size() + 2;
  return int(std::clamp<std::size_t>(120 + 8 * characters, 480, 960));
}

// Where an epoch lies in its session's slot: by its start relative to the end of the recording's last epoch.
std::map<std::string, double> night_lengths(const Subject& s) {
  std::map<std::string, double> last_end;
  for (const Features* f : s.features)
    if (f->epoch >= 0 && std::isfinite(f->end_s)) {
      auto [at, added] = last_end.emplace(f->file + '\n' + f->session, f->end_s);
      if (!added) at->second = std::max(at->second, f->end_s);
    }
  return last_end;
}

Figure trend_figure(const Subject& s, const Trend& trend, const std::map<std::string, double>& last_end) {
  Figure fig{short_name(s) + ": " + trend.name, "session", trend.name + std::string(" [") + trend.unit + "]",
             {}, {}, trend_width(s), 270, false, {}, 0.0};
  Series epochs{"", {}, {}, {}, Series::Style::points, epoch_colour, 1.0, 0.45};
  Series whole{"", {}, {}, {}, Series::Style::points, whole_colour, 1.0, 1.0};
  std::vector<std::pair<double, double>> whole_points;
  std::map<std::string, std::vector<std::pair<double, double>>> nights;  // epoch points, per recording
  for (const Features* f : s.features) {
    const double y = trend.value(*f) * trend.scale;
    if (!std::isfinite(y)) continue;
    const double centre = double(s.slot(f->file, f->session));
    if (f->epoch < 0) {
      whole_points.emplace_back(centre, y);
      continue;
    }
    double x = centre;
    const auto night = last_end.find(f->file + '\n' + f->session);
    if (night != last_end.end() && night->second > 0 && std::isfinite(f->start_s))
      x += slot_half_width * (2 * std::clamp(f->start_s / night->second, 0.0, 1.0) - 1);
    nights[f->file + '\n' + f->session].emplace_back(x, y);
  }
  for (auto& [night, points] : nights) {
    // A night of 30 s epochs has a thousand: drawn as medians of runs of
    // consecutive epochs, the drift reads the same and the page stays small.
    std::sort(points.begin(), points.end());
    const std::size_t runs = std::min(points.size(), max_epoch_points);
    for (std::size_t r = 0; r < runs; ++r) {
      const std::size_t from = r * points.size() / runs, to = (r + 1) * points.size() / runs;
      std::vector<double> ys;
      double x = 0;
      for (std::size_t k = from; k < to; ++k) ys.push_back(points[k].second), x += points[k].first;
      std::nth_element(ys.begin(), ys.begin() + std::ptrdiff_t(ys.size() / 2), ys.end());
      double y = ys[ys.size() / 2];
      if (ys.size() % 2 == 0) y = (y + *std::max_element(ys.begin(), ys.begin() + std::ptrdiff_t(ys.size() / 2))) / 2;
      epochs.x.push_back(x / double(to - from)), epochs.y.push_back(y);
    }
  }
  std::stable_sort(whole_points.begin(), whole_points.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [x, y] : whole_points) whole.x.push_back(x), whole.y.push_back(y);
  if (whole.x.empty() && epochs.x.empty()) {
    fig.labels.push_back({0.5, 0.5, "no value: not found in any template", "#666666"});
    return fig;
  }
  for (std::size_t i = 0; i < s.slots.size(); ++i) fig.xtics.emplace_back(double(i), s.slots[i].name);
  // The line joins the whole-recording values, so the trend over nights reads at a glance.
  Series joined{"", whole.x, whole.y, {}, Series::Style::line, whole_colour, 1.0};
  fig.series = {epochs, joined, whole};
  return fig;
}

std::vector<double> sample_times(std::size_t n, double dt_s) {
  std::vector<double> t(n);
  for (std::size_t i = 0; i < n; ++i) t[i] = double(i) * dt_s;
  return t;
}

Figure template_figure(const Subject& s, const GrandAverage& g, const std::string& unit) {
  const std::string what = g.recordings == 1 ? "template of its one recording"
                                             : "grand-average template, mean of " + std::to_string(g.recordings) +
                                                   " recordings";
  Figure fig{short_name(s) + ": " + what, "t in the cycle [s]", "acceleration [" + unit + "]",
             {}, {}, 760, 300, true, {}, 0.0};
  const auto x = sample_times(g.mean.acc.size(), g.mean.dt_s);
  if (g.recordings >= 2) {
    Series band{"+-1 SD across recordings", x, {}, {}, Series::Style::band, whole_colour, 1.0};
    for (std::size_t i = 0; i < x.size(); ++i) {
      band.y.push_back(g.mean.acc[i] - g.sd[i]);
      band.y_high.push_back(g.mean.acc[i] + g.sd[i]);
    }
    fig.series.push_back(std::move(band));
  }
  bool first = true;
  for (const Template* t : s.templates) {
    Series thin{first ? "each recording" : "", {}, {}, {}, Series::Style::line, recording_colour, 0.7};
    const std::size_t stride = std::max<std::size_t>(1, t->acc.size() / most_samples_per_thin_line);
    for (std::size_t i = 0; i < t->acc.size(); i += stride)
      thin.x.push_back(double(i) * t->dt_s), thin.y.push_back(t->acc[i]);
    fig.series.push_back(std::move(thin));
    first = false;
  }
  fig.series.push_back({g.recordings >= 2 ? "grand average" : "template", x, g.mean.acc, {}, Series::Style::line,
                        whole_colour, 2.0});
  return fig;
}

// ---- tables ----------------------------------------------------------------

std::string file_cell(const Recording& rec) {
  if (rec.report_link.empty()) return escape(rec.file);
  return "<a href=\"" + escape(rec.report_link) + "\">" + escape(rec.file) + "</a>";
}

std::string or_dash(const std::string& text) { return text.empty() ? "&ndash;" : escape(text); }

std::string recordings_table(const CohortReport& r) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> classes;
  for (const auto& rec : r.recordings) {
    const bool ok = is_ok(rec);
    // A failed recording's counts mean something only when it got as far as detecting beats.
    const bool counted = ok || rec.beats_detected > 0;
    rows.push_back({file_cell(rec), or_dash(rec.subject), or_dash(rec.session), or_dash(rec.status),
                    clock_time(rec.duration_s), counted ? std::to_string(rec.beats_detected) : "&ndash;",
                    counted ? std::to_string(rec.beats_kept) : "&ndash;", number(rec.heart_rate_bpm, "%.1f"),
                    ok ? std::string() : escape(rec.reason)});
    classes.push_back(ok ? "" : "failed");
  }
  return table({"file", "subject", "session", "status", "duration (h:mm:ss)", "beats detected", "beats kept",
                "heart rate [bpm]", "why it failed"},
               rows, classes);
}

std::string subjects_table(const std::vector<Subject>& subjects) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> classes;
  for (std::size_t i = 0; i < subjects.size(); ++i) {
    const auto& s = subjects[i];
    const auto ok = std::size_t(std::count_if(s.recordings.begin(), s.recordings.end(),
                                              [](const Recording* rec) { return is_ok(*rec); }));
    rows.push_back({"<a href=\"#subject-" + std::to_string(i) + "\">" + escape(heading(s)) + "</a>",
                    std::to_string(s.recordings.size()), std::to_string(ok),
                    std::to_string(s.recordings.size() - ok), std::to_string(s.slots.size())});
    classes.push_back(ok == 0 && !s.recordings.empty() ? "failed" : "");
  }
  return table({"", "recordings", "ok", "failed", "sessions"}, rows, classes);
}

std::string features_table(const Subject& s, const std::string& unit) {
  std::map<std::string, std::size_t> epochs;  // per recording
  for (const Features* f : s.features)
    if (f->epoch >= 0) ++epochs[f->file + '\n' + f->session];
  std::vector<const Features*> whole;
  for (const Features* f : s.features)
    if (f->epoch < 0) whole.push_back(f);
  std::stable_sort(whole.begin(), whole.end(), [&](const Features* a, const Features* b) {
    return s.slot(a->file, a->session) < s.slot(b->file, b->session);
  });
  std::vector<std::vector<std::string>> rows;
  for (const Features* f : whole)
    rows.push_back({escape(s.slots[s.slot(f->file, f->session)].name), escape(f->file),
                    std::to_string(f->beats_kept), number(f->heart_rate_bpm, "%.1f"),
                    number(f->wave_amplitude[wave_J]), number(f->jk_amplitude),
                    number(1000 * f->wave_t_s[wave_J], "%.0f"), std::to_string(epochs[f->file + '\n' + f->session])});
  const std::string u = escape(unit);
  return table({"session", "file", "beats kept", "heart rate [bpm]", "J [" + u + "]", "J-K [" + u + "]",
                "J time [ms]", "epochs"},
               rows);
}

}  // namespace

GrandAverage grand_average(const std::vector<const CohortReport::Template*>& templates) {
  if (templates.empty()) fail_usage("grand average", "no templates", "one or more");
  for (const Template* t : templates)
    if (!t || t->acc.empty())
      fail_usage("grand average", "an empty template" + (t ? " of '" + t->file + "'" : std::string()),
                 "every template with samples");
  const Template& first = *templates.front();
  const std::size_t n = first.acc.size();
  std::vector<std::vector<double>> on_grid;
  for (const Template* t : templates) on_grid.push_back(t->acc.size() == n ? t->acc : resample_periodic(t->acc, n));

  GrandAverage g;
  g.recordings = templates.size();
  g.mean.subject = first.subject;
  g.mean.dt_s = first.dt_s;
  g.mean.acc.assign(n, 0.0);
  for (const auto& acc : on_grid)
    for (std::size_t i = 0; i < n; ++i) g.mean.acc[i] += acc[i];
  for (double& v : g.mean.acc) v /= double(g.recordings);
  g.sd.assign(n, g.recordings < 2 ? NAN : 0.0);
  if (g.recordings >= 2) {
    for (const auto& acc : on_grid)
      for (std::size_t i = 0; i < n; ++i) g.sd[i] += (acc[i] - g.mean.acc[i]) * (acc[i] - g.mean.acc[i]);
    for (double& v : g.sd) v = std::sqrt(v / double(g.recordings - 1));
  }
  return g;
}

std::string cohort_report_html(const CohortReport& r) {
  for (const auto& rec : r.recordings)
    if (!rec.report_link.empty()) check_relative(rec);
  auto subjects = subjects_of(r);
  const std::string unit = unit_of(r);

  // Every figure in one gnuplot run; each subject's first trend and its template figure remembered.
  constexpr std::size_t none = std::size_t(-1);
  std::vector<Figure> figures;
  std::vector<std::size_t> first_trend(subjects.size(), none), template_at(subjects.size(), none);
  const auto trend_list = trends(r);
  for (std::size_t i = 0; i < subjects.size(); ++i) {
    const auto& s = subjects[i];
    if (!s.features.empty()) {
      first_trend[i] = figures.size();
      const auto last_end = night_lengths(s);
      for (const auto& trend : trend_list) figures.push_back(trend_figure(s, trend, last_end));
    }
    if (!s.templates.empty()) {
      template_at[i] = figures.size();
      figures.push_back(template_figure(s, grand_average(s.templates), unit));
    }
  }
  const auto svgs = render_svg(figures);

  const std::size_t ok = std::size_t(std::count_if(r.recordings.begin(), r.recordings.end(),
                                                   [](const Recording& rec) { return is_ok(rec); }));
  std::size_t named = 0, without_subject = 0;
  for (const auto& s : subjects) {
    if (s.name.empty()) without_subject = s.recordings.size();
    else ++named;
  }
  const std::string title = r.title.empty() ? "Study" : r.title;

  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
       << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
       << "<title>BCG cohort: " << escape(title) << "</title>\n<style>" << page_style << cohort_style
       << "</style></head><body>\n"
       << "<h1>" << escape(title) << ": the cohort</h1>\n"
       << "<p class=\"summary\">" << r.recordings.size() << " recordings: " << ok << " ok, "
       << r.recordings.size() - ok << " failed; " << named << " subjects"
       << (without_subject ? ", and " + std::to_string(without_subject) + " recordings without a subject" : "")
       << ".</p>\n"
       << "<nav><a href=\"#recordings\">Recordings</a><a href=\"#subjects\">Subjects</a>"
       << "<a href=\"#provenance\">Provenance</a></nav>\n";

  html << "<section id=\"recordings\"><h2>Recordings</h2>\n<p>In the manifest's order; failed recordings are "
          "marked and say why. A file's name links to its own report where there is one.</p>\n"
       << "<div class=\"recordings\">" << recordings_table(r) << "</div></section>\n";

  html << "<section id=\"subjects\"><h2>Subjects</h2>\n";
  if (ok == 0) {
    html << "<p class=\"warn\">No recording was processed, so there is no template to plot: every reason is in "
            "the table above.</p>\n";
  } else if (figures.empty()) {
    html << "<p class=\"warn\">The study holds no features or templates of its " << ok
         << " processed recordings: nothing to plot.</p>\n";
  } else {
    html << "<p>Per subject, the features of the templates over its sessions, in the order they first appear in "
            "the manifest. Large dots joined by a line: the whole recording; small dots: each epoch, spread over "
            "its session's slot from the start of the night (left) to its end (right); a night of more than "
         << max_epoch_points << " epochs shows the medians of " << max_epoch_points
         << " runs of consecutive epochs. Then the subject's "
            "templates (grey), their mean with equal weight per recording and the &plusmn;1 SD band across "
            "recordings.</p>\n"
         << subjects_table(subjects);
  }
  for (std::size_t i = 0; i < subjects.size() && !figures.empty(); ++i) {
    const auto& s = subjects[i];
    html << "<section id=\"subject-" << i << "\"><h3>" << escape(heading(s)) << "</h3>\n";
    if (first_trend[i] == none && template_at[i] == none) {
      html << "<p>No recording of this subject was processed (see the table of recordings).</p>\n</section>\n";
      continue;
    }
    if (first_trend[i] != none) {
      // Two figures a row, unless the session names need the page's width.
      html << (trend_width(s) > 480 ? "<div>\n" : "<div class=\"figure-grid\">\n");
      for (std::size_t k = 0; k < trend_list.size(); ++k)
        html << "<figure>" << svgs[first_trend[i] + k] << "</figure>\n";
      html << "</div>\n";
    }
    if (template_at[i] != none) html << "<figure>" << svgs[template_at[i]] << "</figure>\n";
    if (first_trend[i] != none)
      html << "<details><summary>Whole-recording features</summary>\n" << features_table(s, unit) << "</details>\n";
    html << "</section>\n";
  }
  html << "</section>\n";

  html << "<section id=\"provenance\"><h2>Provenance</h2>\n"
       << table({"", ""}, {{"program", "bcg " + escape(r.program_version)},
                           {"command", "<code>" + escape(r.command_line) + "</code>"}})
       << "</section>\n</body></html>\n";
  return html.str();
}

}  // namespace bcg::compare
