#!/usr/bin/env bash
# make rt-compare: hexsim rt-check SECONDS (the target's loop, fw::AcuProgram) and cyclictest (Debian rt-tests) at the same 5 ms interval,
# SCHED_FIFO 80 and mlockall, running at the same time on the same machine (one core each on a 2-core
# machine; cyclictest also holds /dev/cpu_dma_latency at 0 for both). Prints both and their ratio.
# Usage: scripts/perf_rt_compare.sh BUILD_DIR SECONDS   (RT_SERIAL=1: one after the other instead)
set -euo pipefail
build=${1:-build}
secs=${2:-30}
loops=$(awk -v s="$secs" 'BEGIN { printf "%d", s * 200 }')
if ! command -v cyclictest >/dev/null; then
  echo "rt-compare: cyclictest not found (Debian rt-tests, mk/perf.deps: make deps)" >&2
  exit 2
fi
[ -x "$build/hexsim" ] || { echo "rt-compare: $build/hexsim not built" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "rt-compare: $secs s each, 5000 us interval, $(nproc) CPUs, load average $(cut -d' ' -f1-3 /proc/loadavg), $(uname -r)"
run_cyclic() { cyclictest -m -p 80 -i 5000 -t 1 -l "$loops" -h 20000 -q > "$tmp/cyclic.txt" 2>&1; }
run_hexacu() { "$build/hexsim" rt-check "$secs" > "$tmp/hexacu.txt" 2> "$tmp/hexacu.err"; }
if [ "${RT_SERIAL:-0}" = 1 ]; then
  run_hexacu; run_cyclic
else
  run_cyclic & cpid=$!
  run_hexacu || { echo "rt-compare: hexsim rt-check failed:" >&2; tail -5 "$tmp/hexacu.err" >&2; kill "$cpid" 2>/dev/null; exit 1; }
  wait "$cpid"
fi
# cyclictest histogram: "LATENCY_US COUNT" rows (1 us bins), overflows beyond 20000 us.
read -r c_n c_p50 c_p99 c_p999 c_max c_mean < <(awk '
  /^[0-9]+ [0-9]+$/ { v = $1 + 0; c = $2 + 0; if (c > 0) { lat[v] += c; n += c; sum += v * c; if (v > mx) mx = v } }
  /Histogram Overflows/ { of = $4 + 0 }
  /Max Latencies/ { m = $4 + 0; if (m > mx) mx = m }
  END {
    n += of; p50 = p99 = p999 = -1; acc = 0
    for (v = 0; v <= 20000; v++) { acc += lat[v]
      if (p50 < 0 && acc >= 0.5 * n) p50 = v
      if (p99 < 0 && acc >= 0.99 * n) p99 = v
      if (p999 < 0 && acc >= 0.999 * n) p999 = v }
    if (p99 < 0) p99 = mx; if (p999 < 0) p999 = mx
    printf "%d %d %d %d %d %.1f\n", n, p50, p99, p999, mx, n ? sum / n : 0 }' "$tmp/cyclic.txt")
line=$(grep '^rt-check:' "$tmp/hexacu.txt" || true)
[ -n "$line" ] || { echo "rt-compare: no rt-check line from hexsim rt-check" >&2; cat "$tmp/hexacu.txt" >&2; exit 1; }
h_p50=$(sed -E 's/.* p50 ([0-9.]+) .*/\1/' <<<"$line")
h_p99=$(sed -E 's/.* p99 ([0-9.]+) .*/\1/' <<<"$line")
h_p999=$(sed -E 's/.* p99\.9 ([0-9.]+) .*/\1/' <<<"$line")
h_max=$(sed -E 's/.* max ([0-9.]+) mean.*/\1/' <<<"$line")
h_missed=$(sed -E 's/.*missed deadlines ([0-9]+).*/\1/' <<<"$line")
grep -q "SCHED_FIFO not permitted" "$tmp/hexacu.err" && echo "rt-compare: warning: hexacu ran without SCHED_FIFO"
printf '%-34s %10s %10s %10s %10s %8s\n' "wake-up latency (us)" p50 p99 p99.9 max samples
printf '%-34s %10s %10s %10s %10s %8s\n' "hexsim rt-check (full loop)" "$h_p50" "$h_p99" "$h_p999" "$h_max" \
  "$(sed -E 's/.* s, ([0-9]+) cycles.*/\1/' <<<"$line")"
printf '%-34s %10s %10s %10s %10s %8s\n' "cyclictest -i 5000 -p 80 -m" "$c_p50" "$c_p99" "$c_p999" "$c_max" "$c_n"
ratio=$(awk -v h="$h_p99" -v c="$c_p99" 'BEGIN { if (c > 0) printf "%.2f", h / c; else print "inf" }')
echo "ratio hexacu / cyclictest at p99: $ratio (goal <= 1.2); hexacu missed deadlines: $h_missed"
echo "$line"
