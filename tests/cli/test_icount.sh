#!/usr/bin/env bash
# The per-tick instruction count (issue 25, docs/scheduler.md "Background work", docs/modes.md
# "Planning over ticks"): hexsim's default scenario, limits (Star-track with its time-to-limit
# searches), track30, track30_clockstep (UTC steps of +-1 s and +-1 h caught up while tracking, the
# apparent place's restarts as background jobs) and the fault campaign (`hexsim faults --seed 1`: the flood of 16 Presets among
# its rows) under valgrind --tool=icount (host-sim/icount/, mk/icount.mk; valgrind from mk/perf.deps).
# Every tick, the ones that take a command included, stays within 60 000 instructions (the 1 Hz
# astrometry is background work, the time-to-limit search is spread, commands are planned over
# ticks); the counts are plausible and the same run as natively; HEXSIM_ICOUNT without the tool is
# refused.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
sim="$build/hexsim"
budget=60000

make --no-print-directory -s BUILD="$build" "$build/icount/icount-amd64-linux" >/dev/null 2>&1 && ok ||
  bad "icount: cannot build $build/icount/icount-amd64-linux (make $build/icount/icount-amd64-linux)"
out=$(bash scripts/icount_ticks.sh "$build" --only default --only limits --only track30 --only track30_clockstep --only faults 2>&1); rc=$?
[ "$rc" -eq 0 ] && ok || bad "icount: scripts/icount_ticks.sh exit $rc: $out"
# The run's ticks: 645.2 s (default), 766.7 s (limits), 2 227.5 s (track30) and 1 133.3 s
# (track30_clockstep) simulated at 200 a second (hexsim run's summary); the campaign's 76 rows, 864 731 ticks.
for run in default:129036 limits:153331 track30:445497 track30_clockstep:226656 faults:864731; do
  name=${run%%:*} want=${run##*:}
  f=$build/icount/$name.txt
  val() { awk -v k="$1" '$1 == k { print $2; exit }' "$f" 2>/dev/null; }
  ticks=$(val ticks); p50=$(val p50); nocmd=$(val max_nocmd); max=$(val max)
  [ "${ticks:-0}" -eq "$want" ] && ok || bad "icount: $name: ${ticks:-no} ticks counted, want $want"
  [ "${p50:-0}" -ge 5000 ] && [ "${p50:-0}" -le "$budget" ] && ok || bad "icount: $name: p50 $p50 instructions a tick is implausible"
  [ -n "$nocmd" ] && [ "$nocmd" -le "$budget" ] && ok ||
    bad "icount: $name: a tick without a command ran ${nocmd:-?} instructions, above $budget: $(grep '^max_nocmd' "$f")"
  [ -n "$max" ] && [ "$max" -le "$budget" ] && ok ||
    bad "icount: $name: a tick ran ${max:-?} instructions, above $budget: $(grep '^max_at' "$f"); $(grep -m3 '^over' "$f" | tr '\n' ';')"
  n=$(grep '^over ' "$f" | grep -c ' 0 command(s) taken$' || true)
  [ "$n" -eq 0 ] && ok || bad "icount: $name: $n ticks above $budget took no command: $(grep '^over ' "$f" | grep ' 0 command(s) taken$' | head -3)"
done
out=$(HEXSIM_ICOUNT=/dev/null "$sim" run 2>&1); rc=$?
[ "$rc" -eq 2 ] && grep -q "not running under valgrind --tool=icount" <<<"$out" && ok ||
  bad "icount: HEXSIM_ICOUNT without the tool: exit $rc, $out"
finish icount
