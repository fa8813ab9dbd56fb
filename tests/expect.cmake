# Runs CMD (a list) with a time limit and, with AS_MB, an address-space limit;
# passes when it exits with EXIT, its output matches MATCH (and not NOMATCH),
# is at most MAX_BYTES long, ABSENT does not exist and EXISTS does. CLEAN is
# removed first. The limits turn a hang or a memory blow-up into a failure.
# SANITIZED (an ASan build): ASan reserves terabytes of address space for its
# shadow memory, which no address-space limit lets it map ("ReserveShadowMemory
# Range failed"), so the cap is ASan's own instead: hard_rss_limit_mb, the
# resident memory, at 3 x AS_MB (shadow memory and the allocator's quarantine
# are resident too), with the allocator refusing any one request beyond AS_MB
# (max_allocation_size_mb, failing as malloc does under the address-space
# limit: allocator_may_return_null); a blow-up still ends the run.
if(CLEAN)
  file(REMOVE_RECURSE ${CLEAN})
endif()
set(cmd ${CMD})
if(AS_MB AND SANITIZED)
  math(EXPR rss "${AS_MB} * 3")
  set(ENV{ASAN_OPTIONS} "$ENV{ASAN_OPTIONS}:hard_rss_limit_mb=${rss}:max_allocation_size_mb=${AS_MB}:allocator_may_return_null=1")
elseif(AS_MB)
  math(EXPR as "${AS_MB} * 1048576")
  set(cmd prlimit --as=${as} -- ${CMD})
endif()
if(NOT SECONDS)
  set(SECONDS 20)
endif()
execute_process(COMMAND ${cmd} TIMEOUT ${SECONDS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(all "${out}${err}")
string(LENGTH "${all}" n)
set(problems)
if(NOT rc STREQUAL "${EXIT}")
  list(APPEND problems "exit ${rc}, expected ${EXIT} (time limit ${SECONDS} s)")
endif()
if(MATCH AND NOT all MATCHES "${MATCH}")
  list(APPEND problems "output does not match: ${MATCH}")
endif()
if(NOMATCH AND all MATCHES "${NOMATCH}")
  list(APPEND problems "output matches: ${NOMATCH}")
endif()
if(MAX_BYTES AND n GREATER MAX_BYTES)
  list(APPEND problems "output is ${n} bytes, more than ${MAX_BYTES}")
endif()
if(ABSENT AND EXISTS ${ABSENT})
  list(APPEND problems "${ABSENT} was left behind")
endif()
if(EXISTS_PATH AND NOT EXISTS ${EXISTS_PATH})
  list(APPEND problems "${EXISTS_PATH} was not written")
endif()
if(problems)
  string(SUBSTRING "${all}" 0 2000 shown)
  message(FATAL_ERROR "${problems}\n--- output (${n} bytes):\n${shown}")
endif()
