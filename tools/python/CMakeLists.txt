# The Python package `bcg` in build/python/bcg/: the compiled core (_bcg,
# linked with the same libraries and tool parts as the command), the
# package's Python files, its type stubs and py.typed. With
# PYTHONPATH=build/python, `import bcg` finds it.
set(BCG_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)

# NO_EXTRAS: no link-time optimisation of the module's own files, which only
# convert arguments; the libraries' code is the command's.
pybind11_add_module(bcg_python MODULE NO_EXTRAS
  src/module.cpp src/convert.cpp src/recording.cpp src/process.cpp src/model.cpp src/analysis.cpp)
set_target_properties(bcg_python PROPERTIES OUTPUT_NAME _bcg LIBRARY_OUTPUT_DIRECTORY ${BCG_PYTHON_DIR}/bcg
  BCG_SHARED_ZLIB ON)  # acquisition/CMakeLists.txt says why
target_link_libraries(bcg_python PRIVATE bcg_tool_parts)

file(GLOB BCG_PYTHON_FILES CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMAKE_CURRENT_SOURCE_DIR}/bcg/*.py ${CMAKE_CURRENT_SOURCE_DIR}/bcg/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/bcg/py.typed)
set(copied)
foreach(file ${BCG_PYTHON_FILES})
  add_custom_command(OUTPUT ${BCG_PYTHON_DIR}/${file}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/${file} ${BCG_PYTHON_DIR}/${file}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${file} VERBATIM)
  list(APPEND copied ${BCG_PYTHON_DIR}/${file})
endforeach()
# For `pip install --no-build-isolation --no-deps build/python` into a virtual environment.
configure_file(pyproject.toml.in ${BCG_PYTHON_DIR}/pyproject.toml @ONLY)
add_custom_target(bcg_python_files ALL DEPENDS ${copied})
add_dependencies(bcg_python bcg_python_files)

if(BCG_BUILD_TESTS)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest" RESULT_VARIABLE pytest_missing
                  OUTPUT_QUIET ERROR_QUIET)
  if(pytest_missing)
    message(STATUS "Python tests: not registered (needs Debian's python3-pytest)")
  else()
    set(environment PYTHONPATH=${BCG_PYTHON_DIR} PYTHONDONTWRITEBYTECODE=1 BCG_EXECUTABLE=$<TARGET_FILE:bcg>
        BCG_SOURCE_DIR=${PROJECT_SOURCE_DIR} MPLBACKEND=Agg)
    set(pytest ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
    add_test(NAME python COMMAND ${pytest} -m "not timing")
    # The threads test times two runs at once against one: alone on the machine.
    add_test(NAME python_threads COMMAND ${pytest} -m timing)
    set_tests_properties(python python_threads PROPERTIES ENVIRONMENT "${environment}" TIMEOUT 900)
    set_tests_properties(python_threads PROPERTIES RUN_SERIAL TRUE)
  endif()
endif()
