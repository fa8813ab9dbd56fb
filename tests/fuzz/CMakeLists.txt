# The libFuzzer target over the spec and scenario readers (README.md here),
# built from only the sources they need: src/scenario and the spec parts of
# src/sweep. Configured by the `fuzz` preset or by run_fuzz.cmake (ctest).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.71 REQUIRED)
find_package(nlohmann_json 3.9 REQUIRED)

file(GLOB scenario_srcs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/scenario/*.cpp)
add_executable(fuzz_readers fuzz_readers.cpp ${scenario_srcs}
  ${CMAKE_SOURCE_DIR}/src/sweep/spec.cpp ${CMAKE_SOURCE_DIR}/src/sweep/spec_schema.cpp
  ${CMAKE_SOURCE_DIR}/src/sweep/design.cpp ${CMAKE_SOURCE_DIR}/src/sweep/statistics.cpp
  # the metric and UUB column names that `expect` entries are checked against
  ${CMAKE_SOURCE_DIR}/src/sim/metrics.cpp ${CMAKE_SOURCE_DIR}/src/sim/uub.cpp)
target_compile_features(fuzz_readers PRIVATE cxx_std_17)
target_include_directories(fuzz_readers PRIVATE ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(fuzz_readers PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json Boost::headers)
# UBSan findings abort, so libFuzzer reports them like a crash.
set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
target_compile_options(fuzz_readers PRIVATE ${fuzz_flags})
target_link_options(fuzz_readers PRIVATE ${fuzz_flags})
target_compile_definitions(fuzz_readers PRIVATE SLUNG_SWEEPS_DIR="${CMAKE_SOURCE_DIR}/sweeps")

# `ctest --preset fuzz`: SLUNG_FUZZ_SECONDS of fuzzing.
set(SLUNG_FUZZ_SECONDS 60 CACHE STRING "seconds the fuzz test runs")
add_test(NAME fuzz_readers
  COMMAND ${CMAKE_COMMAND} -DFUZZER=$<TARGET_FILE:fuzz_readers> -DWORK=${CMAKE_BINARY_DIR}/fuzz_work
          -DSECONDS=${SLUNG_FUZZ_SECONDS} -P ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_run.cmake)
set_tests_properties(fuzz_readers PROPERTIES LABELS fuzz TIMEOUT 900)
