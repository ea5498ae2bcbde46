#include "bcg/large_buffer.hpp"

#include "bcg/build.hpp"

#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <new>

namespace bcg {
namespace {

constexpr std::size_t huge_page = std::size_t(2) << 20;


// madvise on the part of [data, data + bytes) aligned to `alignment`.
void advise_inner(void* data, std::size_t bytes, std::uintptr_t alignment, int advice) noexcept {
  const auto first = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t begin = (first + alignment - 1) & ~(alignment - 1);
  const std::uintptr_t end = (first + bytes) & ~(alignment - 1);
  if (end > begin) (void)::madvise(reinterpret_cast<void*>(begin), end - begin, advice);
}

// Huge pages for the whole 2 MiB pages inside [data, data + bytes).
void advise_large_buffer(void* data, std::size_t bytes) noexcept {
#if defined(MADV_HUGEPAGE)
  if (data && bytes >= large_buffer_from_bytes) advise_inner(data, bytes, huge_page, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

}  // namespace

void prefault_large_buffer(void* data, std::size_t bytes) noexcept {
  if (!data || bytes < large_buffer_from_bytes) return;
  advise_large_buffer(data, bytes);
#if defined(MADV_POPULATE_WRITE)
  advise_inner(data, bytes, 4096, MADV_POPULATE_WRITE);  // refused before Linux 5.14: the pages fault as usual
#endif
}

void* allocate_large(std::size_t bytes) {
  void* data = nullptr;
  // Rounded to whole huge pages, a buffer's tail would be memory the sanitizer
  // takes for part of it: there it is exactly its size.
  if (bytes >= large_buffer_from_bytes && !built_with_address_sanitizer) {
    if (bytes > SIZE_MAX - huge_page) throw std::bad_alloc();
    // Whole huge pages: the last one would otherwise be shared with other blocks and not advised.
    const std::size_t rounded = (bytes + huge_page - 1) & ~(huge_page - 1);
    data = std::aligned_alloc(huge_page, rounded);
    if (data) advise_large_buffer(data, rounded);
  } else {
    data = std::malloc(bytes ? bytes : 1);
  }
  if (!data) throw std::bad_alloc();
  return data;
}

void release_large(void* data) noexcept { std::free(data); }

}  // namespace bcg
