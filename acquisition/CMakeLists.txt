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
  PRIVATE OpenSSL::Crypto nlohmann_json::nlohmann_json PkgConfig::SNDFILE PkgConfig::MATIO ZLIB::ZLIB edflib::edflib Threads::Threads)
