#include "statistics.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

namespace bcg::dsp::detail {
namespace {

// std::nth_element's contract (x[k] in its sorted place, none before it
// larger, none after it smaller), by quickselect with a branch-free
// partition: on the shuffled values of a column of beats, std::nth_element's
// branches were mispredicted about every other comparison.
void select_in_place(std::span<double> x, std::size_t k) {
  std::size_t lo = 0, hi = x.size();  // x[k] lies in [lo, hi)
  while (hi - lo > 24) {
    double a = x[lo], b = x[lo + (hi - lo) / 2], c = x[hi - 1];
    if (a > b) std::swap(a, b);
    if (b > c) std::swap(b, c);
    if (a > b) std::swap(a, b);
    const double pivot = b;  // median of three
    // Values below the pivot to the front, then values equal to it.
    std::size_t less = lo;
    for (std::size_t i = lo; i < hi; ++i) {
      const double v = x[i];
      x[i] = x[less];
      x[less] = v;
      less += v < pivot;
    }
    if (k < less) {
      hi = less;
      continue;
    }
    std::size_t equal = less;
    for (std::size_t i = less; i < hi; ++i) {
      const double v = x[i];
      x[i] = x[equal];
      x[equal] = v;
      equal += v == pivot;
    }
    if (k < equal) return;
    lo = equal;
  }
  std::sort(x.begin() + static_cast<std::ptrdiff_t>(lo), x.begin() + static_cast<std::ptrdiff_t>(hi));
}

// numpy's linear interpolation between the order statistics around
// q / 100 x (n - 1), once `x` holds every value from rank `offset` on that
// it needs (the ranks below `offset` dropped).
double interpolate_ranks(std::span<double> x, std::size_t n, std::size_t offset, double q) {
  const double position = q / 100.0 * double(n - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const auto middle = x.begin() + static_cast<std::ptrdiff_t>(below - offset);
  if (std::any_of(x.begin(), x.end(), [](double v) { return std::isnan(v); }))
    std::nth_element(x.begin(), middle, x.end());  // NaN has no order: as before
  else
    select_in_place(x, below - offset);
  const double low = *middle;
  if (below + 1 >= n || position == double(below)) return low;
  const double high = *std::min_element(middle + 1, x.end());
  return low + (position - double(below)) * (high - low);
}

// A double's bits as an unsigned key of the same order (finite values).
std::uint64_t order_key(double v) {
  const auto bits = std::bit_cast<std::uint64_t>(v);
  return bits >> 63 ? ~bits : bits | (std::uint64_t{1} << 63);
}

// Long inputs are not copied: a histogram of the top 16 bits of the keys
// finds the bucket(s) holding the ranks the percentile needs, and only the
// values in them are gathered and ordered. The same order statistics, so the
// same result; for a night's channel this saves a copy of it and most of a
// selection over it. NaN (no order) leaves it to the general route.
constexpr std::size_t streamed_from = std::size_t{1} << 16;

template <class Value>
bool percentile_streamed(std::size_t n, Value value, double q, double& result) {
  // Neighbouring samples of a smooth signal share a bucket, and each
  // increment would wait for the one before: four histograms, one per
  // residue of the index mod 4, added up after.
  constexpr std::size_t buckets = std::size_t{1} << 16, lanes = 4;
  std::vector<std::uint32_t> lane_counts(lanes * buckets, 0);
  std::size_t i = 0;
  for (; i + lanes <= n; i += lanes)
    for (std::size_t lane = 0; lane < lanes; ++lane) {
      const double v = value(i + lane);
      if (std::isnan(v)) return false;
      ++lane_counts[lane * buckets + (order_key(v) >> 48)];
    }
  for (; i < n; ++i) {
    const double v = value(i);
    if (std::isnan(v)) return false;
    ++lane_counts[order_key(v) >> 48];
  }
  std::vector<std::uint32_t> counts(buckets);
  for (std::size_t b = 0; b < buckets; ++b)
    counts[b] = lane_counts[b] + lane_counts[buckets + b] + lane_counts[2 * buckets + b] + lane_counts[3 * buckets + b];
  const double position = q / 100.0 * double(n - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const std::size_t last_rank = std::min(n - 1, below + 1);
  std::size_t first_bucket = 0, offset = 0, seen = 0;
  for (; seen + counts[first_bucket] <= below; ++first_bucket) seen += counts[first_bucket];
  offset = seen;
  std::size_t last_bucket = first_bucket;
  for (seen += counts[last_bucket]; seen <= last_rank; seen += counts[++last_bucket]) {}
  std::vector<double> gathered;
  gathered.reserve(seen - offset);
  for (std::size_t i = 0; i < n; ++i) {
    const double v = value(i);
    const auto bucket = order_key(v) >> 48;
    if (bucket >= first_bucket && bucket <= last_bucket) gathered.push_back(v);
  }
  result = interpolate_ranks(gathered, n, offset, q);
  return true;
}

}  // namespace

double percentile_in_place(std::span<double> x, double q) {
  if (x.empty()) return NAN;
  return interpolate_ranks(x, x.size(), 0, q);
}

double MedianNear::operator()(std::span<double> x, double guess) {
  const std::size_t n = x.size();
  constexpr std::size_t worth_it = 64;
  if (n < worth_it || !std::isfinite(guess)) return percentile_in_place(x, 50.0);
  if (!(window_ > 0 && std::isfinite(window_))) {
    const auto [low, high] = std::minmax_element(x.begin(), x.end());
    window_ = 4.0 * (*high - *low) / double(n);  // a few values' spacing, were they spread evenly
    if (!(window_ > 0 && std::isfinite(window_))) return percentile_in_place(x, 50.0);
  }
  inside_.resize(n);
  const std::size_t below = (n - 1) / 2;  // numpy's ranks: below, and below + 1 for an even count
  const std::size_t needed = n % 2 == 0 ? below + 1 : below;
  for (int attempt = 0; attempt < 4; ++attempt) {
    const double low = guess - window_, high = guess + window_;
    std::size_t under = 0, inside = 0, over = 0;
    double* gathered = inside_.data();
    for (std::size_t i = 0; i < n; ++i) {
      const double v = x[i];
      // Without branches: which side a value falls is unpredictable.
      const std::size_t is_under = v < low, is_over = v > high;
      gathered[inside] = v;  // kept where it lies in the window
      inside += std::size_t{v >= low} & std::size_t{v <= high};
      under += is_under;
      over += is_over;
    }
    if (under + inside + over != n) break;  // NaN: no order
    if (under <= below && needed < under + inside) {
      if (inside > n / 8) window_ *= 0.5;
      return interpolate_ranks(std::span<double>(gathered, inside), n, under, 50.0);
    }
    window_ *= 4.0;
  }
  return percentile_in_place(x, 50.0);
}

double percentile(std::span<const double> x, double q) {
  if (x.empty()) return NAN;
  double result = 0;
  if (x.size() >= streamed_from && percentile_streamed(x.size(), [x](std::size_t i) { return x[i]; }, q, result))
    return result;
  std::vector<double> copy(x.begin(), x.end());
  return percentile_in_place(copy, q);
}

double median(std::span<const double> x) { return percentile(x, 50.0); }

double robust_sd(std::span<const double> x) {
  if (x.size() >= streamed_from) {
    const double centre = median(x);
    double mad = 0;
    if (!std::isnan(centre) &&
        percentile_streamed(x.size(), [x, centre](std::size_t i) { return std::abs(x[i] - centre); }, 50.0, mad))
      return 1.4826 * mad;
  }
  std::vector<double> work(x.begin(), x.end());
  const double centre = percentile_in_place(work, 50.0);
  for (double& v : work) v = std::abs(v - centre);
  return 1.4826 * percentile_in_place(work, 50.0);
}

}  // namespace bcg::dsp::detail
