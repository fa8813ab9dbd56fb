#!/bin/bash
# Submits a sweep as an array of N shard jobs and a merge job that runs once
# all of them succeeded; prints both job ids.
#   cluster/slurm/submit_shards.sh SPEC OUTPUT.h5 N [extra sbatch options...]
set -eu
spec=${1:?usage: submit_shards.sh SPEC OUTPUT.h5 N [sbatch options]}
out=${2:?usage: submit_shards.sh SPEC OUTPUT.h5 N [sbatch options]}
n=${3:?usage: submit_shards.sh SPEC OUTPUT.h5 N [sbatch options]}
shift 3
here=$(cd "$(dirname "$0")" && pwd)
array=$(sbatch --parsable --array="1-$n" "$@" "$here/shard.sbatch" "$spec" "$out")
array=${array%%;*}  # "jobid;cluster" on federated setups
merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes "$@" "$here/merge.sbatch" "$out" "$n")
echo "shards: job $array (array 1-$n), merge: job ${merge%%;*}"
