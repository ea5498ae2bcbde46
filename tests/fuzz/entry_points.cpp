#include "entry_points.hpp"

#include <sndfile.h>
#include <unistd.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bcg/acquisition.hpp"
#include "bcg/compare/sources.hpp"
#include "bcg/error.hpp"
#include "bcg/model/circuit.hpp"
#include "batch_run.hpp"
#include "commands.hpp"
#include "dsp_config.hpp"
#include "manifest.hpp"
#include "model_options.hpp"
#include "reference_file.hpp"
#include "study.hpp"

namespace bcg::fuzz {
namespace fs = std::filesystem;

// The readers take paths, so each input is written to a file first: in a
// folder of this process's own on tmpfs (no disk traffic), removed at exit.
// The path is never destroyed: a handler registered while a static is being
// made runs after that static's destructor, and would find it gone.
const fs::path& scratch_dir() {
  static const fs::path* const dir = [] {
    const fs::path base = fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    auto* made = new fs::path(base / ("bcg-fuzz-" + std::to_string(::getpid())));
    fs::create_directories(*made);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(scratch_dir(), ec);
    });
    return made;
  }();
  return *dir;
}

namespace {

fs::path write_input(const std::string& name, std::string_view bytes) {
  const fs::path path = scratch_dir() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error("cannot write the fuzz input " + path.string());
  return path;
}

// A small valid two-channel WAV, for the inputs that name or describe the
// channels of a recording (--channels, the JSON sidecar).
fs::path two_channel_wav(const std::string& name) {
  const fs::path path = scratch_dir() / name;
  SF_INFO info{};
  info.samplerate = 1000;
  info.channels = 2;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* file = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!file) throw std::runtime_error("cannot write " + path.string() + ": " + sf_strerror(nullptr));
  std::array<short, 2 * 64> frames{};
  for (std::size_t i = 0; i < frames.size(); ++i) frames[i] = short((i * 37) % 2000 - 1000);
  sf_writef_short(file, frames.data(), sf_count_t(frames.size() / 2));
  sf_close(file);
  return path;
}

template <typename Parse>
Outcome refused_on_error(Parse&& parse) {
  try {
    parse();
    return Outcome::accepted;
  } catch (const bcg::Error&) {
    return Outcome::refused;
  }
}

std::vector<std::string> lines_of(std::string_view bytes) {
  std::vector<std::string> lines;
  std::istringstream in{std::string(bytes)};
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// A recording is read twice: as the file says, and with the options that let
// a reader go further (a rate for files without one, irregular times
// resampled, channels faster than 300 Hz resampled as they are read).
Outcome read_recording(std::string_view bytes, const std::string& format, const std::string& file_name) {
  const fs::path path = write_input(file_name, bytes);
  acquisition::ReadOptions as_given;
  as_given.format = format;
  acquisition::ReadOptions helped = as_given;
  helped.fs_hz = 1000.0;
  helped.resample_irregular = true;
  helped.time_unit = "ms";
  helped.max_rate_hz = 300.0;
  const Outcome first = refused_on_error([&] { (void)acquisition::read(path, as_given); });
  const Outcome second = refused_on_error([&] { (void)acquisition::read(path, helped); });
  return first == Outcome::accepted || second == Outcome::accepted ? Outcome::accepted : Outcome::refused;
}

Outcome csv(std::string_view bytes) { return read_recording(bytes, "csv", "input.csv"); }
Outcome labchart_text(std::string_view bytes) { return read_recording(bytes, "labchart-text", "input.txt"); }
Outcome mat(std::string_view bytes) { return read_recording(bytes, "mat", "input.mat"); }
Outcome sound(std::string_view bytes) { return read_recording(bytes, "sound", "input.wav"); }
Outcome edf(std::string_view bytes) { return read_recording(bytes, "edf", "input.edf"); }

// FILE.json beside a recording.
Outcome sidecar(std::string_view bytes) {
  static const fs::path recording = two_channel_wav("sidecar.wav");
  write_input("sidecar.wav.json", bytes);
  return refused_on_error([&] { (void)acquisition::read(recording); });
}

// --channels NAMES, applied to a recording whose channels have no names.
Outcome channels(std::string_view bytes) {
  static const fs::path recording = two_channel_wav("unnamed.wav");
  return refused_on_error([&] {
    tools::RecordingOptions options;
    options.channels = std::string(bytes);
    (void)acquisition::read(recording, options.read_options());
  });
}

// --config FILE: the [dsp] table; the config actually used is written back.
Outcome dsp_config(std::string_view bytes) {
  const fs::path path = write_input("config.toml", bytes);
  return refused_on_error([&] {
    dsp::PipelineConfig config;
    tools::DspSettings settings;
    settings.load_file(path, config);
    (void)settings.to_toml(config);
  });
}

// --set dsp.KEY=VALUE, one per line, in order.
Outcome dsp_set(std::string_view bytes) {
  return refused_on_error([&] {
    dsp::PipelineConfig config;
    tools::DspSettings settings;
    for (const auto& assignment : lines_of(bytes)) settings.apply_set(assignment, config);
    (void)settings.to_toml(config);
  });
}

// The model's --set NAME=VALUE and --preset KIND:PCT, one per line, then the
// physical checks every run makes.
Outcome model_set(std::string_view bytes) {
  return refused_on_error([&] {
    const auto& circuit = model::default_circuit();
    model::Parameters parameters = circuit.parameters;
    for (const auto& line : lines_of(bytes)) {
      constexpr std::string_view preset = "--preset ";
      if (line.starts_with(preset)) model::apply_preset(parameters, std::string_view(line).substr(preset.size()));
      else parameters.set_from_text(line);
    }
    circuit.validate(parameters);
  });
}

// --circuit FILE: a netlist, checked against its own default parameters.
Outcome circuit(std::string_view bytes) {
  return refused_on_error([&] {
    const auto parsed = model::parse_circuit(bytes, "fuzz.toml");
    parsed.validate(parsed.parameters);
  });
}

// --parameters FILE: a parameters.toml of an earlier run.
Outcome parameters_toml(std::string_view bytes) {
  const fs::path path = write_input("parameters.toml", bytes);
  return refused_on_error([&] {
    tools::ModelOptions options;
    options.parameters_file = path.string();
    (void)options.parameters(model::default_circuit());
  });
}

// What `bcg compare` reads: a template.csv and a simulate folder's simulation.csv.
Outcome compare_csv(std::string_view bytes) {
  const fs::path path = write_input("compare.csv", bytes);
  const Outcome as_template = refused_on_error([&] { (void)compare::read_template_csv(path, 78.0); });
  const Outcome as_simulation = refused_on_error([&] { (void)compare::read_simulation_csv(path, dsp::BandpassConfig{}); });
  return as_template == Outcome::accepted || as_simulation == Outcome::accepted ? Outcome::accepted
                                                                                 : Outcome::refused;
}

// dsp.ref with ref_kind = peaks: a file of reference peak times.
Outcome peak_times(std::string_view bytes) {
  const fs::path path = write_input("peaks.txt", bytes);
  return refused_on_error([&] { (void)tools::read_peak_times(path); });
}

// --ref-file: two delimited texts with their own clocks, read and lined up as
// `bcg process ACC --ref-file REF [--ref-offset-s S]` does it, in one input
// split at the marker lines below (the offset, when there, is its first number).
constexpr std::string_view reference_marker = "\n--- reference ---\n", offset_marker = "\n--- offset ---\n";

Outcome two_files(std::string_view bytes) {
  const auto cut = [&](std::string_view marker) {
    const std::size_t at = bytes.find(marker);
    if (at == std::string_view::npos) return std::string_view();
    const std::string_view rest = bytes.substr(at + marker.size());
    bytes = bytes.substr(0, at);
    return rest;
  };
  const std::string offset_text(cut(offset_marker));
  const std::string_view reference = cut(reference_marker);
  const fs::path acc = write_input("two_files_acc.csv", bytes), ref = write_input("two_files_ref.csv", reference);
  std::optional<double> offset;
  if (!offset_text.empty()) offset = std::strtod(offset_text.c_str(), nullptr);
  dsp::PipelineConfig config;
  config.acc_channel = config.reference_channel = "1";  // the first column that is not a time
  acquisition::ReadOptions options;
  options.format = "csv";
  options.resample_irregular = true;
  options.fs_hz = 100.0;  // for a file without times, which then needs the offset
  std::vector<std::optional<double>> shifts{std::nullopt};
  if (offset) shifts.push_back(offset);
  Outcome outcome = Outcome::refused;
  for (const char* unit : {"", "ms"}) {
    options.time_unit = unit;
    for (const auto& shift : shifts)
      if (refused_on_error([&] {
            const auto files = tools::read_two_files(acc, ref, options, config, shift);
            (void)tools::two_files_summary(files);
          }) == Outcome::accepted)
        outcome = Outcome::accepted;
  }
  return outcome;
}

// bcg sensitivity --resume DIR: the folder's study.toml, then optionally its
// circuit.toml and runs.csv, in one input split at the marker lines below.
constexpr std::string_view circuit_marker = "\n--- circuit.toml ---\n", runs_marker = "\n--- runs.csv ---\n";

Outcome study_folder(std::string_view bytes) {
  const fs::path dir = scratch_dir() / "study";
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::create_directories(dir);
  auto cut = [&](std::string_view marker) {
    const std::size_t at = bytes.find(marker);
    if (at == std::string_view::npos) return std::string_view();
    const std::string_view rest = bytes.substr(at + marker.size());
    bytes = bytes.substr(0, at);
    return rest;
  };
  const std::string_view runs = cut(runs_marker), circuit_text = cut(circuit_marker);
  auto write = [&](const char* name, std::string_view text) {
    std::ofstream out(dir / name, std::ios::binary);
    out.write(text.data(), std::streamsize(text.size()));
    if (!out) throw std::runtime_error("cannot write the fuzz input " + (dir / name).string());
  };
  write("study.toml", bytes);
  if (!circuit_text.empty()) write("circuit.toml", circuit_text);
  if (!runs.empty()) write("runs.csv", runs);
  return refused_on_error([&] {
    const tools::Study study = tools::read_study(dir);
    // A design of millions of runs is what its study asks for, not a parser's
    // fault; the runs.csv check is fuzzed on studies of a few thousand runs.
    const std::size_t k = study.names.size();
    const std::size_t planned = study.method == tools::Method::sobol ? study.samples * (k + 2) : study.trajectories * (k + 1);
    if (planned > 20'000) return;
    (void)tools::read_finished_runs(dir / "runs.csv", study, tools::study_design(study));
  });
}

// bcg batch MANIFEST.csv: the manifest, then each row's settings (as the
// study would process it; rows of peak times are left out, since their
// file of peaks would be read from wherever the input points).
Outcome manifest(std::string_view bytes) {
  return refused_on_error([&] {
    tools::Manifest m = tools::parse_manifest(bytes, scratch_dir() / "manifest.csv");
    std::erase_if(m.rows, [](const tools::ManifestRow& row) { return row.ref_kind == "peaks"; });
    (void)tools::recording_jobs(m, tools::BatchSettings{});
  });
}

constexpr EntryPoint all[] = {
    {"csv", csv},
    {"labchart_text", labchart_text},
    {"mat", mat},
    {"sound", sound},
    {"edf", edf},
    {"sidecar", sidecar},
    {"channels", channels},
    {"dsp_config", dsp_config},
    {"dsp_set", dsp_set},
    {"model_set", model_set},
    {"circuit", circuit},
    {"parameters_toml", parameters_toml},
    {"compare_csv", compare_csv},
    {"peak_times", peak_times},
    {"study", study_folder},
    {"two_files", two_files},
    {"manifest", manifest},
};

}  // namespace

std::span<const EntryPoint> entry_points() { return all; }

Outcome run(std::string_view parser, std::string_view bytes) {
  for (const auto& entry : all)
    if (entry.name == parser) return entry.run(bytes);
  throw std::invalid_argument("no fuzz entry point called " + std::string(parser));
}

}  // namespace bcg::fuzz
