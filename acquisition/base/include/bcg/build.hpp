// Facts about the build that code must adapt to.
//
//   if (bcg::built_with_address_sanitizer) return;  // its shadow memory: no RLIMIT_AS
#pragma once

namespace bcg {

/// True in an AddressSanitizer build (gcc or clang): its allocator and its
/// reserved shadow memory change what allocation and address-space limits do.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool built_with_address_sanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool built_with_address_sanitizer = true;
#else
inline constexpr bool built_with_address_sanitizer = false;
#endif
#else
inline constexpr bool built_with_address_sanitizer = false;
#endif

}  // namespace bcg
