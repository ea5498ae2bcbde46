// toml++'s configuration wherever bcg includes it (TOML_CONFIG_HEADER, set in
// the top-level CMakeLists.txt).
#pragma once

// Its internal assertions stay off in every build, as in Debian's build of
// the library: toml++ 3.3 asserts on a malformed table header such as "[/a"
// (fixed upstream since: pull request 301), where its parser, going on,
// reports the header as a parse error.
#define TOML_ASSERT(expr) static_assert(true)

// Nor does it tell the compiler to assume what they check: in a clang build
// with NDEBUG, that header would otherwise be undefined behaviour.
#undef TOML_ASSUME
#define TOML_ASSUME(...) static_assert(true)
