// report.html: the model-versus-measurement report, one self-contained file
// (figures inline as SVG, no network, no script) to hand to a cardiologist
// or a reviewer.
//
//   bcg::compare::ReportInput in;
//   in.recording = &recording;  in.measured = &template_result;
//   in.circuit = &circuit;      in.simulation = &sim;  in.comparison = &comparison;
//   std::string html = bcg::compare::report_html(in);
//
// Sections: the recording's facts and the run's provenance; beat statistics
// with a timeline and a histogram of beat lengths; the kept beats under the
// template and its SD band; measured versus simulated f_A, f_V, f_D with the
// I-N waves; the simulator's PV loop, Wiggers diagram and Table-2 metrics
// beside the paper's; per-epoch templates when there are epochs.
#pragma once

#include <string>
#include <vector>

#include "bcg/acquisition.hpp"
#include "bcg/compare.hpp"
#include "bcg/dsp.hpp"
#include "bcg/model/circuit.hpp"
#include "bcg/model/simulate.hpp"

namespace bcg::compare {

struct Provenance {
  std::string program_version;
  std::string command_line;
  std::string input_sha256;
  std::string config_toml;  ///< the whole config used
};

struct ReportInput {
  const acquisition::Recording* recording = nullptr;
  std::string acc_channel, reference_channel;
  const dsp::TemplateResult* measured = nullptr;
  double mass_kg = 0.0;
  const model::Circuit* circuit = nullptr;
  const model::Simulation* simulation = nullptr;
  const Comparison* comparison = nullptr;
  Provenance provenance;
};

/// The whole report as one HTML document. Throws bcg::Error if gnuplot fails.
std::string report_html(const ReportInput& input);

}  // namespace bcg::compare
