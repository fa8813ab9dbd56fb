# One run, the same bits whatever vector width the CPU offers: the paper
# obstacle scenario at the widest level this CPU has and capped at AVX2
# (SLUNG_SIMD, vmath.hpp), every metric and UUB column compared with
# tolerance 0. On a CPU without AVX-512 both runs take the AVX2 path and the
# test shows only that a run repeats. `slung --version` must name the capped level.
add_test(NAME cli_simd_same_run_at_every_width
  COMMAND ${CMAKE_COMMAND} -DSLUNG=$<TARGET_FILE:slung> -DSCENARIO=${CMAKE_SOURCE_DIR}/sweeps/scenarios/paper_obstacle.json
          -DDIR=${CMAKE_CURRENT_BINARY_DIR}/cli_simd -P ${CMAKE_CURRENT_SOURCE_DIR}/simd_same_run.cmake)
set_tests_properties(cli_simd_same_run_at_every_width PROPERTIES TIMEOUT ${_simd_timeout})
