# The ground floor: what every stage shares (base/CMakeLists.txt).
add_subdirectory(base)

# zlib (a dependency of libmatio-dev) inflates a compressed MAT variable's
# header to check it; linked from its archive, like FFTW.
set(ZLIB_USE_STATIC_LIBS ON)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
file(GLOB BCG_ACQUISITION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(bcg_acquisition ${BCG_ACQUISITION_SOURCES})
target_include_directories(bcg_acquisition PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Debian's libz.a is not position-independent code: a target that sets
# BCG_SHARED_ZLIB (the Python module, a shared object) links libz.so instead.
find_library(BCG_ZLIB_SHARED NAMES libz.so z)
set(bcg_zlib "$<IF:$<BOOL:$<TARGET_PROPERTY:BCG_SHARED_ZLIB>>,${BCG_ZLIB_SHARED},ZLIB::ZLIB>")
target_link_libraries(bcg_acquisition PUBLIC bcg_base
  PRIVATE ${NETTLE_LIBRARY} nlohmann_json::nlohmann_json ${bcg_zlib} edflib::edflib Threads::Threads
          ${CMAKE_DL_LIBS})

# libmatio and libsndfile are opened at run time by their sonames (src/mat.cpp
# and src/sound_library.hpp say why), so they are found here for their
# headers and sonames, not linked.
function(bcg_soname variable library_name library_dirs)
  find_library(BCG_${library_name}_FILE NAMES ${library_name} HINTS ${library_dirs} REQUIRED)
  execute_process(COMMAND ${CMAKE_OBJDUMP} -p ${BCG_${library_name}_FILE} OUTPUT_VARIABLE headers ERROR_QUIET)
  if(headers MATCHES "SONAME +([^ \n]+)")
    set(${variable} ${CMAKE_MATCH_1} PARENT_SCOPE)
  else()
    set(${variable} ${BCG_${library_name}_FILE} PARENT_SCOPE)
  endif()
endfunction()
bcg_soname(BCG_MATIO_SONAME matio "${MATIO_LIBRARY_DIRS}")
bcg_soname(BCG_SNDFILE_SONAME sndfile "${SNDFILE_LIBRARY_DIRS}")
target_include_directories(bcg_acquisition PRIVATE ${MATIO_INCLUDE_DIRS} ${NETTLE_INCLUDE_DIR} ${SNDFILE_INCLUDE_DIRS})
target_compile_definitions(bcg_acquisition PRIVATE BCG_MATIO_LIBRARY="${BCG_MATIO_SONAME}"
                                                   BCG_SNDFILE_LIBRARY="${BCG_SNDFILE_SONAME}")
