file(GLOB BCG_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(bcg ${BCG_TOOL_SOURCES})
target_compile_definitions(bcg PRIVATE BCG_VERSION="${PROJECT_VERSION}")
target_link_libraries(bcg PRIVATE bcg_acquisition bcg_dsp bcg_model bcg_compare
  CLI11::CLI11 nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus PkgConfig::SNDFILE)
if(MPI_CXX_FOUND)
  target_compile_definitions(bcg PRIVATE BCG_WITH_MPI)
  target_link_libraries(bcg PRIVATE MPI::MPI_CXX)
endif()
if(BCG_SANITIZE)
  # The command files only parse options and call the libraries: under the
  # sanitizers -O0 compiles them three times faster, and the libraries keep -O1.
  target_compile_options(bcg PRIVATE -O0)
endif()
