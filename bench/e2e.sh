#!/usr/bin/env bash
# End-to-end sweep benchmark: times `slung run SPEC -j THREADS` as a
# whole process with /usr/bin/time -v (wall, CPU, peak RSS) and prints one
# summary line with the machine load, for bench/README.md.
#
#   bench/e2e.sh [SPEC] [THREADS]        (defaults: bench/e2e_10k.json, 2)
#   SLUNG=path/to/slung bench/e2e.sh ... (default: build/release/slung, the release preset's)
#
# The results file goes to /tmp and is removed afterwards.
set -euo pipefail
case "${1:-}" in -h|--help) sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; exit 0;; esac
here="$(cd "$(dirname "$0")" && pwd)"
spec="${1:-$here/e2e_10k.json}"
threads="${2:-2}"
slung="${SLUNG:-$here/../build/release/slung}"
[ -x "$slung" ] || { echo "e2e.sh: $slung not found (cmake --workflow --preset release, or set SLUNG)" >&2; exit 2; }
out="/tmp/slung_e2e_$$.h5"
log="/tmp/slung_e2e_$$.time"
trap 'rm -f "$out" "$out.ckpt" "$out.tmp" "$log"' EXIT

echo "date:    $(date -u +%Y-%m-%dT%H:%M:%SZ)"
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores"
echo "git:     $(git -C "$here/.." rev-parse --short HEAD 2>/dev/null || echo ?)"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "command: $slung run $spec -o $out -j $threads --overwrite --quiet"
/usr/bin/time -v "$slung" run "$spec" -o "$out" -j "$threads" --overwrite --quiet 2> "$log" || {
  cat "$log"; exit 1; }
echo "load after:  $(cut -d' ' -f1-3 /proc/loadavg)"
wall=$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$log")
user=$(sed -n 's/.*User time (seconds): //p' "$log")
sys=$(sed -n 's/.*System time (seconds): //p' "$log")
rss=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$log")
runs=$("$slung" info "$out" | sed -n 's/.*`, \([0-9]*\) runs.*/\1/p' | head -1)
echo "wall:    $wall   user: ${user} s   sys: ${sys} s   peak RSS: $((rss / 1024)) MiB"
awk -v u="$user" -v s="$sys" -v n="$runs" -v w="$wall" 'BEGIN {
  k = split(w, a, ":"); sec = 0; for (i = 1; i <= k; ++i) sec = sec * 60 + a[i];
  printf "runs:    %d   %.1f runs/s   %.2f ms CPU/run\n", n, n / sec, 1e3 * (u + s) / n }'
"$slung" info "$out" | head -5
