find_package(GTest REQUIRED)
include(GoogleTest)

# Sanitized builds (the debug preset, ASan + UBSan; docs/DECISIONS.md
# "Sanitizers") run several times slower, so every time limit is scaled by
# SLUNG_TEST_TIME_SCALE; and ASan reserves terabytes of address space for its
# shadow memory, so the hostile-input tests cap memory with ASan's own RSS
# limit instead of an address-space limit (tests/expect.cmake). In the tests
# run under mpirun LeakSanitizer ignores OpenMPI's own allocations
# (tests/lsan_openmpi.supp), which needs the slow unwinder: OpenMPI has no
# frame pointers, and the fast one stops at its first frame.
if(SLUNG_SANITIZE)
  set(SLUNG_TEST_TIME_SCALE 5)
  # The slow unwinder costs the MPI tests most (mpi_executor_instant, 25 s
  # in a release build: 13 min).
  set(SLUNG_TEST_MPI_TIME_SCALE 40)
  set(SLUNG_SANITIZER_MPI_ENV
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan_openmpi.supp:print_suppressions=0"
    "ASAN_OPTIONS=fast_unwind_on_malloc=0:malloc_context_size=16")
else()
  set(SLUNG_TEST_TIME_SCALE 1)
  set(SLUNG_TEST_MPI_TIME_SCALE 1)
  set(SLUNG_SANITIZER_MPI_ENV "")
endif()
# slung_seconds(VAR SECONDS [SCALE]): VAR = SECONDS x the scale (default SLUNG_TEST_TIME_SCALE).
function(slung_seconds var seconds)
  set(scale ${SLUNG_TEST_TIME_SCALE})
  if(ARGC GREATER 2)
    set(scale ${ARGV2})
  endif()
  math(EXPR s "${seconds} * ${scale}")
  set(${var} ${s} PARENT_SCOPE)
endfunction()
slung_seconds(_gtest_timeout 600)
slung_seconds(_py_timeout 900)
slung_seconds(_py_mpi_timeout 900 ${SLUNG_TEST_MPI_TIME_SCALE})
slung_seconds(_mpi_timeout 300 ${SLUNG_TEST_MPI_TIME_SCALE})
slung_seconds(_mpi_instant_timeout 150 ${SLUNG_TEST_MPI_TIME_SCALE})
slung_seconds(_simd_timeout 120)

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
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${_gtest_timeout})
endforeach()
# The spec's key table holds the `tune` blocks, which the tune layer parses.
target_link_libraries(test_sweep_spec PRIVATE slung_tune)

# The kernels' narrower paths on a CPU that has the wider ones: SLUNG_SIMD
# caps the level (vmath.hpp), so AVX2 and the portable code stay tested on an
# AVX-512 machine.
foreach(level avx2 portable)
  foreach(t test_dynamics_vmath test_dynamics_exp)
    add_test(NAME ${t}_simd_${level} COMMAND ${t})
    set_tests_properties(${t}_simd_${level} PROPERTIES ENVIRONMENT "SLUNG_SIMD=${level}" TIMEOUT ${_simd_timeout})
  endforeach()
endforeach()

# CLI and Python tests are CMake scripts / pytest files in their own file.
file(GLOB cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cmake)
foreach(f ${cli_tests})
  include(${f})
endforeach()

# The fuzzer (tests/fuzz/README.md): a clang build of its own next to this
# one, then 60 s of fuzzing; skipped without clang. Labels fuzz and cluster
# are what `ctest --preset quick` leaves out (CMakePresets.json).
add_test(NAME fuzz_readers
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${CMAKE_SOURCE_DIR} -DBUILD=${CMAKE_BINARY_DIR}/fuzz -DSECONDS=60
          -DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER} -P ${CMAKE_SOURCE_DIR}/tests/fuzz/fuzz_run.cmake)
# Alone: libFuzzer's 2 s per input is wall time, which other tests on 2 cores can eat.
set_tests_properties(fuzz_readers PROPERTIES LABELS fuzz TIMEOUT 900 SKIP_REGULAR_EXPRESSION "SKIP:" RUN_SERIAL TRUE)

# Python tests run under SLUNG_PYTHON (cmake/SlungPython.cmake), with the
# build tree's package slung importable when it is built.
set(slung_module_env "")
if(SLUNG_HAVE_PYTHON_MODULE)
  set(slung_module_env "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SLUNG_PYTHON_MODULE=1")
endif()
file(GLOB py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
foreach(py ${py_tests})
  get_filename_component(name ${py} NAME_WE)
  add_test(NAME py_${name}
    COMMAND ${SLUNG_PYTHON} -m pytest -q -p no:cacheprovider ${py}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(py_${name} PROPERTIES TIMEOUT ${_py_timeout}
    ENVIRONMENT "SLUNG_BINARY=$<TARGET_FILE:slung>;SLUNG_SOURCE_DIR=${CMAKE_SOURCE_DIR};SLUNG_PYTHON=${SLUNG_PYTHON};SLUNG_TEST_TIME_SCALE=${SLUNG_TEST_TIME_SCALE};${slung_module_env}")
endforeach()
# The reports and plots must not warn where no NaN is expected (the analysis
# silences numpy only around all-NaN columns): there a warning fails the test.
foreach(t py_test_report py_test_report_synthetic py_test_report_stats py_test_plot_run py_test_sobol
    py_test_figures_print py_test_report_print)
  set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT "PYTHONWARNINGS=error::RuntimeWarning")
endforeach()
# Without the module every test of it is skipped: a line that starts "N skipped".
set_tests_properties(py_test_module PROPERTIES SKIP_REGULAR_EXPRESSION "\n[0-9]+ skipped in")

# MPI tests (label mpi) run under mpirun; OpenMPI refuses root unless told,
# and CI runs as root, so the tests (not the user's shell) allow it.
set(SLUNG_MPI_TEST_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
if(SLUNG_HAVE_MPI)
  add_executable(test_mpi_executor mpi/test_mpi_executor.cpp)
  target_link_libraries(test_mpi_executor PRIVATE slung_mpi GTest::gtest slung_warnings)
  add_test(NAME mpi_executor
    COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe --bind-to none ${MPIEXEC_NUMPROC_FLAG} 3 $<TARGET_FILE:test_mpi_executor>
            --gtest_filter=-MpiExecutorInstant.*)
  add_test(NAME mpi_executor_instant
    COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe --bind-to none ${MPIEXEC_NUMPROC_FLAG} 2 $<TARGET_FILE:test_mpi_executor>
            --instant --gtest_filter=MpiExecutorInstant.*)
  set_tests_properties(py_test_mpi py_test_mpi_tune py_test_mpi_boundary PROPERTIES TIMEOUT ${_py_mpi_timeout} ENVIRONMENT
    "SLUNG_BINARY=$<TARGET_FILE:slung>;SLUNG_SOURCE_DIR=${CMAKE_SOURCE_DIR};SLUNG_MPIEXEC=${MPIEXEC_EXECUTABLE};SLUNG_TEST_TIME_SCALE=${SLUNG_TEST_MPI_TIME_SCALE};${SLUNG_MPI_TEST_ENV};${SLUNG_SANITIZER_MPI_ENV}")
  # With MPI, several tasks of `slung tune` work: the refusal is tested only without it.
  set_property(TEST py_test_tune APPEND PROPERTY ENVIRONMENT "SLUNG_MPIEXEC=${MPIEXEC_EXECUTABLE}")
else()
  foreach(_t mpi_executor mpi_executor_instant)
    add_test(NAME ${_t} COMMAND sh -c "echo 'skipped: slung was built without MPI (SLUNG_WITH_MPI=OFF or MPI not found)'; exit 77")
  endforeach()
  set_tests_properties(py_test_mpi py_test_mpi_tune py_test_mpi_boundary PROPERTIES SKIP_REGULAR_EXPRESSION "[0-9]+ skipped in"
    ENVIRONMENT "SLUNG_BINARY=$<TARGET_FILE:slung>;SLUNG_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endif()
set_tests_properties(mpi_executor mpi_executor_instant PROPERTIES LABELS mpi TIMEOUT ${_mpi_timeout} SKIP_RETURN_CODE 77
  ENVIRONMENT "${SLUNG_MPI_TEST_ENV};${SLUNG_SANITIZER_MPI_ENV}")
set_tests_properties(py_test_mpi py_test_mpi_tune py_test_mpi_boundary PROPERTIES LABELS mpi)
# The tests that render whole reports, print them in Chromium or animate (a third of the
# suite's time): in the full suite, not in the quick preset's everyday loop.
set_tests_properties(py_test_report_print py_test_figures_print py_test_report_layout py_test_animate
                     PROPERTIES LABELS render)

# A one-node Slurm started by the test itself (root only; skipped otherwise).
add_test(NAME cluster_slurm_e2e
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cluster/slurm_e2e.sh $<TARGET_FILE:slung> ${CMAKE_SOURCE_DIR} ${SLUNG_PYTHON}
          $<IF:$<BOOL:${SLUNG_HAVE_MPI}>,mpi,nompi>)
# Alone: its daemons and MPI job share the 2 cores with nothing else (it once failed beside the fuzzer).
set_tests_properties(cluster_slurm_e2e PROPERTIES LABELS cluster TIMEOUT 900 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
set_tests_properties(mpi_executor_instant PROPERTIES TIMEOUT ${_mpi_instant_timeout})  # a deadlock fails in minutes, not 5
