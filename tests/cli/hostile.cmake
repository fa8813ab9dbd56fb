# Hostile input (docs/DECISIONS.md "Sweep spec", "Scenario"): each is exit 2
# with the file, the JSON path and the limit, fast, in bounded memory, and
# leaves no file behind. The inputs are written here at configure time.
set(_h ${CMAKE_CURRENT_BINARY_DIR}/cli_hostile)
file(MAKE_DIRECTORY ${_h} ${_h}/existing_dir)
string(REPEAT "[" 100000 _open)
string(REPEAT "]" 100000 _close)
file(WRITE ${_h}/deep_grid.json "{\"grid\": {\"plant.load.mass\": ${_open}${_close}}}\n")
string(REPEAT "{\"a\": " 60000 _open)
string(REPEAT "}" 60000 _close)
file(WRITE ${_h}/deep_base.json "{\"base\": ${_open}1${_close}}\n")
file(WRITE ${_h}/deep_scenario.json "{\"plant\": ${_open}1${_close}}\n")
file(WRITE ${_h}/base_device.json "{\"base_file\": \"/dev/zero\"}\n")
file(WRITE ${_h}/base_directory.json "{\"base_file\": \"/tmp\"}\n")
string(REPEAT " " 17000000 _pad)
file(WRITE ${_h}/too_large.json "{${_pad}}\n")
file(WRITE ${_h}/index_far.json "{\"grid\": {\"obstacles.10000000.radius\": [0.1]}}\n")
file(WRITE ${_h}/index_zero.json "{\"grid\": {\"obstacles.0.radius\": [0.1], \"obstacles.00.radius\": [0.2]}}\n")
file(WRITE ${_h}/index_next.json "{\"grid\": {\"obstacles.0.radius\": [0.1], \"obstacles.1.radius\": [0.2]}}\n")
file(WRITE ${_h}/overflow.json "{\"grid\": {\"plant.load.mass\": [1e999]}}\n")
file(WRITE ${_h}/dt_out_tiny.json "{\"base\": {\"integration\": {\"dt_out\": 1e-9}}}\n")
file(WRITE ${_h}/dt_out_denormal.json "{\"base\": {\"integration\": {\"dt_out\": 1e-320}}}\n")
file(WRITE ${_h}/dt_out_tiny_scenario.json "{\"integration\": {\"dt_out\": 1e-9}}\n")
file(WRITE ${_h}/nul_base_file.json "{\"base_file\": \"paper.json\\u0000junk\"}\n")
file(WRITE ${_h}/nul_output.json "{\"output\": {\"file\": \"${_h}/nul.h5\\u0000junk\"}}\n")
string(REPEAT "y" 1000000 _long)
file(WRITE ${_h}/long_value.json "{\"base\": {\"plant\": {\"load\": {\"model\": \"${_long}\"}}}}\n")
file(WRITE ${_h}/long_key.json "{\"grid\": {\"${_long}\": [1]}}\n")
file(WRITE ${_h}/long_run.json "{\"integration\": {\"t_end\": 100000}}\n")
file(WRITE ${_h}/short.json "{\"integration\": {\"t_end\": 0.5}}\n")
file(WRITE ${_h}/tiny.json "{\"name\": \"tiny\", \"base\": {\"integration\": {\"t_end\": 0.5}}}\n")

slung_seconds(_hostile_seconds 20)
# slung_expect(NAME EXIT code MATCH regex [ABSENT path] [EXISTS path] [CLEAN path] ARGS slung arguments...)
function(slung_expect name)
  cmake_parse_arguments(a "" "EXIT;MATCH;ABSENT;EXISTS;CLEAN" "ARGS" ${ARGN})
  string(REPLACE ";" "\\;" cmd "$<TARGET_FILE:slung>;${a_ARGS}")
  add_test(NAME cli_hostile_${name}
    COMMAND ${CMAKE_COMMAND} "-DCMD=${cmd}" -DEXIT=${a_EXIT} "-DMATCH=${a_MATCH}" -DABSENT=${a_ABSENT}
            -DEXISTS_PATH=${a_EXISTS} -DCLEAN=${a_CLEAN} -DSECONDS=${_hostile_seconds} -DAS_MB=1024 -DMAX_BYTES=2000
            -DSANITIZED=${SLUNG_SANITIZE}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/expect.cmake)
endfunction()

slung_expect(deep_grid EXIT 2 MATCH "deep_grid.json: `grid.plant.load.mass.0.0[.0]*`: nested deeper than 64 levels"
             ARGS validate ${_h}/deep_grid.json)
slung_expect(deep_base EXIT 2 MATCH "deep_base.json: `base.a.a[.a]*`: nested deeper than 64 levels"
             ARGS validate ${_h}/deep_base.json)
slung_expect(deep_scenario EXIT 2 MATCH "deep_scenario.json: `plant.a[.a]*`: nested deeper than 64 levels"
             ABSENT ${_h}/deep.h5 ARGS sim ${_h}/deep_scenario.json -o ${_h}/deep.h5)
slung_expect(base_file_device EXIT 2 MATCH "base_device.json: `base_file`: /dev/zero: cannot read the base scenario: not a regular file"
             ARGS validate ${_h}/base_device.json)
slung_expect(base_file_directory EXIT 2 MATCH "`base_file`: /tmp: cannot read the base scenario: it is a directory"
             ARGS validate ${_h}/base_directory.json)
slung_expect(sim_directory EXIT 2 MATCH "^slung: error: /tmp: cannot read the scenario file: it is a directory"
             ABSENT ${_h}/dir.h5 ARGS sim /tmp -o ${_h}/dir.h5)
slung_expect(sim_device EXIT 2 MATCH "/dev/zero: cannot read the scenario file: not a regular file"
             ABSENT ${_h}/dev.h5 ARGS sim /dev/zero -o ${_h}/dev.h5)
slung_expect(spec_too_large EXIT 2 MATCH "too_large.json: cannot read the sweep spec: larger than 16777216 bytes. the limit for JSON input is 16 MiB"
             ARGS validate ${_h}/too_large.json)
slung_expect(index_far EXIT 2
             MATCH "index_far.json: `grid.obstacles.10000000.radius`: index 10000000 is past the end of `obstacles` .0 entries in the base scenario.. a new entry takes the next index, 0"
             ARGS validate ${_h}/index_far.json)
slung_expect(index_leading_zero EXIT 2 MATCH "index_zero.json: `grid.obstacles.00.radius`: index `00` has a leading zero"
             ARGS validate ${_h}/index_zero.json)
slung_expect(index_next EXIT 0 MATCH "varied: +obstacles.0.radius, obstacles.1.radius" ARGS validate ${_h}/index_next.json)
slung_expect(number_overflow EXIT 2 MATCH "overflow.json:1:35: malformed JSON: number overflow parsing '1e999'"
             ARGS validate ${_h}/overflow.json)
slung_expect(dt_out_tiny EXIT 2
             MATCH "dt_out_tiny.json: base scenario: `integration.dt_out`: t_end / dt_out = 40000000000 observer samples, more than the limit of 1e7 per run"
             ARGS validate ${_h}/dt_out_tiny.json)
slung_expect(dt_out_denormal EXIT 2 MATCH "`integration.dt_out`: t_end / dt_out = inf observer samples, more than the limit of 1e7"
             ARGS validate ${_h}/dt_out_denormal.json)
slung_expect(dt_out_tiny_sim EXIT 2 MATCH "dt_out_tiny_scenario.json: `integration.dt_out`: .*limit of 1e7"
             ABSENT ${_h}/tiny_dt.h5 ARGS sim ${_h}/dt_out_tiny_scenario.json -o ${_h}/tiny_dt.h5)
slung_expect(nul_base_file EXIT 2 MATCH "nul_base_file.json: `base_file`: a string must not contain NUL"
             ARGS validate ${_h}/nul_base_file.json)
slung_expect(nul_output_file EXIT 2 MATCH "nul_output.json: `output.file`: a string must not contain NUL"
             ABSENT ${_h}/nul.h5 ARGS run ${_h}/nul_output.json --quiet)
slung_expect(long_value_shortened EXIT 2 MATCH "got the string \"y+…" ARGS validate ${_h}/long_value.json)
slung_expect(long_key_shortened EXIT 2 MATCH "`grid.y+…`: `y+…` names no scenario key" ARGS validate ${_h}/long_key.json)
slung_expect(run_output_trailing_slash EXIT 0 CLEAN ${_h}/run_dir EXISTS ${_h}/run_dir/tiny.h5
             ARGS run ${_h}/tiny.json -o ${_h}/run_dir/ --quiet)
slung_expect(threads_too_many EXIT 2 MATCH "`-j`: 100000 threads: at most 1024"
             ABSENT ${_h}/threads.h5 ARGS run ${_h}/tiny.json -o ${_h}/threads.h5 -j 100000 --quiet)
slung_expect(sim_output_trailing_slash EXIT 0 MATCH "wrote .*sim_dir/short.h5" CLEAN ${_h}/sim_dir
             EXISTS ${_h}/sim_dir/short.h5 ARGS sim ${_h}/short.json -o ${_h}/sim_dir/)
slung_expect(output_existing_directory EXIT 2 MATCH "it is a directory .write .*existing_dir/ to put tiny.h5 in it"
             ABSENT ${_h}/existing_dir/tiny.h5 ARGS run ${_h}/tiny.json -o ${_h}/existing_dir --quiet)
slung_expect(sim_trajectory_too_large EXIT 2
             MATCH "long_run.json: `integration.dt_out`: a kept trajectory of 10000003 samples x 83 values is more than the limit of 1e8 values"
             ABSENT ${_h}/long_run.h5 ARGS sim ${_h}/long_run.json -o ${_h}/long_run.h5)
