# The error type every stage shares (header only).
add_library(bcg_error INTERFACE)
target_include_directories(bcg_error INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# zlib (a dependency of libmatio-dev) inflates a compressed MAT variable's header to check it.
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
file(GLOB BCG_ACQUISITION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(bcg_acquisition ${BCG_ACQUISITION_SOURCES})
target_include_directories(bcg_acquisition PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(bcg_acquisition PUBLIC bcg_error
  PRIVATE ${NETTLE_LIBRARY} nlohmann_json::nlohmann_json PkgConfig::SNDFILE ZLIB::ZLIB edflib::edflib Threads::Threads
          ${CMAKE_DL_LIBS})

# libmatio is opened at run time by its soname (src/mat.cpp says why), so it
# is found here for its header and its soname, not linked.
target_include_directories(bcg_acquisition PRIVATE ${MATIO_INCLUDE_DIRS} ${NETTLE_INCLUDE_DIR})
find_library(BCG_MATIO_FILE NAMES matio HINTS ${MATIO_LIBRARY_DIRS} REQUIRED)
execute_process(COMMAND ${CMAKE_OBJDUMP} -p ${BCG_MATIO_FILE} OUTPUT_VARIABLE matio_headers ERROR_QUIET)
if(matio_headers MATCHES "SONAME +([^ \n]+)")
  set(BCG_MATIO_SONAME ${CMAKE_MATCH_1})
else()
  set(BCG_MATIO_SONAME ${BCG_MATIO_FILE})
endif()
target_compile_definitions(bcg_acquisition PRIVATE BCG_MATIO_LIBRARY="${BCG_MATIO_SONAME}")
