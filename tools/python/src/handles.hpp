// What the Python objects hold of the libraries: a recording, a processed
// recording, a simulation. Each is made once, with the GIL released, and read
// from Python afterwards.
#pragma once

#include <chrono>
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>
#include <pybind11/pybind11.h>

#include "bcg/acquisition.hpp"
#include "bcg/dsp.hpp"
#include "bcg/model/circuit.hpp"
#include "bcg/model/simulate.hpp"
#include "dsp_config.hpp"

namespace bcg::python {
namespace py = pybind11;

struct RecordingHandle {
  std::shared_ptr<const acquisition::Recording> recording;
};

struct ResultHandle {
  dsp::TemplateResult result;
  dsp::PipelineConfig config;
  tools::DspSettings settings;
  nlohmann::ordered_json summary;  ///< summary.json, as `bcg process` composes it
  std::optional<double> subject_mass_kg;  ///< the recording's, when it gives one
  double engine_seconds = 0.0;  ///< in acquisition::read and dsp::run (the benchmark's reference)
};

struct SimulationHandle {
  model::Circuit circuit;
  model::Parameters parameters;
  model::SimulationConfig config;
  model::Simulation simulation;
  double engine_seconds = 0.0;  ///< in model::simulate
};

/// Seconds since `start` on the steady clock.
inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// The options of `bcg info` and `bcg process` for reading a file
/// (--channels, --fs, --time-unit, --resample-irregular, --format).
acquisition::ReadOptions read_options(const std::string& channel_names, std::optional<double> fs_hz,
                                      const std::string& time_unit, bool resample_irregular,
                                      const std::string& format);

void add_recording(py::module_& m);
void add_process(py::module_& m);
void add_model(py::module_& m);
void add_analysis(py::module_& m);

}  // namespace bcg::python
