file(GLOB BCG_MODEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(NOT BCG_MODEL_SOURCES)
  add_library(bcg_model INTERFACE)
  return()
endif()
add_library(bcg_model ${BCG_MODEL_SOURCES})
target_include_directories(bcg_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(bcg_model PUBLIC bcg_error)
