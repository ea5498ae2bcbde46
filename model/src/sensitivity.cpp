#include "bcg/model/sensitivity.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

#include <boost/math/distributions/normal.hpp>
#include <boost/random/sobol.hpp>

namespace bcg::model {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t npos = static_cast<std::size_t>(-1);

// Draws in [0, n) from the 64-bit Mersenne Twister, whose sequence the C++
// standard fixes (unlike the distributions'), so designs and bootstrap
// draws are the same with every standard library. The modulo bias is below
// n / 2^64.
std::size_t draw_below(std::mt19937_64& rng, std::size_t n) { return static_cast<std::size_t>(rng() % n); }

// z such that P(|Z| < z) = confidence for a standard normal Z.
double two_sided_z(double confidence) {
  if (!(confidence > 0.0 && confidence < 1.0)) throw std::invalid_argument("confidence must be in (0, 1)");
  return boost::math::quantile(boost::math::normal(), 0.5 + confidence / 2.0);
}

double mean(std::span<const double> x) {
  return x.empty() ? nan : std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
}

// Standard deviation with n - 1 (numpy's ddof=1, as SALib reports sigma and confidence).
double sample_sd(std::span<const double> x) {
  if (x.size() < 2) return nan;
  const double m = mean(x);
  double sum = 0.0;
  for (double v : x) sum += (v - m) * (v - m);
  return std::sqrt(sum / static_cast<double>(x.size() - 1));
}

}  // namespace

std::vector<double> scale(std::span<const double> unit_point, std::span<const Bounds> bounds) {
  if (unit_point.size() != bounds.size()) throw std::invalid_argument("scale: one bound per coordinate");
  std::vector<double> out(unit_point.size());
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = bounds[i].low + unit_point[i] * (bounds[i].high - bounds[i].low);
  return out;
}

MorrisDesign morris_design(std::size_t parameters, std::size_t trajectories, int levels, std::uint64_t seed) {
  if (parameters < 1) throw std::invalid_argument("morris_design: at least one parameter");
  if (trajectories < 2) throw std::invalid_argument("morris_design: at least two trajectories");
  if (levels < 2 || levels % 2 != 0) throw std::invalid_argument("morris_design: an even number of levels >= 2");
  MorrisDesign d;
  d.parameters = parameters;
  d.trajectories = trajectories;
  d.levels = levels;
  const double grid = 1.0 / (levels - 1);
  // Morris (1991): with p even and delta = p / (2 (p - 1)), every level is
  // reached with equal probability and x + delta stays on the grid.
  d.delta = levels / (2.0 * (levels - 1));
  const int step_levels = levels / 2;  // the delta is this many grid steps
  d.points.reserve(trajectories * (parameters + 1) * parameters);
  d.changed.reserve(trajectories * (parameters + 1));
  std::mt19937_64 rng(seed);
  std::vector<int> level(parameters);
  std::vector<int> direction(parameters);
  std::vector<std::size_t> order(parameters);
  for (std::size_t t = 0; t < trajectories; ++t) {
    // A random base level x* in {0 .. p/2 - 1}, a random direction per
    // parameter (start at x* going up or at x* + delta going down), and a
    // random order of the steps: Campolongo et al. (2007), section 2.
    for (std::size_t i = 0; i < parameters; ++i) {
      const int base = static_cast<int>(draw_below(rng, static_cast<std::size_t>(step_levels)));
      direction[i] = draw_below(rng, 2) ? 1 : -1;
      level[i] = direction[i] > 0 ? base : base + step_levels;
    }
    std::iota(order.begin(), order.end(), std::size_t{0});
    for (std::size_t i = parameters; i > 1; --i) std::swap(order[i - 1], order[draw_below(rng, i)]);  // Fisher-Yates
    auto emit = [&](std::size_t changed) {
      for (int l : level) d.points.push_back(l * grid);
      d.changed.push_back(changed);
    };
    emit(npos);
    for (std::size_t i : order) {
      level[i] += direction[i] * step_levels;
      emit(i);
    }
  }
  return d;
}

MorrisEffects morris_effects(const MorrisDesign& design, std::span<const double> outputs,
                             const BootstrapConfig& bootstrap) {
  if (outputs.size() != design.runs()) throw std::invalid_argument("morris_effects: one output per run");
  const std::size_t k = design.parameters;
  std::vector<std::vector<double>> effects(k);
  for (std::size_t r = 1; r < design.runs(); ++r) {
    const std::size_t i = design.changed[r];
    if (i == npos || !std::isfinite(outputs[r]) || !std::isfinite(outputs[r - 1])) continue;
    // The step went up or down by delta: the effect is always (y(x + delta) - y(x)) / delta.
    const double step = design.points[r * k + i] - design.points[(r - 1) * k + i];
    effects[i].push_back((outputs[r] - outputs[r - 1]) / step);
  }
  const double z = two_sided_z(bootstrap.confidence);
  std::mt19937_64 rng(bootstrap.seed);
  MorrisEffects m;
  for (std::size_t i = 0; i < k; ++i) {
    const auto& ee = effects[i];
    std::vector<double> magnitude(ee.size());
    std::transform(ee.begin(), ee.end(), magnitude.begin(), [](double v) { return std::abs(v); });
    m.mu.push_back(mean(ee));
    m.mu_star.push_back(mean(magnitude));
    m.sigma.push_back(sample_sd(ee));
    m.effects.push_back(ee.size());
    // The bootstrap of mu* resamples the effects (as SALib does).
    double conf = nan;
    if (ee.size() >= 2 && bootstrap.resamples >= 2) {
      std::vector<double> means(bootstrap.resamples);
      for (auto& v : means) {
        double sum = 0.0;
        for (std::size_t n = 0; n < ee.size(); ++n) sum += magnitude[draw_below(rng, ee.size())];
        v = sum / static_cast<double>(ee.size());
      }
      conf = z * sample_sd(means);
    }
    m.mu_star_conf.push_back(conf);
  }
  return m;
}

SaltelliDesign saltelli_design(std::size_t parameters, std::size_t base_samples, std::size_t skip) {
  if (parameters < 1) throw std::invalid_argument("saltelli_design: at least one parameter");
  if (base_samples < 2) throw std::invalid_argument("saltelli_design: at least two base samples");
  // Beyond the table's dimensions (3,667 in Boost 1.74) the engine throws std::invalid_argument.
  SaltelliDesign d;
  d.parameters = parameters;
  d.base_samples = base_samples;
  if (skip == npos) {
    skip = 16;
    while (skip < base_samples) skip *= 2;
  }
  d.skipped = skip;
  const std::size_t k = parameters;
  boost::random::sobol sequence(2 * k);
  // Boost's engine leaves out the sequence's point 0 (the origin): its
  // first output after seed(n) is point n + 1.
  if (skip > 0) sequence.seed(skip - 1);
  std::vector<double> row(2 * k);
  d.points.reserve(base_samples * (k + 2) * k);
  for (std::size_t j = 0; j < base_samples; ++j) {
    // The engine's 64-bit integers, kept to the top 53 bits: an exact double in [0, 1).
    const bool origin = skip == 0 && j == 0;
    for (auto& u : row) u = origin ? 0.0 : static_cast<double>(sequence() >> 11) * 0x1p-53;
    const double* a = row.data();
    const double* b = row.data() + k;
    d.points.insert(d.points.end(), a, a + k);
    for (std::size_t i = 0; i < k; ++i) {
      d.points.insert(d.points.end(), a, a + k);
      d.points[d.points.size() - k + i] = b[i];
    }
    d.points.insert(d.points.end(), b, b + k);
  }
  return d;
}

namespace {

// The outputs of one complete block: f(A), f(AB^1..k), f(B).
struct Block {
  const double* y;
};

struct Estimate {
  std::vector<double> S1, ST;
  double variance;
};

// Saltelli et al. (2010) first order and Jansen (1999) total, over the
// blocks listed in `which` (repeats allowed, for the bootstrap).
//
// The first order is taken on outputs centred on the mean m of f(A) and f(B):
// mean (f(B) - m)(f(AB^i) - f(A)). Subtracting a constant changes only the
// term m mean (f(AB^i) - f(A)), whose expectation is zero, so the estimator
// keeps its target (m estimated from the same blocks adds a bias of about
// (ST - S1) / 2N, 1e-4 here); uncentred, that term's spread grows with the
// output's mean (LV EF, about 56 %, had a 95 % half-width of 1.2 for
// S1 = 0.69 at N = 1024). Jansen's total and the variance do not change.
// m is the mean of the blocks in `which`, so each bootstrap resample centres
// on its own mean: the bootstrap repeats the whole estimator, centring
// included, as the point estimate does it on all the blocks.
Estimate estimate(const std::vector<Block>& blocks, std::span<const std::size_t> which, std::size_t k) {
  const double n = static_cast<double>(which.size());
  // Var f over A and B together, as SALib takes it (population variance).
  double sum = 0.0;
  for (std::size_t j : which) sum += blocks[j].y[0] + blocks[j].y[k + 1];
  const double m = sum / (2.0 * n);
  double squares = 0.0;
  for (std::size_t j : which) {
    const double a = blocks[j].y[0] - m, b = blocks[j].y[k + 1] - m;
    squares += a * a + b * b;
  }
  Estimate e{std::vector<double>(k), std::vector<double>(k), squares / (2.0 * n)};
  for (std::size_t i = 0; i < k; ++i) {
    double first = 0.0, total = 0.0;
    for (std::size_t j : which) {
      const double fa = blocks[j].y[0], fab = blocks[j].y[1 + i], fb = blocks[j].y[k + 1];
      first += (fb - m) * (fab - fa);
      total += (fa - fab) * (fa - fab);
    }
    const bool varies = e.variance > 0.0;
    e.S1[i] = varies ? first / n / e.variance : nan;
    e.ST[i] = varies ? total / (2.0 * n) / e.variance : nan;
  }
  return e;
}

}  // namespace

SobolIndices sobol_indices(const SaltelliDesign& design, std::span<const double> outputs,
                           const BootstrapConfig& bootstrap) {
  const std::size_t k = design.parameters, width = k + 2;
  if (outputs.size() != design.base_samples * width) throw std::invalid_argument("sobol_indices: one output per run");
  std::vector<Block> blocks;
  for (std::size_t j = 0; j < design.base_samples; ++j) {
    const double* y = outputs.data() + j * width;
    if (std::all_of(y, y + width, [](double v) { return std::isfinite(v); })) blocks.push_back({y});
  }
  SobolIndices s;
  s.blocks_used = blocks.size();
  if (blocks.size() < 2) {
    s.S1 = s.S1_conf = s.ST = s.ST_conf = std::vector<double>(k, nan);
    s.variance = nan;
    return s;
  }
  std::vector<std::size_t> all(blocks.size());
  std::iota(all.begin(), all.end(), std::size_t{0});
  Estimate point = estimate(blocks, all, k);
  s.S1 = point.S1;
  s.ST = point.ST;
  s.variance = point.variance;
  s.S1_conf = s.ST_conf = std::vector<double>(k, nan);
  if (bootstrap.resamples < 2) return s;
  // Resampling whole blocks keeps each A, B and AB^i together (SALib's bootstrap).
  const double z = two_sided_z(bootstrap.confidence);
  std::mt19937_64 rng(bootstrap.seed);
  std::vector<std::vector<double>> s1(k), st(k);
  std::vector<std::size_t> which(blocks.size());
  for (std::size_t b = 0; b < bootstrap.resamples; ++b) {
    for (auto& j : which) j = draw_below(rng, blocks.size());
    const Estimate e = estimate(blocks, which, k);
    for (std::size_t i = 0; i < k; ++i) {
      if (std::isfinite(e.S1[i])) s1[i].push_back(e.S1[i]);
      if (std::isfinite(e.ST[i])) st[i].push_back(e.ST[i]);
    }
  }
  for (std::size_t i = 0; i < k; ++i) {
    s.S1_conf[i] = z * sample_sd(s1[i]);
    s.ST_conf[i] = z * sample_sd(st[i]);
  }
  return s;
}

}  // namespace bcg::model
