# What every stage shares: the error type (bcg/error.hpp), the helper task
# (bcg/helper_task.hpp) and the memory of large buffers (bcg/large_buffer.hpp).
# The ground floor: it depends on nothing of bcg.
find_package(Threads REQUIRED)
add_library(bcg_base STATIC src/helper_task.cpp src/large_buffer.cpp)
target_include_directories(bcg_base PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bcg_base PRIVATE Threads::Threads)
