// Writing a sound file (acquisition.hpp's write_sound_file), for recordings
// that bcg makes itself.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "bcg/acquisition.hpp"
#include "sound_library.hpp"

namespace bcg::acquisition {

void write_sound_file(const std::filesystem::path& path, std::span<const std::span<const double>> channels,
                      int rate_hz, const SoundWriting& how) {
  const bool flac = how.encoding == SoundWriting::Encoding::flac_pcm24;
  if (channels.empty()) fail_usage(path.string(), "no channels to write", "at least one");
  const std::size_t frames = channels.front().size(), count_of_channels = channels.size();
  for (const auto& channel : channels)
    if (channel.size() != frames)
      fail_usage(path.string(), "channels of different lengths", "channels of " + std::to_string(frames) + " samples");
  if (rate_hz <= 0) fail_usage(path.string(), "a rate of " + std::to_string(rate_hz) + " Hz", "a positive rate");
  if (flac && !(how.full_scale > 0 && std::isfinite(how.full_scale)))
    fail_usage(path.string(), "a full scale of " + std::to_string(how.full_scale), "a positive, finite full scale");
  if (flac)  // an integer code has no NaN
    for (const auto& channel : channels)
      if (std::any_of(channel.begin(), channel.end(), [](double v) { return !std::isfinite(v); }))
        fail_usage(path.string(), "a sample that is not a finite number", "finite samples for 24-bit FLAC");
  SF_INFO info{};
  info.samplerate = rate_hz;
  info.channels = int(count_of_channels);
  info.format = flac ? (SF_FORMAT_FLAC | SF_FORMAT_PCM_24) : (SF_FORMAT_WAV | SF_FORMAT_FLOAT);
  const SoundLibrary& sf = sound_library(path.string());
  SoundFile file = sf.open_file(path.c_str(), SFM_WRITE, &info);
  if (!file)
    fail_data(path.string(), std::string("a file that cannot be written (") + sf.strerror(nullptr) + ")",
              "a writable place for the sound file");
  // A PEAK chunk carries the time of writing; without it the bytes depend on the samples only.
  sf.command(file.get(), SFC_SET_ADD_PEAK_CHUNK, nullptr, SF_FALSE);
  if (!how.software.empty()) sf.set_string(file.get(), SF_STR_SOFTWARE, how.software.c_str());
  if (!how.comment.empty()) sf.set_string(file.get(), SF_STR_COMMENT, how.comment.c_str());

  constexpr std::size_t chunk = 1 << 14;
  std::vector<int> codes(flac ? chunk * count_of_channels : 0);
  std::vector<float> floats(flac ? 0 : chunk * count_of_channels);
  for (std::size_t start = 0; start < frames; start += chunk) {
    const std::size_t count = std::min(chunk, frames - start);
    sf_count_t written = 0;
    if (flac) {
      // 24-bit codes, rounded and held to [-2^23, 2^23 - 1]; libsndfile takes them in the top bits of an int.
      constexpr double full = 8388608.0;
      for (std::size_t i = 0; i < count; ++i)
        for (std::size_t c = 0; c < count_of_channels; ++c) {
          const double code = std::clamp(std::nearbyint(channels[c][start + i] / how.full_scale * full), -full, full - 1);
          codes[i * count_of_channels + c] = int(code) * 256;
        }
      written = sf.writef_int(file.get(), codes.data(), sf_count_t(count));
    } else {
      for (std::size_t i = 0; i < count; ++i)
        for (std::size_t c = 0; c < count_of_channels; ++c)
          floats[i * count_of_channels + c] = float(channels[c][start + i]);
      written = sf.writef_float(file.get(), floats.data(), sf_count_t(count));
    }
    if (written != sf_count_t(count))
      fail_data(path.string(), std::string("a write that failed (") + sf.strerror(file.get()) + ")",
                "room for the recording");
  }
  if (sf.close(file.release()) != 0)
    fail_data(path.string(), "a file that could not be completed", "room for the recording");
}

}  // namespace bcg::acquisition
