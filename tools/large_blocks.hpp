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
