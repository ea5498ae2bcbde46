// report.html of a study (bcg batch): the cohort at a glance, one self-contained page (inline SVG, no script,
// no network).
//
//   bcg::compare::CohortReport r;
//   r.recordings.push_back({.file = "s01_n1.edf", .subject = "S01", .session = "night 1", .status = "ok", ...});
//   r.features.push_back({.file = "s01_n1.edf", .subject = "S01", .session = "night 1", .epoch = -1, ...});
//   r.templates.push_back({.file = "s01_n1.edf", .subject = "S01", .session = "night 1", .acc = acc});
//   std::string html = bcg::compare::cohort_report_html(r);
//
// The page: a summary line and a table of every recording (failed ones marked, with their reason); then per
// subject, in order of first appearance, trend plots of heart rate, J amplitude, J-K amplitude and the J wave's
// time over the sessions (the whole recording as a large dot, each epoch as a small one spread over the
// session's slot in the order of the night), the subject's grand-average template with its +-1 SD band over
// recordings, a table of the whole-recording features; and the provenance.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

namespace bcg::compare {

struct CohortReport {
  struct Recording {
    std::string file, subject, session;   ///< as the manifest gives them (subject/session may be empty)
    std::string status;                   ///< "ok" or "failed"
    std::string reason;                   ///< why it failed (the message `bcg process` prints)
    double duration_s = NAN, heart_rate_bpm = NAN;
    std::size_t beats_detected = 0, beats_kept = 0;
    /// href of its own report.html, relative to the page (a URL path, percent-encoded where it needs to be);
    /// empty: none. A link with a scheme (`https:`, `javascript:`) or to another host (`//`) is refused.
    std::string report_link;
  };
  /// The wave features of one template: the whole recording (epoch -1) or one epoch window.
  struct Features {
    std::string file, subject, session;
    int epoch = -1;
    double start_s = NAN, end_s = NAN;
    std::size_t beats_kept = 0;
    double heart_rate_bpm = NAN;
    /// I, J, K, L, M, N (wave_names order) time in the cycle; NaN when absent
    std::array<double, 6> wave_t_s{NAN, NAN, NAN, NAN, NAN, NAN};
    /// in `unit`; NaN when absent
    std::array<double, 6> wave_amplitude{NAN, NAN, NAN, NAN, NAN, NAN};
    double jk_amplitude = NAN;             ///< J minus K
  };
  /// A recording's whole template (the mean acceleration over one 0.8 s cycle).
  struct Template {
    std::string file, subject, session;
    double dt_s = 0.001;
    std::vector<double> acc;
  };
  std::vector<Recording> recordings;     ///< in manifest order
  std::vector<Features> features;        ///< ok recordings only, any order
  std::vector<Template> templates;       ///< ok recordings only
  std::string unit = "m/s^2";            ///< of the amplitudes and templates
  std::string title, program_version, command_line;
};

/// The mean of several recordings' templates and its spread across them.
struct GrandAverage {
  CohortReport::Template mean;  ///< on the first template's grid (its dt_s and length); file/session empty
  std::vector<double> sd;       ///< sample SD across recordings (n - 1); NaN everywhere for one recording
  std::size_t recordings = 0;   ///< how many were averaged
};

/// Each template with equal weight, sample by sample, on the grid of the first: a template of another length
/// (another analysis rate) is put on it by resample_periodic (compare.hpp), its cycle mapped onto the first's.
/// The subject is the first's. Throws bcg::Error (usage) for no templates or an empty one.
GrandAverage grand_average(const std::vector<const CohortReport::Template*>& templates);

/// The whole page; a template without samples is left out. Throws bcg::Error if gnuplot fails, or for a
/// report link that is not relative.
std::string cohort_report_html(const CohortReport& report);

}  // namespace bcg::compare
