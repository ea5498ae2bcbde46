// The bcg program's large allocations (a recording's channels, the pipeline's
// signals and histograms: from half a megabyte to hundreds) are mapped on
// their own, aligned to 2 MiB and advised for transparent huge pages (but for
// a last part under 128 KiB), so that their first touch faults once
// per 2 MiB instead of once per 4 KiB. On a virtual machine a 4 KiB fault
// costs about 10 us: with malloc, faults were a quarter of the time of
// `bcg process` on a 10-minute CSV. A released block is kept for the next
// one of its size (up to a bound), as malloc keeps its heap: memory already
// touched costs no fault at all. Smaller allocations stay with malloc, whose
// heap is moved onto huge pages too (small_blocks_on_huge_pages): before,
// its 4 KiB faults were about 300 of the 520 of that run.
//
// Replaces the global operator new and delete of the program only; the
// libraries leave allocation to whoever links them.
#include "large_blocks.hpp"

#if BCG_LARGE_BLOCKS
#include <malloc.h>
#include <pthread.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <mutex>
#include <new>
#include <vector>

namespace {

constexpr std::size_t huge_page = std::size_t(2) << 20;
// Linux 6.1's MADV_COLLAPSE, which glibc 2.36's headers do not name.
constexpr int madvise_collapse = 25;
// From here blocks are mapped on their own and kept for reuse.
constexpr std::size_t mapped_from = std::size_t(512) << 10;
// Released blocks kept for reuse, at most this many bytes in all.
constexpr std::size_t kept_at_most = std::size_t(64) << 20;
// The block starts this far into its mapping: room for the mapping's size,
// and 64-byte alignment kept.
constexpr std::size_t header = 64;
constexpr std::size_t slots = 512;

// The live mapped blocks. delete looks here only for pointers at offset
// `header` in a huge page, so it never reads memory it does not own.
std::atomic<std::uintptr_t> live_blocks[slots];

// Released mappings, by size, for the next block of the same size.
struct KeptMappings {
  std::mutex mutex;
  std::vector<std::pair<std::size_t, char*>> mappings;  // size, base
  std::size_t bytes = 0;
};
KeptMappings& kept_mappings() {
  static KeptMappings* kept = [] {
    auto* created = new KeptMappings;  // never destroyed: delete may run after static destructors
    // A child forked while another thread holds the lock (the MAT reader's
    // trial read forks) would wait for it forever: fork takes it first.
    ::pthread_atfork([] { kept_mappings().mutex.lock(); }, [] { kept_mappings().mutex.unlock(); },
                     [] { kept_mappings().mutex.unlock(); });
    return created;
  }();
  return *kept;
}

// A kept mapping for `size` bytes: the latest of that size, else the first
// part of the smallest larger one, whose rest stays kept (sizes are whole
// huge pages, so the rest starts on one). A released file buffer thus
// becomes the channels and signals made after it, with no fault at all.
char* take_kept_mapping(std::size_t size) {
  auto& kept = kept_mappings();
  std::lock_guard lock(kept.mutex);
  auto best = kept.mappings.end();
  for (auto it = kept.mappings.begin(); it != kept.mappings.end(); ++it)
    if (it->first >= size && (best == kept.mappings.end() || it->first <= best->first)) best = it;
  if (best == kept.mappings.end()) return nullptr;
  char* const base = best->second;
  kept.bytes -= size;
  if (best->first == size) {
    kept.mappings.erase(best);
  } else {
    best->first -= size;
    best->second += size;
  }
  return base;
}

void keep_or_unmap(char* base, std::size_t size) {
  auto& kept = kept_mappings();
  {
    std::lock_guard lock(kept.mutex);
    if (kept.bytes + size <= kept_at_most) {
      try {
        kept.mappings.emplace_back(size, base);  // malloc'd: its capacity is far below mapped_from
        kept.bytes += size;
        return;
      } catch (...) {
      }
    }
  }
  ::munmap(base, size);
}

// A new mapping of `size` bytes, its first `huge` advised for huge pages.
char* map_new(std::size_t size, std::size_t huge) {
  void* mapped = ::mmap(nullptr, size + huge_page, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (mapped == MAP_FAILED) return nullptr;
  auto* start = static_cast<char*>(mapped);
  const std::size_t misalignment = reinterpret_cast<std::uintptr_t>(start) & (huge_page - 1);
  const std::size_t head = misalignment ? huge_page - misalignment : 0;
  if (head) ::munmap(start, head);
  if (huge_page - head) ::munmap(start + head + size, huge_page - head);
  char* const base = start + head;
#if defined(MADV_HUGEPAGE)
  if (huge) (void)::madvise(base, huge, MADV_HUGEPAGE);
#endif
  return base;
}

void* map_block(std::size_t bytes) {
  if (bytes > SIZE_MAX - 2 * huge_page - header) return nullptr;
  const std::size_t size = (bytes + header + huge_page - 1) & ~(huge_page - 1);
  // Huge pages for the 2 MiB the block fills, and for its last part if that
  // is at least a sixteenth of one: 32 faults of 4 KiB cost more here than
  // one of 2 MiB (about 11 us against 125 us). A block takes at most its
  // size and 2 MiB less 128 KiB.
  const std::size_t used = bytes + header;
  std::size_t huge = used & ~(huge_page - 1);
  if (used - huge >= huge_page / 16) huge += huge_page;
  char* base = take_kept_mapping(size);
  if (!base) base = map_new(size, huge);
  if (!base) return nullptr;
  *reinterpret_cast<std::size_t*>(base) = size;
  const auto block = reinterpret_cast<std::uintptr_t>(base + header);
  for (auto& slot : live_blocks) {
    std::uintptr_t empty = 0;
    if (slot.load(std::memory_order_relaxed) == 0 && slot.compare_exchange_strong(empty, block)) return base + header;
  }
  keep_or_unmap(base, size);  // every slot taken: malloc serves this one
  return nullptr;
}

bool unmap_block(void* pointer) {
  const auto block = reinterpret_cast<std::uintptr_t>(pointer);
  if ((block & (huge_page - 1)) != header) return false;
  for (auto& slot : live_blocks) {
    std::uintptr_t expected = block;
    if (slot.load(std::memory_order_relaxed) == block && slot.compare_exchange_strong(expected, 0)) {
      char* const base = static_cast<char*>(pointer) - header;
      keep_or_unmap(base, *reinterpret_cast<std::size_t*>(base));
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

// Volatile: a compiler may drop a malloc whose block is never used.
void* volatile rest_of_heap_top = nullptr;

}  // namespace

namespace bcg::tools {

void small_blocks_on_huge_pages() {
  constexpr std::size_t room = std::size_t(8) << 20;
  // Blocks malloc would map on their own (from 128 KiB) stay in the heap, up
  // to the size from which operator new maps them itself.
  (void)::mallopt(M_MMAP_THRESHOLD, int(mapped_from));
  // The heap grows by `room` at a time and never shrinks: a part given back
  // and grown again would come without the advice.
  (void)::mallopt(M_TOP_PAD, int(room));
  (void)::mallopt(M_TRIM_THRESHOLD, INT32_MAX);
  // What is left of the heap's top is taken, never touched nor released; the
  // break is moved up to a huge page; the heap is grown from there.
  const struct mallinfo2 info = ::mallinfo2();
  if (info.keepcost > 256) rest_of_heap_top = std::malloc(info.keepcost - 128);
  auto* const end = static_cast<char*>(::sbrk(0));
  if (end == reinterpret_cast<char*>(-1)) return;
  const std::size_t pad = (huge_page - (reinterpret_cast<std::uintptr_t>(end) & (huge_page - 1))) & (huge_page - 1);
  if (pad && ::sbrk(std::intptr_t(pad)) == reinterpret_cast<void*>(-1)) return;
  void* volatile growth = std::malloc(mapped_from / 2);  // larger than any free block at start-up
  std::free(growth);
  auto* const grown = static_cast<char*>(::sbrk(0));
  char* const from = end + pad;
  if (grown <= from) return;
  (void)::madvise(from, std::size_t(grown - from), MADV_HUGEPAGE);
  // Growing, malloc wrote its chunk headers into the first huge page before
  // the advice, which made that page's table: it would fault 4 KiB at a
  // time. It is made one huge page now (a copy of 2 MiB, once).
  (void)::madvise(from, huge_page, madvise_collapse);
}

void share_heap_between_threads() { (void)::mallopt(M_ARENA_MAX, 1); }

}  // namespace bcg::tools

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
#else
namespace bcg::tools {
void small_blocks_on_huge_pages() {}
void share_heap_between_threads() {}
}  // namespace bcg::tools
#endif
