// bcg._bcg.read and the recording it returns.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "bcg/helper_task.hpp"
#include "commands.hpp"
#include "convert.hpp"
#include "handles.hpp"

namespace bcg::python {
namespace {

py::dict metadata_dict(const acquisition::Metadata& m) {
  py::dict d;
  d["start_time"] = m.start_time ? py::object(py::str(*m.start_time)) : py::none();
  d["subject_mass_kg"] = m.subject_mass_kg ? py::object(py::float_(*m.subject_mass_kg)) : py::none();
  d["sensitivity_mV_per_g"] = m.sensitivity_mV_per_g ? py::object(py::float_(*m.sensitivity_mV_per_g)) : py::none();
  py::list comments;
  for (const auto& c : m.comments) {
    py::dict comment;
    comment["time_s"] = c.time_s;
    comment["channel"] = c.channel;
    comment["text"] = c.text;
    comments.append(comment);
  }
  d["comments"] = comments;
  py::dict other;
  for (const auto& [key, value] : m.other) other[py::str(key)] = value;
  d["other"] = other;
  return d;
}

RecordingHandle read(const std::filesystem::path& path, const std::string& channel_names, std::optional<double> fs_hz,
                     const std::string& time_unit, bool resample_irregular, const std::string& format,
                     const std::vector<std::string>& only, bool checksum) {
  auto options = read_options(channel_names, fs_hz, time_unit, resample_irregular, format);
  options.only_channels = only;
  options.checksum = checksum;
  py::gil_scoped_release unlocked;
  start_helper_threads(2);
  return {std::make_shared<const acquisition::Recording>(acquisition::read(path, options))};
}

}  // namespace

acquisition::ReadOptions read_options(const std::string& channel_names, std::optional<double> fs_hz,
                                      const std::string& time_unit, bool resample_irregular,
                                      const std::string& format) {
  // The command line's choices for --time-unit, which CLI11 checks there.
  if (!time_unit.empty() && time_unit != "s" && time_unit != "ms")
    fail_argument("time_unit", "'" + time_unit + "'", "s or ms");
  tools::RecordingOptions options;
  options.channels = channel_names;
  options.fs_hz = fs_hz;
  options.format = format;
  options.time_unit = time_unit;
  options.resample_irregular = resample_irregular;
  return options.read_options();
}

void add_recording(py::module_& m) {
  py::class_<RecordingHandle>(m, "_Recording", "A recording as read (see bcg.Recording).")
      .def_property_readonly("source", [](const RecordingHandle& h) { return h.recording->source.string(); })
      .def_property_readonly("format", [](const RecordingHandle& h) { return h.recording->format; })
      .def_property_readonly("sha256", [](const RecordingHandle& h) { return h.recording->sha256; })
      .def_property_readonly("names",
                             [](const RecordingHandle& h) {
                               py::list names;
                               for (const auto& c : h.recording->channels) names.append(c.name);
                               return names;
                             })
      .def("channel_name", [](const RecordingHandle& h, const std::string& query) {
        return h.recording->channel(query).name;
      })
      .def("samples",
           [](py::object self, std::size_t index) {
             const auto& channel = self.cast<const RecordingHandle&>().recording->channels.at(index);
             return view_array(channel.samples, self);
           })
      .def("channel_facts",
           [](const RecordingHandle& h, std::size_t index) {
             const auto& c = h.recording->channels.at(index);
             py::dict d;
             d["rate_hz"] = c.rate_hz;
             d["unit"] = c.unit;
             d["aliases"] = c.aliases;
             d["range"] = c.range_min && c.range_max ? py::object(py::make_tuple(*c.range_min, *c.range_max))
                                                     : py::none();
             d["block_starts"] = c.block_starts;
             return d;
           })
      .def_property_readonly("metadata", [](const RecordingHandle& h) { return metadata_dict(h.recording->metadata); });

  m.def("read", &read, py::arg("path"), py::arg("channels"), py::arg("fs"), py::arg("time_unit"),
        py::arg("resample_irregular"), py::arg("format"), py::arg("only"), py::arg("checksum"),
        "acquisition::read with the options of `bcg info`/`bcg process` (see bcg.read).");
}

}  // namespace bcg::python
