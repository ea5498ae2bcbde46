// Replays the fuzz corpus through the parsers' fuzz entry points
// (tests/fuzz/entry_points.hpp) in the ordinary builds, so every input that
// once crashed a parser, and every seed, is checked by each test run (and
// under ASan + UBSan in the asan build). Refusing an input with bcg::Error is
// the right outcome; any other exception fails the test, a crash fails the
// program.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "entry_points.hpp"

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

std::vector<std::string> parser_names() {
  std::vector<std::string> names;
  for (const auto& entry : bcg::fuzz::entry_points()) names.emplace_back(entry.name);
  return names;
}

class FuzzCorpus : public testing::TestWithParam<std::string> {};

long peak_rss_kib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

// Memory must stay bounded by the input: these files are kilobytes, so a
// parser that believes a header's claim shows up as hundreds of megabytes.
// (A failed allocation inside a C library reads as a refusal, so the peak is
// what tells.) Under AddressSanitizer an allocation that large also aborts.
constexpr long allowed_growth_kib = 256 * 1024;

void replay(const std::string& parser, const std::vector<fs::path>& inputs) {
  for (const auto& input : inputs) {
    SCOPED_TRACE(input.string());
    const long before = peak_rss_kib();
    EXPECT_NO_THROW(bcg::fuzz::run(parser, bytes_of(input)));
    EXPECT_LT(peak_rss_kib() - before, allowed_growth_kib) << "memory not bounded by the input";
  }
}

TEST_P(FuzzCorpus, RegressionInputsAreReadOrRefusedWithoutACrash) {
  replay(GetParam(), files_in(fuzz_dir / "regressions" / GetParam()));
}

TEST_P(FuzzCorpus, SeedsAreReadOrRefusedWithoutACrash) {
  const auto seeds = files_in(fuzz_dir / "corpus" / GetParam());
  EXPECT_FALSE(seeds.empty()) << "every parser's fuzzer starts from seeds in tests/fuzz/corpus/" << GetParam();
  replay(GetParam(), seeds);
}

// Seeds that are valid files must also be read, or the fuzzer would start
// from inputs the parser refuses at the first byte.
TEST_P(FuzzCorpus, SomeSeedIsAccepted) {
  bool accepted = false;
  for (const auto& seed : files_in(fuzz_dir / "corpus" / GetParam()))
    accepted = accepted || bcg::fuzz::run(GetParam(), bytes_of(seed)) == bcg::fuzz::Outcome::accepted;
  EXPECT_TRUE(accepted) << "no seed in tests/fuzz/corpus/" << GetParam() << " is a valid input";
}

TEST_P(FuzzCorpus, HasAHarness) {
  EXPECT_TRUE(fs::exists(fuzz_dir / ("fuzz_" + GetParam() + ".cpp"))) << "tests/fuzz/fuzz_" << GetParam() << ".cpp";
}

INSTANTIATE_TEST_SUITE_P(Parsers, FuzzCorpus, testing::ValuesIn(parser_names()),
                         [](const auto& info) { return info.param; });

TEST(FuzzCorpus, EveryHarnessHasAnEntryPoint) {
  const auto names = parser_names();
  for (const auto& entry : fs::directory_iterator(fuzz_dir)) {
    const std::string file = entry.path().filename().string();
    if (!file.starts_with("fuzz_") || entry.path().extension() != ".cpp") continue;
    const std::string parser = entry.path().stem().string().substr(5);
    EXPECT_NE(std::find(names.begin(), names.end(), parser), names.end()) << file;
  }
}

}  // namespace

// AddressSanitizer reads its defaults from here: refuse (abort on) any single
// allocation past 512 MiB, as the fuzzers do with -malloc_limit_mb. Other
// builds never call it, so it needs no test for the sanitizer (which GCC and
// clang would name differently).
extern "C" const char* __asan_default_options() { return "max_allocation_size_mb=512"; }
