#!/usr/bin/env bash
# Same-minute A/B of two slung binaries on a shared machine: both run the same
# spec at -j 1 at the same time, each pinned to its own core, then again with
# the cores swapped, PAIRS times. Minute-to-minute drift (±25% on the shared
# 2-vCPU machine of bench/README.md) hits both alike; the summed user CPU of
# each binary is the comparison. Needs 2 cores and taskset (util-linux).
#
#   bench/ab.sh A_BINARY B_BINARY [SPEC] [PAIRS]   (defaults: bench/e2e_1k.json, 2)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
if [ $# -lt 2 ] || [ ! -x "$1" ] || [ ! -x "$2" ]; then
  echo "usage: bench/ab.sh A_BINARY B_BINARY [SPEC] [PAIRS] (both binaries must exist)" >&2; exit 2
fi
a="$1" b="$2"
spec="${3:-$here/e2e_1k.json}"
pairs="${4:-2}"
tmp="$(mktemp -d /tmp/slung_ab.XXXXXX)"
trap 'rm -rf "$tmp"' EXIT
echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)  load: $(cut -d' ' -f1-3 /proc/loadavg)  spec: $spec"
run() {  # binary core tag
  taskset -c "$2" /usr/bin/time -f "%U" -o "$tmp/$3.time" "$1" run "$spec" -o "$tmp/$3.h5" -j 1 --overwrite --quiet
  cat "$tmp/$3.time"
}
sum_a=0 sum_b=0
for p in $(seq 1 "$pairs"); do
  for core_a in 0 1; do
    core_b=$((1 - core_a))
    run "$a" "$core_a" "a$p$core_a" > "$tmp/ua" & run "$b" "$core_b" "b$p$core_a" > "$tmp/ub" & wait
    ua=$(cat "$tmp/ua") ub=$(cat "$tmp/ub")
    echo "pair $p, A on core $core_a: A $ua s, B $ub s"
    sum_a=$(awk -v s="$sum_a" -v x="$ua" 'BEGIN { print s + x }')
    sum_b=$(awk -v s="$sum_b" -v x="$ub" 'BEGIN { print s + x }')
  done
done
awk -v a="$sum_a" -v b="$sum_b" 'BEGIN { printf "A: %.2f s CPU in all, B: %.2f s; B/A = %.4f\n", a, b, b / a }'
