# The parsers' entry points, shared by the libFuzzer harnesses and by the
# ordinary test that replays the corpus (tests/test_fuzz_regressions.cpp).
# The option parsers come from tools/ (bcg_tool_parts), so the harnesses
# need no `bcg` executable.
add_library(bcg_fuzz_entry_points STATIC entry_points.cpp)
target_include_directories(bcg_fuzz_entry_points PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# libsndfile itself too: the sound harness writes its input as a WAV file
# (bcg opens the library only at run time).
target_link_libraries(bcg_fuzz_entry_points PUBLIC bcg_tool_parts PkgConfig::SNDFILE)

if(NOT BCG_BUILD_FUZZERS)
  return()
endif()

# One harness per parser: tests/fuzz/fuzz_<parser>.cpp, with its seeds in
# corpus/<parser>/ and, for text formats, a dictionary <parser>.dict.
file(GLOB BCG_FUZZ_HARNESS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
add_custom_target(fuzzers)
foreach(source ${BCG_FUZZ_HARNESS_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE bcg_fuzz_entry_points)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzzers ${name})
endforeach()
