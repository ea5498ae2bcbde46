// What the dsp tests share: reading the scipy fixtures in tests/fixtures/dsp,
// and a median by a full sort.
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace bcg::test {

inline std::filesystem::path dsp_fixture(const std::string& name) {
  return std::filesystem::path(BCG_FIXTURE_DIR) / "dsp" / name;
}

/// The columns of a CSV file with a header row, as numbers.
inline std::vector<std::vector<double>> read_columns(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::string line;
  std::getline(in, line);
  const auto columns = static_cast<std::size_t>(std::count(line.begin(), line.end(), ',') + 1);
  std::vector<std::vector<double>> out(columns);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream fields(line);
    std::string field;
    for (std::size_t c = 0; c < columns && std::getline(fields, field, ','); ++c)
      out[c].push_back(std::stod(field));
  }
  return out;
}

/// The median by a full sort: for an even count the two middle values
/// interpolated as percentile does (numpy.median's mean of them, up to an ulp).
inline double sorted_median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : v[n / 2 - 1] + 0.5 * (v[n / 2] - v[n / 2 - 1]);
}

inline nlohmann::json read_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  return nlohmann::json::parse(in);
}

inline double peak_abs(const std::vector<double>& x) {
  double peak = 0;
  for (double v : x) peak = std::max(peak, std::abs(v));
  return peak;
}

inline double max_abs_difference(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return INFINITY;
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

}  // namespace bcg::test
