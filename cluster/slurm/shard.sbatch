#!/bin/bash
# One shard of a sweep per array task, for clusters where multi-node MPI jobs
# wait long in the queue; submit_shards.sh adds the dependent merge job.
#   sbatch --array=1-N cluster/slurm/shard.sbatch SPEC OUTPUT.h5 [slung run options]
# Task K writes OUTPUT.shard-K-of-N.h5; resubmitting finishes unfinished shards.
#SBATCH --job-name=slung-shard
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=16
#SBATCH --time=01:00:00
#SBATCH --signal=TERM@120
#SBATCH --requeue
#SBATCH --open-mode=append
set -u
spec=${1:?usage: sbatch --array=1-N shard.sbatch SPEC OUTPUT.h5 [slung run options]}
out=${2:?usage: sbatch --array=1-N shard.sbatch SPEC OUTPUT.h5 [slung run options]}
shift 2
slung=${SLUNG:-slung}
k=${SLURM_ARRAY_TASK_ID:?submit as an array: sbatch --array=1-N}
n=${SLURM_ARRAY_TASK_COUNT:?submit as an array: sbatch --array=1-N}
threads=${SLURM_CPUS_PER_TASK:-1}
# Under srun, a job step: --signal reaches it (a plain command in the batch shell would not get it).
srun --ntasks=1 --cpus-per-task="$threads" "$slung" run "$spec" -o "${out%.h5}.shard-$k-of-$n.h5" --shard "$k/$n" --resume -j "$threads" "$@"
rc=$?
if [ "$rc" = 130 ]; then
  echo "slung: shard $k/$n stopped before the time limit; requeueing to resume" >&2
  scontrol requeue "${SLURM_ARRAY_JOB_ID}_${k}"
fi
exit "$rc"
