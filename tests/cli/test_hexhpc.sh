#!/usr/bin/env bash
# build/hexhpc, the independent safety level's program (docs/safety.md, "Two levels"): it links no
# simulation and none of the ACU's controller, supervisor or CANopen code (nm), its bad input is one line,
# and its core runs a moving mount with the allocation trap armed, clear throughout (--bench).
# Arg: build dir.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
hpc="$build/hexhpc"

[ -x "$hpc" ] && ok || bad "no $hpc"
n=$(nm -C "$build/hexacu" | grep -cE ' (sim|hostsim)::')
[ "$n" -eq 0 ] && ok || bad "hexacu links $n simulation symbols"
n=$(nm -C "$hpc" | grep -cE ' (sim|hostsim)::')
[ "$n" -eq 0 ] && ok || bad "hexhpc links $n simulation symbols"
acu=$(nm -C "$hpc" | grep -E ' fw::(Controller|Servo|Acu|ModeManager|canopen::)| safety::(Supervisor|SafetyMonitor)' | head -3)
[ -z "$acu" ] && ok || bad "hexhpc links ACU code: $acu"
n=$(nm -C "$hpc" | grep -c ' safety::Hpc::cycle')
[ "$n" -ge 1 ] && ok || bad "hexhpc has no safety::Hpc::cycle"

out=$("$hpc" --help 2>&1); rc=$?
[ "$rc" -eq 0 ] && grep -q "^usage: hexhpc --bus" <<<"$out" && ok || bad "--help: exit $rc: $out"
expect_bad_input "unknown option" "unknown option '--bogus'" "$hpc" --bogus 1
expect_bad_input "no --bus" "--bus CAN0,CAN1 is required" "$hpc"
expect_bad_input "one interface" "--bus needs two interfaces" "$hpc" --bus vcan0
expect_bad_input "bench count" "--bench needs a cycle count 1..200000, got 'x'" "$hpc" --bench x
expect_bad_input "duration" "--duration is not a positive number: '-1'" "$hpc" --bus a,b --duration -1
expect_bad_input "no such interface" "nosuchcan0" "$hpc" --bus nosuchcan0,nosuchcan1

# The core on a mount slewing 40..80 deg at 0.5 deg/s: clear every cycle, no heap (the trap aborts).
out=$("$hpc" --bench 4000 2>&1); rc=$?
[ "$rc" -eq 0 ] && grep -q "^hexhpc bench: 4000 cycles, 4000 clear; cycle ns: median [0-9]*" <<<"$out" && ok \
  || bad "bench: exit $rc: $out"
finish hexhpc
