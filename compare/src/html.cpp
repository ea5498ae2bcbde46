#include "html.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace bcg::compare {

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string number(double v, const char* format) {
  if (!std::isfinite(v)) return "&ndash;";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

std::string table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                  const std::vector<std::string>& row_classes) {
  std::ostringstream t;
  t << "<table>";
  // A table of name-value pairs has no header row.
  if (std::any_of(header.begin(), header.end(), [](const std::string& h) { return !h.empty(); })) {
    t << "<thead><tr>";
    for (const auto& h : header) t << "<th>" << h << "</th>";
    t << "</tr></thead>";
  }
  t << "<tbody>";
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const bool classed = r < row_classes.size() && !row_classes[r].empty();
    t << (classed ? "<tr class=\"" + escape(row_classes[r]) + "\">" : std::string("<tr>"));
    for (const auto& cell : rows[r]) t << "<td>" << cell << "</td>";
    t << "</tr>";
  }
  t << "</tbody></table>\n";
  return t.str();
}

const char* const page_style = R"css(
body { font-family: Helvetica, Arial, sans-serif; max-width: 980px; margin: 2em auto; color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }
th, td { border: 1px solid #ddd; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
thead th { background: #f3f3f3; }
figure { margin: 1em 0; } figure svg { width: 100%; height: auto; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
.warn { background: #fff4e0; border-left: 4px solid #E69F00; padding: 0.5em 0.8em; }
tr.failed td { background: #fde4e4; color: #8a1c1c; } tr.failed td:first-child { border-left: 4px solid #D55E00; }
.figure-grid { display: grid; grid-template-columns: repeat(auto-fit, minmax(420px, 1fr)); gap: 0 1em; }
nav a { margin-right: 1em; }
)css";

}  // namespace bcg::compare
