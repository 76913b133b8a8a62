#!/usr/bin/env bash
# hexsim faults (the fault-injection campaign) and a one-simulated-hour soak (issue 8, docs/faults.md).
# The campaign exits 1 while any row fails or cannot be injected: this script checks every injectable
# row of the classes that must pass, and that the table names the NOT INJECTABLE ones with a reason.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
sim="$build/hexsim"

out=$("$sim" faults --seed 1 2>&1); rc=$?
echo "$out" | grep -q "^fault .*detect_ms" && ok || bad "faults: no table header"
if echo "$out" | grep -q " 0 not passed$"; then want_rc=0; else want_rc=1; fi
[ "$rc" -eq "$want_rc" ] && ok || bad "faults: exit $rc, the table's last line wants $want_rc"
# Every class below must pass at every moment (3 moments each).
for cls in "drive fault" "main encoder jump" "main encoder noise" "main encoder stuck" "aux encoder drifts" \
           "limit switch opens" "ambient sensor open" "jack temperature sensor open" "wind gust" "command flood" \
           "power-up, aux 2" "heartbeat stop: I/O node"; do
  n=$(echo "$out" | grep -F "$cls" | grep -c " PASS: ")
  want=3; [ "$cls" = "power-up, aux 2" ] && want=1
  [ "$n" -eq "$want" ] && ok || bad "faults: '$cls' passes $n of $want rows: $(echo "$out" | grep -F "$cls" | grep -v ' PASS: ' | head -2)"
done
# Rows that cannot be injected say so with a reason and are not counted as passed.
for cls in "CAN frame loss" "CAN bus-off" "servo overruns"; do
  echo "$out" | grep -F "$cls" | grep -q "NOT INJECTABLE: ." && ok || bad "faults: '$cls' not reported NOT INJECTABLE"
done
# Zero excursion beyond a hard limit on every injectable row (leg tolerance 0.5 mm, angles 0.01 arcsec).
bad_exc=$(echo "$out" | awk '/ (PASS|FAIL): / { for (i = 1; i <= NF; i++) if ($i ~ /^(PASS|FAIL):$/) { e = $(i-4); a = $(i-3); if (e + 0 > 0.5 || a + 0 > 0.01) print } }')
[ -z "$bad_exc" ] && ok || bad "faults: hard limit crossed: $bad_exc"
# Deterministic for a seed.
out2=$("$sim" faults --seed 1 2>&1)
[ "$out" = "$out2" ] && ok || bad "faults: two runs with --seed 1 differ"
expect_bad_input "faults --seed x" "$sim" faults --seed x
expect_bad_input "faults --bogus" "$sim" faults --bogus

# One simulated hour of soak (about 5 s wall on this machine).
t0=$(date +%s.%N)
sout=$("$sim" soak --hours 1 --seed 3 2>&1); src=$?
t1=$(date +%s.%N)
[ "$src" -eq 0 ] && ok || bad "soak: exit $src: $sout"
echo "$sout" | grep -q "^violations: 0$" && ok || bad "soak: violations: $(echo "$sout" | grep -A5 violations)"
echo "$sout" | grep -q "^soak: 1.000 simulated h (720000 ticks)" && ok || bad "soak: did not run one hour: $sout"
nf=$(echo "$sout" | sed -n 's/^faults injected: \([0-9]*\).*/\1/p')
nc=$(echo "$sout" | sed -n 's/^commands: \([0-9]*\) .*/\1/p')
[ "${nf:-0}" -gt 10 ] && [ "${nc:-0}" -gt 100 ] && ok || bad "soak: too little exercised (faults ${nf:-?}, commands ${nc:-?})"
echo "$sout" | grep -q "^heap calls inside ticks: 0" && ok || bad "soak: heap calls inside ticks"
echo "soak 1 h: $(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }') s wall"
expect_bad_input "soak --hours -1" "$sim" soak --hours -1
expect_bad_input "soak --hours" "$sim" soak --hours
expect_bad_input "soak --seed -3" "$sim" soak --hours 1 --seed -3
finish test_faults
