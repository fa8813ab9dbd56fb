#!/bin/bash
# Rank 0's intake when runs cost nothing (bench/mpi_writer.cpp): rows/s it
# receives and journals from 1 and 2 sending ranks, the HDF5 file's cost per
# row, the bytes one run sends, and the core count that saturates it at 16 ms
# a run. bench/README.md "MPI: what limits scaling".
#   bench/mpi_writer.sh [BUILD_DIR] [RUNS]
# BUILD_DIR needs -DSLUNG_BUILD_BENCH=ON and MPI (target mpi_writer).
set -eu
build=${1:-build/bench}
runs=${2:-50000}
exe=$build/bench/mpi_writer
[ -x "$exe" ] || { echo "no $exe: cmake --build $build --target mpi_writer" >&2; exit 2; }
root=()
[ "$(id -u)" = 0 ] && root=(--allow-run-as-root)  # OpenMPI refuses root without it
echo "$(date -u +%FT%TZ), load $(cut -d' ' -f1 /proc/loadavg), $(nproc) cores"
for p in 1 2 3; do
  mpirun "${root[@]}" --oversubscribe --bind-to none -n "$p" "$exe" "$runs"
done
mpirun "${root[@]}" --oversubscribe --bind-to none -n 2 "$exe" $((runs / 50)) --trajectories
