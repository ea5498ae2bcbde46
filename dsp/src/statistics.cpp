#include "statistics.hpp"

#include <algorithm>
#include <cmath>

namespace bcg::dsp::detail {

double percentile(std::span<const double> x, double q) {
  if (x.empty()) return NAN;
  std::vector<double> sorted(x.begin(), x.end());
  const double position = q / 100.0 * double(sorted.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(below), sorted.end());
  const double low = sorted[below];
  if (above == below) return low;
  const double high = *std::min_element(sorted.begin() + static_cast<std::ptrdiff_t>(below) + 1, sorted.end());
  return low + (position - double(below)) * (high - low);
}

double median(std::span<const double> x) { return percentile(x, 50.0); }

double robust_sd(std::span<const double> x) {
  const double centre = median(x);
  std::vector<double> deviation(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) deviation[i] = std::abs(x[i] - centre);
  return 1.4826 * median(deviation);
}

}  // namespace bcg::dsp::detail
