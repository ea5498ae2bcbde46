#include "bcg/compare/sensitivity_report.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "bcg/compare/figures.hpp"
#include "html.hpp"

namespace bcg::compare {
namespace {

struct Measures {
  const char *first, *second, *rank_by;
};

Measures measures(const std::string& method) {
  if (method == "morris") return {"mu*", "sigma", "mu*"};
  return {"S1", "ST", "ST"};
}

// Two bars per parameter, side by side, the parameters named on the x axis.
Figure bars(const SensitivityReport& r, const SensitivityReport::Feature& f) {
  const Measures m = measures(r.method);
  Figure fig;
  fig.title = f.name;
  fig.ylabel = r.method == "morris" ? "elementary effect (per unit range)" : "index";
  fig.height = 300;
  fig.box_width = 0.38;
  Series first{m.first, {}, {}, {}, Series::Style::boxes, "#0072B2", 1.0};
  Series second{m.second, {}, {}, {}, Series::Style::boxes, "#D55E00", 1.0};
  for (std::size_t i = 0; i < r.parameters.size(); ++i) {
    const double x = static_cast<double>(i);
    fig.xtics.emplace_back(x, r.parameters[i]);
    first.x.push_back(x - 0.2);
    first.y.push_back(f.first[i]);
    second.x.push_back(x + 0.2);
    second.y.push_back(f.second[i]);
  }
  fig.series = {first, second};
  return fig;
}

// The quantity parameters are ranked by: ST (Sobol) or mu* (Morris).
const std::vector<double>& ranking_measure(const SensitivityReport& r, const SensitivityReport::Feature& f) {
  return r.method == "morris" ? f.first : f.second;
}

std::vector<std::size_t> ranked(const std::vector<double>& by) {
  std::vector<std::size_t> order(by.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  auto key = [&](std::size_t i) { return std::isfinite(by[i]) ? by[i] : -INFINITY; };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key(a) > key(b); });
  return order;
}

std::string with_conf(double v, double conf) {
  return number(v) + (std::isfinite(conf) ? " &plusmn; " + number(conf, "%.2g") : "");
}

}  // namespace

std::string sensitivity_report_html(const SensitivityReport& r) {
  const Measures m = measures(r.method);
  std::vector<Figure> figures;
  for (const auto& f : r.features) figures.push_back(bars(r, f));
  const auto svgs = render_svg(figures);
  const std::string method_title = r.method == "morris" ? "Morris elementary effects" : "Sobol indices";

  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
       << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
       << "<title>BCG sensitivity: " << method_title << "</title>\n<style>" << page_style << "</style></head><body>\n"
       << "<h1>Sensitivity of the BCG: " << method_title << "</h1>\n<p>" << r.runs << " runs of the closed-loop model"
       << " (Guidoboni et al. 2019), " << r.failed_runs << " failed and left out of the estimators.</p>\n"
       << "<nav><a href=\"#parameters\">Parameters</a><a href=\"#ranking\">Ranking</a><a href=\"#charts\">Charts</a>"
       << "<a href=\"#values\">Values</a><a href=\"#provenance\">Provenance</a></nav>\n";
  if (r.failed_runs > 0) {
    html << "<p class=\"warn\">" << r.failed_runs << " of " << r.runs << " runs failed";
    for (const auto& f : r.failures) html << "<br>" << escape(f);
    if (r.failures.size() < r.failed_runs) html << "<br>&hellip; (every reason is in runs.csv)";
    html << "</p>\n";
  }

  html << "<section id=\"parameters\"><h2>Parameters</h2>\n";
  std::vector<std::vector<std::string>> rows;
  for (std::size_t i = 0; i < r.parameters.size(); ++i)
    rows.push_back({escape(r.parameters[i]), number(r.low[i], "%.6g"), number(r.high[i], "%.6g")});
  html << table({"parameter", "low", "high"}, rows) << "</section>\n";

  html << "<section id=\"ranking\"><h2>Ranking</h2>\n<p>Per feature, the parameters in decreasing order of "
       << m.rank_by << (r.method == "morris" ? " (Campolongo et al. 2007)" : " (Jansen 1999)") << ".</p>\n";
  rows.clear();
  for (const auto& f : r.features) {
    const auto& by = ranking_measure(r, f);
    const auto& conf = r.method == "morris" ? f.first_conf : f.second_conf;
    std::string cell;
    for (std::size_t i : ranked(by))
      cell += (cell.empty() ? "" : ", ") + escape(r.parameters[i]) + " " + with_conf(by[i], conf[i]);
    rows.push_back({escape(f.name), std::to_string(f.runs_used), cell});
  }
  html << table({"feature", "runs used", std::string(m.rank_by) + ", largest first"}, rows) << "</section>\n";

  html << "<section id=\"charts\"><h2>Charts</h2>\n<p>Blue: " << m.first << "; orange: " << m.second << ".</p>\n";
  for (const auto& svg : svgs) html << "<figure>" << svg << "</figure>\n";
  html << "</section>\n";

  html << "<section id=\"values\"><h2>Values</h2>\n";
  rows.clear();
  for (const auto& f : r.features)
    for (std::size_t i = 0; i < r.parameters.size(); ++i)
      rows.push_back({escape(f.name), escape(r.parameters[i]), with_conf(f.first[i], f.first_conf[i]),
                      with_conf(f.second[i], f.second_conf[i])});
  html << table({"feature", "parameter", m.first, m.second}, rows) << "</section>\n";

  html << "<section id=\"provenance\"><h2>Provenance</h2>\n"
       << table({"", ""}, {{"program", "bcg " + escape(r.program_version)},
                           {"command", "<code>" + escape(r.command_line) + "</code>"}})
       << "<p>study.toml, beside this report, from which the study can be continued or repeated:</p>\n"
       << "<pre>" << escape(r.study_toml) << "</pre>\n</section>\n</body></html>\n";
  return html.str();
}

}  // namespace bcg::compare
