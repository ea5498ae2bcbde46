// Pearson's correlation, shared by the comparison and the fit.
#pragma once

#include <cmath>
#include <limits>
#include <numeric>
#include <span>

namespace bcg::compare::detail {

/// Pearson's r of two equally long signals; NaN when either does not vary.
inline double pearson(std::span<const double> a, std::span<const double> b) {
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / double(a.size());
  const double mb = std::accumulate(b.begin(), b.end(), 0.0) / double(b.size());
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace bcg::compare::detail
