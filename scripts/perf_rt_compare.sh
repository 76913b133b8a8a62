#!/usr/bin/env bash
# make rt-compare: RT_PAIRS pairs (default 6) of hexsim rt-check (the target's loop, fw::AcuProgram)
# and cyclictest (Debian rt-tests) running at the same time, both at the same 5000 us interval,
# SCHED_FIFO PRIORITY and mlockall, each pinned to its own CPU. A pair is two halves of SECONDS / 2:
# with two or more CPUs the two swap CPUs at the half, so that each program spends as long on each
# CPU and a pair compares the programs, not the CPUs (the one that takes the interrupts is the worse).
# cyclictest keeps its own phase (its start); the loop's deadlines are on theirs (fw::loopPhaseAtOrAfter,
# 0.5 ms from the kernel's tick). RT_CYCLIC_OFFSET_US=N puts cyclictest's wake-ups at whole seconds + N us
# + k x 5 ms instead (cyclictest --secaligned), e.g. 1500 for a phase as clear of the tick as the loop's.
# Prints each pair's p50 / p99 / p99.9 / max of both over its two halves, the ratio at p99, the load
# average before the pair, the median of the ratios, and a PNG of both latency distributions
# (host-sim/plot_rt_compare.py). Quantiles of both come from their 1 us histograms the same way: the
# upper edge of the bin that holds the quantile.
# RT_CONTROL=1 runs the same pairs with a second cyclictest in the loop's place (same options, the loop's
# CPUs): the spread of the ratio between two identical programs on this machine, the floor under which
# a difference between the loop and cyclictest cannot be told from the machine's own noise.
# Usage: scripts/perf_rt_compare.sh BUILD_DIR SECONDS [PAIRS] [PRIORITY]
#   RT_OUT=DIR (default BUILD_DIR/perf/rt_compare): histograms (pairK_* both halves, halfKa_* / halfKb_*
#   each half), outputs and rt_compare.png.
set -euo pipefail
build=${1:-build}
secs=${2:-30}
pairs=${3:-6}
prio=${4:-80}
out=${RT_OUT:-$build/perf/rt_compare}
half=$(awk -v s="$secs" 'BEGIN { printf "%g", s / 2 }')
loops=$(awk -v s="$secs" 'BEGIN { printf "%d", s / 2 * 200 }')
offset=${RT_CYCLIC_OFFSET_US:-}
control=${RT_CONTROL:-0}
if ! command -v cyclictest >/dev/null; then
  echo "rt-compare: cyclictest not found (Debian rt-tests, mk/perf.deps: make deps)" >&2
  exit 2
fi
[[ "$control" =~ ^[01]$ ]] || { echo "rt-compare: RT_CONTROL is not 0 or 1: '$control'" >&2; exit 2; }
[ "$control" = 1 ] || [ -x "$build/hexsim" ] || { echo "rt-compare: $build/hexsim not built" >&2; exit 2; }
a_name=rt-check; a_note=""
[ "$control" = 1 ] && { a_name="cyclictest A"; a_note=", control run: a second cyclictest (A) in the loop's place"; }
cyclic() {  # cyclictest on CPU $1, its -h histogram on stdout
  cyclictest -m -p "$prio" -i 5000 -t 1 -a "$1" -l "$loops" -h 20000 -q ${offset:+--secaligned=$offset}
}
[[ "$pairs" =~ ^[1-9][0-9]*$ ]] || { echo "rt-compare: PAIRS is not a positive integer: '$pairs'" >&2; exit 2; }
[ "$loops" -ge 200 ] || { echo "rt-compare: SECONDS must be at least 2 (two halves of 1 s): '$secs'" >&2; exit 2; }
[ -z "$offset" ] || [[ "$offset" =~ ^[0-9]+$ && "$offset" -lt 5000 ]] ||
  { echo "rt-compare: RT_CYCLIC_OFFSET_US is not a whole number of us below 5000: '$offset'" >&2; exit 2; }
mkdir -p "$out"
rm -f "$out"/pair*.hist "$out"/half*.hist "$out"/half*.txt "$out"/half*.err "$out"/pair*.txt "$out"/pair*.err "$out"/summary.txt
ncpu=$(nproc)
echo "rt-compare: $pairs pairs of $secs s (two halves of $half s, CPUs swapped), 5000 us interval, SCHED_FIFO $prio, $ncpu CPUs, $(uname -r), cyclictest phase ${offset:+whole s + $offset us}${offset:-its own}$a_note" | tee "$out/summary.txt"
# quantiles FILE: "N P50 P99 P999" of "US COUNT" lines (cyclictest -h or hexsim rt-check --histogram),
# overflows ("overflow N" / "# Histogram Overflows: N") counted in N and above every bin.
quantiles() {
  awk '/^[0-9]+[ \t]+[0-9]+$/ { c = $2 + 0; if (c > 0) { lat[$1 + 0] += c; n += c; if ($1 + 0 > top) top = $1 + 0 } }
    /^overflow / { of += $2 }
    /Histogram Overflows/ { of += $4 }
    END { n += of; p50 = p99 = p999 = -1; acc = 0
      for (v = 0; v <= top; v++) { acc += lat[v]
        if (p50 < 0 && acc >= 0.5 * n) p50 = v + 1
        if (p99 < 0 && acc >= 0.99 * n) p99 = v + 1
        if (p999 < 0 && acc >= 0.999 * n) p999 = v + 1 }
      if (p50 < 0) p50 = "over"; if (p99 < 0) p99 = "over"; if (p999 < 0) p999 = "over"
      printf "%d %s %s %s\n", n, p50, p99, p999 }' "$1"
}
# merge OUT A B: the two halves' "US COUNT" histograms summed, their overflows ("overflow N" /
# "# Histogram Overflows: N") summed as "overflow N", their maxima ("# Max Latencies: N") the larger.
merge() {
  awk '/^[0-9]+[ \t]+[0-9]+$/ { c[$1 + 0] += $2 }
    /^overflow / { of += $2 }
    /Histogram Overflows/ { of += $4 }
    /Max Latencies/ { if ($4 + 0 > mx) mx = $4 + 0 }
    END { for (v in c) if (c[v] > 0) printf "%d %d\n", v, c[v]; printf "overflow %d\n", of; if (mx) printf "# Max Latencies: %d\n", mx }' \
    "$2" "$3" | sort -n >"$1"
}
printf '%-5s %-16s %-9s | %-35s | %-34s | %-9s %s\n' pair load CPUs "$a_name p50 p99 p99.9 max (us)" \
  "cyclictest p50 p99 p99.9 max (us)" "ratio p99" missed | tee -a "$out/summary.txt"
ratios=()
fallback=0
for k in $(seq 1 "$pairs"); do
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  h_max=0; h_missed=0
  for h in a b; do
    # odd pairs start with the loop on the last CPU, even ones on CPU 0; the second half swaps them
    x=$((ncpu - 1)); y=0
    [ $((k % 2)) -eq 0 ] && { x=0; y=$((ncpu - 1)); }
    if [ "$h" = a ]; then lcpu=$x; ccpu=$y; else lcpu=$y; ccpu=$x; fi
    [ "$h" = a ] && cpus="$lcpu/$ccpu"
    f=$out/half$k$h
    cyclic "$ccpu" >"${f}_cyclic.hist" 2>&1 & cpid=$!
    if [ "$control" = 1 ]; then
      a_run=(cyclic "$lcpu"); a_out=${f}_hexacu.hist
    else
      a_run=("$build/hexsim" rt-check "$half" --rt-priority "$prio" --rt-cpu "$lcpu" --histogram "${f}_hexacu.hist")
      a_out=${f}_hexacu.txt
    fi
    if ! "${a_run[@]}" >"$a_out" 2>"${f}_hexacu.err"; then
      echo "rt-compare: pair $k$h: $a_name failed:" >&2; tail -5 "${f}_hexacu.err" >&2
      kill "$cpid" 2>/dev/null || true
      exit 1
    fi
    wait "$cpid" || { echo "rt-compare: pair $k$h: cyclictest failed: $(tail -3 "${f}_cyclic.hist")" >&2; exit 1; }
    [ "$control" = 1 ] && continue  # no rt-check line: A's maximum is in its histogram, no deadlines to miss
    grep -q "SCHED_FIFO $prio not permitted" "${f}_hexacu.err" && fallback=1
    line=$(grep '^rt-check:.*wake-up latency' "${f}_hexacu.txt" || true)
    [ -n "$line" ] || { echo "rt-compare: pair $k$h: no rt-check line" >&2; cat "${f}_hexacu.txt" >&2; exit 1; }
    h_max=$(awk -v a="$h_max" -v b="$(sed -E 's/.* max ([0-9.]+) mean.*/\1/' <<<"$line")" 'BEGIN { print (b + 0 > a + 0) ? b : a }')
    h_missed=$((h_missed + $(sed -E 's/.*missed deadlines ([0-9]+).*/\1/' <<<"$line")))
  done
  merge "$out/pair${k}_hexacu.hist" "$out/half${k}a_hexacu.hist" "$out/half${k}b_hexacu.hist"
  merge "$out/pair${k}_cyclic.hist" "$out/half${k}a_cyclic.hist" "$out/half${k}b_cyclic.hist"
  c_max=$(awk '/Max Latencies/ { print $4 + 0 }' "$out/pair${k}_cyclic.hist")
  [ "$control" = 1 ] && h_max=$(awk '/Max Latencies/ { print $4 + 0 }' "$out/pair${k}_hexacu.hist")
  read -r _ h50 h99 h999 < <(quantiles "$out/pair${k}_hexacu.hist")
  read -r _ c50 c99 c999 < <(quantiles "$out/pair${k}_cyclic.hist")
  ratio=$(awk -v h="$h99" -v c="$c99" 'BEGIN { if (c + 0 > 0 && h != "over") printf "%.2f", h / c; else print "inf" }')
  ratios+=("$ratio")
  printf '%-5s %-16s %-9s | %6s %6s %7s %9s    | %6s %6s %7s %9s   | %-9s %s\n' "$k" "${load// /,}" "$cpus,swap" \
    "$h50" "$h99" "$h999" "$h_max" "$c50" "$c99" "$c999" "$c_max" "$ratio" "$h_missed" | tee -a "$out/summary.txt"
done
median=$(printf '%s\n' "${ratios[@]}" | sort -g | awk '{ v[NR] = $1 } END { if (NR % 2) print v[(NR + 1) / 2]; else printf "%.2f\n", (v[NR / 2] + v[NR / 2 + 1]) / 2 }')
echo "median ratio at p99: $median (goal: every pair <= 1.2, median <= 1.0, on a quiet machine: load average below 0.5)" | tee -a "$out/summary.txt"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$out/summary.txt"
[ "$fallback" = 1 ] && echo "rt-compare: warning: hexsim rt-check ran without SCHED_FIFO (not permitted): not a comparison" | tee -a "$out/summary.txt"
if /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then
  /usr/bin/python3 host-sim/plot_rt_compare.py "$out" "$out/rt_compare.png" ${a_note:+"$a_name"} && echo "rt-compare: plot $out/rt_compare.png"
else
  echo "rt-compare: warning: no matplotlib for /usr/bin/python3 (python3-matplotlib, make deps): no plot" >&2
fi
