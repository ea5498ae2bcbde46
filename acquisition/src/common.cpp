// What the readers share: loading, locations, time columns, channel names.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <set>
#include <sstream>
#include <system_error>

#include "readers.hpp"

namespace bcg::acquisition::detail {

std::string where(const std::filesystem::path& path, std::size_t line) {
  return line ? path.string() + ":" + std::to_string(line) : path.string();
}

std::uint64_t memory_budget() {
  std::uint64_t budget = std::numeric_limits<std::uint64_t>::max();
  const auto page = std::uint64_t(::sysconf(_SC_PAGESIZE));
  // MemAvailable counts the page cache the kernel would give back; without
  // /proc, fall back to the free pages.
  std::ifstream meminfo("/proc/meminfo");
  bool found = false;
  for (std::string key; meminfo >> key;) {
    std::uint64_t kib = 0;
    meminfo >> kib;
    if (key == "MemAvailable:") {
      budget = kib * 1024;
      found = true;
      break;
    }
    meminfo.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
  }
  if (!found) {
    const long pages = ::sysconf(_SC_AVPHYS_PAGES);
    if (pages > 0) budget = std::uint64_t(pages) * page;
  }
  // A container's memory limit (cgroup v2, then v1): past it the kernel kills.
  for (const auto& [max_file, used_file] : {std::pair{"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"},
                                            std::pair{"/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                                      "/sys/fs/cgroup/memory/memory.usage_in_bytes"}}) {
    std::uint64_t max = 0, used = 0;
    if ((std::ifstream(max_file) >> max) && (std::ifstream(used_file) >> used)) {
      budget = std::min<std::uint64_t>(budget, max > used ? max - used : 0);
      break;
    }
  }
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    std::uint64_t used_pages = 0;
    std::ifstream("/proc/self/statm") >> used_pages;
    const std::uint64_t used = used_pages * page;
    budget = std::min<std::uint64_t>(budget, limit.rlim_cur > used ? limit.rlim_cur - used : 0);
  }
  return budget;
}

void require_memory(std::uint64_t bytes, const std::string& where, const std::string& what) {
  const std::uint64_t budget = memory_budget();
  if (bytes <= budget) return;
  const auto megabytes = [](std::uint64_t b) { return std::to_string((b + (1u << 20) - 1) >> 20) + " MiB"; };
  fail_data(where, what + " needs " + megabytes(bytes) + " of memory, and this process can have " + megabytes(budget),
            "a recording that fits in memory (split it into shorter files, or raise ulimit -v)");
}

void LoadProgress::publish(const char* data, std::size_t bytes) {
  {
    std::lock_guard lock(mutex_);
    data_ = data;
    bytes_ = bytes;
  }
  changed_.notify_all();
}

void LoadProgress::finish() {
  {
    std::lock_guard lock(mutex_);
    finished_ = true;
  }
  changed_.notify_all();
}

bool LoadProgress::wait_beyond(std::size_t seen, const char*& data, std::size_t& bytes) {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return bytes_ > seen || finished_; });
  data = data_;
  bytes = bytes_;
  return bytes_ > seen;
}

void load_file_into(const std::filesystem::path& path, FileBytes& bytes, LoadProgress* progress) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status))
    fail_data(path.string(), "no such file", "a readable recording");
  if (std::filesystem::is_directory(status))
    fail_data(path.string(), "a directory", "a recording file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail_data(path.string(), "a file that cannot be opened for reading", "a readable recording");
  bytes = FileBytes();
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  if (size > 0) {
    require_memory(std::uint64_t(size), path.string(), "reading its " + std::to_string(size) + " bytes");
    bytes = FileBytes(std::size_t(size));
    in.seekg(0);
    // In parts, each told as it lands; a file that shrank meanwhile ends early.
    constexpr std::size_t part = std::size_t(2) << 20;
    for (std::size_t got = 0; got < std::size_t(size) && in;) {
      in.read(bytes.data() + got, std::streamsize(std::min(part, std::size_t(size) - got)));
      got += std::size_t(in.gcount());
      bytes.set_size(got);
      if (progress) progress->publish(bytes.data(), got);
    }
  } else {
    // Not seekable (a pipe): read to the end, checking the memory as it grows.
    in.clear();
    constexpr std::size_t chunk = std::size_t(1) << 24;
    for (std::size_t got = 0; in; bytes.set_size(got)) {
      require_memory(got + chunk, path.string(), "reading more than " + std::to_string(got) + " bytes from a pipe");
      bytes.grow(std::max(got + chunk, 2 * bytes.capacity()));
      in.read(bytes.data() + got, std::streamsize(chunk));
      got += std::size_t(in.gcount());
    }
    if (progress) progress->publish(bytes.data(), bytes.size());  // the buffer moved as it grew
  }
  if (bytes.size() == 0) fail_data(path.string(), "an empty file", "a recording");
}

FileBytes load_file(const std::filesystem::path& path) {
  FileBytes bytes;
  load_file_into(path, bytes, nullptr);
  return bytes;
}

LoadedText::LoadedText(const std::filesystem::path& path, bool checksum) {
  if (checksum) checksum_ = HelperTask([this] { digest_ = following_sha256(progress_); });
  try {
    load_file_into(path, bytes_, checksum ? &progress_ : nullptr);
  } catch (...) {
    progress_.finish();  // the follower stops, and checksum_ waits for it before the bytes go
    throw;
  }
  progress_.finish();
}

double median_step(std::span<const double> t) {
  if (t.size() < 2) return 0.0;
  std::vector<double, LargeBufferAllocator<double>> steps(t.size() - 1);
  for (std::size_t i = 0; i < steps.size(); ++i) steps[i] = t[i + 1] - t[i];
  const auto middle = steps.begin() + std::ptrdiff_t(steps.size() / 2);
  std::nth_element(steps.begin(), middle, steps.end());
  return *middle;
}

double rate_from_times(std::span<const double> t, const std::filesystem::path& path, std::size_t first_line,
                       double step) {
  if (t.size() < 2)
    fail_data(where(path, first_line), std::to_string(t.size()) + " time value(s)",
              "at least two samples to give the rate");
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    if (!(t[i + 1] - t[i] > 0))
      fail_data(where(path, first_line + i + 1),
                "time " + std::to_string(t[i + 1]) + " s after " + std::to_string(t[i]) + " s",
                "times that increase");
  }
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    const double s = t[i + 1] - t[i];
    if (std::abs(s - step) > 0.01 * step) {
      char found[160];
      std::snprintf(found, sizeof found, "a time step of %.9g s (from %.9g s to %.9g s)", s,
                    t[i], t[i + 1]);
      char expected[160];
      std::snprintf(expected, sizeof expected,
                    "a regular sampling: every step within 1 %% of the median %.9g s", step);
      fail_data(where(path, first_line + i + 1), found, expected);
    }
  }
  return rate_of_regular_times(t);
}

double rate_of_regular_times(std::span<const double> t) {
  // The mean step over the whole column is the better estimate once regular.
  return double(t.size() - 1) / (t.back() - t.front());
}

double rate_from_times(std::span<const double> t, const std::filesystem::path& path, std::size_t first_line) {
  return rate_from_times(t, path, first_line, median_step(t));
}

void name_channel(Channel& channel, std::string_view name) {
  channel.name = std::string(name);
  auto [base, unit] = split_unit_suffix(name);
  if (!unit.empty()) {
    if (channel.unit.empty()) channel.unit = unit;
    if (std::find(channel.aliases.begin(), channel.aliases.end(), base) == channel.aliases.end())
      channel.aliases.push_back(base);
  }
}

std::vector<bool> selected_channels(const Recording& named, const ReadOptions& options) {
  std::vector<bool> selected(named.channels.size(), options.only_channels.empty());
  for (const auto& query : options.only_channels)
    selected[std::size_t(&named.channel(query) - named.channels.data())] = true;
  return selected;
}

void check_recording(const Recording& recording) {
  const auto file = recording.source.string();
  if (recording.channels.empty()) fail_data(file, "no channels", "at least one signal channel");
  std::set<std::string> names;
  for (const auto& c : recording.channels) {
    if (c.samples.empty()) fail_data(file, "channel '" + c.name + "' with no samples", "samples");
    if (!(c.rate_hz > 0) || !std::isfinite(c.rate_hz))
      fail_data(file, "channel '" + c.name + "' with rate " + std::to_string(c.rate_hz) + " Hz",
                "a positive sample rate (give one with --fs)");
    if (!names.insert(c.name).second)
      fail_data(file, "two channels named '" + c.name + "'", "unique channel names");
  }
}

}  // namespace bcg::acquisition::detail
