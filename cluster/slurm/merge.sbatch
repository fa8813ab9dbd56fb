#!/bin/bash
# Joins the N shard files of shard.sbatch into OUTPUT.h5 (the file one machine
# writes). submit_shards.sh runs it after every shard succeeded.
#   sbatch --dependency=afterok:ARRAY_JOB_ID cluster/slurm/merge.sbatch OUTPUT.h5 N
#SBATCH --job-name=slung-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
set -eu
out=${1:?usage: sbatch merge.sbatch OUTPUT.h5 N}
n=${2:?usage: sbatch merge.sbatch OUTPUT.h5 N}
slung=${SLUNG:-slung}
shards=()
for k in $(seq 1 "$n"); do shards+=("${out%.h5}.shard-$k-of-$n.h5"); done
"$slung" merge "${shards[@]}" -o "$out"
