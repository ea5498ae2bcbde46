// A sensitivity study of the model as data: what is varied and how far, the
// design it implies, the features measured on every run, and its files
// (study.toml, runs.csv, indices.csv, indices.json).
//
//   Study study = read_study(dir);                    // or a Study filled from the command line
//   auto design = study_design(study);                // the points, from the seed
//   RunResult r = evaluate_run(study, design.point(i));
//   RunLog log(dir / "runs.csv", study);  log.append(i, design.point(i), r);
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bcg/error.hpp"
#include "bcg/model/circuit.hpp"
#include "bcg/model/sensitivity.hpp"
#include "bcg/model/simulate.hpp"
#include "model_options.hpp"

namespace bcg::tools {

/// The features of every run, in runs.csv's order, each name with its unit:
/// LV stroke volume, ejection fraction, cardiac output, end-diastolic
/// pressure; aortic systolic and diastolic pressure; peak-to-peak of the
/// band-limited f_D and f_V; the J, K and L waves of the band-limited f_A
/// (amplitude; J's time in the cycle, K's and L's relative to J).
const std::vector<std::string>& feature_names();

/// The features of a finished simulation; NaN for a wave that is absent.
std::vector<double> simulation_features(const model::Simulation& sim);

enum class Method { morris, sobol };

/// Everything study.toml holds: enough to repeat the study exactly.
struct Study {
  Method method = Method::sobol;
  std::vector<std::string> names;      ///< varied parameters
  std::vector<model::Bounds> bounds;   ///< one per name
  std::size_t samples = 0;             ///< Sobol: N base samples
  std::size_t skip = 0;                ///< Sobol: points of the sequence skipped
  std::size_t trajectories = 0;        ///< Morris: R
  int levels = 0;                      ///< Morris: p
  std::uint64_t seed = 1;              ///< Morris design and every bootstrap
  std::size_t bootstrap = 100;
  double confidence = 0.95;
  model::SimulationConfig simulation;
  model::Circuit circuit;
  bool custom_circuit = false;         ///< not the built-in one: circuit.toml is kept beside
  model::Parameters base;              ///< every parameter's value when not varied
};

/// The design of the study; its points are in the unit cube.
struct StudyDesign {
  model::MorrisDesign morris;
  model::SaltelliDesign sobol;
  Method method = Method::sobol;
  const model::Design& points() const { return method == Method::morris ? static_cast<const model::Design&>(morris) : sobol; }
  std::size_t runs() const { return points().runs(); }
};

StudyDesign study_design(const Study& study);

/// A study as `bcg sensitivity` is asked for one: the names, ranges and sizes
/// as given (unset sizes take the method's defaults), the model's options.
struct StudyRequest {
  ModelOptions model;
  std::string method;  ///< morris or sobol
  std::string params;  ///< NAME,NAME,...
  double range_pct = 20.0;
  std::vector<std::string> bounds;  ///< NAME=LO:HI
  std::optional<std::size_t> samples, trajectories;
  std::optional<int> levels;
  std::uint64_t seed = 1;
  std::size_t bootstrap = 100;
  double confidence = 0.95;
  int cycles = 8;
  bool steady = false;
};

/// The study a request describes; check_study() refuses what cannot run
/// (usage errors naming the command line's options).
Study study_from_request(const StudyRequest& request);

/// The parameter values of run `run`, scaled to the bounds.
std::vector<double> run_parameters(const Study& study, const StudyDesign& design, std::size_t run);

struct RunResult {
  bool ok = false;
  std::vector<double> features;  ///< feature_names() order; empty when failed
  std::string reason;            ///< why it failed
  std::string payload;           ///< bytes a caller attaches to a run (bcg batch: a recording's rows), carried as they are
};

/// One model run at these values of the varied parameters. A failure
/// (invalid values, the solver giving up) is returned, never thrown.
RunResult evaluate_run(const Study& study, std::span<const double> values);

/// study.toml's text, and the study read back from it (`where` names it in
/// errors; `circuit_text` is circuit.toml's for a custom circuit).
std::string study_toml(const Study& study);
Study parse_study(const std::string& toml_text, const std::string& where, const std::string& circuit_text);
/// Refuses what the study cannot run or estimate: unknown or repeated
/// parameters, LO >= HI, bounds reaching zero for a parameter whose default
/// is positive, too few samples, trajectories or levels for the method.
void check_study(const Study& study, ErrorKind kind, const std::string& where);
/// DIR/study.toml (and DIR/circuit.toml), checked; refuses a folder that is not a study.
Study read_study(const std::filesystem::path& dir);

/// runs.csv, appended to as runs finish (thread-safe); each line is whole
/// and flushed before append() returns.
class RunLog {
 public:
  /// Writes the header if the file is new.
  RunLog(const std::filesystem::path& path, const Study& study);
  ~RunLog();
  RunLog(const RunLog&) = delete;
  RunLog& operator=(const RunLog&) = delete;
  void append(std::size_t run, std::span<const double> values, const RunResult& result);

 private:
  std::filesystem::path path_;
  std::mutex mutex_;
  std::FILE* file_ = nullptr;
};

/// The finished runs of an interrupted study's runs.csv, checked against the
/// design (a run's parameter values must be the design's, bit for bit). A
/// last line cut short by the interruption is dropped; the file is rewritten
/// without it so that appending continues cleanly.
std::map<std::size_t, RunResult> read_finished_runs(const std::filesystem::path& path, const Study& study,
                                                    const StudyDesign& design);

/// Writes `text` beside `path` and renames it there: the file is whole or absent.
void write_whole(const std::filesystem::path& path, const std::string& text);

/// The indices of every feature from the runs in run order (failed runs and
/// absent features are NaN and left out by the estimators).
struct FeatureIndices {
  std::string feature;
  model::MorrisEffects morris;
  model::SobolIndices sobol;
  std::size_t runs_used = 0;  ///< runs whose value of this feature is finite
};
std::vector<FeatureIndices> study_indices(const Study& study, const StudyDesign& design,
                                          const std::vector<RunResult>& runs);

std::string indices_csv(const Study& study, const std::vector<FeatureIndices>& indices);
nlohmann::ordered_json indices_json(const Study& study, const std::vector<FeatureIndices>& indices,
                                    const std::vector<RunResult>& runs);

const char* method_name(Method method);

}  // namespace bcg::tools
