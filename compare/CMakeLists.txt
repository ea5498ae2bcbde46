file(GLOB BCG_COMPARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(bcg_compare ${BCG_COMPARE_SOURCES})
target_include_directories(bcg_compare PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# compare/ is where measurement (dsp) and model meet; neither knows the other.
target_link_libraries(bcg_compare PUBLIC bcg_acquisition bcg_dsp bcg_model
  PRIVATE nlohmann_json::nlohmann_json Ceres::ceres)
