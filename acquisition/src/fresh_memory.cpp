// Memory that readers fill once, front to back: file bytes and sample vectors.
#include <sys/mman.h>

#include <cstdint>
#include <cstring>
#include <new>

#include "readers.hpp"

namespace bcg::acquisition::detail {
namespace {

constexpr std::size_t huge_page = std::size_t(2) << 20;
// Below this a buffer comes from the heap: the calls would cost more than the faults.
constexpr std::size_t mapped_from = std::size_t(1) << 20;

}  // namespace

namespace {

// Calls madvise on the part of [data, data + bytes) aligned to `alignment`.
void advise_inner(void* data, std::size_t bytes, std::uintptr_t alignment, int advice) {
  const auto first = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t begin = (first + alignment - 1) & ~(alignment - 1);
  const std::uintptr_t end = (first + bytes) & ~(alignment - 1);
  if (end > begin) (void)::madvise(reinterpret_cast<void*>(begin), end - begin, advice);
}

void advise_huge_pages(void* data, std::size_t bytes) {
#if defined(MADV_HUGEPAGE)
  advise_inner(data, bytes, huge_page, MADV_HUGEPAGE);
#endif
}

}  // namespace

void prepare_fresh_memory(void* data, std::size_t bytes) {
  if (bytes < mapped_from) return;
  advise_huge_pages(data, bytes);
#if defined(MADV_POPULATE_WRITE)
  advise_inner(data, bytes, 4096, MADV_POPULATE_WRITE);
#endif
}

void* allocate_huge_pages(std::size_t bytes) {
  // From operator new, so that a program that maps its large blocks itself
  // (bcg does) can give these pages to its next blocks once they are
  // released, with no fault and no zeroing. No prefaulting: a pipe's buffer
  // grows ahead of what is read into it.
  void* data = ::operator new(bytes ? bytes : 1);
  if (bytes >= mapped_from) advise_huge_pages(data, bytes);
  return data;
}

void release_huge_pages(void* data, std::size_t) { ::operator delete(data); }

FileBytes::FileBytes(std::size_t capacity)
    : data_(static_cast<char*>(allocate_huge_pages(capacity)), Release{capacity}), capacity_(capacity) {}

void FileBytes::grow(std::size_t capacity) {
  if (capacity <= capacity_) return;
  FileBytes larger(capacity);
  if (size_) std::memcpy(larger.data(), data(), size_);
  larger.size_ = size_;
  *this = std::move(larger);
}

}  // namespace bcg::acquisition::detail
