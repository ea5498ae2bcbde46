#include "statistics.hpp"

#include <algorithm>
#include <cmath>

namespace bcg::dsp::detail {

double percentile_in_place(std::span<double> x, double q) {
  if (x.empty()) return NAN;
  const double position = q / 100.0 * double(x.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const auto middle = x.begin() + static_cast<std::ptrdiff_t>(below);
  std::nth_element(x.begin(), middle, x.end());
  const double low = *middle;
  if (below + 1 >= x.size() || position == double(below)) return low;
  const double high = *std::min_element(middle + 1, x.end());
  return low + (position - double(below)) * (high - low);
}

double percentile(std::span<const double> x, double q) {
  std::vector<double> copy(x.begin(), x.end());
  return percentile_in_place(copy, q);
}

double median(std::span<const double> x) { return percentile(x, 50.0); }

double robust_sd(std::span<const double> x) {
  std::vector<double> work(x.begin(), x.end());
  const double centre = percentile_in_place(work, 50.0);
  for (double& v : work) v = std::abs(v - centre);
  return 1.4826 * percentile_in_place(work, 50.0);
}

}  // namespace bcg::dsp::detail
