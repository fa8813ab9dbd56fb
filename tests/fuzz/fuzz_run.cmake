# Runs the fuzz target for SECONDS with the seeds and dictionary here; any
# finding (crash, leak, UBSan report, > 2 s for one input, > 1 GiB) fails
# and leaves the input in WORK. With SOURCE and BUILD (the release build's
# ctest) it first configures and builds the `fuzz` preset in BUILD.
#   cmake -DFUZZER=... -DWORK=... -DSECONDS=60 -P fuzz_run.cmake
#   cmake -DSOURCE=... -DBUILD=... -DSECONDS=60 [-DLAUNCHER=ccache] -P fuzz_run.cmake
if(DEFINED SOURCE)
  find_program(CLANGXX clang++)
  if(NOT CLANGXX)
    message("SKIP: no clang++ (deps/apt.txt lists clang and libfuzzer-14-dev)")
    return()
  endif()
  string(TIMESTAMP t0 "%s")
  set(launcher)
  if(LAUNCHER)
    set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER})
  endif()
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE} --preset fuzz -B ${BUILD} ${launcher}
                  OUTPUT_QUIET RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "configuring the fuzz build in ${BUILD} failed (${rc})")
  endif()
  execute_process(COMMAND ${CMAKE_COMMAND} --build ${BUILD} -j2 --target fuzz_readers
                  OUTPUT_QUIET RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "building the fuzz target in ${BUILD} failed (${rc})")
  endif()
  string(TIMESTAMP t1 "%s")
  math(EXPR took "${t1} - ${t0}")
  message("fuzz build: ${took} s")
  set(FUZZER ${BUILD}/tests/fuzz/fuzz_readers)
  set(WORK ${BUILD}/fuzz_work)
endif()

file(MAKE_DIRECTORY ${WORK})
execute_process(COMMAND ${FUZZER} ${WORK} ${CMAKE_CURRENT_LIST_DIR}/corpus -dict=${CMAKE_CURRENT_LIST_DIR}/json.dict
                        -max_total_time=${SECONDS} -timeout=2 -rss_limit_mb=1024 -malloc_limit_mb=1024
                        -artifact_prefix=${WORK}/ -print_final_stats=1
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the fuzzer found an input that fails (exit ${rc}): ${WORK}/crash-*, leak-*, timeout-* "
                      "or oom-*; tests/fuzz/README.md says how to replay it")
endif()
