# `slung run` and `slung tune` refuse an output in one wording (the journaled
# runs' engine, sweep/journaled_run.hpp): a finished output, an unfinished
# journal beside it, --resume of another spec's file, and an output whose
# lock another process holds. Each
# case: both exit 2 with the same message, and it says what it should.
# SLUNG: the binary; SPEC: a spec with a tune block (run runs its design); DIR: scratch.
file(REMOVE_RECURSE ${DIR})
file(MAKE_DIRECTORY ${DIR})
set(problems)
function(compare case run_rc run_err tune_rc tune_err match)
  if(NOT run_rc EQUAL 2 OR NOT tune_rc EQUAL 2)
    list(APPEND problems "${case}: exit ${run_rc} (run), ${tune_rc} (tune), expected 2")
  endif()
  if(NOT run_err STREQUAL tune_err)
    list(APPEND problems "${case}: the messages differ:\n  run:  ${run_err}  tune: ${tune_err}")
  endif()
  if(NOT run_err MATCHES "${match}")
    list(APPEND problems "${case}: `${run_err}` does not match ${match}")
  endif()
  set(problems ${problems} PARENT_SCOPE)
endfunction()
function(both case out match)
  execute_process(COMMAND ${SLUNG} run ${SPEC} -o ${out} --quiet ${ARGN} TIMEOUT 60 RESULT_VARIABLE rrc ERROR_VARIABLE rerr OUTPUT_QUIET)
  execute_process(COMMAND ${SLUNG} tune ${SPEC} -o ${out} --quiet ${ARGN} TIMEOUT 60 RESULT_VARIABLE trc ERROR_VARIABLE terr OUTPUT_QUIET)
  compare(${case} "${rrc}" "${rerr}" "${trc}" "${terr}" "${match}")
  set(problems ${problems} PARENT_SCOPE)
endfunction()

file(WRITE ${DIR}/done.h5 "a finished file (only its existence counts here)")
both(finished ${DIR}/done.h5 "done.h5 exists; use --overwrite to replace it or --resume to finish it")
file(WRITE ${DIR}/part.h5.ckpt "a journal (a record or more)")
both(unfinished ${DIR}/part.h5 "part.h5.ckpt; use --resume to finish them or --overwrite to start again")
# --resume of a finished file of another spec
file(WRITE ${DIR}/other.json "{\"name\": \"other\", \"base\": {\"integration\": {\"t_end\": 0.2}}}\n")
execute_process(COMMAND ${SLUNG} run ${DIR}/other.json -o ${DIR}/other.h5 --quiet TIMEOUT 60 RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
if(NOT rc EQUAL 0)
  list(APPEND problems "run other.json: exit ${rc}")
endif()
both(other_spec ${DIR}/other.h5 "refusing to resume: .*other.h5 was made by a different spec .hash [0-9a-f]+, this spec [0-9a-f]+." --resume)
# The lock: this shell holds the flock of locked.h5.ckpt on fd 9 while both commands try it.
execute_process(COMMAND sh -c "exec 9>>'${DIR}/locked.h5.ckpt' && flock -n 9 && \
'${SLUNG}' run '${SPEC}' -o '${DIR}/locked.h5' --quiet 2>'${DIR}/run.err'; echo $? >'${DIR}/run.rc'; \
'${SLUNG}' tune '${SPEC}' -o '${DIR}/locked.h5' --quiet 2>'${DIR}/tune.err'; echo $? >'${DIR}/tune.rc'"
  TIMEOUT 120 RESULT_VARIABLE rc)
foreach(f run.err run.rc tune.err tune.rc)
  if(EXISTS ${DIR}/${f})
    file(READ ${DIR}/${f} ${f})
  else()
    set(${f} "")
  endif()
endforeach()
string(STRIP "${run.rc}" run.rc)
string(STRIP "${tune.rc}" tune.rc)
compare(locked "${run.rc}" "${run.err}" "${tune.rc}" "${tune.err}" "another slung .pid [0-9]+. is writing .*locked.h5")
if(problems)
  message(FATAL_ERROR "${problems}")
endif()
