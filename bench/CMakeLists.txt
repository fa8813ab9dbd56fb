find_package(benchmark REQUIRED)
# Every bench/bench_<module>_*.cpp is one Google Benchmark executable.
file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "^bench_([a-z]+)_.*$" "\\1" module ${name})
  add_executable(${name} ${src})
  list(APPEND bench_names ${name})
  target_link_libraries(${name} PRIVATE slung_${module} benchmark::benchmark slung_warnings)
  target_compile_definitions(${name} PRIVATE SLUNG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_compile_options(${name} PRIVATE -fno-omit-frame-pointer)
endforeach()

# `cmake --build <dir> --target bench_all`: every benchmark above, JSON in <dir>/bench-results.
add_custom_target(bench_all
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_all.sh ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/bench-results
  DEPENDS ${bench_names}
  USES_TERMINAL
  COMMENT "Running every bench/bench_*.cpp")

# MPI: rank 0's receive + write rate (bench/mpi_writer.sh runs it under mpirun).
if(SLUNG_HAVE_MPI)
  add_executable(mpi_writer mpi_writer.cpp)
  target_link_libraries(mpi_writer PRIVATE slung_mpi slung_warnings)
  target_compile_definitions(mpi_writer PRIVATE SLUNG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# Work against precision of dopri5 and ark4 (a table; see bench/README.md).
add_executable(work_precision work_precision.cpp)
target_link_libraries(work_precision PRIVATE slung_sim slung_warnings)
target_compile_definitions(work_precision PRIVATE SLUNG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
