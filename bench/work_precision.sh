#!/usr/bin/env bash
# The work-precision diagram: bench/work_precision on the paper obstacle
# scenario (40 s), on a hover-heavy one (80 s, 60 s of it hover) and with
# cables 100 times stiffer (40 s), CSV and Markdown per scenario in OUT_DIR,
# and the PNG of all three.
#
#   bench/work_precision.sh [BUILD_DIR] [OUT_DIR] [REPS]
#   (defaults build/bench, the bench preset's, /tmp/slung_work_precision, 3; the PNG goes to OUT_DIR/work_precision.png)
set -euo pipefail
case "${1:-}" in -h|--help) sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; exit 0;; esac
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-$here/../build/bench}"
out="${2:-/tmp/slung_work_precision}"
reps="${3:-3}"
exe="$build/bench/work_precision"
[ -x "$exe" ] || { echo "work_precision.sh: $exe not found (build the bench preset: cmake --preset bench && cmake --build --preset bench)" >&2; exit 2; }
mkdir -p "$out"
for t_end in 40 80; do
  "$exe" --t-end "$t_end" --reps "$reps" --csv "$out/t$t_end.csv" | tee "$out/t$t_end.md"
done
"$exe" --stiffness 100 --reps "$reps" --csv "$out/stiff100.csv" | tee "$out/stiff100.md"
python3 "$here/work_precision_plot.py" "$out/work_precision.png" "$out/t40.csv" "$out/t80.csv" "$out/stiff100.csv"
echo "wrote $out/work_precision.png"
