# cmake -DBUILD=<build tree> -DSOURCE=<source tree> -DWORK=<scratch> [-DLAUNCHER=ccache] [-DCXX=g++]
#   [-DPYTHON_PACKAGE_DIR=lib/python3/dist-packages -DPYTHON=python3] -P install_embed.cmake
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK})
set(prefix ${WORK}/prefix)
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${prefix})
foreach(must include/slung/version.hpp include/slung/sim/run.hpp share/slung/analysis/report.py
             share/slung/analysis/slung_analysis/stats.py share/slung/analysis/slung_analysis/figures.py
             share/slung/analysis/slung_analysis/text.py share/slung/analysis/slung_analysis/style.py)
  if(NOT EXISTS ${prefix}/${must})
    message(FATAL_ERROR "not installed: ${must}")
  endif()
endforeach()
file(GLOB_RECURSE cli_header ${prefix}/include/slung/cli.hpp)
if(cli_header)
  message(FATAL_ERROR "the CLI's header was installed: ${cli_header}")
endif()

set(cfg -S ${SOURCE}/examples/embed -B ${WORK}/embed -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release)
if(CXX)
  list(APPEND cfg -DCMAKE_CXX_COMPILER=${CXX})
endif()
if(LAUNCHER)
  list(APPEND cfg -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER})
endif()
run(${CMAKE_COMMAND} ${cfg})
run(${CMAKE_COMMAND} --build ${WORK}/embed)

# A short scenario: the comparison, not the physics, is under test.
set(scenario ${WORK}/short.json)
file(WRITE ${scenario} "{\"integration\": {\"t_end\": 3}}\n")
run(${WORK}/embed/embed ${scenario})
set(embed_out "${out}")
run(${prefix}/bin/slung sim ${scenario} -o ${WORK}/sim.h5 --no-trajectory)
set(sim_out "${out}")

# The installed Python package, imported from the prefix alone.
if(PYTHON_PACKAGE_DIR)
  set(print_two [=[import sys, slung
r = slung.simulate(sys.argv[1], trajectory=False)
assert slung.__file__.startswith(sys.argv[2]), slung.__file__
print("status: %s" % r.status)
for name, unit in (("tracking_settled_max", "m"), ("tension_max", "N")):
    print("  %-24s %12.6g %s" % (name, r.metrics[name], unit))]=])
  run(${CMAKE_COMMAND} -E env PYTHONPATH=${prefix}/${PYTHON_PACKAGE_DIR} --
      ${PYTHON} -c "${print_two}" ${scenario} ${prefix})
  set(python_out "${out}")
endif()

foreach(line "status: [a-z_]+" "  tracking_settled_max +[^ ]+ m" "  tension_max +[^ ]+ N")
  string(REGEX MATCH "${line}" from_embed "${embed_out}")
  string(REGEX MATCH "${line}" from_sim "${sim_out}")
  string(REGEX MATCH "${line}" from_python "${python_out}")
  if(NOT from_embed OR NOT from_embed STREQUAL from_sim OR (PYTHON_PACKAGE_DIR AND NOT from_python STREQUAL from_sim))
    message(FATAL_ERROR "embed, slung sim (and Python) differ on '${line}':\nembed:  '${from_embed}'\n"
                        "sim:    '${from_sim}'\npython: '${from_python}'\n"
                        "embed printed:\n${embed_out}\nslung sim printed:\n${sim_out}")
  endif()
  message(STATUS "same: ${from_embed}")
endforeach()

# The installed binary runs its own analysis/ (share/slung/analysis) and,
# without it, does not fall back to the source tree's.
set(plot ${prefix}/bin/slung plot ${WORK}/sim.h5 -o ${WORK}/figures)
execute_process(COMMAND ${plot} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "trajectory")
  message(FATAL_ERROR "installed slung plot of a run without trajectory: exit ${rc}, expected 2\n${out}\n${err}")
endif()
file(RENAME ${prefix}/share/slung/analysis ${WORK}/analysis_moved)
execute_process(COMMAND ${plot} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(FIND "${err}" "${SOURCE}/analysis" source_named)
if(rc EQUAL 0 OR NOT err MATCHES "cannot find analysis/plot_run.py" OR NOT err MATCHES "share/slung/analysis"
   OR NOT source_named EQUAL -1)
  message(FATAL_ERROR "installed slung plot without share/slung/analysis: exit ${rc}\n${out}\n${err}")
endif()
message(STATUS "the installed slung uses ${prefix}/share/slung/analysis only")
