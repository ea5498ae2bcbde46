# One .cpp per element kind in src/elements/ (listed in src/elements/registry.cpp).
file(GLOB BCG_MODEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp
                                              ${CMAKE_CURRENT_SOURCE_DIR}/src/elements/*.cpp)
add_library(bcg_model ${BCG_MODEL_SOURCES})
target_include_directories(bcg_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(bcg_model PUBLIC bcg_base
  PRIVATE SUNDIALS::cvode_static SUNDIALS::nvecserial_static SUNDIALS::sunmatrixdense_static
          Eigen3::Eigen Boost::headers
  PUBLIC bcg_toml)

# The built-in netlist, compiled in as a string literal (re-generated when it changes).
set(BCG_DEFAULT_CIRCUIT ${CMAKE_CURRENT_SOURCE_DIR}/circuits/default.toml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${BCG_DEFAULT_CIRCUIT})
file(READ ${BCG_DEFAULT_CIRCUIT} BCG_DEFAULT_CIRCUIT_TEXT)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/default_circuit_toml.hpp
  CONTENT "// Generated from model/circuits/default.toml by model/CMakeLists.txt.
#pragma once
namespace bcg::model::detail {
inline constexpr const char* default_circuit_toml = R\"bcgnetlist(@BCG_DEFAULT_CIRCUIT_TEXT@)bcgnetlist\";
}
" @ONLY)
target_include_directories(bcg_model PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
