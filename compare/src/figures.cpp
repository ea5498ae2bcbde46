// gnuplot's SVG terminal behind every figure: data files and one script in
// a scratch folder, one process for all figures, SVG read back and inlined.
#include "bcg/compare/figures.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "bcg/error.hpp"

extern char** environ;

namespace bcg::compare {
namespace fs = std::filesystem;
namespace {

// A folder for gnuplot's files, removed however rendering ends.
struct ScratchFolder {
  fs::path path;
  ScratchFolder() {
    std::random_device device;
    path = fs::temp_directory_path() / ("bcg-figures-" + std::to_string(::getpid()) + "-" + std::to_string(device()));
    fs::create_directories(path);
  }
  ~ScratchFolder() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// A string as a gnuplot single-quoted literal ('' is a quote inside).
std::string quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) {
    if (c == '\'') out += "''";
    else if (c != '\n') out += c;
  }
  return out + "'";
}

std::string read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream all;
  all << in.rdbuf();
  return all.str();
}

void write_data(const fs::path& path, const Series& s) {
  std::ofstream out(path);
  char line[96];
  for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
      out << '\n';  // a gap in the line
      continue;
    }
    if (s.style == Series::Style::band)
      std::snprintf(line, sizeof line, "%.9g %.9g %.9g\n", s.x[i], s.y[i], s.y_high[i]);
    else
      std::snprintf(line, sizeof line, "%.9g %.9g\n", s.x[i], s.y[i]);
    out << line;
  }
}

std::string plot_clause(const fs::path& data, const Series& s) {
  std::ostringstream c;
  c << quoted(data.string());
  switch (s.style) {
    case Series::Style::line: c << " using 1:2 with lines"; break;
    case Series::Style::points: c << " using 1:2 with points pt 7 ps " << s.point_size; break;
    case Series::Style::band: c << " using 1:2:3 with filledcurves fs transparent solid 0.25 noborder"; break;
    case Series::Style::boxes: c << " using 1:2 with boxes fs solid 0.6 noborder"; break;
  }
  c << " lw " << s.width << " lc rgb " << quoted(s.color);
  c << (s.title.empty() ? " notitle" : " title " + quoted(s.title));
  return c.str();
}

void replace_all(std::string& text, const std::string& from, const std::string& to) {
  for (auto at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
}

// The <svg> element alone (inline SVG in HTML takes no XML prolog or
// DOCTYPE), its ids prefixed so that several figures share one page.
std::string svg_element(const std::string& file_text, const std::string& prefix) {
  const auto start = file_text.find("<svg");
  if (start == std::string::npos) return {};
  std::string svg = file_text.substr(start);
  for (const char* q : {"\"", "'"}) {
    replace_all(svg, std::string("id=") + q, std::string("id=") + q + prefix);
    replace_all(svg, std::string("href=") + q + "#", std::string("href=") + q + "#" + prefix);
  }
  replace_all(svg, "url(#", "url(#" + prefix);
  return svg;
}

void run_gnuplot(const fs::path& script, const fs::path& log) {
  const char* configured = std::getenv("BCG_GNUPLOT");
  std::string program = configured && *configured ? configured : "gnuplot";
  std::string script_arg = script.string();
  char* argv[] = {program.data(), script_arg.data(), nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, program.c_str(), &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0)
    fail_data("figures", "no program '" + program + "' to run",
              "gnuplot on PATH (Debian package gnuplot-nox) or BCG_GNUPLOT naming it");
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::string message = read_all(log);
    if (message.size() > 400) message.resize(400);
    fail_data("figures", "gnuplot failing (" + message + ")", "gnuplot 5 with its SVG terminal");
  }
}

}  // namespace

std::vector<std::string> render_svg(const std::vector<Figure>& figures) {
  if (figures.empty()) return {};
  ScratchFolder scratch;
  std::ostringstream script;
  script << "set encoding utf8\n";
  for (std::size_t f = 0; f < figures.size(); ++f) {
    const Figure& fig = figures[f];
    script << "reset\n"
           << "set terminal svg size " << fig.width << "," << fig.height
           << " dynamic noenhanced font 'Helvetica,12' background rgb 'white'\n"
           << "set output " << quoted((scratch.path / ("figure" + std::to_string(f) + ".svg")).string()) << "\n"
           << "set title " << quoted(fig.title) << "\n"
           << "set xlabel " << quoted(fig.xlabel) << "\n"
           << "set ylabel " << quoted(fig.ylabel) << "\n"
           << "set grid lc rgb '#dddddd'\nset border 3\nset tics nomirror\nset style fill solid\n"
           << (fig.legend ? "set key outside right top\n" : "unset key\n");
    if (!fig.xtics.empty()) {
      script << "set xtics (";
      for (std::size_t t = 0; t < fig.xtics.size(); ++t)
        script << (t ? ", " : "") << quoted(fig.xtics[t].second) << " " << fig.xtics[t].first;
      script << ")\nset xrange [" << fig.xtics.front().first - 0.6 << ":" << fig.xtics.back().first + 0.6 << "]\n";
    }
    if (fig.box_width > 0) script << "set boxwidth " << fig.box_width << " absolute\n";
    for (const auto& label : fig.labels)
      script << "set label " << quoted(label.text) << " at " << label.x << "," << label.y
             << " center offset 0,0.8 tc rgb " << quoted(label.color) << " front\n";
    std::vector<std::string> clauses;
    for (std::size_t s = 0; s < fig.series.size(); ++s) {
      if (fig.series[s].x.empty()) continue;
      const fs::path data = scratch.path / ("f" + std::to_string(f) + "s" + std::to_string(s) + ".dat");
      write_data(data, fig.series[s]);
      clauses.push_back(plot_clause(data, fig.series[s]));
    }
    if (clauses.empty()) {
      script << "set xrange [0:1]\nset yrange [0:1]\nplot NaN notitle\n";
    } else {
      script << "plot ";
      for (std::size_t i = 0; i < clauses.size(); ++i) script << (i ? ", \\\n     " : "") << clauses[i];
      script << "\n";
    }
    script << "unset output\n";
  }
  const fs::path script_path = scratch.path / "figures.gp";
  {
    std::ofstream out(script_path);
    out << script.str();
  }
  run_gnuplot(script_path, scratch.path / "gnuplot.log");
  std::vector<std::string> svgs;
  for (std::size_t f = 0; f < figures.size(); ++f) {
    std::string svg = svg_element(read_all(scratch.path / ("figure" + std::to_string(f) + ".svg")),
                                  "fig" + std::to_string(f) + "-");
    if (svg.empty()) fail_data("figures", "no SVG from gnuplot for '" + figures[f].title + "'", "an SVG file");
    svgs.push_back(std::move(svg));
  }
  return svgs;
}

}  // namespace bcg::compare
