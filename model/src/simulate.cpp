#include "bcg/model/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "bcg/error.hpp"
#include "equations.hpp"
#include "sundials_kernels.hpp"

namespace bcg::model {
namespace {

using detail::CompiledCircuit;
using detail::ModeCache;
using detail::ModeSystem;

std::string seconds(double t) {
  std::ostringstream out;
  out.precision(9);
  out << "t = " << t << " s";
  return out.str();
}

// The integrator's view of the circuit: which valves conduct, and which
// activation formula holds on the current segment (systole or diastole), so
// the right-hand side stays smooth up to the segment's end.
struct Problem {
  const CompiledCircuit& circuit;
  ModeCache modes;
  std::uint32_t open_valves = 0;
  const ModeSystem* mode = nullptr;
  double cycle_start = 0;
  bool systolic = true;
  std::vector<double> activations, activation_rates;

  explicit Problem(const CompiledCircuit& c)
      : circuit(c), modes(c), activations(c.chambers.size()), activation_rates(c.chambers.size()) {}

  // The activations at t. CVODE evaluates the right-hand side, the Jacobian
  // and the roots several times at one t: the tanh are computed once.
  void set_time(double t) {
    if (t == activations_time_) return;
    activations_time_ = t;
    rates_time_ = std::numeric_limits<double>::quiet_NaN();
    const double phase = std::min(t - cycle_start, circuit.systole * (1 - 1e-15));
    for (std::size_t k = 0; k < activations.size(); ++k)
      activations[k] = systolic ? detail::activation(phase, circuit.activation_rates[k], circuit) : 0.0;
  }
  /// The activations and their rates of change at t (the recorder's f_A needs da/dt).
  void set_time_and_rates(double t) {
    if (t == rates_time_) return;
    activations_time_ = rates_time_ = t;
    const double phase = std::min(t - cycle_start, circuit.systole * (1 - 1e-15));
    for (std::size_t k = 0; k < activations.size(); ++k) {
      if (systolic)
        detail::activation_and_rate(phase, circuit.activation_rates[k], circuit, activations[k], activation_rates[k]);
      else
        activations[k] = activation_rates[k] = 0.0;
    }
  }
  /// Enters a systolic or diastolic segment of the cycle starting at cycle_start.
  void set_segment(double start, bool is_systolic) {
    cycle_start = start;
    systolic = is_systolic;
    activations_time_ = rates_time_ = std::numeric_limits<double>::quiet_NaN();
  }
  void use_mode(std::uint32_t open) {
    open_valves = open;
    mode = &modes.get(open);
  }

  // P_from - P_to of every valve in the current mode: positive means "wants to conduct".
  void valve_drives(const double* y, double* out) { mode->valve_drives(activations, y, out); }

  // The valve states consistent at (t, y): each valve conducts iff its drive is
  // positive in the resulting configuration; `forced` valves keep their state.
  void settle_valves(const double* y, std::uint32_t forced) {
    std::vector<double> drive(circuit.valves.size());
    for (std::size_t iteration = 0; iteration <= 2 * circuit.valves.size() + 1; ++iteration) {
      valve_drives(y, drive.data());
      std::uint32_t next = open_valves;
      for (std::size_t v = 0; v < drive.size(); ++v) {
        const std::uint32_t bit = 1u << v;
        if (forced & bit) continue;
        if (drive[v] > 0) next |= bit;
        if (drive[v] < 0) next &= ~bit;
      }
      if (next == open_valves) return;
      use_mode(next);
    }
  }

 private:
  double activations_time_ = std::numeric_limits<double>::quiet_NaN();
  double rates_time_ = std::numeric_limits<double>::quiet_NaN();
};

int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user) {
  auto& p = *static_cast<Problem*>(user);
  p.set_time(t);
  p.mode->derivative(p.activations, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  return 0;
}

int jacobian(sunrealtype t, N_Vector, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
  auto& p = *static_cast<Problem*>(user);
  p.set_time(t);
  p.mode->jacobian(p.activations, SUNDenseMatrix_Data(J), p.circuit.state_size);
  return 0;
}

int valve_roots(sunrealtype t, N_Vector y, sunrealtype* gout, void* user) {
  auto& p = *static_cast<Problem*>(user);
  p.set_time(t);
  p.valve_drives(N_VGetArrayPointer(y), gout);
  return 0;
}

void remember_error(int, const char* module, const char* function, char* message, void* user) {
  auto& text = *static_cast<std::string*>(user);
  text = std::string(module) + " " + function + ": " + message;
}

// SUNDIALS objects, released in reverse order.
struct Sundials {
  SUNContext context = nullptr;
  N_Vector y = nullptr;
  SUNMatrix matrix = nullptr;
  SUNLinearSolver solver = nullptr;
  void* cvode = nullptr;
  N_Vector sample = nullptr;
  ~Sundials() {
    if (cvode) CVodeFree(&cvode);
    if (sample) N_VDestroy(sample);
    if (solver) SUNLinSolFree(solver);
    if (matrix) SUNMatDestroy(matrix);
    if (y) N_VDestroy(y);
    if (context) SUNContext_Free(&context);
  }
};

class Integrator {
 public:
  Integrator(const CompiledCircuit& c, const SimulationConfig& config) : problem_(c), n_(c.state_size) {
    if (SUNContext_Create(nullptr, &s_.context) != 0) fail_data("solver", "no SUNDIALS context", "memory");
    s_.y = N_VNew_Serial(static_cast<sunindextype>(n_), s_.context);
    s_.sample = N_VNew_Serial(static_cast<sunindextype>(n_), s_.context);
    s_.matrix = SUNDenseMatrix(static_cast<sunindextype>(n_), static_cast<sunindextype>(n_), s_.context);
    if (s_.y && s_.sample && s_.matrix) {
      detail::use_compiled_vector_kernels(s_.y);  // before CVodeInit clones y
      detail::use_compiled_vector_kernels(s_.sample);
      detail::use_compiled_matrix_kernels(s_.matrix);
      s_.solver = detail::dense_lu_solver(s_.matrix, s_.context);
    }
    s_.cvode = CVodeCreate(CV_BDF, s_.context);
    if (!s_.y || !s_.sample || !s_.matrix || !s_.solver || !s_.cvode) fail_data("solver", "SUNDIALS objects not created", "memory");
    std::copy(c.initial_state.begin(), c.initial_state.end(), N_VGetArrayPointer(s_.y));
    check(CVodeInit(s_.cvode, rhs, 0.0, s_.y), 0.0);
    CVodeSetErrHandlerFn(s_.cvode, remember_error, &message_);
    check(CVodeSStolerances(s_.cvode, config.rtol, effective_atol(config)), 0.0);
    check(CVodeSetUserData(s_.cvode, &problem_), 0.0);
    check(CVodeSetLinearSolver(s_.cvode, s_.solver, s_.matrix), 0.0);
    check(CVodeSetJacFn(s_.cvode, jacobian), 0.0);
    check(CVodeSetMaxNumSteps(s_.cvode, 100000), 0.0);
    if (!c.valves.empty()) {
      check(CVodeRootInit(s_.cvode, static_cast<int>(c.valves.size()), valve_roots), 0.0);
      CVodeSetNoInactiveRootWarn(s_.cvode);
    }
    roots_.resize(c.valves.size());
    problem_.use_mode(0);
    initial_volume_ = total_volume(y());
  }

  const double* y() const { return N_VGetArrayPointer(s_.y); }
  /// max |total volume - initial| / initial over every step so far.
  double volume_drift() const { return volume_drift_; }
  double t() const { return t_; }
  Problem& problem() { return problem_; }
  SolverStats stats() {
    SolverStats total = stats_;
    add_counters(total);
    return total;
  }

  /// Enters the segment starting at the current time: systole or diastole of `cycle_start`'s cycle.
  void begin_segment(double cycle_start, bool systolic, double end) {
    problem_.set_segment(cycle_start, systolic);
    problem_.set_time(t_);
    problem_.settle_valves(y(), 0);
    segment_end_ = end;
    restart();
  }

  /// Integrates to the segment's end one step at a time, switching valves at
  /// their roots; record(t, y) is called at each of `times` (ascending, within
  /// [segment start, end)) from CVODE's own interpolating polynomial.
  template <class Record>
  void run_segment(const double* times, std::size_t count, Record&& record) {
    std::size_t next = 0;
    for (; next < count && times[next] <= t_ + rounding(t_); ++next) record(times[next], y());
    while (segment_end_ - t_ > rounding(segment_end_)) {
      double reached = t_;
      const int flag = CVode(s_.cvode, segment_end_, s_.y, &reached, CV_ONE_STEP);
      if (flag < 0)
        fail_data(seconds(reached), "a solver failure (" + message_ + ")",
                  "parameters for which the circulation can be integrated");
      for (; next < count && times[next] <= reached; ++next) {
        check(CVodeGetDky(s_.cvode, times[next], 0, s_.sample), times[next]);
        record(times[next], N_VGetArrayPointer(s_.sample));
      }
      t_ = reached;
      track_volume(y());
      if (flag == CV_ROOT_RETURN) switch_valves();
    }
    t_ = segment_end_;
    for (; next < count; ++next) record(times[next], y());  // only rounding can leave any
  }

 private:
  double total_volume(const double* y) const {
    double total = 0;
    for (std::size_t k = 0; k < problem_.circuit.nodes.size(); ++k) total += y[k];
    return total;
  }
  void track_volume(const double* y) {
    volume_drift_ = std::max(volume_drift_, std::abs(total_volume(y) - initial_volume_) / std::abs(initial_volume_));
  }
  void check(int flag, double t) {
    if (flag < 0) fail_data(seconds(t), "a solver set-up failure (" + message_ + ")", "a valid configuration");
  }
  static double rounding(double t) { return 1e-12 * std::max(1.0, std::abs(t)); }
  void switch_valves() {
    CVodeGetRootInfo(s_.cvode, roots_.data());
    std::uint32_t toggled = 0;
    for (std::size_t v = 0; v < roots_.size(); ++v)
      if (roots_[v] != 0) toggled |= 1u << v;
    problem_.set_time(t_);
    problem_.use_mode(problem_.open_valves ^ toggled);
    problem_.settle_valves(y(), toggled);
    stats_.valve_switches += __builtin_popcount(toggled);
    restart();
  }
  void add_counters(SolverStats& into) {
    long v = 0;
    CVodeGetNumSteps(s_.cvode, &v), into.steps += v;
    CVodeGetNumRhsEvals(s_.cvode, &v), into.rhs_evaluations += v;
    CVodeGetNumJacEvals(s_.cvode, &v), into.jacobian_evaluations += v;
    CVodeGetNumErrTestFails(s_.cvode, &v), into.error_test_failures += v;
  }
  // The right-hand side changes at a valve switch or a segment boundary: start afresh.
  void restart() {
    add_counters(stats_);
    ++stats_.restarts;
    check(CVodeReInit(s_.cvode, t_, s_.y), t_);
    check(CVodeSetStopTime(s_.cvode, segment_end_), t_);
    if (!roots_.empty()) {
      std::vector<int> direction(roots_.size());
      for (std::size_t v = 0; v < roots_.size(); ++v)
        direction[v] = (problem_.open_valves >> v) & 1u ? -1 : 1;
      CVodeSetRootDirection(s_.cvode, direction.data());
    }
  }

  Sundials s_;
  Problem problem_;
  std::size_t n_;
  double t_ = 0, segment_end_ = 0;
  double initial_volume_ = 0, volume_drift_ = 0;
  std::vector<int> roots_;
  SolverStats stats_;
  std::string message_ = "no message";
};

// numpy.gradient with unit spacing dt: central inside, one-sided at the ends.
std::vector<double> gradient(const std::vector<double>& f, double dt) {
  const std::size_t n = f.size();
  std::vector<double> d(n, 0.0);
  if (n < 2) return d;
  d[0] = (f[1] - f[0]) / dt;
  d[n - 1] = (f[n - 1] - f[n - 2]) / dt;
  for (std::size_t i = 1; i + 1 < n; ++i) d[i] = (f[i + 1] - f[i - 1]) / (2 * dt);
  return d;
}

// Stores the sample at the current time: states, pressures, flows and BCG.
// The series are sized ahead (a run's sample count is known per cycle), so a
// sample is written in place rather than appended to some fifty vectors.
class Recorder {
 public:
  Recorder(const CompiledCircuit& c, Simulation& sim)
      : c_(c), sim_(sim), yp_(c.state_size), ypp_(c.state_size), ft_(c.state_size), p_(c.nodes.size()),
        q_(c.branches.size()) {
    sim_.volume_ml.resize(c.nodes.size());
    sim_.pressure_mmHg.resize(c.nodes.size());
    sim_.flow_ml_s.resize(c.branches.size());
  }

  /// Makes room for `more` samples after those recorded.
  void make_room(std::size_t more) {
    const std::size_t needed = count_ + more;
    if (needed <= sim_.time_s.size()) return;
    resize_series(std::max(needed, 2 * sim_.time_s.size()));
  }
  /// Trims the series to the samples recorded.
  void finish() { resize_series(count_); }
  /// Forgets all but the last `kept` samples.
  void keep_last(std::size_t kept) {
    kept = std::min(kept, count_);
    const std::size_t first = count_ - kept;
    auto shift = [&](std::vector<double>& series) {
      std::copy(series.begin() + static_cast<std::ptrdiff_t>(first),
                series.begin() + static_cast<std::ptrdiff_t>(count_), series.begin());
    };
    for (auto* series : {&sim_.time_s, &sim_.fD_g_cm, &sim_.fV_exact_g_cm_s, &sim_.fA_exact_dyne}) shift(*series);
    for (auto* group : {&sim_.volume_ml, &sim_.pressure_mmHg, &sim_.flow_ml_s})
      for (auto& series : *group) shift(series);
    count_ = kept;
  }

  void record(Problem& problem, double t, const double* y) {
    if (count_ == sim_.time_s.size()) make_room(1);
    const std::size_t i = count_++;
    problem.set_time_and_rates(t);
    const ModeSystem& mode = *problem.mode;
    mode.derivative(problem.activations, y, yp_.data());
    // y'' = G(t) y' + dG/dt y: the exact second derivative inside a segment.
    mode.derivative(problem.activations, yp_.data(), ypp_.data());
    for (std::size_t c = 0; c < problem.activations.size(); ++c)  // remove h (not multiplied by y')
      if (problem.activations[c] != 0.0)
        for (const auto& e : mode.h[c]) ypp_[e.row] -= problem.activations[c] * e.value;
    mode.time_derivative(problem.activation_rates, y, ft_.data());
    detail::pressures(c_, problem.activations, y, yp_.data(), p_.data());
    detail::flows(c_, problem.open_valves, y, p_.data(), q_.data());
    sim_.time_s[i] = t;
    double fd = 0, fv = 0, fa = 0;
    for (std::size_t k = 0; k < c_.nodes.size(); ++k) {
      sim_.volume_ml[k][i] = y[k];
      sim_.pressure_mmHg[k][i] = p_[k];
      if (c_.nodes[k].in_bcg) {
        fd += c_.nodes[k].y_cm * y[k];
        fv += c_.nodes[k].y_cm * yp_[k];
        fa += c_.nodes[k].y_cm * (ypp_[k] + ft_[k]);
      }
    }
    for (std::size_t b = 0; b < c_.branches.size(); ++b) sim_.flow_ml_s[b][i] = q_[b];
    sim_.fD_g_cm[i] = c_.blood_density * fd;
    sim_.fV_exact_g_cm_s[i] = c_.blood_density * fv;
    sim_.fA_exact_dyne[i] = c_.blood_density * fa;
  }

 private:
  void resize_series(std::size_t n) {
    for (auto* series : {&sim_.time_s, &sim_.fD_g_cm, &sim_.fV_exact_g_cm_s, &sim_.fA_exact_dyne}) series->resize(n);
    for (auto* group : {&sim_.volume_ml, &sim_.pressure_mmHg, &sim_.flow_ml_s})
      for (auto& series : *group) series.resize(n);
  }

  const CompiledCircuit& c_;
  Simulation& sim_;
  std::vector<double> yp_, ypp_, ft_, p_, q_;
  std::size_t count_ = 0;
};

VentricleMetrics ventricle(const Simulation& sim, std::size_t node, double period) {
  const auto range = sim.last_cycle();
  const auto& v = sim.volume_ml[node];
  const auto first = v.begin() + static_cast<std::ptrdiff_t>(range.first);
  const auto last = first + static_cast<std::ptrdiff_t>(range.count);
  VentricleMetrics m;
  m.EDV = *std::max_element(first, last);
  m.ESV = *std::min_element(first, last);
  m.SV = m.EDV - m.ESV;
  m.EF = 100.0 * m.SV / m.EDV;
  m.CO = 60.0 / period * m.SV / 1000.0;
  // End of diastole: the last sample before the next activation starts.
  m.EDP = sim.pressure_mmHg[node][range.first + range.count - 1];
  return m;
}

Metrics compute_metrics(const Circuit& circuit, const CompiledCircuit& c, const Simulation& sim, int cycles) {
  Metrics m;
  m.left = ventricle(sim, circuit.left_ventricle, c.period);
  m.right = ventricle(sim, circuit.right_ventricle, c.period);
  const auto range = sim.last_cycle();
  const auto& aorta = sim.pressure_mmHg[circuit.aorta];
  const auto first = aorta.begin() + static_cast<std::ptrdiff_t>(range.first);
  const auto last = first + static_cast<std::ptrdiff_t>(range.count);
  m.aortic_systolic = *std::max_element(first, last);
  m.aortic_diastolic = *std::min_element(first, last);
  double sum = 0;
  for (auto it = first; it != last; ++it) sum += *it;
  m.aortic_mean = sum / static_cast<double>(range.count);
  m.pulmonary_artery_EDP = circuit.pulmonary_artery < circuit.nodes.size()
                               ? sim.pressure_mmHg[circuit.pulmonary_artery][range.first + range.count - 1]
                               : std::numeric_limits<double>::quiet_NaN();
  m.cycles = cycles;
  double initial = 0;
  for (std::size_t k = 0; k < c.nodes.size(); ++k) initial += sim.volume_ml[k][0];
  for (std::size_t i = 0; i < sim.time_s.size(); ++i) {
    double total = 0;
    for (std::size_t k = 0; k < c.nodes.size(); ++k) total += sim.volume_ml[k][i];
    m.volume_drift = std::max(m.volume_drift, std::abs(total - initial) / std::abs(initial));
  }
  return m;
}

void check_config(const SimulationConfig& config) {
  auto positive = [](double v, const char* name, const char* what) {
    if (!(std::isfinite(v) && v > 0)) {
      std::ostringstream found;
      found << name << " = " << v;
      fail_data(name, found.str(), what);
    }
  };
  positive(config.rtol, "rtol", "a positive relative tolerance");
  if (!(std::isfinite(config.atol) && config.atol >= 0)) fail_data("atol", "a negative or non-finite value", "atol >= 0");
  positive(config.dt, "dt", "a positive output step in seconds");
  if (!config.steady && config.cycles < 1) fail_data("cycles", std::to_string(config.cycles), "at least 1 cycle");
  if (config.steady) positive(config.steady_tolerance, "steady tolerance", "a positive relative change");
  if (config.steady && config.max_cycles < 2) fail_data("max_cycles", std::to_string(config.max_cycles), "at least 2");
}

}  // namespace

Simulation simulate(const Circuit& circuit, const Parameters& parameters, const SimulationConfig& config) {
  check_config(config);
  const CompiledCircuit c = detail::compile(circuit, parameters);
  const double period = c.period;
  const std::size_t per_cycle = std::max<std::size_t>(2, static_cast<std::size_t>(std::llround(period / config.dt)));
  if (per_cycle > 10'000'000) fail_data("dt", "an output step of " + std::to_string(config.dt) + " s", "at most 1e7 samples per cycle");
  const double step = period / static_cast<double>(per_cycle);
  // Index of the first sample of diastole in a cycle (phase >= Ts).
  std::size_t first_diastolic = 0;
  while (first_diastolic < per_cycle && static_cast<double>(first_diastolic) * step < c.systole * (1 - 1e-12)) ++first_diastolic;

  Simulation sim;
  for (const auto& n : circuit.nodes) sim.node_names.push_back(n.name);
  for (const auto& b : circuit.branches) sim.branch_names.push_back(b.name);
  sim.dt = step;
  sim.samples_per_cycle = per_cycle;
  Integrator integrator(c, config);
  Recorder recorder(c, sim);
  const int max_cycles = config.steady ? config.max_cycles : config.cycles;
  std::vector<double> previous(c.nodes.size());
  int cycles = 0;
  bool steady = false;
  std::vector<double> times(per_cycle);
  auto record = [&](double t, const double* y) { recorder.record(integrator.problem(), t, y); };
  // With keep_only_last_cycle, two samples before the last cycle are kept too,
  // so that its central differences (f_V, f_A) equal a full record's.
  const bool last_only = config.keep_only_last_cycle;
  const std::size_t margin = std::min<std::size_t>(2, per_cycle);
  auto first_recorded = [&](int k) -> std::size_t {  // index in cycle k of its first sample kept
    if (!last_only || config.steady || k >= max_cycles - 1) return 0;
    return k == max_cycles - 2 ? per_cycle - margin : per_cycle;
  };
  // A fixed run's samples are known; a steady run grows cycle by cycle.
  recorder.make_room(last_only ? margin + per_cycle + 1
                     : config.steady ? per_cycle + 1 : static_cast<std::size_t>(max_cycles) * per_cycle + 1);
  for (int k = 0; k < max_cycles && !steady; ++k) {
    if (last_only && config.steady) recorder.keep_last(margin);
    recorder.make_room(per_cycle + 1);
    const double start = k * period;
    for (std::size_t j = 0; j < per_cycle; ++j) times[j] = start + static_cast<double>(j) * step;
    const std::size_t from = first_recorded(k), from_diastolic = std::max(from, first_diastolic);
    std::copy(integrator.y(), integrator.y() + c.nodes.size(), previous.begin());
    integrator.begin_segment(start, true, start + c.systole);
    integrator.run_segment(times.data() + from, from < first_diastolic ? first_diastolic - from : 0, record);
    integrator.begin_segment(start, false, start + period);
    integrator.run_segment(times.data() + from_diastolic, per_cycle - from_diastolic, record);
    cycles = k + 1;
    if (config.steady && cycles >= 2) {
      steady = true;
      for (std::size_t i = 0; i < c.nodes.size(); ++i) {
        const double v = integrator.y()[i];
        if (std::abs(v - previous[i]) > config.steady_tolerance * std::max(std::abs(v), 1e-9)) steady = false;
      }
    }
  }
  if (config.steady && !steady)
    fail_data(seconds(integrator.t()), "no periodic state after " + std::to_string(cycles) + " cycles",
              "every volume to change by less than the steady tolerance from one cycle to the next");
  // The closing sample, at the start of the next cycle (activation on).
  {
    const double t_end = cycles * period;
    integrator.begin_segment(t_end, true, t_end + c.systole);
    recorder.record(integrator.problem(), t_end, integrator.y());
  }
  recorder.finish();
  sim.fV_g_cm_s = gradient(sim.fD_g_cm, step);
  sim.fA_dyne = gradient(sim.fV_g_cm_s, step);
  sim.stats = integrator.stats();
  sim.metrics = compute_metrics(circuit, c, sim, cycles);
  sim.metrics.volume_drift = std::max(sim.metrics.volume_drift, integrator.volume_drift());
  return sim;
}

}  // namespace bcg::model
