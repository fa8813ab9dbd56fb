find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/test_<module>_*.cpp is one GoogleTest executable linked to the
# module it names (scenario, dynamics, sim, io, sweep).
file(GLOB test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${test_srcs})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "^test_([a-z]+)_.*$" "\\1" module ${name})
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE slung_${module} GTest::gtest_main slung_warnings)
  target_compile_definitions(${name} PRIVATE
    SLUNG_SOURCE_DIR="${CMAKE_SOURCE_DIR}" SLUNG_BINARY="$<TARGET_FILE:slung>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# CLI and Python tests are CMake scripts / pytest files in their own file.
file(GLOB cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cmake)
foreach(f ${cli_tests})
  include(${f})
endforeach()

# The fuzzer (tests/fuzz/README.md): a clang build of its own next to this
# one, then 60 s of fuzzing; skipped without clang.
add_test(NAME fuzz_readers
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${CMAKE_SOURCE_DIR} -DBUILD=${CMAKE_BINARY_DIR}/fuzz -DSECONDS=60
          -DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER} -P ${CMAKE_SOURCE_DIR}/tests/fuzz/fuzz_run.cmake)
set_tests_properties(fuzz_readers PROPERTIES LABELS fuzz TIMEOUT 900 SKIP_REGULAR_EXPRESSION "SKIP:")

# Python tests need the interpreter that has numpy, h5py, matplotlib.
find_program(SLUNG_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT SLUNG_PYTHON)
  find_program(SLUNG_PYTHON NAMES python3)
endif()
file(GLOB py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
foreach(py ${py_tests})
  get_filename_component(name ${py} NAME_WE)
  add_test(NAME py_${name}
    COMMAND ${SLUNG_PYTHON} -m pytest -q -p no:cacheprovider ${py}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(py_${name} PROPERTIES TIMEOUT 900
    ENVIRONMENT "SLUNG_BINARY=$<TARGET_FILE:slung>;SLUNG_SOURCE_DIR=${CMAKE_SOURCE_DIR};SLUNG_PYTHON=${SLUNG_PYTHON}")
endforeach()
