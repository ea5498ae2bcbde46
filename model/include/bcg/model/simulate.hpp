// The closed-loop simulation: the circuit's residual equations solved with
// SUNDIALS CVODE (BDF, dense direct solver, analytic Jacobian), stopped at
// every activation discontinuity and at every valve switch (root functions).
//
//   const auto& circuit = bcg::model::default_circuit();
//   bcg::model::SimulationConfig config;            // 8 cycles, rtol 1e-6, 1 ms
//   auto sim = bcg::model::simulate(circuit, circuit.parameters, config);
//   double sv = sim.metrics.left.SV;                 // ml, last cycle
//   auto cycle = sim.last_cycle();                   // first sample, count
//
// Units are the paper's: ml, ml/s, mmHg, s, g cm (f_D), g cm/s (f_V), dyne (f_A).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "bcg/model/circuit.hpp"

namespace bcg::model {

struct SimulationConfig {
  int cycles = 8;              ///< cardiac cycles to run (the paper: 8)
  bool steady = false;         ///< run until periodic instead (see steady_tolerance)
  double steady_tolerance = 1e-4;  ///< max relative change of any volume over one cycle
  int max_cycles = 1000;       ///< for steady
  double rtol = 1e-6;          ///< CVODE relative tolerance
  double atol = 0.0;           ///< absolute (ml, ml/s); 0: rtol x nominal_magnitude
  /// The magnitude (ml, ml/s) the default absolute tolerance is relative to,
  /// as Modelica tools take tolerance x nominal: the order of the circuit's
  /// smaller volumes (2 to 50 ml in the arteries) and of its flows.
  static constexpr double nominal_magnitude = 10.0;
  double dt = 1e-3;            ///< output step (s); rounded so a cycle holds whole steps
  /// Keep only the last cycle in the series (with two samples before it and the
  /// closing one): all that the commands write or compare, and a parameter
  /// study needs; recording is about 30 % of a run. The last cycle's samples
  /// and the metrics are a full record's (volume_drift then covers the
  /// solver's steps and the samples kept).
  bool keep_only_last_cycle = false;
};

struct VentricleMetrics {
  double EDV = 0, ESV = 0, SV = 0;  ///< ml: max, min and their difference over the cycle
  double EF = 0;                    ///< percent: 100 SV / EDV
  double CO = 0;                    ///< l/min: 60 / Tc x SV / 1000
  double EDP = 0;                   ///< mmHg at the last sample before activation starts
};

struct Metrics {
  VentricleMetrics left, right;
  double aortic_systolic = 0, aortic_diastolic = 0, aortic_mean = 0;  ///< mmHg
  double pulmonary_artery_EDP = 0;  ///< mmHg, same instant as EDP (NaN without that node)
  int cycles = 0;                   ///< cycles run
  double volume_drift = 0;          ///< max |total volume - initial| / initial, over every solver step and sample kept
};

struct SolverStats {
  long steps = 0, rhs_evaluations = 0, jacobian_evaluations = 0, error_test_failures = 0;
  long valve_switches = 0, restarts = 0;
};

/// The absolute tolerance a run uses: config.atol, or its default.
inline double effective_atol(const SimulationConfig& config) {
  return config.atol > 0 ? config.atol : config.rtol * SimulationConfig::nominal_magnitude;
}

/// Every sample of the run, t = 0 .. cycles x Tc inclusive (or from just before
/// the last cycle, with keep_only_last_cycle). Series are indexed
/// [variable][sample] in circuit order (nodes; branches).
struct Simulation {
  std::vector<std::string> node_names, branch_names;
  double dt = 0;                    ///< actual output step: Tc / samples_per_cycle
  std::size_t samples_per_cycle = 0;
  std::vector<double> time_s;
  std::vector<std::vector<double>> volume_ml, pressure_mmHg, flow_ml_s;
  std::vector<double> fD_g_cm;      ///< rho_b sum V_i y_i
  std::vector<double> fV_g_cm_s;    ///< central differences of f_D at dt (numpy.gradient)
  std::vector<double> fA_dyne;      ///< central differences of f_V
  std::vector<double> fV_exact_g_cm_s;  ///< rho_b sum y_i dV_i/dt from the equations
  std::vector<double> fA_exact_dyne;    ///< rho_b sum y_i d2V_i/dt2 from the equations
  Metrics metrics;
  SolverStats stats;

  struct Range { std::size_t first = 0, count = 0; };
  /// The last full cycle [t_end - Tc, t_end): the periodic result the paper reports.
  Range last_cycle() const { return {time_s.size() - 1 - samples_per_cycle, samples_per_cycle}; }
};

/// Runs the circuit. Throws bcg::Error for invalid parameters (naming them)
/// or a solver failure (naming the time reached and CVODE's message).
Simulation simulate(const Circuit& circuit, const Parameters& parameters,
                    const SimulationConfig& config = {});

}  // namespace bcg::model
