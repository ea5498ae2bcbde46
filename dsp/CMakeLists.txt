file(GLOB BCG_DSP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(bcg_dsp ${BCG_DSP_SOURCES})
target_include_directories(bcg_dsp PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
find_package(Threads REQUIRED)
target_link_libraries(bcg_dsp PUBLIC bcg_acquisition PRIVATE bcg_fftw3 Eigen3::Eigen Threads::Threads)
