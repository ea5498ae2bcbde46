# The parsers' entry points, shared by the libFuzzer harnesses and by the
# ordinary test that replays the corpus (tests/test_fuzz_regressions.cpp).
# The option parsers live in tools/; their sources are compiled in here so the
# harnesses need no `bcg` executable.
add_library(bcg_fuzz_entry_points STATIC entry_points.cpp
  ${PROJECT_SOURCE_DIR}/tools/dsp_config.cpp
  ${PROJECT_SOURCE_DIR}/tools/model_options.cpp
  ${PROJECT_SOURCE_DIR}/tools/recording_options.cpp
  ${PROJECT_SOURCE_DIR}/tools/study.cpp
  ${PROJECT_SOURCE_DIR}/tools/interrupt.cpp)
target_include_directories(bcg_fuzz_entry_points PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                                 PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(bcg_fuzz_entry_points PUBLIC bcg_acquisition bcg_dsp bcg_model bcg_compare
  PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus PkgConfig::SNDFILE)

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
