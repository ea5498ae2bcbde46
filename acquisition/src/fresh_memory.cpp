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
  if (bytes < mapped_from) return ::operator new(bytes ? bytes : 1);
  // Mapped whole and aligned to a huge page, so that every 2 MiB of it can
  // be one page, and given back to the system as soon as it is released.
  // No prefaulting: a pipe's buffer grows ahead of what is read into it.
  const std::size_t rounded = (bytes + huge_page - 1) & ~(huge_page - 1);
  void* mapped = ::mmap(nullptr, rounded + huge_page, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (mapped == MAP_FAILED) throw std::bad_alloc();
  auto* start = static_cast<char*>(mapped);
  const auto misalignment = reinterpret_cast<std::uintptr_t>(start) & (huge_page - 1);
  const std::size_t head = misalignment ? huge_page - misalignment : 0;
  if (head) ::munmap(start, head);
  if (huge_page - head) ::munmap(start + head + rounded, huge_page - head);
  advise_huge_pages(start + head, rounded);
  return start + head;
}

void release_huge_pages(void* data, std::size_t bytes) {
  if (!data) return;
  if (bytes < mapped_from)
    ::operator delete(data);
  else
    ::munmap(data, (bytes + huge_page - 1) & ~(huge_page - 1));
}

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
