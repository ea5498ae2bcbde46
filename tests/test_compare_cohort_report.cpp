// The cohort page of a study: the grand average against closed forms, and the page's table, groups, figures
// and escaping read back from the HTML (and, where Chromium is installed, rendered by it).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "bcg/compare.hpp"
#include "bcg/compare/cohort_report.hpp"
#include "bcg/error.hpp"
#include "support.hpp"

namespace {

using bcg::compare::CohortReport;
using bcg::compare::grand_average;

std::vector<double> sampled(std::size_t n, double (*f)(double)) {
  std::vector<double> y(n);
  for (std::size_t i = 0; i < n; ++i) y[i] = f(double(i) / double(n));
  return y;
}

CohortReport::Template cycle(std::vector<double> acc, double dt_s = 0.001) {
  return {"f.csv", "S", "1", dt_s, std::move(acc)};
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

// The text between the opening tag that carries `id` and the matching </section> (sections nest one deep).
std::string section(const std::string& html, const std::string& id) {
  const auto start = html.find("<section id=\"" + id + "\"");
  if (start == std::string::npos) return {};
  std::size_t depth = 0, at = start;
  while (true) {
    const auto open = html.find("<section", at + 1), close = html.find("</section>", at + 1);
    if (close == std::string::npos) return {};
    if (open < close) {
      ++depth, at = open;
    } else if (depth == 0) {
      return html.substr(start, close - start);
    } else {
      --depth, at = close;
    }
  }
}

// A page that stands alone and is closed properly: no script, no network, elements balanced.
void expect_self_contained_page(const std::string& html) {
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("</body></html>"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<img"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org"));  // only SVG's namespaces
  for (const char* element : {"svg", "table", "section", "tr", "figure", "a"})
    EXPECT_EQ(count(html, std::string("<") + element + " ") + count(html, std::string("<") + element + ">"),
              count(html, std::string("</") + element + ">"))
        << element;
}

// The x of each tick label named in `labels`, read from gnuplot's SVG (`translate(x,y)` before `<text>label`).
std::vector<double> label_x(const std::string& svg, const std::vector<std::string>& labels) {
  std::vector<double> xs;
  for (const auto& label : labels) {
    const auto text = svg.find("<text>" + label + "</text>");
    if (text == std::string::npos) return {};
    const auto translate = svg.rfind("translate(", text);
    xs.push_back(std::stod(svg.substr(translate + 10)));
  }
  return xs;
}

CohortReport::Features features(const std::string& file, const std::string& subject, const std::string& session,
                                int epoch, double start_s, double hr) {
  CohortReport::Features f;
  f.file = file, f.subject = subject, f.session = session, f.epoch = epoch;
  f.start_s = start_s, f.end_s = start_s + 3600, f.beats_kept = 4000, f.heart_rate_bpm = hr;
  f.wave_t_s = {0.14, 0.20, 0.26, 0.33, 0.40, 0.47};
  f.wave_amplitude = {-0.02, 0.05, -0.04, 0.02, -0.01, 0.01};
  f.jk_amplitude = 0.09;
  return f;
}

// A recording processed with two epochs of an hour, its whole template a scaled sine.
void add_ok(CohortReport& r, const std::string& file, const std::string& subject, const std::string& session,
            const std::string& link, double scale) {
  r.recordings.push_back({file, subject, session, "ok", "", 7200, 60 + scale, 8000, 7600, link});
  r.features.push_back(features(file, subject, session, -1, 0, 60 + scale));
  r.features.push_back(features(file, subject, session, 0, 0, 58 + scale));
  r.features.push_back(features(file, subject, session, 1, 3600, 62 + scale));
  std::vector<double> acc(800);
  for (std::size_t i = 0; i < acc.size(); ++i) acc[i] = scale * std::sin(2 * std::numbers::pi * double(i) / 800);
  r.templates.push_back({file, subject, session, 0.001, acc});
}

void add_failed(CohortReport& r, const std::string& file, const std::string& subject, const std::string& reason) {
  r.recordings.push_back({file, subject, "N1", "failed", reason, NAN, NAN, 0, 0, ""});
}

// Three nights of P<1> (sessions in an order that is not alphabetical), one of S02 beside a failure, and two
// recordings without a subject.
CohortReport study() {
  CohortReport r;
  r.title = "Sleep & BCG";
  r.program_version = "9.9.9";
  r.command_line = "bcg batch manifest.csv --out <study>";
  add_ok(r, "p1_n3.csv", "P<1>", "N3", "recordings/1/report.html", 1.0);
  add_ok(r, "p1_n1.csv", "P<1>", "N1", "recordings/2/report.html", 2.0);
  add_failed(r, "s02_n1.csv", "S02", "s02_n1.csv:12: found 'x<y' in column 3; expected a number");
  add_ok(r, "s02_n2.csv", "S02", "N2", "", 1.5);
  add_ok(r, "p1_n2.csv", "P<1>", "N2", "recordings/4/report.html", 3.0);
  add_ok(r, "a<b&c.csv", "", "", "recordings/5/report.html", 1.0);
  add_failed(r, "lost.csv", "", "no beats: the pulse channel is flat");
  return r;
}

}  // namespace

TEST(GrandAverage, IsTheMeanAndSampleSdOfThreeTemplatesAsInClosedForm) {
  // a = s, b = 2 s + 1, c = 3 s - 1 with s = sin(2 pi t): mean 2 s, deviations -s, 1, s - 1, so the sample
  // SD is sqrt((s^2 + 1 + (s - 1)^2) / 2) = sqrt(s^2 - s + 1).
  const std::size_t n = 800;
  auto a = cycle(sampled(n, [](double t) { return std::sin(2 * std::numbers::pi * t); }));
  auto b = cycle(sampled(n, [](double t) { return 2 * std::sin(2 * std::numbers::pi * t) + 1; }));
  auto c = cycle(sampled(n, [](double t) { return 3 * std::sin(2 * std::numbers::pi * t) - 1; }));
  const auto g = grand_average({&a, &b, &c});
  ASSERT_EQ(g.mean.acc.size(), n);
  ASSERT_EQ(g.sd.size(), n);
  EXPECT_EQ(g.recordings, 3u);
  EXPECT_EQ(g.mean.dt_s, 0.001);
  for (std::size_t i = 0; i < n; ++i) {
    const double s = std::sin(2 * std::numbers::pi * double(i) / double(n));
    EXPECT_NEAR(g.mean.acc[i], 2 * s, 1e-12) << i;
    EXPECT_NEAR(g.sd[i], std::sqrt(s * s - s + 1), 1e-12) << i;
  }
}

TEST(GrandAverage, PutsTemplatesOfOtherRatesOnTheFirstsGridByPeriodicLinearInterpolation) {
  // 0.8 s at 1 kHz, at 500 Hz and at 2 kHz. On the 800-sample grid the 400-sample template's sample 2j is its
  // j, sample 2j + 1 halfway to its j + 1 (the last halfway back to its first); the 1600-sample one's sample i
  // is its 2i.
  auto first = cycle(sampled(800, [](double t) { return std::cos(2 * std::numbers::pi * t); }));
  auto half = cycle(sampled(400, [](double t) { return std::sin(6 * std::numbers::pi * t) + 0.5; }), 0.002);
  auto twice = cycle(sampled(1600, [](double t) { return t * t; }), 0.0005);
  const auto g = grand_average({&first, &half, &twice});
  ASSERT_EQ(g.mean.acc.size(), 800u);
  EXPECT_EQ(g.mean.dt_s, 0.001);
  const auto by_library = bcg::compare::resample_periodic(half.acc, 800);
  for (std::size_t i = 0; i < 800; ++i) {
    const std::size_t j = i / 2;
    const double h = i % 2 == 0 ? half.acc[j] : (half.acc[j] + half.acc[(j + 1) % 400]) / 2;
    EXPECT_NEAR(by_library[i], h, 1e-12) << i;
    const double values[] = {first.acc[i], h, twice.acc[2 * i]};
    const double mean = (values[0] + values[1] + values[2]) / 3;
    double squares = 0;
    for (double v : values) squares += (v - mean) * (v - mean);
    EXPECT_NEAR(g.mean.acc[i], mean, 1e-12) << i;
    EXPECT_NEAR(g.sd[i], std::sqrt(squares / 2), 1e-12) << i;
  }
}

TEST(GrandAverage, OfOneTemplateIsItWithoutAnSdAndRefusesNothingToAverage) {
  auto only = cycle({1.0, -2.0, 3.0});
  const auto g = grand_average({&only});
  EXPECT_EQ(g.mean.acc, only.acc);
  EXPECT_EQ(g.recordings, 1u);
  for (double sd : g.sd) EXPECT_TRUE(std::isnan(sd));
  EXPECT_THROW(grand_average({}), bcg::Error);
  auto empty = cycle({});
  EXPECT_THROW(grand_average({&only, &empty}), bcg::Error);
}

class CohortPage : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { html_ = new std::string(bcg::compare::cohort_report_html(study())); }
  static void TearDownTestSuite() { delete html_; }
  static const std::string& html() { return *html_; }
  static std::string* html_;
};
std::string* CohortPage::html_ = nullptr;

TEST_F(CohortPage, IsOneSelfContainedPageWithItsSummaryAndProvenance) {
  expect_self_contained_page(html());
  EXPECT_NE(html().find("7 recordings: 5 ok, 2 failed; 2 subjects, and 2 recordings without a subject."),
            std::string::npos);
  EXPECT_NE(html().find("<h1>Sleep &amp; BCG"), std::string::npos);
  const auto provenance = section(html(), "provenance");
  EXPECT_NE(provenance.find("bcg 9.9.9"), std::string::npos);
  EXPECT_NE(provenance.find("bcg batch manifest.csv --out &lt;study&gt;"), std::string::npos);
}

TEST_F(CohortPage, HasOneRowPerRecordingWithFailuresMarkedAndEscaped) {
  const auto table = section(html(), "recordings");
  EXPECT_EQ(count(table, "<tr"), 1 + study().recordings.size());  // the header row and one per recording
  EXPECT_EQ(count(table, "<tr class=\"failed\">"), 2u);
  EXPECT_NE(table.find("s02_n1.csv:12: found 'x&lt;y' in column 3; expected a number"), std::string::npos);
  EXPECT_NE(table.find("no beats: the pulse channel is flat"), std::string::npos);
  EXPECT_NE(table.find("a&lt;b&amp;c.csv"), std::string::npos);
  EXPECT_EQ(html().find("a<b&c"), std::string::npos);
  EXPECT_EQ(html().find("P<1>"), std::string::npos);  // in the tables and in gnuplot's titles
  EXPECT_EQ(html().find("'x<y'"), std::string::npos);
  EXPECT_NE(table.find("<td>2:00:00</td>"), std::string::npos);
}

TEST_F(CohortPage, LinksTheRecordingsThatHaveAReportAndOnlyThose) {
  const auto table = section(html(), "recordings");
  EXPECT_EQ(count(table, "<a href="), 4u);
  EXPECT_NE(table.find("<a href=\"recordings/5/report.html\">a&lt;b&amp;c.csv</a>"), std::string::npos);
  EXPECT_NE(table.find("<td>s02_n2.csv</td>"), std::string::npos);
  EXPECT_NE(table.find("<td>lost.csv</td>"), std::string::npos);
}

TEST_F(CohortPage, GivesEachSubjectItsTrendsAndGrandAverageInOrderOfFirstAppearance) {
  const auto p1 = section(html(), "subject-0"), s02 = section(html(), "subject-1"), none = section(html(), "subject-2");
  EXPECT_NE(p1.find("<h3>Subject P&lt;1&gt;</h3>"), std::string::npos);
  EXPECT_NE(s02.find("<h3>Subject S02</h3>"), std::string::npos);
  EXPECT_NE(none.find("<h3>Recordings without a subject</h3>"), std::string::npos);
  for (const auto* s : {&p1, &s02, &none}) {
    EXPECT_EQ(count(*s, "<svg"), 5u);
    for (const char* trend : {": heart rate</text>", ": J amplitude</text>", ": J-K amplitude</text>",
                              ": J time in the cycle</text>"})
      EXPECT_EQ(count(*s, trend), 1u) << trend;
  }
  EXPECT_NE(p1.find(": grand-average template, mean of 3 recordings</text>"), std::string::npos);
  EXPECT_NE(s02.find("S02: template of its one recording"), std::string::npos);
  EXPECT_NE(none.find("(no subject): template of its one recording"), std::string::npos);
  // P<1>'s sessions left to right as the manifest first names them, not sorted.
  const auto xs = label_x(p1.substr(0, p1.find("</svg>")), {"N3", "N1", "N2"});
  ASSERT_EQ(xs.size(), 3u);
  EXPECT_LT(xs[0], xs[1]);
  EXPECT_LT(xs[1], xs[2]);
  // S02's failed night keeps its slot on the axis, first, before the one processed.
  const auto s02_xs = label_x(s02.substr(0, s02.find("</svg>")), {"N1", "N2"});
  ASSERT_EQ(s02_xs.size(), 2u);
  EXPECT_LT(s02_xs[0], s02_xs[1]);
}

TEST_F(CohortPage, RendersInHeadlessChromiumWithoutConsoleErrors) {
  const auto browser = bcg::test::chromium();
  if (!browser) GTEST_SKIP() << "chromium is not installed (Debian package chromium): browser check skipped";
  bcg::test::ScratchDir scratch;
  bcg::test::write_text(scratch / "report.html", html());
  const auto dom = bcg::test::run_shell("timeout 120 " + *browser + bcg::test::chromium_flags(scratch / "profile") +
                                        " --enable-logging=stderr --v=0 --dump-dom file://" +
                                        (scratch / "report.html").string());
  EXPECT_EQ(dom.out.find(":CONSOLE"), std::string::npos) << dom.out;
  // The DOM the browser built: every section, the two failed rows, the figures inline.
  for (const char* heading : {"<h2>Recordings</h2>", "<h2>Subjects</h2>", "<h2>Provenance</h2>",
                              "<h3>Recordings without a subject</h3>"})
    EXPECT_NE(dom.out.find(heading), std::string::npos) << heading;
  EXPECT_EQ(count(dom.out, "<tr class=\"failed\">"), 2u);
  EXPECT_EQ(count(dom.out, "<svg"), 15u);
}

TEST(CohortReportPage, WithEveryRecordingFailedStillGivesTheTableAndSaysWhyThereAreNoPlots) {
  CohortReport r;
  add_failed(r, "one.csv", "S01", "too short: 12 s");
  add_failed(r, "two.csv", "S02", "no acc_y channel");
  const auto html = bcg::compare::cohort_report_html(r);
  expect_self_contained_page(html);
  EXPECT_EQ(count(section(html, "recordings"), "<tr class=\"failed\">"), 2u);
  EXPECT_NE(html.find("2 recordings: 0 ok, 2 failed; 2 subjects."), std::string::npos);
  EXPECT_NE(section(html, "subjects").find("No recording was processed"), std::string::npos);
  EXPECT_EQ(count(html, "<svg"), 0u);
}

TEST(CohortReportPage, AbsentWavesAndOneSessionStillDraw) {
  CohortReport r;
  add_ok(r, "only.csv", "S01", "N1", "", 1.0);
  for (auto& f : r.features) {
    f.wave_t_s.fill(NAN), f.wave_amplitude.fill(NAN), f.jk_amplitude = NAN;  // no wave found in any template
    if (f.epoch == 1) f.heart_rate_bpm = NAN;
  }
  const auto html = bcg::compare::cohort_report_html(r);
  expect_self_contained_page(html);
  EXPECT_EQ(count(html, "<svg"), 5u);
  EXPECT_EQ(count(html, "no value: not found in any template"), 3u);  // J, J-K and J's time
}

TEST(CohortReportPage, RefusesReportLinksThatLeaveTheStudy) {
  for (const char* link : {"javascript:alert(1)", "https://example.org/r.html", "//host/r.html", "c:\\r.html"}) {
    CohortReport r;
    add_ok(r, "x.csv", "S01", "N1", link, 1.0);
    EXPECT_THROW(bcg::compare::cohort_report_html(r), bcg::Error) << link;
  }
  CohortReport r;
  add_ok(r, "x.csv", "S01", "N1", "./a:b/report.html", 1.0);
  EXPECT_NE(bcg::compare::cohort_report_html(r).find("href=\"./a:b/report.html\""), std::string::npos);
}


namespace {

// One night of `epochs` 30 s epochs whose heart rate drifts from 55 to 65 bpm.
CohortReport night_of(std::size_t epochs) {
  CohortReport r;
  r.recordings.push_back({"night.flac", "S", "N1", "ok", "", 30.0 * double(epochs), 60, 8000, 7600, ""});
  r.features.push_back(features("night.flac", "S", "N1", -1, 0, 60));
  for (std::size_t e = 0; e < epochs; ++e) {
    auto f = features("night.flac", "S", "N1", int(e), 30.0 * double(e), 55 + 10 * double(e) / double(epochs));
    f.end_s = f.start_s + 30;
    r.features.push_back(f);
  }
  r.templates.push_back({"night.flac", "S", "N1", 0.001, std::vector<double>(800, 0.0)});
  r.templates.back().acc[100] = 1;
  return r;
}

}  // namespace

TEST(CohortReportPage, DrawsANightOfAThousandEpochsAsFortyMediansOfRunsOfThem) {
  // An 8-hour night of 30 s epochs is 960 points per trend: the page grows with the points drawn, so a night of
  // 1000 or 4000 epochs must make the page of one of 40.
  const std::size_t forty = bcg::compare::cohort_report_html(night_of(40)).size();
  const std::size_t thousand = bcg::compare::cohort_report_html(night_of(1000)).size();
  const std::size_t four_thousand = bcg::compare::cohort_report_html(night_of(4000)).size();
  EXPECT_LT(double(thousand), 1.1 * double(forty));
  EXPECT_LT(double(four_thousand), 1.1 * double(forty));
  EXPECT_GT(double(thousand), 0.9 * double(forty));
}
