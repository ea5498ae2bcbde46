// report.html of a sensitivity study: one self-contained page (inline SVG,
// no script, no network) with a bar chart per feature and the rankings.
//
//   bcg::compare::SensitivityReport r;
//   r.method = "sobol";  r.parameters = {"qL", "ELS"};
//   r.features.push_back({.name = "LV_EF_percent", .first = {0.6, 0.3}, .second = {0.65, 0.35}});
//   std::string html = bcg::compare::sensitivity_report_html(r);
//
// Morris studies chart mu* and sigma (Morris 1991; Campolongo et al. 2007),
// Sobol studies S1 and ST; parameters are ranked by mu* or ST.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace bcg::compare {

struct SensitivityReport {
  std::string method;                  ///< "morris" or "sobol"
  std::vector<std::string> parameters;
  std::vector<double> low, high;       ///< bounds, one per parameter
  struct Feature {
    std::string name;
    std::vector<double> first, first_conf;    ///< mu* or S1, per parameter, and its half-width
    std::vector<double> second, second_conf;  ///< sigma or ST (sigma has no half-width: NaN)
    std::size_t runs_used = 0;
  };
  std::vector<Feature> features;
  std::size_t runs = 0, failed_runs = 0;
  std::vector<std::string> failures;   ///< "run N: reason", the first few
  std::string program_version, command_line, study_toml;
};

/// The whole page. Throws bcg::Error if gnuplot fails.
std::string sensitivity_report_html(const SensitivityReport& report);

}  // namespace bcg::compare
