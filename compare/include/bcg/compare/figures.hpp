// Figures as inline SVG, drawn by gnuplot (Debian package gnuplot-nox).
//
//   bcg::compare::Figure f{.title = "Template", .xlabel = "t [s]", .ylabel = "a [m/s^2]"};
//   f.series.push_back({.title = "mean", .x = t, .y = acc});
//   std::vector<std::string> svg = bcg::compare::render_svg({f});  // one gnuplot run
//
// Every figure of the project goes through here, so they share one look.
// Throws bcg::Error when gnuplot is missing or fails.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace bcg::compare {

struct Series {
  enum class Style { line, points, band, boxes };
  std::string title;            ///< legend entry; empty: none
  std::vector<double> x, y;
  std::vector<double> y_high;   ///< band only: the band is [y, y_high]
  Style style = Style::line;
  std::string color = "#1f77b4";
  double width = 1.5;
  double point_size = 0.35;     ///< points only: gnuplot's point size
};

struct Label {
  double x = 0, y = 0;
  std::string text;
  std::string color = "#000000";
};

struct Figure {
  std::string title, xlabel, ylabel;
  std::vector<Series> series;
  std::vector<Label> labels;
  int width = 760, height = 340;  ///< pixels
  bool legend = true;
  /// Named ticks on the x axis instead of numbers (bar charts by category).
  std::vector<std::pair<double, std::string>> xtics;
  double box_width = 0.0;  ///< boxes: width in x units; 0: adjacent boxes touch
};

/// Renders every figure with one gnuplot process; returns <svg> elements,
/// ready to inline in HTML. `gnuplot` is found on PATH, or named by the
/// environment variable BCG_GNUPLOT.
std::vector<std::string> render_svg(const std::vector<Figure>& figures);

}  // namespace bcg::compare
