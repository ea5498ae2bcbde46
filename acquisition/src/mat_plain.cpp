// Plain MAT files: the longest numeric vectors are the channels, a scalar Fs
// or a time vector the rate, every other variable a fact.
#include <matio.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "mat_internal.hpp"
#include "readers.hpp"
#include "text_fields.hpp"

namespace bcg::acquisition::detail::matfile {
namespace {

bool is_rate_name(const std::string& n) {
  return n == "Fs" || n == "fs" || n == "samplerate" || n == "SampleRate" || n == "srate";
}
bool is_time_name(const std::string& n) { return n == "time" || n == "t"; }

// Short numeric vectors are facts: their values, when few enough to read.
std::string numeric_fact(const matvar_t& info, const std::vector<double>& values) {
  constexpr std::size_t shown = 64;
  std::string text = describe(info);
  if (values.empty()) return text;
  text += values.size() <= shown ? ":" : " (first " + std::to_string(shown) + "):";
  for (std::size_t i = 0; i < std::min(shown, values.size()); ++i) text += " " + format_number(values[i]);
  return text;
}

}  // namespace

Recording read_plain(const MatReader& mat, const ReadOptions& options) {
  Recording rec;
  rec.format = "mat";
  const auto& path = mat.path();

  struct Candidate {
    const matvar_t* info;
    std::size_t length;   // samples per channel
    std::size_t columns;  // channels it holds
    bool by_rows;         // k x N: each row a channel
  };
  std::vector<Candidate> candidates;
  const matvar_t* rate_var = nullptr;
  const matvar_t* time_var = nullptr;
  std::vector<const matvar_t*> unreadable;  // complex or sparse arrays

  for (const auto& owned : mat.infos()) {
    const matvar_t& v = *owned;
    const std::string name = v.name;
    const auto count = element_count(v).value_or(0);
    if ((is_numeric_class(v.class_type) && v.isComplex) || v.class_type == MAT_C_SPARSE) {
      unreadable.push_back(&v);
      continue;
    }
    if (!is_real_numeric(v) || count == 0) continue;
    if (count == 1 && is_rate_name(name) && !rate_var) {
      rate_var = &v;
      continue;
    }
    const auto length = vector_length(v);
    if (length && is_time_name(name) && *length > 1 && !time_var) {
      time_var = &v;
      continue;
    }
    const auto dims = dims_of(v);
    if (length && *length > 1) candidates.push_back({&v, *length, 1, false});
    else if (dims.size() == 2 && dims[0] > 1 && dims[1] > 1)
      candidates.push_back({&v, std::max(dims[0], dims[1]), std::min(dims[0], dims[1]), dims[1] > dims[0]});
  }

  std::size_t longest = 0;
  for (const auto& c : candidates) longest = std::max(longest, c.length);
  for (const auto* v : unreadable) {
    const auto dims = dims_of(*v);
    const std::size_t extent = dims.empty() ? 0 : *std::max_element(dims.begin(), dims.end());
    if (candidates.empty() || extent >= longest)
      fail_data(var_where(path, v->name), describe(*v),
                "real, full (not complex or sparse) numeric vectors as channels");
  }
  if (candidates.empty())
    fail_data(path.string(), "no numeric vector among the variables" +
                                 (mat.infos().empty() ? std::string(" (the file holds none)") : std::string()),
              "real numeric vectors (N x 1 or 1 x N) as channels");

  // Channels are the longest vectors. One alone beside others of comparable
  // length (a tenth or more) is a guess we do not make.
  std::vector<const Candidate*> chosen, comparable;
  for (const auto& c : candidates) {
    if (c.length == longest) chosen.push_back(&c);
    else if (c.length * 10 >= longest) comparable.push_back(&c);
  }
  if (chosen.size() == 1 && !comparable.empty()) {
    std::string list;
    for (const auto& c : candidates)
      list += (list.empty() ? "" : ", ") + std::string(c.info->name) + " (" + std::to_string(c.length) + ")";
    fail_data(path.string(), "vectors of different lengths and no majority: " + list,
              "channels of one length (several vectors of the same number of samples)");
  }

  // The rate: a scalar Fs (or its kin), else a time vector, else --fs.
  double rate_hz = 0;
  if (rate_var) {
    const auto values = mat.numbers(rate_var->name);
    rate_hz = values.at(0);
    if (!(rate_hz > 0) || !std::isfinite(rate_hz))
      fail_data(var_where(path, rate_var->name), format_number(rate_hz), "a positive sample rate in Hz");
    rec.metadata.other["rate_from"] = rate_var->name;
  }
  if (time_var) {
    auto times = mat.numbers(time_var->name);
    if (!rate_var) {
      if (times.size() != longest)
        fail_data(var_where(path, time_var->name), std::to_string(times.size()) + " times",
                  std::to_string(longest) + ", one per sample of the channels");
      // Seconds, unless --time-unit says otherwise.
      const double unit_s = options.time_unit.empty() ? 1.0 : seconds_per_time_unit(options.time_unit);
      if (!(unit_s > 0)) fail_usage("--time-unit", "'" + options.time_unit + "'", "s, ms or us");
      for (auto& t : times) t *= unit_s;
      try {
        rate_hz = rate_from_times(times, path, 1);
      } catch (const Error& e) {
        // rate_from_times counts lines; here they are the vector's elements.
        const auto colon = e.where().rfind(':');
        fail_data(var_where(path, time_var->name) + " element " + e.where().substr(colon + 1), e.found(),
                  e.expected());
      }
      rec.metadata.other["rate_from"] = time_var->name;
    }
    rec.metadata.other[time_var->name] = describe(*time_var) + ": time [s] from " + format_number(times.front()) +
                                         " to " + format_number(times.back());
  }
  if (rate_hz == 0) {
    if (!options.fs_hz)
      fail_usage(path.string(), "no sample rate (no Fs/fs/samplerate/SampleRate/srate scalar, no time/t vector)",
                 "a rate given with --fs");
    rate_hz = *options.fs_hz;
    rec.metadata.other["rate_from"] = "--fs";
  }

  for (const auto* c : chosen) {
    const std::string name = c->info->name;
    const auto values = mat.numbers(name);
    check_finite(values.begin(), values.end(), rate_hz, path, name);
    for (std::size_t k = 0; k < c->columns; ++k) {
      Channel channel;
      channel.rate_hz = rate_hz;
      channel.samples.resize(c->length);
      for (std::size_t i = 0; i < c->length; ++i)  // column-major storage
        channel.samples[i] = c->by_rows ? values[k + i * c->columns] : values[i + k * c->length];
      name_channel(channel, c->columns == 1 ? name : name + "_" + std::to_string(k + 1));
      rec.channels.push_back(std::move(channel));
      note_nans(rec, rec.channels.back());
    }
  }

  // Everything else is recorded as a fact.
  for (const auto& owned : mat.infos()) {
    const matvar_t& v = *owned;
    const std::string name = v.name;
    if (&v == time_var || std::any_of(chosen.begin(), chosen.end(), [&](const Candidate* c) { return c->info == &v; }))
      continue;
    if (is_real_numeric(v) || v.isLogical) {
      const auto count = element_count(v).value_or(0);
      rec.metadata.other[name] = count <= 64 ? numeric_fact(v, mat.numbers(name)) : describe(v);
    } else if (v.class_type == MAT_C_CHAR || v.class_type == MAT_C_CELL) {
      const auto var = mat.read(name);
      const auto text = text_entries(*var, path, name);
      rec.metadata.other[name] = text ? join(*text, "; ") : describe(v);
    } else {
      rec.metadata.other[name] = describe(v);
    }
  }
  return rec;
}

}  // namespace bcg::acquisition::detail::matfile
