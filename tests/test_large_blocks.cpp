// The bcg program's operator new (tools/large_blocks.cpp), linked into this
// test program as into bcg: blocks from 512 KiB on in 2 MiB-aligned mappings,
// released ones kept for the next block they can hold, everything else with
// malloc; the standard's failure rules either way. And malloc's heap moved
// onto huge pages, shared by the threads of the commands that read.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <new>
#include <sstream>
#include <string>
#include <random>
#include <thread>
#include <vector>

#include "large_blocks.hpp"

namespace {

constexpr std::uintptr_t huge_page = std::uintptr_t(2) << 20;

std::uintptr_t offset_in_huge_page(const void* p) { return reinterpret_cast<std::uintptr_t>(p) & (huge_page - 1); }

// The path ("[heap]", a file, or empty) and VmFlags ("rd wr mr ...") of the
// mapping that holds `address`, from /proc/self/smaps; empty flags if none.
std::pair<std::string, std::string> mapping_holding(const void* address) {
  const auto at = reinterpret_cast<std::uintptr_t>(address);
  std::ifstream smaps("/proc/self/smaps");
  bool inside = false;
  std::string path;
  for (std::string line; std::getline(smaps, line);) {
    std::uintptr_t start = 0, end = 0;
    char dash = 0;
    std::istringstream fields(line);
    if (line.rfind("VmFlags:", 0) == 0) {
      if (inside) return {path, line.substr(8)};
    } else if (fields >> std::hex >> start >> dash >> end && dash == '-') {
      inside = start <= at && at < end;
      std::string perms, offset, device, inode;
      path.clear();
      fields >> perms >> offset >> device >> inode >> path;
    }
  }
  return {};
}

}  // namespace

TEST(LargeBlocks, ABigBlockStartsItsOwnHugePagesAndIsReusedOnceReleased) {
  if (!BCG_LARGE_BLOCKS) GTEST_SKIP() << "a sanitizer build: its own allocator serves operator new";
  std::vector<double> channel(600'000, 1.5);  // a 10-minute channel, 4.8 MB
  EXPECT_EQ(offset_in_huge_page(channel.data()), 64u);
  std::vector<double>().swap(channel);
  // Kept, not unmapped: the next block of its size is the same memory, as it
  // was left (a fresh mapping reads zero). Bytes, which may be read unset.
  auto* block = new unsigned char[5'000'000];
  block[123] = 0xAB;
  delete[] block;
  auto* again = new unsigned char[5'000'000];
  EXPECT_EQ(again, block);
  EXPECT_EQ(again[123], 0xAB);
  delete[] again;
}

// A released block larger than the next one asked for serves it from its
// first part, and its rest the one after: a file buffer freed after parsing
// becomes the signals made next, its pages already touched.
TEST(LargeBlocks, ASmallerBlockIsCutFromALargerReleasedOne) {
  if (!BCG_LARGE_BLOCKS) GTEST_SKIP() << "a sanitizer build: its own allocator serves operator new";
  // 30 and 8 MiB mapped: larger than what the test above leaves kept.
  constexpr std::size_t text_bytes = 30'000'000, channel_bytes = 7'000'000;
  auto* text = new unsigned char[text_bytes];
  text[4 * huge_page + 123] = 0xCD;
  const auto text_at = reinterpret_cast<std::uintptr_t>(text);
  delete[] text;
  auto* first = new unsigned char[channel_bytes];
  auto* second = new unsigned char[channel_bytes];
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(first), text_at);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(second), text_at + 4 * huge_page);
  EXPECT_EQ(second[123], 0xCD);
  delete[] second;
  delete[] first;
}

TEST(LargeBlocks, ThreadsAllocatingAndReleasingMixedSizesKeepTheirContents) {
  // Four threads, each keeping a few live blocks of 16 B to 9 MB filled with
  // its own pattern, releasing and replacing them at random.
  const auto worker = [](unsigned seed, bool& intact) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> exponent(4, 23);
    struct Block {
      unsigned char* data;
      std::size_t size;
      unsigned char fill;
    };
    std::vector<Block> live;
    for (int round = 0; round < 400; ++round) {
      if (live.size() >= 6 || (!live.empty() && rng() % 3 == 0)) {
        const std::size_t k = rng() % live.size();
        const Block b = live[k];
        for (std::size_t i = 0; i < b.size; i += 4096) intact &= b.data[i] == b.fill;
        intact &= b.data[b.size - 1] == b.fill;
        delete[] b.data;
        live.erase(live.begin() + std::ptrdiff_t(k));
      } else {
        const std::size_t size = (std::size_t(1) << exponent(rng)) + rng() % 1000;
        const auto fill = static_cast<unsigned char>(rng());
        auto* data = new unsigned char[size];
        std::memset(data, fill, size);
        live.push_back({data, size, fill});
      }
    }
    for (const Block& b : live) {
      intact &= b.data[0] == b.fill && b.data[b.size - 1] == b.fill;
      delete[] b.data;
    }
  };
  bool intact[4] = {true, true, true, true};
  std::vector<std::thread> threads;
  for (unsigned t = 0; t < 4; ++t) threads.emplace_back(worker, 1234 + t, std::ref(intact[t]));
  for (auto& t : threads) t.join();
  for (bool ok : intact) EXPECT_TRUE(ok);
}

namespace {
int handler_calls = 0;
void count_and_give_up() {
  ++handler_calls;
  std::set_new_handler(nullptr);  // the next failure throws
}
}  // namespace

TEST(LargeBlocks, AnImpossibleSizeFailsAsTheStandardSays) {
  // AddressSanitizer's allocator reports such a size as an error instead.
  if (!BCG_LARGE_BLOCKS) GTEST_SKIP() << "a sanitizer build: its own allocator serves operator new";
  const std::size_t impossible = std::size_t(1) << 62;
  EXPECT_EQ(::operator new(impossible, std::nothrow), nullptr);
  EXPECT_THROW(::operator delete(::operator new(impossible)), std::bad_alloc);
  handler_calls = 0;
  std::set_new_handler(count_and_give_up);
  EXPECT_THROW(::operator delete(::operator new(impossible)), std::bad_alloc);
  EXPECT_EQ(handler_calls, 1);
  ::operator delete(nullptr);  // no effect
}

namespace {
// As bcg's main and its commands that read set the heap up: whether a block
// of this thread and one of a thread started after lie in the heap, in its
// part advised for huge pages ("hg"). A thread's own arena would be a
// mapping of its own.
bool heap_shared_and_advised() {
  bcg::tools::small_blocks_on_huge_pages();
  bcg::tools::share_heap_between_threads();
  // Larger than any block the test program freed before: from the heap's top.
  constexpr std::size_t bytes = 300 << 10;
  void* volatile here = std::malloc(bytes);
  void* volatile there = nullptr;
  std::thread([&] { there = std::malloc(bytes); }).join();
  const auto here_mapping = mapping_holding(here), there_mapping = mapping_holding(there);
  std::fprintf(stderr, "this thread's block: '%s' [%s]; a later thread's: '%s' [%s]\n", here_mapping.first.c_str(),
               here_mapping.second.c_str(), there_mapping.first.c_str(), there_mapping.second.c_str());
  for (const auto& [path, flags] : {here_mapping, there_mapping})
    if (path != "[heap]" || (flags + " ").find(" hg ") == std::string::npos) return false;
  return true;
}
}  // namespace

// In a child process of its own: the heap is the process's.
TEST(SmallBlocks, TheHeapIsAdvisedForHugePagesAndSharedByLaterThreads) {
  if (!BCG_LARGE_BLOCKS) GTEST_SKIP() << "a sanitizer build: its own allocator serves malloc";
  if (!std::filesystem::exists("/sys/kernel/mm/transparent_hugepage/enabled"))
    GTEST_SKIP() << "a kernel without transparent huge pages";
  GTEST_FLAG_SET(death_test_style, "threadsafe");  // a fresh process, its heap untouched by earlier tests
  EXPECT_EXIT(std::_Exit(heap_shared_and_advised() ? 0 : 1), ::testing::ExitedWithCode(0), "");
}
