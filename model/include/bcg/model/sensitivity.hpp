// Global sensitivity analysis: the designs (which points to run) and the
// estimators (what the outputs say), as pure functions on the unit cube.
//
//   auto design = bcg::model::saltelli_design(/*parameters=*/3, /*base_samples=*/1024);
//   std::vector<double> y(design.runs());
//   for (std::size_t r = 0; r < design.runs(); ++r) y[r] = f(design.point(r));  // in [0, 1)^k
//   auto indices = bcg::model::sobol_indices(design, y, {.seed = 1});
//   indices.S1[0];  indices.ST[0];  indices.S1_conf[0];
//
//   auto morris = bcg::model::morris_design(k, /*trajectories=*/20, /*levels=*/4, /*seed=*/1);
//   auto effects = bcg::model::morris_effects(morris, outputs);   // mu, mu*, sigma
//
// Points are in the unit cube; scale() maps them to parameter bounds. An
// output that is NaN (a failed run, an absent feature) is left out: for
// Sobol the whole block of k + 2 runs it belongs to, for Morris the
// elementary effects it takes part in. Every result depends only on the
// design, the outputs in run order and the seed, so a study split over
// threads or machines gives the same numbers bit for bit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace bcg::model {

struct Bounds {
  double low = 0.0, high = 1.0;
};

/// Points in [0, 1]^parameters, row-major: point r is points[r * parameters ...].
struct Design {
  std::size_t parameters = 0;
  std::vector<double> points;
  std::size_t runs() const { return parameters ? points.size() / parameters : 0; }
  std::span<const double> point(std::size_t run) const {
    return {points.data() + run * parameters, parameters};
  }
};

/// low + u (high - low) for each coordinate.
std::vector<double> scale(std::span<const double> unit_point, std::span<const Bounds> bounds);

// ---- Morris (1991) elementary effects, with mu* of Campolongo et al. (2007) ----

struct MorrisDesign : Design {
  std::size_t trajectories = 0;
  int levels = 0;        ///< p: the grid {0, 1/(p-1), ..., 1}
  double delta = 0.0;    ///< the step p / (2 (p - 1)) (Morris 1991)
  /// Per run: the parameter changed from the previous run of its trajectory
  /// (the first run of a trajectory: npos).
  std::vector<std::size_t> changed;
};

/// `trajectories` one-at-a-time paths of parameters + 1 points on a p-level
/// grid; each step moves one parameter, in random order, by +delta or -delta.
/// `levels` must be even and >= 2; parameters >= 1; trajectories >= 2.
MorrisDesign morris_design(std::size_t parameters, std::size_t trajectories, int levels, std::uint64_t seed);

struct MorrisEffects {
  std::vector<double> mu;            ///< mean elementary effect
  std::vector<double> mu_star;       ///< mean absolute elementary effect (Campolongo 2007)
  std::vector<double> sigma;         ///< standard deviation (n - 1), NaN below 2 effects
  std::vector<double> mu_star_conf;  ///< half-width of the bootstrap interval of mu*
  std::vector<std::size_t> effects;  ///< elementary effects used per parameter
};

struct BootstrapConfig {
  std::size_t resamples = 100;  ///< SALib's default
  double confidence = 0.95;     ///< conf = z((1 + confidence) / 2) x bootstrap standard deviation
  std::uint64_t seed = 1;
};

/// Elementary effects d_i = (y(x + delta e_i) - y(x)) / delta on the unit
/// scale (as SALib reports them); outputs[r] belongs to design.point(r).
MorrisEffects morris_effects(const MorrisDesign& design, std::span<const double> outputs,
                             const BootstrapConfig& bootstrap = {});

// ---- Sobol indices: Saltelli sampling, Saltelli (2010) S1, Jansen (1999) ST ----

struct SaltelliDesign : Design {
  std::size_t base_samples = 0;  ///< N: runs = N (parameters + 2)
  std::size_t skipped = 0;       ///< points of the Sobol sequence skipped before the first
};

/// Rows of a 2k-dimensional Sobol sequence (Joe-Kuo direction numbers)
/// split into A (first k columns) and B (last k); block j holds, in order,
/// A_j, AB_j^1 ... AB_j^k (A_j with column i from B_j), B_j. `skip`: points
/// skipped first; default (npos) the largest of 16 and the smallest power of
/// two >= N, as SALib does. base_samples >= 2.
SaltelliDesign saltelli_design(std::size_t parameters, std::size_t base_samples,
                               std::size_t skip = static_cast<std::size_t>(-1));

struct SobolIndices {
  std::vector<double> S1, S1_conf, ST, ST_conf;
  std::size_t blocks_used = 0;  ///< base samples whose k + 2 outputs are all finite
  double variance = 0.0;        ///< of f over A and B together
};

/// First order V_i = mean f(B)(f(AB^i) - f(A)) (Saltelli et al. 2010, Table 2)
/// and total E_i = mean (f(A) - f(AB^i))^2 / 2 (Jansen 1999), each over Var f,
/// with f centred on the mean of f(A) and f(B) (the same targets, and a
/// narrower spread of V_i when f is far from zero); confidence half-widths by
/// bootstrapping the blocks, each resample centred on its own mean. NaN where
/// fewer than two blocks are complete or the output does not vary.
SobolIndices sobol_indices(const SaltelliDesign& design, std::span<const double> outputs,
                           const BootstrapConfig& bootstrap = {});

}  // namespace bcg::model
