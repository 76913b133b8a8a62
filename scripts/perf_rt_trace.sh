#!/usr/bin/env bash
# make rt-trace: where late wake-ups come from. Records the kernel's timer and scheduler events of every
# CPU (perf record -a: timer:hrtimer_start, timer:hrtimer_expire_entry, sched:sched_wakeup,
# sched:sched_switch) during one pair of scripts/perf_rt_compare.sh (hexsim rt-check SECONDS on the last
# CPU and cyclictest on CPU 0, same 5 ms interval and SCHED_FIFO priority), then splits every wake-up
# of both into timer (the interrupt late) + wakeup (the handler) + run (another task ran first), and
# names what ran before the latest ones, and compares the wake-ups whose deadline met the kernel's tick
# with the others (scripts/perf_rt_trace.py). RT_PHASE_US=N: the loop's deadlines at k x 5 ms + N us
# (hexsim rt-check --phase-us; default 500, clear of the tick). Needs root and perf (linux-perf).
# Usage: scripts/perf_rt_trace.sh BUILD_DIR SECONDS [PRIORITY] [LOOP_CPU]   (cyclictest on another CPU)
set -euo pipefail
build=${1:-build}
secs=${2:-10}
prio=${3:-80}
command -v perf >/dev/null || { echo "rt-trace: perf not found (Debian linux-perf)" >&2; exit 2; }
command -v cyclictest >/dev/null || { echo "rt-trace: cyclictest not found (rt-tests, make deps)" >&2; exit 2; }
[ -x "$build/hexsim" ] || { echo "rt-trace: $build/hexsim not built" >&2; exit 2; }
out=$build/perf/rt_trace
mkdir -p "$out"
ncpu=$(nproc)
lcpu=${4:-$((ncpu - 1))}; ccpu=0
[ "$ncpu" -ge 2 ] && [ "$lcpu" = 0 ] && ccpu=$((ncpu - 1))
loops=$(awk -v s="$secs" 'BEGIN { printf "%d", s * 200 }')
echo "rt-trace: $secs s, SCHED_FIFO $prio, loop on CPU $lcpu (deadlines at k x 5 ms + ${RT_PHASE_US:-500} us), cyclictest on CPU $ccpu, load average $(cut -d' ' -f1-3 /proc/loadavg), $(uname -r)"
cat >"$out/pair.sh" <<PAIR
cyclictest -m -p $prio -i 5000 -t 1 -a $ccpu -l $loops -q >"$out/cyclic.txt" 2>&1 & c=\$!
"$build/hexsim" rt-check $secs --rt-priority $prio --rt-cpu $lcpu ${RT_PHASE_US:+--phase-us $RT_PHASE_US} >"$out/hexacu.txt" 2>&1
wait \$c
PAIR
perf record -q -a -o "$out/perf.data" -e timer:hrtimer_start,timer:hrtimer_expire_entry,sched:sched_wakeup,sched:sched_switch \
  -- bash "$out/pair.sh"
grep '^rt-check:.*wake-up' "$out/hexacu.txt" || true
perf script -i "$out/perf.data" 2>/dev/null | /usr/bin/python3 scripts/perf_rt_trace.py hexsim cyclictest
