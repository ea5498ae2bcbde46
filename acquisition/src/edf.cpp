// EDF, EDF+ (and BDF, BDF+) through edflib.
//
// Each ordinary signal becomes a channel named by its label, in its physical
// dimension, at samples-per-record / record duration; its physical minimum
// and maximum are the recording range. EDF+ annotation signals are not
// channels: edflib hides them and hands their annotations over, which become
// comments. edflib refuses EDF+D (discontinuous) files, so they are refused
// here with that reason rather than read as if continuous.
#include <edflib.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <set>

#include "readers.hpp"

namespace bcg::acquisition::detail {
namespace {

constexpr double edf_time_unit_s = 1.0 / double(EDFLIB_TIME_DIMENSION);  // edflib counts 100 ns

class EdfHandle {
 public:
  explicit EdfHandle(int handle) : handle_(handle) {}
  ~EdfHandle() { edfclose_file(handle_); }
  EdfHandle(const EdfHandle&) = delete;
  EdfHandle& operator=(const EdfHandle&) = delete;
  int get() const { return handle_; }

 private:
  int handle_;
};

std::string trimmed(const char* text) {
  std::string s(text);
  const auto space = [](unsigned char c) { return std::isspace(c) != 0; };
  s.erase(s.begin(), std::find_if_not(s.begin(), s.end(), space));
  s.erase(std::find_if_not(s.rbegin(), s.rend(), space).base(), s.end());
  return s;
}

std::optional<std::string> non_ascii_byte(const std::string& header, std::size_t from) {
  for (std::size_t i = from; i < header.size(); ++i) {
    const auto c = static_cast<unsigned char>(header[i]);
    if (c < 32 || c > 126) {
      char found[64];
      std::snprintf(found, sizeof found, "byte 0x%02X at header offset %zu", unsigned(c), i);
      return std::string(found) + " (EDF headers are printable ASCII; edflib refuses others)";
    }
  }
  return std::nullopt;
}

// What is wrong with a header edflib only calls "format errors", for the
// common faults: a non-ASCII byte, a count that is not a number, a size that
// disagrees with the file (EDF spec: 8 version, 80+80 ids, 8 date, 8 time,
// 8 header bytes, 44 reserved, 8 records, 8 record duration, 4 signals; then
// per signal 16 label, 80 transducer, 8 unit, 4x8 min/max, 80 prefilter,
// 8 samples per record, 32 reserved).
std::optional<std::string> explain_format_error(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(256, '\0');
  in.read(head.data(), 256);
  if (in.gcount() != 256) return "a file of " + std::to_string(in.gcount()) + " bytes, shorter than an EDF header";
  const auto field = [&](std::size_t offset, std::size_t length) -> std::optional<long long> {
    const std::string text = trimmed(head.substr(offset, length).c_str());
    char* end = nullptr;
    const long long value = std::strtoll(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0') return std::nullopt;
    return value;
  };
  const bool bdf = static_cast<unsigned char>(head[0]) == 0xFF;
  if (auto byte = non_ascii_byte(head, bdf ? 1 : 0)) return byte;
  const auto header_bytes = field(184, 8), records = field(236, 8), signals = field(252, 4);
  const auto not_a_number = [&](std::size_t offset, std::size_t length, const char* what) {
    return "'" + trimmed(head.substr(offset, length).c_str()) + "' as the " + what + " (header bytes " +
           std::to_string(offset) + "-" + std::to_string(offset + length - 1) + ")";
  };
  if (!header_bytes) return not_a_number(184, 8, "number of header bytes");
  if (!records) return not_a_number(236, 8, "number of data records");
  if (!signals) return not_a_number(252, 4, "number of signals");
  if (*signals < 1 || *signals > EDFLIB_MAXSIGNALS)
    return std::to_string(*signals) + " signals (header bytes 252-255)";
  if (*header_bytes != 256 * (*signals + 1))
    return "a header size of " + std::to_string(*header_bytes) + " bytes for " + std::to_string(*signals) +
           " signals (the EDF rule is 256 x (signals + 1) = " + std::to_string(256 * (*signals + 1)) + ")";
  head.resize(std::size_t(*header_bytes));
  in.read(head.data() + 256, *header_bytes - 256);
  if (in.gcount() != *header_bytes - 256)
    return "a file that ends inside its " + std::to_string(*header_bytes) + "-byte header";
  if (auto byte = non_ascii_byte(head, 256)) return byte;
  long long samples_per_record = 0;
  const std::size_t samples_field = 256 + std::size_t(*signals) * 216;
  for (long long s = 0; s < *signals; ++s) {
    const auto n = field(samples_field + std::size_t(s) * 8, 8);
    if (!n || *n < 1) return std::nullopt;
    samples_per_record += *n;
  }
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || *records < 1) return std::nullopt;
  const long long record_bytes = samples_per_record * (bdf ? 3 : 2);
  if (*records > (std::numeric_limits<long long>::max() - *header_bytes) / record_bytes) return std::nullopt;
  const long long expected = *header_bytes + *records * record_bytes;
  if (expected == (long long)size) return std::nullopt;
  return "a file of " + std::to_string(size) + " bytes, while its header (" + std::to_string(*records) +
         " data records of " + std::to_string(record_bytes) + " bytes after " + std::to_string(*header_bytes) +
         " header bytes) says " + std::to_string(expected);
}

[[noreturn]] void fail_open(const std::filesystem::path& path, int code) {
  const std::string file = path.string();
  const std::string expected = "a valid EDF, EDF+, BDF or BDF+ file";
  switch (code) {
    case EDFLIB_NO_SUCH_FILE_OR_DIRECTORY: fail_data(file, "no such file, or one that cannot be opened", "a readable recording");
    case EDFLIB_FILE_CONTAINS_FORMAT_ERRORS:
      if (auto reason = explain_format_error(path)) fail_data(file, *reason, expected);
      fail_data(file, "an EDF header with format errors (edflib: EDFLIB_FILE_CONTAINS_FORMAT_ERRORS)", expected);
    case EDFLIB_FILE_IS_DISCONTINUOUS:
      fail_data(file, "an EDF+D/BDF+D file (discontinuous data records)",
                "a continuous EDF, EDF+C, BDF or BDF+C file (edflib does not read discontinuous ones)");
    case EDFLIB_FILE_READ_ERROR:
      if (auto reason = explain_format_error(path)) fail_data(file, *reason, expected);
      fail_data(file, "a read error (edflib: EDFLIB_FILE_READ_ERROR)", expected);
    case EDFLIB_MALLOC_ERROR: fail_data(file, "not enough memory to open it (edflib: EDFLIB_MALLOC_ERROR)", expected);
    case EDFLIB_MAXFILES_REACHED: fail_data(file, "too many EDF files open at once (edflib)", "fewer open files");
    case EDFLIB_FILE_ALREADY_OPENED: fail_data(file, "a file already open in this process (edflib)", "one open at a time");
    case EDFLIB_FILETYPE_ERROR: fail_data(file, "a file that is not EDF or BDF (edflib: EDFLIB_FILETYPE_ERROR)", expected);
    default: fail_data(file, "a file edflib cannot open (error " + std::to_string(code) + ")", expected);
  }
}

std::string iso_start_time(const edf_hdr_struct& h) {
  char text[64];
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d", h.startdate_year, h.startdate_month,
                h.startdate_day, h.starttime_hour, h.starttime_minute, h.starttime_second);
  std::string iso = text;
  if (h.starttime_subsecond > 0) {
    std::snprintf(text, sizeof text, ".%07lld", h.starttime_subsecond);
    std::string fraction = text;
    fraction.erase(fraction.find_last_not_of('0') + 1);
    iso += fraction;
  }
  return iso;
}

void read_header_facts(const edf_hdr_struct& h, Metadata& metadata) {
  metadata.start_time = iso_start_time(h);
  const std::pair<const char*, const char*> fields[] = {
      {"patient", h.patient},
      {"recording", h.recording},
      {"patient_code", h.patientcode},
      {"patient_sex", h.gender},
      {"patient_birthdate", h.birthdate},
      {"patient_name", h.patient_name},
      {"patient_additional", h.patient_additional},
      {"admin_code", h.admincode},
      {"technician", h.technician},
      {"equipment", h.equipment},
      {"recording_additional", h.recording_additional}};
  for (const auto& [key, value] : fields)
    if (auto text = trimmed(value); !text.empty()) metadata.other[key] = text;
}

LargeVector<double> read_signal(const std::filesystem::path& path, int handle, int signal,
                                const std::string& name, long long count) {
  LargeVector<double> samples(static_cast<std::size_t>(count));
  constexpr long long chunk = 1 << 20;
  for (long long done = 0; done < count;) {
    const int n = int(std::min(chunk, count - done));
    const int got = edfread_physical_samples(handle, signal, n, samples.data() + done);
    if (got <= 0)
      fail_data(path.string() + " (signal '" + name + "', sample " + std::to_string(done) + ")",
                "a read error after " + std::to_string(done) + " of " + std::to_string(count) + " samples",
                "every sample its header announces");
    done += got;
  }
  return samples;
}

}  // namespace

Recording read_edf(const std::filesystem::path& path, const ReadOptions& options) {
  // edflib fills a large header (640 signals): keep it off the stack.
  auto header = std::make_unique<edf_hdr_struct>();
  if (edfopen_file_readonly(path.c_str(), header.get(), EDFLIB_READ_ALL_ANNOTATIONS) != 0)
    fail_open(path, header->filetype);
  const EdfHandle handle(header->handle);
  const edf_hdr_struct& h = *header;

  static const char* const formats[] = {"edf", "edf+", "bdf", "bdf+"};
  Recording recording;
  recording.format = h.filetype >= 0 && h.filetype < 4 ? formats[h.filetype] : "edf";
  if (h.edfsignals < 1)
    fail_data(path.string(), "an EDF file with no signals besides annotations", "at least one signal");
  if (!options.channel_names.empty() && options.channel_names.size() != std::size_t(h.edfsignals))
    fail_usage("--channels", std::to_string(options.channel_names.size()) + " names",
               std::to_string(h.edfsignals) + " names, one per signal of " + path.string());
  if (h.datarecord_duration <= 0)
    fail_data(path.string() + ": header byte 244", "a data record duration of " +
                  std::to_string(double(h.datarecord_duration) * edf_time_unit_s) + " s",
              "a positive duration (the rate is samples per record / record duration)");
  const double record_s = double(h.datarecord_duration) * edf_time_unit_s;
  // edflib checked the header's record count against the file's size; the
  // samples of every signal, as doubles, must also fit in memory.
  std::uint64_t total_samples = 0;
  for (int s = 0; s < h.edfsignals; ++s) total_samples += std::uint64_t(std::max(0LL, h.signalparam[s].smp_in_file));
  require_memory(total_samples * sizeof(double), path.string(), "holding its " + std::to_string(total_samples) + " samples");

  std::set<std::string> labels;
  for (int s = 0; s < h.edfsignals; ++s) {
    const edf_param_struct& p = h.signalparam[s];
    Channel channel;
    std::string label = trimmed(p.label);
    if (label.empty()) label = "channel_" + std::to_string(s + 1);
    if (options.channel_names.empty() && !labels.insert(label).second)
      fail_data(path.string(), "two signals labelled '" + label + "'",
                "unique labels (name the signals with --channels)");
    channel.unit = trimmed(p.physdimension);
    channel.rate_hz = double(p.smp_in_datarecord) / record_s;
    channel.range_min = std::min(p.phys_min, p.phys_max);  // EDF allows min > max (inverted polarity)
    channel.range_max = std::max(p.phys_min, p.phys_max);
    if (options.fs_hz && *options.fs_hz != channel.rate_hz)
      fail_usage("--fs " + std::to_string(*options.fs_hz),
                 "a rate for a file that states its own (" + label + ": " + std::to_string(channel.rate_hz) + " Hz)",
                 "no --fs for this file (or the rate it states)");
    channel.samples = read_signal(path, handle.get(), s, label, p.smp_in_file);
    if (options.channel_names.empty()) {
      name_channel(channel, label);
    } else {
      name_channel(channel, options.channel_names[std::size_t(s)]);
      channel.aliases.push_back(label);
    }
    if (auto text = trimmed(p.transducer); !text.empty()) recording.metadata.other[channel.name + ".transducer"] = text;
    if (auto text = trimmed(p.prefilter); !text.empty()) recording.metadata.other[channel.name + ".prefilter"] = text;
    recording.channels.push_back(std::move(channel));
  }

  read_header_facts(h, recording.metadata);
  for (long long i = 0; i < h.annotations_in_file; ++i) {
    edf_annotation_struct annotation{};
    if (edf_get_annotation(handle.get(), int(i), &annotation) != 0) continue;
    recording.metadata.comments.push_back({double(annotation.onset) * edf_time_unit_s, "", annotation.annotation});
  }
  return recording;
}

}  // namespace bcg::acquisition::detail
