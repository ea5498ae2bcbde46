// Whether this build's global operator new is large_blocks.cpp's: sanitizer
// builds keep their own allocator, which checks what that one would hide.
#pragma once

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define BCG_SANITIZER_ALLOCATOR 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define BCG_SANITIZER_ALLOCATOR 1
#endif

#ifdef BCG_SANITIZER_ALLOCATOR
#define BCG_LARGE_BLOCKS 0
#else
#define BCG_LARGE_BLOCKS 1
#endif

namespace bcg::tools {

/// Moves malloc's heap, which serves the blocks below large_blocks.cpp's
/// bound, onto memory advised for transparent huge pages, which the kernel
/// then faults 2 MiB at a time. Called once, first thing in main.
void small_blocks_on_huge_pages();

/// Makes the threads started from now on allocate from that heap too,
/// rather than each from an arena of its own, faulted 4 KiB at a time. For
/// the commands whose threads allocate little (reading a recording, the
/// pipeline); the model's parallel runs allocate enough to wait for a
/// shared heap's lock (a sweep ran 20 % slower).
void share_heap_between_threads();

}  // namespace bcg::tools
