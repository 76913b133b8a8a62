#!/usr/bin/env bash
# make ticks-report: the full tick's execution time (hexsim ticks: p50/p99/p99.9/max over HOURS simulated
# hours, replayed REPEAT times (TICKS_REPEAT, default 3) for each tick's minimum) for the default scenario
# and track30, and its instruction count per tick under valgrind --tool=callgrind (only
# fw::Controller::runTick and what it calls; CG_HOURS simulated hours).
# Usage: scripts/perf_ticks.sh BUILD_DIR HOURS
set -euo pipefail
build=${1:-build}
hours=${2:-1}
cg_hours=${CG_HOURS:-0.05}
repeat=${TICKS_REPEAT:-3}
cd "$(dirname "$0")/.."
mkdir -p build/perf
echo "ticks-report: $(date -u +%FT%TZ), $(nproc) CPUs, load average $(cut -d' ' -f1-3 /proc/loadavg)"
for sc in default host-sim/scenarios/track30.scn; do
  args=(); [ "$sc" = default ] || args=(--scenario "$sc")
  "$build/hexsim" ticks "${args[@]}" --hours "$hours" --repeat "$repeat"
  if command -v valgrind >/dev/null; then
    out="build/perf/callgrind.$(basename "$sc" .scn).out"
    valgrind --tool=callgrind --callgrind-out-file="$out" --toggle-collect='fw::Controller::runTick*' \
      "$build/hexsim" ticks "${args[@]}" --hours "$cg_hours" > "build/perf/callgrind.$(basename "$sc" .scn).txt" 2>/dev/null
    total=$(awk '/^(summary|totals):/ { print $2; exit }' "$out")
    ticks=$(awk -v h="$cg_hours" 'BEGIN { printf "%d", h * 3600 * 200 + 0.5 }')
    echo "callgrind: $(basename "$sc" .scn) over $cg_hours h ($ticks ticks): $total instructions in fw::Controller::runTick, $(awk -v t="$total" -v n="$ticks" 'BEGIN { printf "%.0f", t / n }') per tick"
  else
    echo "callgrind: valgrind not installed (mk/perf.deps: make deps)"
  fi
  echo
done
