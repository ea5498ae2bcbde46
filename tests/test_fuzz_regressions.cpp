// Replays the fuzz inputs through the parsers' fuzz entry points
// (tests/fuzz/entry_points.hpp) in the ordinary builds, so every input that
// once crashed a parser (tests/fuzz/regressions/<parser>/), and every seed
// (tests/fuzz/corpus/<parser>/), is checked by each test run (and under
// ASan + UBSan in the asan build). Refusing an input with bcg::Error is the
// right outcome; any other exception, a crash, a hang, a leak or a memory
// peak out of proportion to the input fails the test, naming the input.
//
// The harnesses are the files tests/fuzz/fuzz_<parser>.cpp, so a new harness
// is replayed, and fails here until it has an entry point and inputs.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <system_error>
#include <vector>

#include "entry_points.hpp"

// LeakSanitizer's check on demand; only an ASan or LSan runtime defines it.
extern "C" __attribute__((weak)) int __lsan_do_recoverable_leak_check();

namespace {
namespace fs = std::filesystem;

const fs::path fuzz_dir = BCG_FUZZ_DIR;

std::string bytes_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> files;
  if (fs::is_directory(dir))
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.is_regular_file()) files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

// <parser> of every tests/fuzz/fuzz_<parser>.cpp, as the fuzz CMakeLists globs them.
std::vector<std::string> harness_names() {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(fuzz_dir)) {
    const std::string stem = entry.path().stem().string();
    if (stem.starts_with("fuzz_") && entry.path().extension() == ".cpp") names.push_back(stem.substr(5));
  }
  std::sort(names.begin(), names.end());
  return names;
}

bool has_entry_point(std::string_view parser) {
  const auto all = bcg::fuzz::entry_points();
  return std::any_of(all.begin(), all.end(), [&](const auto& entry) { return entry.name == parser; });
}

// Memory must stay bounded by the input: these files are kilobytes, so a
// parser that believes a header's claim shows up as hundreds of megabytes.
// (A failed allocation inside a C library reads as a refusal, so the peak is
// what tells.) Under AddressSanitizer an allocation that large also aborts.
constexpr long allowed_growth_kib = 256 * 1024;
// A parser that loops for ever on an input (libsndfile did on one WAV) is
// stopped here, not by the test runner's timeout; the slowest input takes
// half a second under ASan. (The largest peaks are near 15 MiB, 27 under ASan.)
constexpr unsigned allowed_seconds = 60;

// The resident memory now (not the high-water mark, which a forked child
// inherits from its parent's past).
long current_rss_kib() {
  long pages_total = 0, pages_resident = 0;
  std::ifstream statm("/proc/self/statm");
  statm >> pages_total >> pages_resident;
  return pages_resident * (::sysconf(_SC_PAGESIZE) / 1024);
}

// How one input's replay ended, in a child process of its own: ru_maxrss is
// a process's high-water mark, so only a fresh process measures one input.
struct Replay {
  fs::path input;
  int exit_code = -1;         ///< of the child; -1 when a signal ended it
  int signal = 0;             ///< the signal that ended it, or 0
  std::string message;        ///< what an unexpected exception said
  long peak_growth_kib = 0;   ///< the child's (and its own children's) peak RSS beyond what it inherited
};

// The child's exit codes, apart from the sanitizers' (1 by default) and 0.
constexpr int accepted_code = 20, refused_code = 21, threw_code = 22, leaked_code = 23;

void write_all(int fd, const void* data, std::size_t size) {
  const char* bytes = static_cast<const char*>(data);
  for (std::size_t done = 0; done < size;) {
    const ssize_t n = ::write(fd, bytes + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    done += std::size_t(n);
  }
}

[[noreturn]] void replay_in_child(int report_fd, const std::string& parser, const std::string& bytes) {
  // What the child inherited counts in its RSS from the start; report it first.
  const long inherited_kib = current_rss_kib();
  write_all(report_fd, &inherited_kib, sizeof inherited_kib);
  // A group of its own: a process it forks (the MAT reader's trial read) holds
  // the report pipe too, and is stopped with it if the deadline passes.
  ::setpgid(0, 0);
  ::alarm(allowed_seconds);
  int code = threw_code;
  try {
    code = bcg::fuzz::run(parser, bytes) == bcg::fuzz::Outcome::accepted ? accepted_code : refused_code;
  } catch (const std::exception& e) {
    write_all(report_fd, e.what(), std::strlen(e.what()));
  } catch (...) {
    constexpr char what[] = "an exception that is not a std::exception";
    write_all(report_fd, what, sizeof what - 1);
  }
  // _exit skips the sanitizer's check at exit, so it is made here.
  if (__lsan_do_recoverable_leak_check && __lsan_do_recoverable_leak_check() != 0) code = leaked_code;
  ::close(report_fd);
  _exit(code);  // no atexit handlers: the parent's scratch files and output buffers are its own
}

Replay replay(const std::string& parser, const fs::path& input) {
  Replay r;
  r.input = input;
  const std::string bytes = bytes_of(input);
  (void)bcg::fuzz::scratch_dir();  // made here, so that the children share it and it is removed once
  int channel[2];
  if (::pipe2(channel, O_CLOEXEC) != 0) throw std::system_error(errno, std::generic_category(), "pipe2");
  const pid_t child = ::fork();
  if (child < 0) throw std::system_error(errno, std::generic_category(), "fork");
  if (child == 0) {
    ::close(channel[0]);
    replay_in_child(channel[1], parser, bytes);
  }
  (void)::setpgid(child, child);  // as the child does itself: whichever runs first
  ::close(channel[1]);
  std::string report;
  char buffer[4096];
  // The child's alarm does not reach a process it forked, which keeps the
  // pipe open: past the deadline the whole group is stopped from here.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(allowed_seconds + 5);
  bool overdue = false;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    pollfd readable{channel[0], POLLIN, 0};
    const int ready = left.count() > 0 ? ::poll(&readable, 1, int(left.count())) : 0;
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) {
      overdue = true;
      ::kill(-child, SIGKILL);
      ::kill(child, SIGKILL);
      break;
    }
    const ssize_t n = ::read(channel[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    report.append(buffer, std::size_t(n));
  }
  ::close(channel[0]);
  int status = 0;
  rusage usage{};
  while (::wait4(child, &status, 0, &usage) < 0)
    if (errno != EINTR) throw std::system_error(errno, std::generic_category(), "wait4");
  long inherited_kib = 0;
  if (report.size() >= sizeof inherited_kib) {
    std::memcpy(&inherited_kib, report.data(), sizeof inherited_kib);
    r.message = report.substr(sizeof inherited_kib);
  }
  r.peak_growth_kib = usage.ru_maxrss - inherited_kib;
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = overdue ? SIGALRM : WTERMSIG(status);
  return r;
}

// Each input's replay, made once for all the tests that ask.
const std::vector<Replay>& replays(const std::string& parser, const std::string& folder) {
  static std::map<std::string, std::vector<Replay>> made;
  const std::string key = folder + "/" + parser;
  if (auto found = made.find(key); found != made.end()) return found->second;
  std::vector<Replay> all;
  for (const auto& input : files_in(fuzz_dir / folder / parser)) all.push_back(replay(parser, input));
  return made[key] = std::move(all);
}

void expect_read_or_refused_within_bounds(const Replay& r) {
  const std::string input = fs::relative(r.input, fuzz_dir.parent_path().parent_path()).string();
  if (r.signal == SIGALRM)
    ADD_FAILURE() << input << ": not finished within " << allowed_seconds << " s";
  else if (r.signal != 0)
    ADD_FAILURE() << input << ": the parser died by signal " << r.signal << " (" << strsignal(r.signal) << ")";
  else if (r.exit_code == threw_code)
    ADD_FAILURE() << input << ": threw other than bcg::Error: " << r.message;
  else if (r.exit_code == leaked_code)
    ADD_FAILURE() << input << ": leaked memory (LeakSanitizer's report above)";
  else if (r.exit_code != accepted_code && r.exit_code != refused_code)
    ADD_FAILURE() << input << ": the replay exited with code " << r.exit_code << " (a sanitizer's report above?)";
  EXPECT_LT(r.peak_growth_kib, allowed_growth_kib)
      << input << ": the memory peak grew by " << r.peak_growth_kib / 1024 << " MiB, beyond the bound of "
      << allowed_growth_kib / 1024 << " MiB for an input of " << fs::file_size(r.input) << " bytes";
}

class FuzzHarness : public testing::TestWithParam<std::string> {};

TEST_P(FuzzHarness, HasAnEntryPoint) {
  EXPECT_TRUE(has_entry_point(GetParam())) << "tests/fuzz/fuzz_" << GetParam()
                                           << ".cpp has no entry point in tests/fuzz/entry_points.cpp";
}

TEST_P(FuzzHarness, RegressionsAndSeedsAreReadOrRefusedWithinBounds) {
  ASSERT_TRUE(has_entry_point(GetParam())) << "no entry point to replay the inputs through";
  const auto& regressions = replays(GetParam(), "regressions");
  const auto& seeds = replays(GetParam(), "corpus");
  ASSERT_GT(regressions.size() + seeds.size(), 0u)
      << "nothing to replay for fuzz_" << GetParam() << ": no file in tests/fuzz/regressions/" << GetParam()
      << "/ nor in tests/fuzz/corpus/" << GetParam() << "/";
  for (const auto* inputs : {&regressions, &seeds})
    for (const auto& r : *inputs) expect_read_or_refused_within_bounds(r);
}

// Seeds that are valid files must also be read, or the fuzzer would start
// from inputs the parser refuses at the first byte.
TEST_P(FuzzHarness, SomeSeedIsAccepted) {
  ASSERT_TRUE(has_entry_point(GetParam())) << "no entry point to replay the seeds through";
  const auto& seeds = replays(GetParam(), "corpus");
  EXPECT_TRUE(std::any_of(seeds.begin(), seeds.end(), [](const Replay& r) { return r.exit_code == accepted_code; }))
      << "no seed in tests/fuzz/corpus/" << GetParam() << "/ is a valid input";
}

INSTANTIATE_TEST_SUITE_P(Harnesses, FuzzHarness, testing::ValuesIn(harness_names()),
                         [](const auto& info) { return info.param; });

TEST(FuzzHarness, EveryEntryPointHasAHarness) {
  const auto names = harness_names();
  for (const auto& entry : bcg::fuzz::entry_points())
    EXPECT_NE(std::find(names.begin(), names.end(), entry.name), names.end())
        << "the entry point " << entry.name << " has no tests/fuzz/fuzz_" << entry.name << ".cpp";
}

}  // namespace

// AddressSanitizer reads its defaults from here: refuse (abort on) any single
// allocation past 512 MiB, as the fuzzers do with -malloc_limit_mb. Other
// builds never call it, so it needs no test for the sanitizer (which GCC and
// clang would name differently).
extern "C" const char* __asan_default_options() { return "max_allocation_size_mb=512"; }
