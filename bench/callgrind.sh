#!/usr/bin/env bash
# Instruction counts (valgrind --tool=callgrind; valgrind has no AVX-512, so
# this counts the AVX2 path) of one default run of the
# paper obstacle scenario, split into the stepper's RHS evaluations, the
# observer's diagnostics evaluations, the metrics, and the rest (stepper
# algebra, dense output, driver, UUB). Repeatable whatever else the machine
# does, so before/after comparisons in bench/README.md use these.
#
#   bench/callgrind.sh [BUILD_DIR]   (default build/bench: `cmake --preset bench && cmake --build --preset bench`)
set -euo pipefail
case "${1:-}" in -h|--help) sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; exit 0;; esac
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-$here/../build/bench}"
exe="$build/bench/bench_sim_run"
[ -x "$exe" ] || { echo "callgrind.sh: $exe not found (build the bench preset, or pass a build directory configured with -DSLUNG_BUILD_BENCH=ON)" >&2; exit 2; }
out="$(mktemp /tmp/slung_callgrind.XXXXXX)"
trap 'rm -f "$out"' EXIT
valgrind --tool=callgrind --callgrind-out-file="$out" --toggle-collect='slung::simulate(*' \
  "$exe" --benchmark_filter=BM_OneRunForProfiling >/dev/null 2>&1
ann="$(callgrind_annotate --inclusive=yes --show-percs=no "$out" 2>/dev/null)"
tree="$(callgrind_annotate --tree=caller --inclusive=yes --show-percs=no "$out" 2>/dev/null)"
# Inclusive Ir of the first line naming a function.
ir() { grep -F -m1 "$1" <<< "$ann" | awk '{gsub(",", "", $1); print $1}'; }
# Calls of the function named $1, summed over its callers: in the caller
# tree, "< caller (Nx)" lines precede the callee's "* callee" line.
calls() { awk -v who="$1" '
  / < / { if (match($0, /\([0-9,]+x\)/)) { c = substr($0, RSTART + 1, RLENGTH - 3); gsub(",", "", c); n += c } ; next }
  / \*  / { if (index($0, who)) { print n; exit } ; n = 0 }
  /^ *$/ { n = 0 }' <<< "$tree"; }
total=$(ir 'slung::simulate(slung::Scenario const&')
rhs=$(ir 'slung::ClosedLoop::operator()(')
n_rhs=$(calls 'slung::ClosedLoop::operator()(')
obs=$(ir 'slung::ClosedLoop::evaluate(')
n_obs=$(calls 'slung::ClosedLoop::evaluate(')
# the metrics: at the points (steps' ends, inside steps) and at the samples (MODEL.md §8)
met=$(( $(ir 'slung::MetricAccumulator::observe_point(') + $(ir 'slung::MetricAccumulator::observe_sample(') ))
awk -v T="$total" -v R="$rhs" -v nR="$n_rhs" -v O="$obs" -v nO="$n_obs" -v M="$met" 'BEGIN {
  rest = T - R - O - M;
  printf "simulate():                 %12d Ir\n", T;
  printf "  stepper RHS evaluations:  %12d Ir (%5.1f%%)  %d calls, %.0f Ir each\n", R, 100 * R / T, nR, R / nR;
  printf "  observer evaluate():      %12d Ir (%5.1f%%)  %d calls, %.0f Ir each\n", O, 100 * O / T, nO, O / nO;
  printf "  metrics (points, samples): %11d Ir (%5.1f%%)\n", M, 100 * M / T;
  printf "  stepper algebra + rest:   %12d Ir (%5.1f%%)\n", rest, 100 * rest / T;
  printf "  total / (RHS evals x Ir each) = %.3f\n", T / R;
}'
