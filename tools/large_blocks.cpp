// The bcg program's large allocations (a recording's channels, the pipeline's
// signals: megabytes each) are mapped on their own, aligned to 2 MiB and
// advised for transparent huge pages, so that their first touch faults once
// per 2 MiB instead of once per 4 KiB. On a virtual machine a 4 KiB fault
// costs about 10 us: before this, faults were half the time of `bcg process`
// on a 10-minute CSV. Smaller allocations stay with malloc.
//
// Replaces the global operator new and delete of the program only; the
// libraries leave allocation to whoever links them. Sanitizer builds keep
// their own allocator, which checks what this one would hide.
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define BCG_SANITIZER_ALLOCATOR 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define BCG_SANITIZER_ALLOCATOR 1
#endif

#ifndef BCG_SANITIZER_ALLOCATOR
#include <sys/mman.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>

namespace {

constexpr std::size_t huge_page = std::size_t(2) << 20;
// From here the rounding to whole huge pages costs at most a third more memory.
constexpr std::size_t mapped_from = std::size_t(4) << 20;
// The block starts this far into its mapping: room for the mapping's size,
// and 64-byte alignment kept.
constexpr std::size_t header = 64;
constexpr std::size_t slots = 512;

// The live mapped blocks. delete looks here only for pointers at offset
// `header` in a huge page, so it never reads memory it does not own.
std::atomic<std::uintptr_t> live_blocks[slots];

void* map_block(std::size_t bytes) {
  if (bytes > SIZE_MAX - 2 * huge_page - header) return nullptr;
  const std::size_t size = (bytes + header + huge_page - 1) & ~(huge_page - 1);
  void* mapped = ::mmap(nullptr, size + huge_page, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (mapped == MAP_FAILED) return nullptr;
  auto* start = static_cast<char*>(mapped);
  const std::size_t misalignment = reinterpret_cast<std::uintptr_t>(start) & (huge_page - 1);
  const std::size_t head = misalignment ? huge_page - misalignment : 0;
  if (head) ::munmap(start, head);
  if (huge_page - head) ::munmap(start + head + size, huge_page - head);
  char* const base = start + head;
#if defined(MADV_HUGEPAGE)
  (void)::madvise(base, size, MADV_HUGEPAGE);
#endif
  *reinterpret_cast<std::size_t*>(base) = size;
  const auto block = reinterpret_cast<std::uintptr_t>(base + header);
  for (auto& slot : live_blocks) {
    std::uintptr_t empty = 0;
    if (slot.load(std::memory_order_relaxed) == 0 && slot.compare_exchange_strong(empty, block)) return base + header;
  }
  ::munmap(base, size);  // every slot taken: malloc serves this one
  return nullptr;
}

bool unmap_block(void* pointer) {
  const auto block = reinterpret_cast<std::uintptr_t>(pointer);
  if ((block & (huge_page - 1)) != header) return false;
  for (auto& slot : live_blocks) {
    std::uintptr_t expected = block;
    if (slot.load(std::memory_order_relaxed) == block && slot.compare_exchange_strong(expected, 0)) {
      char* const base = static_cast<char*>(pointer) - header;
      ::munmap(base, *reinterpret_cast<std::size_t*>(base));
      return true;
    }
  }
  return false;
}

void* allocate(std::size_t bytes) {
  if (bytes >= mapped_from)
    if (void* block = map_block(bytes)) return block;
  for (;;) {
    if (void* block = std::malloc(bytes ? bytes : 1)) return block;
    const std::new_handler handler = std::get_new_handler();
    if (!handler) return nullptr;
    handler();
  }
}

void release(void* pointer) noexcept {
  if (pointer && !unmap_block(pointer)) std::free(pointer);
}

}  // namespace

void* operator new(std::size_t bytes) {
  if (void* block = allocate(bytes)) return block;
  throw std::bad_alloc();
}
void* operator new[](std::size_t bytes) { return ::operator new(bytes); }
void* operator new(std::size_t bytes, const std::nothrow_t&) noexcept {
  try {
    return allocate(bytes);
  } catch (...) {  // a new_handler may throw
    return nullptr;
  }
}
void* operator new[](std::size_t bytes, const std::nothrow_t& tag) noexcept { return ::operator new(bytes, tag); }
void operator delete(void* pointer) noexcept { release(pointer); }
void operator delete[](void* pointer) noexcept { release(pointer); }
void operator delete(void* pointer, std::size_t) noexcept { release(pointer); }
void operator delete[](void* pointer, std::size_t) noexcept { release(pointer); }
void operator delete(void* pointer, const std::nothrow_t&) noexcept { release(pointer); }
void operator delete[](void* pointer, const std::nothrow_t&) noexcept { release(pointer); }
#endif
