#!/usr/bin/env bash
# Peak memory against run count: the streaming writer keeps it flat. Runs the
# e2e design (paper obstacle scenario, load mass and k varied) with the
# horizon cut to T_END (default 0.02 s: a run costs almost nothing, so the
# output path is what is measured) at each run count, and prints peak RSS,
# wall time, file size and RSS growth per extra run.
#
#   bench/memory.sh [THREADS] [COUNTS...]   SLUNG=path/to/slung (default build/release/slung)
#   e.g. bench/memory.sh 2 10000 100000 1000000
# With SHARDS=N, each count is also run as N shards and the peak RSS of
# `slung merge` of them is printed.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
threads="${1:-2}"
shift || true
counts=("$@")
[ ${#counts[@]} -gt 0 ] || counts=(10000 100000 1000000)
slung="${SLUNG:-$here/../build/release/slung}"
t_end="${T_END:-0.02}"
tmp="$(mktemp -d /tmp/slung_mem.XXXXXX)"
trap 'rm -rf "$tmp"' EXIT
echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ); load $(cut -d' ' -f1-3 /proc/loadavg); $slung; t_end $t_end s; -j $threads"
prev_n=0; prev_rss=0
for n in "${counts[@]}"; do
  cat > "$tmp/spec.json" <<JSON
{"name": "mem_$n", "base_file": "$here/../sweeps/scenarios/paper_obstacle.json",
 "base": {"integration": {"t_end": $t_end, "dt_out": 0.01}}, "seed": 5,
 "random": {"samples": $n, "method": "lhs",
            "vary": {"plant.load.mass": {"uniform": [0.15, 0.25]}, "control.nngdac.k": {"uniform": [7, 9]}}}}
JSON
  /usr/bin/time -v "$slung" run "$tmp/spec.json" -o "$tmp/out.h5" -j "$threads" --overwrite --quiet --force 2> "$tmp/time"
  rss=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$tmp/time")
  wall=$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$tmp/time")
  size=$(stat -c %s "$tmp/out.h5")
  line="runs $n: peak RSS $((rss / 1024)) MiB, wall $wall, file $((size / 1024)) KiB"
  if [ "$prev_n" -gt 0 ]; then
    slope=$(awk -v a="$rss" -v b="$prev_rss" -v n="$n" -v m="$prev_n" 'BEGIN { printf "%.1f", 1024 * (a - b) / (n - m) }')
    line="$line; +$slope bytes per extra run"
  fi
  echo "$line"
  prev_n=$n; prev_rss=$rss
  if [ "${SHARDS:-0}" -gt 1 ]; then
    parts=()
    for k in $(seq 1 "$SHARDS"); do
      "$slung" run "$tmp/spec.json" -o "$tmp/part$k.h5" -j "$threads" --shard "$k/$SHARDS" --overwrite --quiet --force
      parts+=("$tmp/part$k.h5")
    done
    /usr/bin/time -v "$slung" merge "${parts[@]}" -o "$tmp/merged.h5" --overwrite > /dev/null 2> "$tmp/time"
    rss=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$tmp/time")
    wall=$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$tmp/time")
    echo "  merge of $SHARDS shards: peak RSS $((rss / 1024)) MiB, wall $wall"
    rm -f "${parts[@]}" "$tmp/merged.h5"
  fi
done
