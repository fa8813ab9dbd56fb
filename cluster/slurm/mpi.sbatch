#!/bin/bash
# One sweep as one MPI job over several nodes: rank 0 dispatches and writes,
# every rank computes with its cores (README.md "Run on a cluster").
#   sbatch cluster/slurm/mpi.sbatch SPEC [slung run options, e.g. -o results/x.h5]
# Resubmitting the same command finishes an interrupted sweep (--resume).
#SBATCH --job-name=slung-mpi
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=16
#SBATCH --time=01:00:00
# 2 minutes before the time limit every task gets SIGTERM: rank 0 stops
# handing out runs, keeps the finished ones in OUTPUT.ckpt and exits 130;
# the job then requeues itself and resumes.
#SBATCH --signal=TERM@120
#SBATCH --requeue
#SBATCH --open-mode=append
set -u
spec=${1:?usage: sbatch mpi.sbatch SPEC [slung run options]}
shift
slung=${SLUNG:-slung}
threads=${SLURM_CPUS_PER_TASK:-1}
export OMP_NUM_THREADS=$threads OMP_PROC_BIND=false
# --mpi=pmix: Slurm starts the OpenMPI ranks itself (Debian 12: slurm-wlm 22.05, OpenMPI 4.1, PMIx 4).
# (srun does not inherit --cpus-per-task since Slurm 22.05: pass it.)
srun --mpi="${SLUNG_SRUN_MPI:-pmix}" --cpus-per-task="$threads" "$slung" run "$spec" --resume -j "$threads" "$@"
rc=$?
if [ "$rc" = 130 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
  echo "slung: stopped before the time limit; requeueing job $SLURM_JOB_ID to resume" >&2
  scontrol requeue "$SLURM_JOB_ID"
fi
exit "$rc"
