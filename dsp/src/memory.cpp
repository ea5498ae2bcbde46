#include "memory.hpp"

#include <algorithm>
#include <cstdint>
#include <new>

#include <sys/mman.h>

namespace bcg::dsp::detail {
namespace {
constexpr std::size_t huge_page = std::size_t{2} << 20;
}

void advise_huge_pages(const void* data, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
  if (bytes < 2 * huge_page) return;
  const auto begin = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (begin + huge_page - 1) & ~(huge_page - 1);
  const std::uintptr_t last = (begin + bytes) & ~(huge_page - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

HugePageArray huge_page_array(std::size_t n) {
  const std::size_t bytes = std::max<std::size_t>(1, n) * sizeof(double);
  void* memory = nullptr;
  if (bytes >= 2 * huge_page) {
    const std::size_t rounded = (bytes + huge_page - 1) / huge_page * huge_page;
    memory = std::aligned_alloc(huge_page, rounded);
    if (memory) advise_huge_pages(memory, rounded);
  } else {
    memory = std::malloc(bytes);
  }
  if (!memory) throw std::bad_alloc();
  return HugePageArray(static_cast<double*>(memory));
}

}  // namespace bcg::dsp::detail
