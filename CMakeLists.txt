cmake_minimum_required(VERSION 3.25)
project(bcg VERSION 0.1.0 DESCRIPTION "Ballistocardiography toolkit" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(BCG_WERROR "Treat warnings as errors" OFF)
option(BCG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BCG_BUILD_TESTS "Build the tests" ON)
option(BCG_BUILD_BENCHMARKS "Build the benchmarks in tests/bench" ON)
option(BCG_BUILD_FUZZERS "Build the libFuzzer harnesses in tests/fuzz (clang only)" OFF)
option(BCG_PYTHON "Build the Python package (tools/python/) when pybind11, Python 3 and NumPy are found" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 warns falsely on "literal" + std::string at -O2 (GCC bug 105329).
  add_compile_options(-Wno-restrict)
endif()
if(BCG_WERROR)
  add_compile_options(-Werror)
endif()
if(BCG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(BCG_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "BCG_BUILD_FUZZERS needs clang (libFuzzer): use the asan preset")
  endif()
  # Coverage for libFuzzer in every library; the harnesses add the fuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Every dependency is a Debian 12 package; nothing is downloaded.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
# toml++'s code is compiled into bcg (model/src/toml_implementation.cpp)
# rather than linked as libtomlplusplus.so, whose loading cost every command
# about 0.7 ms of start-up.
get_target_property(BCG_TOML_INCLUDE_DIRS tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
add_library(bcg_toml INTERFACE)
target_include_directories(bcg_toml INTERFACE ${BCG_TOML_INCLUDE_DIRS})
target_compile_definitions(bcg_toml INTERFACE TOML_HEADER_ONLY=0
  TOML_CONFIG_HEADER="${CMAKE_CURRENT_SOURCE_DIR}/model/src/toml_config.hpp")
if((BCG_SANITIZE OR BCG_BUILD_FUZZERS) AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # toml++ 3.3 reaches __builtin_unreachable on some non-ASCII input (its
  # issues 190 and 295, fixed upstream by pull request 305), as Debian's
  # build of it does. UBSan leaves toml++'s code alone, as it did when that
  # was a shared library; AddressSanitizer still checks it.
  target_compile_options(bcg_toml INTERFACE
    -fsanitize-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/model/src/toml_ubsan_ignorelist.txt)
endif()
find_package(nlohmann_json 3 REQUIRED)
# SHA-256 of inputs, for provenance: Nettle, linked statically when its
# archive is there (a shared libcrypto cost every command 6 ms of start-up).
find_library(NETTLE_LIBRARY NAMES libnettle.a nettle REQUIRED)
find_path(NETTLE_INCLUDE_DIR nettle/sha2.h REQUIRED)
find_package(Boost 1.74 REQUIRED)  # header-only: Boost.Random's Sobol sequence, Boost.Math's normal quantile
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
# FFTW from the archive libfftw3-dev ships, for the same reason (1 ms).
find_library(FFTW3_ARCHIVE NAMES libfftw3.a HINTS ${FFTW3_LIBRARY_DIRS} REQUIRED)
add_library(bcg_fftw3 STATIC IMPORTED)
set_target_properties(bcg_fftw3 PROPERTIES IMPORTED_LOCATION ${FFTW3_ARCHIVE}
  INTERFACE_INCLUDE_DIRECTORIES "${FFTW3_INCLUDE_DIRS}" INTERFACE_LINK_LIBRARIES m)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
# edflib (libedf-dev) ships only a header and a static library.
find_path(EDFLIB_INCLUDE_DIR edflib.h REQUIRED)
find_library(EDFLIB_LIBRARY NAMES libedf.a edf REQUIRED)
add_library(edflib::edflib STATIC IMPORTED)
set_target_properties(edflib::edflib PROPERTIES
  IMPORTED_LOCATION ${EDFLIB_LIBRARY}
  INTERFACE_INCLUDE_DIRECTORIES ${EDFLIB_INCLUDE_DIR})

# Model calibration: Ceres Solver's bounded Levenberg-Marquardt (libceres-dev).
find_package(Ceres 2.1 REQUIRED)

# Studies (bcg batch): one SQLite database per study (libsqlite3-dev).
find_package(SQLite3 3.31 REQUIRED)

# MPI is optional: with it, `mpirun -np N bcg sensitivity` splits a study over ranks.
find_package(MPI COMPONENTS CXX)

# The Python package links the same libraries as the command (the same code,
# the same numbers), so they are compiled as position-independent code; with
# -fno-semantic-interposition GCC inlines and calls within a library as it
# does without -fPIC. Not in a sanitizer build: an extension built with
# AddressSanitizer loads only into a python started with libasan preloaded.
set(BCG_PYTHON_MODULE OFF)
if(BCG_PYTHON AND (BCG_SANITIZE OR BCG_BUILD_FUZZERS))
  message(STATUS "Python package: not built with the sanitizers (an ASan extension needs libasan preloaded into python)")
elseif(BCG_PYTHON)
  # Debian's python3, not another one earlier on PATH (pyenv): its numpy and pytest are the packages'.
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the package is built for")
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(BCG_PYTHON_MODULE ON)
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      add_compile_options(-fno-semantic-interposition)
    endif()
  else()
    message(STATUS "Python package: not built (needs Debian's pybind11-dev, python3-dev and python3-numpy)")
  endif()
endif()

add_subdirectory(acquisition)
add_subdirectory(dsp)
add_subdirectory(model)
add_subdirectory(compare)
add_subdirectory(tools)

if(BCG_BUILD_TESTS OR BCG_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(BCG_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(BCG_PYTHON_MODULE)
  set_target_properties(bcg_base bcg_acquisition bcg_dsp bcg_model bcg_compare bcg_tool_parts
                        PROPERTIES POSITION_INDEPENDENT_CODE ON)
  add_subdirectory(tools/python)  # after enable_testing(): it registers the pytest suite
endif()
