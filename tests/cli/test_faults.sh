#!/usr/bin/env bash
# hexsim faults (the fault-injection campaign) and a one-simulated-hour soak (issue 8, docs/faults.md).
# The campaign exits 1 when any row fails or cannot be injected; every row must pass (exit 0).
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
sim="$build/hexsim"

out=$("$sim" faults --seed 1 2>&1); rc=$?
echo "$out" | grep -q "^fault .*detect_ms" && ok || bad "faults: no table header"
[ "$rc" -eq 0 ] && ok || bad "faults: exit $rc: $(echo "$out" | grep -v ' PASS: ' | head -8)"
echo "$out" | grep -q "^[0-9]* rows, 0 not passed$" && ok || bad "faults: not every row passed: $(echo "$out" | tail -1)"
! echo "$out" | grep -q "NOT INJECTABLE" && ok || bad "faults: NOT INJECTABLE rows: $(echo "$out" | grep 'NOT INJECTABLE')"
# Every class below must pass at every moment (3 moments each).
for cls in "drive fault" "main encoder jump" "main encoder noise" "main encoder stuck" "aux encoder drifts" \
           "limit switch opens" "ambient sensor open" "jack temperature sensor open" "wind gust" "command flood" \
           "power-up, aux 2" "heartbeat stop: I/O node" "heartbeat stop: aux encoder" "heartbeat stop: drive" \
           "servo overruns" "CAN frame loss 0.1 %" "CAN frame loss 10 %" "CAN bus-off can0" "CAN bus-off can1"; do
  n=$(echo "$out" | grep -F "$cls" | grep -c " PASS: ")
  want=3; [ "$cls" = "power-up, aux 2" ] && want=1
  [ "$n" -eq "$want" ] && ok || bad "faults: '$cls' passes $n of $want rows: $(echo "$out" | grep -F "$cls" | grep -v ' PASS: ' | head -2)"
done
# The ACU itself failing (docs/faults.md, "ACU rows"): every class at every moment, detected by the HPC
# (first cause "HPC ...") except the HPC's own failure, which the ACU detects (Hpc).
for cls in "ACU frozen (SIGSTOP)" "ACU killed (SIGKILL)" "ACU heartbeat on, SYNC/PDOs stop" "ACU side: HPC killed" \
           "ACU runaway: jack 2 full speed out" "ACU runaway: wrong sign, every jack"; do
  n=$(echo "$out" | grep -F "$cls" | grep -c " PASS: ")
  [ "$n" -eq 3 ] && ok || bad "faults: '$cls' passes $n of 3 rows: $(echo "$out" | grep -F "$cls" | grep -v ' PASS: ' | head -2)"
done
n=$(echo "$out" | grep "^ACU " | grep -v "HPC killed" | grep -c " HPC [A-Za-z]* ")
[ "$n" -eq 15 ] && ok || bad "faults: $n of 15 ACU rows name an HPC cause: $(echo "$out" | grep '^ACU ' | head -3)"
[ "$(echo "$out" | grep -F "ACU side: HPC killed" | grep -c " Hpc ")" -eq 3 ] && ok || bad "faults: the HPC's failure is not the ACU's Hpc at every moment"
# The rows' first causes name the fault.
[ "$(echo "$out" | grep -F "servo overruns" | grep -c " Watchdog ")" -eq 3 ] && ok || bad "faults: servo overruns not Watchdog at every moment"
n=$(echo "$out" | grep -F "CAN frame loss 0.1 %" | grep -c " none .* frame deliveries lost")
[ "$n" -eq 3 ] && ok || bad "faults: 0.1 % loss rows did not lose frames without a latch: $(echo "$out" | grep -F 'CAN frame loss 0.1')"
# Zero excursion beyond a hard limit on every injectable row (leg tolerance 0.5 mm, angles 0.01 arcsec).
bad_exc=$(echo "$out" | awk '/ (PASS|FAIL): / { for (i = 1; i <= NF; i++) if ($i ~ /^(PASS|FAIL):$/) { e = $(i-4); a = $(i-3); if (e + 0 > 0.5 || a + 0 > 0.01) print } }')
[ -z "$bad_exc" ] && ok || bad "faults: hard limit crossed: $bad_exc"
# Deterministic for a seed.
out2=$("$sim" faults --seed 1 2>&1)
[ "$out" = "$out2" ] && ok || bad "faults: two runs with --seed 1 differ"
expect_bad_input "faults --seed x" "--seed needs a non-negative integer, got 'x'" "$sim" faults --seed x
expect_bad_input "faults --bogus" "unknown option '--bogus'" "$sim" faults --bogus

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
expect_bad_input "soak --hours -1" "--hours must be a number in (0, 1000], got '-1'" "$sim" soak --hours -1
expect_bad_input "soak --hours" "--hours needs a value" "$sim" soak --hours
expect_bad_input "soak --seed -3" "--seed needs a non-negative integer, got '-3'" "$sim" soak --hours 1 --seed -3
finish test_faults
