// acquisition: read a recording file into named, calibrated channels.
//
//   bcg::acquisition::Recording rec = bcg::acquisition::read("night.mat");
//   const auto& acc = rec.channel("acc_y");          // by name, alias or 1-based index
//   auto a = bcg::acquisition::to_acceleration(acc); // volts -> m/s^2, clipping marked
//
// Formats, chosen by content first and extension second:
//   - CSV/TSV with a header row (delimiter sniffed; a time column gives the rate);
//   - LabChart text export (Interval=, ChannelTitle=, UnitName=, Range= lines; blocks);
//   - LabChart "Export MATLAB" files and plain MAT files (libmatio);
//   - WAV, FLAC and every other format libsndfile reads;
//   - EDF and EDF+ (edflib).
// Every failure is a bcg::Error naming the file, the line or offset, what was
// found and what was expected. Files are only ever opened for reading.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "bcg/error.hpp"
#include "bcg/large_buffer.hpp"

namespace bcg::acquisition {

/// Standard gravity [m/s^2], for g -> m/s^2.
inline constexpr double standard_gravity = 9.80665;

/// One signal: samples at a fixed rate, in a unit.
struct Channel {
  std::string name;                  ///< as written in the file
  std::vector<std::string> aliases;  ///< other names it answers to ("acc_y" for "acc_y_V")
  std::string unit;                  ///< "V", "mV", "g", "m/s^2", "mmHg", ...; empty when unknown
  double rate_hz = 0.0;
  /// The file's own rate when the channel was resampled as it was read
  /// (ReadOptions::max_rate_hz); 0 when rate_hz is the file's.
  double recorded_rate_hz = 0.0;
  LargeVector<double> samples;       ///< NaN where the file has no value
  /// The recording range in `unit`, when the file states it (LabChart Range=,
  /// rangemin/rangemax, EDF physical min/max). Samples at the range are clipped.
  std::optional<double> range_min, range_max;
  /// First sample of each recording block (LabChart blocks, EDF+D records):
  /// the signal is not continuous across a block start. Always starts with 0.
  std::vector<std::size_t> block_starts{0};
  /// Time of sample 0 [s] on the file's own clock (Recording::clock): the
  /// first time of a time column; 0 when the file gives a rate alone or a
  /// start date and time.
  double start_s = 0.0;

  bool answers_to(std::string_view query) const;
  double duration_s() const { return rate_hz > 0 ? double(samples.size()) / rate_hz : 0.0; }
  std::size_t nan_count() const;
};

/// What calibration and the pipeline need of a channel, its samples held
/// elsewhere (a Channel, or a caller's array): processed without a copy.
struct ChannelView {
  std::string_view name;
  std::string_view unit;  ///< empty when unknown
  double rate_hz = 0.0;
  std::span<const double> samples;
  std::optional<double> range_min, range_max;  ///< as Channel's

  double duration_s() const { return rate_hz > 0 ? double(samples.size()) / rate_hz : 0.0; }
};

/// A view of `channel`, valid while it lives.
inline ChannelView view_of(const Channel& channel) {
  return {channel.name, channel.unit, channel.rate_hz, channel.samples, channel.range_min, channel.range_max};
}

/// A comment the operator typed during the recording.
struct Comment {
  double time_s = 0.0;   ///< from the start of the recording
  std::string channel;   ///< empty when it applies to all channels
  std::string text;
};

/// What the file says about the session, when it says it.
struct Metadata {
  std::optional<std::string> start_time;          ///< ISO 8601, as the file gives it
  std::optional<double> subject_mass_kg;
  std::optional<double> sensitivity_mV_per_g;     ///< accelerometer sensitivity
  std::vector<Comment> comments;
  std::map<std::string, std::string> other;       ///< further file-specific facts
};

/// What a file counts its times on, for lining up two files of one session
/// (bcg/acquisition/align.hpp).
enum class Clock {
  none,         ///< a rate alone (a sound file, --fs): nothing says when sample 0 was taken
  time_column,  ///< a column of times, in seconds once its unit is applied; Channel::start_s is its first
  start_time,   ///< a start date and time of day (Metadata::start_time): when sample 0 was taken
};

/// "rate only", "time column", "start time".
const char* to_string(Clock clock);

struct Recording {
  std::filesystem::path source;
  std::string format;  ///< "csv", "labchart-text", "labchart-mat", "mat", "sound/WAV", "edf", ...
  std::vector<Channel> channels;
  Metadata metadata;
  std::string sha256;  ///< of the file's bytes as read, when ReadOptions::checksum; else empty
  Clock clock = Clock::none;

  /// The channel named `query` (its name or an alias), or, when no channel has
  /// that name and `query` is a number, the channel at that 1-based index
  /// (LabChart's numbering). Throws a usage Error listing the channels otherwise.
  const Channel& channel(std::string_view query) const;
  /// The longest channel's duration.
  double duration_s() const;
};

/// Choices for files that do not say everything themselves.
struct ReadOptions {
  std::optional<double> fs_hz;             ///< rate when the file has none (--fs)
  std::vector<std::string> channel_names;  ///< names for unnamed channels (--channels)
  std::string format;                      ///< force a reader: csv, labchart-text, mat, sound, edf
  /// Unit of a time column whose header names none ("t", "time"): "s" unless
  /// set ("ms", --time-unit).
  std::string time_unit;
  /// An irregular time column (a step off the median by more than 1 %) is
  /// refused; with this set, every channel is interpolated linearly onto a
  /// regular grid at the mean rate instead (--resample-irregular).
  bool resample_irregular = false;
  /// Only these channels, by name, alias or 1-based index as
  /// Recording::channel() finds them (the names a sidecar gives count), kept
  /// in file order; empty: all. The others are never held as samples: a sound
  /// file is decoded in blocks, so memory holds the chosen channels only. A
  /// name no channel answers to is Recording::channel()'s usage Error.
  std::vector<std::string> only_channels;
  /// Channels sampled faster than this [Hz] are resampled to it as they are
  /// read, with scipy.signal.resample_poly's anti-aliasing filter (a Kaiser
  /// windowed sinc, beta 5, cut at the new Nyquist frequency): a sound file
  /// is decoded and resampled block by block, so a 10 kHz channel is never
  /// held at 10 kHz; other formats are resampled once read. The new rate is
  /// the file's times up/down (the fraction nearest the ratio, terms up to
  /// 10000), this rate within 1e-9. A stated range stays; a sample within
  /// 0.1 % of it is still taken for clipped. Unset: every rate as read.
  std::optional<double> max_rate_hz;
  /// Recording::sha256 as well, of the very bytes read: for a text file (or
  /// a pipe) from memory, on a second thread that hashes each part of the
  /// file as it is loaded; for another format from the file alongside the
  /// reading.
  bool checksum = false;
};

/// Reads `path` with the reader its content (then its extension) calls for.
/// A pipe is read once, to its end: CSV and LabChart text only.
Recording read(const std::filesystem::path& path, const ReadOptions& options = {});

/// The reader read() would choose for `path`: "csv", "labchart-text", "mat",
/// "sound" or "edf"; "stream" for a pipe (read once, as text). Text is parsed
/// whole whichever channels are asked for; the others read only those.
std::string reader_for(const std::filesystem::path& path, const ReadOptions& options = {});

/// `channel` at max_rate_hz when it is faster, resampled as
/// ReadOptions::max_rate_hz does it (name, unit and range kept,
/// recorded_rate_hz set); nullopt when it is not faster.
std::optional<Channel> resampled_to(const ChannelView& channel, double max_rate_hz);

/// What `bcg info` lists of a channel, kept when its samples are not.
struct ChannelFacts {
  std::string name, unit;
  double rate_hz = 0, recorded_rate_hz = 0;  ///< as Channel's
  std::size_t samples = 0, nan = 0;
  double clipped_fraction = 0;
  double duration_s() const { return rate_hz > 0 ? double(samples) / rate_hz : 0.0; }
};
ChannelFacts facts_of(const Channel& channel);

/// How an accelerometer's output becomes acceleration. Defaults: the paper's
/// Kionix sensor, 1000 mV/g within +-2 g.
struct CalibrationConfig {
  double sensitivity_mV_per_g = 1000.0;
  /// Output at 0 g in the channel's unit (V or mV). Unset: the channel's
  /// median, right for an axis that is horizontal on a bed at rest.
  std::optional<double> zero_g_offset;
  double range_g = 2.0;  ///< the sensor's range; samples at or beyond it are clipped
};

/// A channel turned into acceleration.
struct Acceleration {
  LargeVector<double> samples;        ///< m/s^2 when calibrated, else the channel's own unit
  std::string unit;                   ///< "m/s^2", or the channel's own (possibly empty)
  bool calibrated = false;            ///< false: unknown unit, processed as it is
  LargeVector<std::uint8_t> clipped;  ///< 1 where the sample is at the sensor's or file's range
  double clipped_fraction = 0.0;
  double rate_hz = 0.0;
};

/// Volts (or mV) to m/s^2 with the sensitivity, g to m/s^2, m/s^2 as it is;
/// any other unit is kept and `calibrated` is false.
Acceleration to_acceleration(const ChannelView& channel, const CalibrationConfig& config = {});
inline Acceleration to_acceleration(const Channel& channel, const CalibrationConfig& config = {}) {
  return to_acceleration(view_of(channel), config);
}
/// The same, the channel's own samples becoming the acceleration's (no copy
/// of a night's channel); the channel is left empty.
Acceleration to_acceleration(Channel&& channel, const CalibrationConfig& config = {});

/// 1 where a sample sits at the channel's stated range; without one, where it
/// is in a flat run (at least 5 ms and 3 samples) at the channel's extreme
/// values, the mark a saturated amplifier leaves.
std::vector<std::uint8_t> clipped_samples(const Channel& channel);

/// Fraction of clipped samples, as clipped_samples() defines them.
double clipped_fraction(const Channel& channel);

/// The SHA-256 of a file's bytes, as 64 lowercase hex digits (provenance).
std::string file_sha256(const std::filesystem::path& path);
/// The same of bytes in memory (a configuration's text, for instance).
std::string text_sha256(std::string_view text);

/// How write_sound_file stores the samples.
struct SoundWriting {
  enum class Encoding {
    flac_pcm24,   ///< FLAC, 24-bit integer codes of value / full_scale, rounded and held to [-1, 1)
    wav_float32,  ///< WAV, float32 values as they are
  };
  Encoding encoding = Encoding::wav_float32;
  double full_scale = 1.0;  ///< flac_pcm24: the value stored as code 1.0
  std::string software;     ///< the file's software tag, when not empty
  std::string comment;      ///< the file's comment tag, when not empty
};

/// Writes channels of equal length at `rate_hz` into a new sound file at
/// `path` (through libsndfile, loaded on first use), with no PEAK chunk, so
/// that the same samples give the same bytes. Throws bcg::Error naming
/// `path` when libsndfile is missing or the file cannot be written whole.
void write_sound_file(const std::filesystem::path& path, std::span<const std::span<const double>> channels,
                      int rate_hz, const SoundWriting& how);

/// The unit a name's suffix carries (`acc_y_V` -> {"acc_y", "V"}); the
/// known suffixes are _V, _mV, _uV, _g, _m_s2, _mmHg. None: {name, ""}.
std::pair<std::string, std::string> split_unit_suffix(std::string_view name);

}  // namespace bcg::acquisition
