#!/usr/bin/env bash
# make icount-report: instructions per tick (fw::Controller::runTick and all it calls, the count of
# valgrind --tool=icount, host-sim/icount/) over every scenario (host-sim/scenarios/*.scn, and the
# default one) and `hexsim faults --seed 1`: p50, p99, p99.9, max, the tick at the max and what it was
# doing, the ticks above BUDGET (default 60 000) with theirs. Files in build/icount/ (NAME.txt: the
# summary and the histogram in 100-instruction bins). Exit 1 when a run fails or, with --assert, when a
# tick is above BUDGET.
# --table prints the table from the files of an earlier run without running anything.
# Usage: scripts/icount_ticks.sh BUILD_DIR [--assert] [--table] [--only NAME...]
set -euo pipefail
build=${1:-build}; shift || true
assert=0; only=(); table=0
while [ $# -gt 0 ]; do
  case "$1" in
    --assert) assert=1 ;;
    --table) table=1 ;;
    --only) shift; only+=("$1") ;;
    *) echo "icount_ticks.sh: unknown argument '$1' (usage: BUILD_DIR [--assert] [--table] [--only NAME])" >&2; exit 2 ;;
  esac
  shift
done
budget=${BUDGET:-60000}
cd "$(dirname "$0")/.."
out=$build/icount
[ -x "$out/icount-amd64-linux" ] || { echo "icount_ticks.sh: $out/icount-amd64-linux missing (make $out/icount-amd64-linux)" >&2; exit 2; }
runs=(default faults)
for sc in host-sim/scenarios/*.scn; do [ "$(basename "$sc")" = default.scn ] || runs+=("$(basename "$sc" .scn)"); done
[ ${#only[@]} -eq 0 ] || runs=("${only[@]}")

one() {  # NAME: runs it under the tool, its summary in $out/NAME.txt
  local name=$1 args=()
  case "$name" in
    default) args=(run) ;;
    faults) args=(faults --seed 1) ;;
    *) [ -f "host-sim/scenarios/$name.scn" ] || { echo "icount_ticks.sh: no scenario host-sim/scenarios/$name.scn" >&2; return 2; }
       args=(run --scenario "host-sim/scenarios/$name.scn")
       case "$name" in track30_wind|wind_stow) args+=(--plant host-sim/plants/amiba.plant --wind 10,60) ;; esac ;;
  esac
  rm -f "$out/$name.txt"
  VALGRIND_LIB=$out HEXSIM_ICOUNT=$out/$name.txt valgrind -q --tool=icount "$build/hexsim" "${args[@]}" \
    > "$out/$name.log" 2>&1 || { echo "icount_ticks.sh: hexsim ${args[*]} failed (exit $?, $out/$name.log)" >&2; return 1; }
  # the same run as natively: its summary and result lines against hexsim's own without the tool
  "$build/hexsim" "${args[@]}" 2>&1 | grep -v -e ' wall: ' -e '^task max execution' > "$out/$name.native" || true
  grep -v -e '^==' -e ' wall: ' -e '^task max execution' "$out/$name.log" | diff -q - "$out/$name.native" >/dev/null ||
    { echo "icount_ticks.sh: hexsim ${args[*]} under the tool differs from its native run ($out/$name.log, $out/$name.native)" >&2; return 1; }
  [ -s "$out/$name.txt" ] || { echo "icount_ticks.sh: no counts from hexsim ${args[*]} ($out/$name.log)" >&2; return 1; }
}
pids=(); fail=0
[ $table -eq 1 ] && runs_to_do=() || runs_to_do=("${runs[@]}")
for r in "${runs_to_do[@]}"; do
  one "$r" & pids+=($!)
  if [ ${#pids[@]} -ge 2 ]; then wait "${pids[0]}" || fail=1; pids=("${pids[@]:1}"); fi
done
for p in "${pids[@]}"; do wait "$p" || fail=1; done
[ $fail -eq 0 ] || exit 1

printf '%-12s %9s %7s %7s %7s %8s %9s %6s %9s  %s\n' run ticks mean p50 p99 p99.9 max ">$budget" "max, no command" "at the max"
worst=0; worst_nocmd=0
for r in "${runs[@]}"; do
  f=$out/$r.txt
  [ -s "$f" ] || { echo "icount_ticks.sh: no $f (run without --table first)" >&2; exit 1; }
  v() { awk -v k="$1" '$1 == k { print $2; exit }' "$f"; }
  above=$(awk '$1 == "above" { print $3; exit }' "$f")
  max=$(v max)
  printf '%-12s %9s %7s %7s %7s %8s %9s %6s %9s  %s\n' "$r" "$(v ticks)" "$(v mean)" "$(v p50)" "$(v p99)" "$(v p99.9)" "$max" "$above" "$(v max_nocmd)" \
    "$(sed -n 's/^max_at //p' "$f")"
  [ "$max" -le "$worst" ] || worst=$max
  [ "$(v max_nocmd)" -le "$worst_nocmd" ] || worst_nocmd=$(v max_nocmd)
done
echo "max over all runs: $worst instructions a tick (budget $budget); over the ticks that took no command: $worst_nocmd"
for r in "${runs[@]}"; do
  n=$(grep -c '^over ' "$out/$r.txt" || true)
  [ "$n" -eq 0 ] || { echo "$r: ticks above $budget (first $n):"; sed -n 's/^over /  /p' "$out/$r.txt" | head -20; }
done
if [ $assert -eq 1 ] && [ "$worst" -gt "$budget" ]; then
  echo "icount_ticks.sh: a tick ran $worst instructions, above the budget of $budget" >&2; exit 1
fi
