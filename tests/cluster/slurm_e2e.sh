#!/bin/bash
# End-to-end test of cluster/slurm/ on a one-node Slurm started here, as root:
# munged with a generated key, slurmctld and slurmd on localhost with a
# generated slurm.conf, everything in a temporary directory. Submits
#   (a) cluster/slurm/mpi.sbatch: one MPI job, 2 ranks (srun --mpi=pmix),
#   (b) cluster/slurm/submit_shards.sh: an array of 3 shards + a dependent merge,
# on sweeps/ci_smoke.json and checks that both files have the datasets of
# `slung run -j 2` on one machine; then (c) SIGTERMs a longer MPI job as
# --signal does before the time limit and checks that it requeues itself and
# resumes to the same file. Installs nothing; stops what it started.
#   tests/cluster/slurm_e2e.sh SLUNG_BINARY SOURCE_DIR [PYTHON [mpi|nompi]]
# (nompi: slung was built without MPI; only (b) runs.)
# Exit 0 ok, 1 a difference, a failed job or a timeout, 77 skipped (not root,
# or the Slurm / munge binaries missing).
set -u
slung=${1:?usage: slurm_e2e.sh SLUNG_BINARY SOURCE_DIR [PYTHON]}
src=${2:?usage: slurm_e2e.sh SLUNG_BINARY SOURCE_DIR [PYTHON]}
python=${3:-/usr/bin/python3}
with_mpi=${4:-mpi}
timeout_s=${SLUNG_E2E_TIMEOUT:-600}
slung=$(realpath "$slung") src=$(realpath "$src")

skip() { echo "skipped: $*"; exit 77; }
[ "$(id -u)" = 0 ] || skip "needs root (it starts munged, slurmctld and slurmd)"
for b in munged slurmctld slurmd sbatch squeue scontrol sinfo srun; do
  command -v "$b" > /dev/null || PATH=$PATH:/usr/sbin:/sbin command -v "$b" > /dev/null ||
    skip "$b not found (apt-get install slurm-wlm munge)"
done
export PATH=$PATH:/usr/sbin:/sbin

tmp=$(mktemp -d /tmp/slung_slurm_e2e.XXXXXX)
pids=()
cleanup() {
  [ -f "$tmp/slurm.conf" ] && SLURM_CONF=$tmp/slurm.conf scancel --quiet --user=root 2> /dev/null
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null; done
  sleep 1
  for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null; done
  wait 2> /dev/null
  if [ "${keep:-0}" = 1 ]; then echo "logs kept in $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$tmp"/*.log "$tmp"/jobs/*.out; do [ -f "$f" ] && { echo "---- $f"; tail -n 30 "$f"; }; done
  exit 1
}

# ---- munge
mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool" "$tmp/jobs"
chmod 700 "$tmp/munge"
head -c 1024 /dev/urandom > "$tmp/munge/munge.key"
chmod 400 "$tmp/munge/munge.key"
munged -F -f --key-file="$tmp/munge/munge.key" --socket="$tmp/munge/munge.socket" \
  --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/munged.log" --seed-file="$tmp/munge/seed" > /dev/null 2>&1 &
pids+=($!)

# ---- slurm.conf on two free ports
read -r ctld_port d_port < <("$python" -c '
import socket
ss = [socket.socket() for _ in range(2)]
for s in ss: s.bind(("127.0.0.1", 0))
print(*[s.getsockname()[1] for s in ss])')
cat > "$tmp/slurm.conf" << EOF
ClusterName=slunge2e
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SlurmdParameters=config_overrides
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=e2e Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$tmp/slurm.conf
for i in $(seq 50); do [ -S "$tmp/munge/munge.socket" ] && break; sleep 0.1; done
slurmctld -D -c -f "$SLURM_CONF" > /dev/null 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" > /dev/null 2>&1 &
pids+=($!)
up=0
for i in $(seq 60); do
  if sinfo -h -N -o '%T' 2> /dev/null | grep -qE '^(idle|mixed|allocated)'; then up=1; break; fi
  sleep 1
done
[ "$up" = 1 ] || fail "the one-node Slurm did not come up in 60 s"

# ---- the reference, and the two jobs
spec=$src/sweeps/ci_smoke.json
"$slung" run "$spec" -j 2 -o "$tmp/ref.h5" --quiet || fail "the reference sweep failed"
export SLUNG=$slung
one=(--nodes=1 --cpus-per-task=1 --chdir="$tmp/jobs")
mpi_job=
if [ "$with_mpi" = mpi ]; then
  mpi_job=$(sbatch --parsable "${one[@]}" --ntasks=2 --ntasks-per-node=2 -o "$tmp/jobs/mpi.out" \
    "$src/cluster/slurm/mpi.sbatch" "$spec" -o "$tmp/mpi.h5" --quiet) || fail "sbatch mpi.sbatch"
else
  echo "slung was built without MPI: the MPI job (a) is not tested"
fi
shards=$("$src/cluster/slurm/submit_shards.sh" "$spec" "$tmp/sharded.h5" 3 "${one[@]}" \
  -o "$tmp/jobs/%x-%A_%a.out") || fail "submit_shards.sh"
echo "submitted: mpi job $mpi_job; $shards"
read -r array_job merge_job < <(echo "$shards" | sed -E 's/^shards: job ([0-9]+).*merge: job ([0-9]+)$/\1 \2/')

t0=$SECONDS
while squeue -h -o %i 2> /dev/null | grep -q .; do
  [ $((SECONDS - t0)) -lt "$timeout_s" ] || fail "jobs still queued or running after $timeout_s s: $(squeue -h)"
  sleep 2
done
for j in $mpi_job "$array_job" "$merge_job"; do
  lines=$(scontrol -o show job "$j")  # one line per array task
  echo "$lines" | grep -oE '^JobId=[0-9]+|JobState=[A-Z_]+|ExitCode=[0-9:]+' | paste -sd ' '
  [ -n "$lines" ] && ! echo "$lines" | grep -qvE 'JobState=COMPLETED .*ExitCode=0:0' || fail "job $j did not complete"
done

"$python" - "$src" "$tmp/ref.h5" "$tmp/sharded.h5" ${mpi_job:+"$tmp/mpi.h5"} << 'EOF' || fail "the files differ"
import sys
sys.path.insert(0, sys.argv[1] + "/tests/python")
import h5py
from test_resume_kill import contents
ref = contents(sys.argv[2])
for path, ranks in zip(sys.argv[3:], (1, 2)):  # sharded (ranks 1), then the MPI file
    got = contents(path)
    bad = sorted(k for k in set(ref) | set(got) if ref.get(k) != got.get(k))
    with h5py.File(path, "r") as f:
        r = int(f.attrs["ranks"])
    print(f"{path}: {len(got)} datasets, {len(bad)} differ from the -j 2 file, ranks {r}")
    if bad or r != ranks:
        print("  differ:", bad[:10])
        sys.exit(1)
EOF
echo "ok: the merged shards${mpi_job:+ and the MPI job} equal the single-machine file"

# ---- (c) the time limit: SIGTERM to the job's steps, as --signal=TERM@120
# does; the job must stop cleanly, requeue itself and finish with --resume.
[ "$with_mpi" = mpi ] || exit 0
# 12,000 runs (≈ 20 s on 2 ranks): with 4,500 (≈ 7 s) the journal reached the
# size below and the signal reached the ranks (about 1 s later) only after
# the last run, so the job completed instead of requeueing (seen in CI).
"$python" -c 'import json, sys; s = json.load(open(sys.argv[1])); s["random"]["samples"] = 4000
s["name"] = "ci_smoke_long"; json.dump(s, open(sys.argv[2], "w"))' "$spec" "$tmp/long.json"
"$slung" run "$tmp/long.json" -j 2 -o "$tmp/long_ref.h5" --quiet || fail "the long reference sweep failed"
long_job=$(sbatch --parsable "${one[@]}" --ntasks=2 --ntasks-per-node=2 -o "$tmp/jobs/long.out" \
  "$src/cluster/slurm/mpi.sbatch" "$tmp/long.json" -o "$tmp/long.h5" --quiet) || fail "sbatch the long job"
t0=$SECONDS
until [ "$(stat -c %s "$tmp/long.h5.ckpt" 2> /dev/null || echo 0)" -gt 50000 ]; do  # ~50 rows journaled
  [ $((SECONDS - t0)) -lt 120 ] || fail "the long job wrote no checkpoint in 120 s"
  sleep 0.1
done
scancel --signal=TERM "$long_job"
t0=$SECONDS
# Slurm holds a requeued job about 2 minutes (its credential lifetime) before
# it may start again; the test shortens that to 5 s, not to 0: slurmd refuses
# a relaunch whose credential dates from the same second as the revocation
# ("Job credential revoked", the job then FAILS; seen once in CI).
until [ "$(squeue -h -j "$long_job" -o %T 2> /dev/null)" = PENDING ]; do
  [ $((SECONDS - t0)) -lt 120 ] || fail "the long job did not requeue in 120 s"
  sleep 0.5
done
scontrol update JobId="$long_job" StartTime=now+5
while squeue -h -o %i 2> /dev/null | grep -q .; do
  [ $((SECONDS - t0)) -lt "$timeout_s" ] || fail "the requeued job is not done after $timeout_s s: $(squeue -h)"
  sleep 2
done
line=$(scontrol -o show job "$long_job")
echo "$line" | grep -oE '^JobId=[0-9]+|JobState=[A-Z_]+|Restarts=[0-9]+|ExitCode=[0-9:]+' | paste -sd ' '
echo "$line" | grep -qE 'JobState=COMPLETED .*Restarts=1 .*ExitCode=0:0' || fail "the long job did not requeue once and complete"
grep -E 'interrupted|resuming' "$tmp/jobs/long.out"
grep -q 'interrupted' "$tmp/jobs/long.out" && grep -q 'resuming' "$tmp/jobs/long.out" || fail "no interrupt + resume in long.out"
"$python" - "$src" "$tmp/long_ref.h5" "$tmp/long.h5" << 'EOF' || fail "the requeued job's file differs"
import sys
sys.path.insert(0, sys.argv[1] + "/tests/python")
from test_resume_kill import contents
sys.exit(0 if contents(sys.argv[2]) == contents(sys.argv[3]) else 1)
EOF
echo "ok: stopped by SIGTERM, requeued, resumed: the same file"
