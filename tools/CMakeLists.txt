file(GLOB BCG_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(bcg ${BCG_TOOL_SOURCES})
target_compile_definitions(bcg PRIVATE BCG_VERSION="${PROJECT_VERSION}")
target_link_libraries(bcg PRIVATE bcg_acquisition bcg_dsp bcg_model bcg_compare
  CLI11::CLI11 nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus PkgConfig::SNDFILE)
if(MPI_CXX_FOUND)
  # The MPI calls live in bcg-mpi.so beside bcg, opened only for a distributed
  # study (mpi/transport.hpp says why).
  add_library(bcg-mpi MODULE mpi/transport.cpp)
  target_link_libraries(bcg-mpi PRIVATE MPI::MPI_CXX)
  set_target_properties(bcg-mpi PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  target_compile_definitions(bcg PRIVATE BCG_WITH_MPI)
  target_link_libraries(bcg PRIVATE ${CMAKE_DL_LIBS})
  add_dependencies(bcg bcg-mpi)
endif()
if(BCG_SANITIZE)
  # The command files only parse options and call the libraries: under the
  # sanitizers -O0 compiles them three times faster, and the libraries keep -O1.
  target_compile_options(bcg PRIVATE -O0)
endif()
