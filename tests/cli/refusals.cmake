# One wording of every refusal of an output: run and tune (tests/refusal_same.cmake).
set(_rf ${CMAKE_CURRENT_BINARY_DIR}/cli_refusals)
file(MAKE_DIRECTORY ${_rf})
file(WRITE ${_rf}/tune.json "{\"name\": \"refusals\", \"base\": {\"integration\": {\"t_end\": 0.5}}, \"tune\": {\"vary\": {\"control.nngdac.k\": {\"bounds\": [4, 16]}}, \"objective\": {\"metric\": \"tracking_rms\", \"statistic\": \"mean\"}, \"max_evaluations\": 2}}\n")
add_test(NAME cli_refusals_run_tune_same_words
  COMMAND ${CMAKE_COMMAND} -DSLUNG=$<TARGET_FILE:slung> -DSPEC=${_rf}/tune.json -DDIR=${_rf}/work
          -P ${CMAKE_CURRENT_SOURCE_DIR}/refusal_same.cmake)
