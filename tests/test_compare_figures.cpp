// compare/figures: gnuplot draws what it is given, and says so when it cannot.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "bcg/compare/figures.hpp"
#include "bcg/error.hpp"

namespace cmp = bcg::compare;

namespace {
cmp::Figure sine_figure() {
  cmp::Figure f;
  f.title = "A sine's 'title' with quotes";
  f.xlabel = "t [s]";
  f.ylabel = "f_A [dyne]";
  cmp::Series s;
  s.title = "sine";
  for (int i = 0; i < 100; ++i) {
    s.x.push_back(i * 0.01);
    s.y.push_back(std::sin(2 * M_PI * i * 0.01));
  }
  f.series.push_back(s);
  cmp::Series band = s;
  band.style = cmp::Series::Style::band;
  band.title = "";
  for (double& v : band.y) v -= 0.1;
  band.y_high = s.y;
  for (double& v : band.y_high) v += 0.1;
  f.series.push_back(band);
  f.labels.push_back({0.25, 1.0, "J"});
  return f;
}
}  // namespace

TEST(Figures, OneSvgElementPerFigureWithItsTextAndCurve) {
  const auto svgs = cmp::render_svg({sine_figure(), sine_figure()});
  ASSERT_EQ(svgs.size(), 2u);
  for (const auto& svg : svgs) {
    EXPECT_EQ(svg.rfind("<svg", 0), 0u) << "inline SVG starts with the element, no prolog";
    EXPECT_NE(svg.find("</svg>"), std::string::npos);
    EXPECT_NE(svg.find("A sine's 'title' with quotes"), std::string::npos);
    EXPECT_NE(svg.find(">J<"), std::string::npos);
    EXPECT_NE(svg.find("<path"), std::string::npos);
    EXPECT_EQ(svg.find("<script"), std::string::npos) << "a report must read without scripts";
  }
  // Ids are unique across the figures of one page.
  EXPECT_NE(svgs[0].find("id=\"fig0-"), std::string::npos);
  EXPECT_NE(svgs[1].find("id=\"fig1-"), std::string::npos);
  EXPECT_EQ(svgs[1].find("id=\"fig0-"), std::string::npos);
}

TEST(Figures, MissingGnuplotIsAClearError) {
  ::setenv("BCG_GNUPLOT", "/nonexistent/gnuplot", 1);
  try {
    (void)cmp::render_svg({sine_figure()});
    ::unsetenv("BCG_GNUPLOT");
    FAIL() << "rendered without gnuplot";
  } catch (const bcg::Error& e) {
    ::unsetenv("BCG_GNUPLOT");
    EXPECT_NE(std::string(e.what()).find("gnuplot-nox"), std::string::npos) << e.what();
  }
}

// Bar charts by category: named ticks in place of numbers, boxes side by side.
TEST(Figures, NamedTicksLabelTheCategories) {
  cmp::Figure f;
  f.title = "bars";
  f.box_width = 0.4;
  f.xtics = {{0.0, "qL"}, {1.0, "ELS'"}, {2.0, "C15"}};
  cmp::Series s{"S1", {-0.2, 0.8, 1.8}, {0.5, 0.3, 0.01}, {}, cmp::Series::Style::boxes, "#0072B2", 1.0};
  f.series.push_back(s);
  const auto svg = cmp::render_svg({f}).at(0);
  for (const char* tick : {">qL<", ">ELS'<", ">C15<"}) EXPECT_NE(svg.find(tick), std::string::npos) << tick;
}
