#!/usr/bin/env bash
# End-to-end: hexsim serve (the simulated mount, TCS interface) and indiserver running build/indi_hexapod,
# inside a loopback-only network namespace (indiserver binds every interface); Debian's indi_setprop,
# indi_getprop and indi_eval connect, slew to a star (EQUATORIAL_EOD_COORD), wait for Ok, check the
# position to 1 arcsec, abort a slew, park, and read a fault the simulator raises. Bounded: < 120 s.
# Skipped (", 1 skipped") only where indi-bin is not installed or no namespace can be made.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
cli_skip=0
skip() { cli_skip=$((cli_skip+1)); echo "SKIP: $*"; }
summary() { echo "indi: $cli_pass passed, $cli_fail failed, $cli_skip skipped"; [ "$cli_fail" -eq 0 ]; }
D=Hexapod

if [ -z "${TCS_IN_NETNS:-}" ]; then
  for t in indiserver indi_setprop indi_getprop indi_eval ip; do
    command -v "$t" >/dev/null 2>&1 || { skip "$t not installed (Debian indi-bin / iproute2)"; summary; exit; }
  done
  [ -x "$build/hexsim" ] && [ -x "$build/indi_hexapod" ] || { bad "$build/hexsim or $build/indi_hexapod not built"; summary; exit; }
  ns="hexapod_indi_$$"
  if ! ip netns add "$ns" 2>/dev/null; then skip "cannot create a network namespace (not root?)"; summary; exit; fi
  ip netns exec "$ns" ip link set lo up
  out=$(TCS_IN_NETNS=1 timeout -k 2 120 ip netns exec "$ns" bash "$0" "$build" 2>&1); rc=$?
  ip netns del "$ns"
  printf '%s\n' "$out" | grep -v -E '^indi: [0-9]+ passed'
  line=$(printf '%s\n' "$out" | grep -E '^indi: [0-9]+ passed' | tail -n 1)
  if [ -z "$line" ]; then bad "the namespace run ended without a summary (exit $rc; timeout is 124)"; summary; exit; fi
  echo "$line"
  [ "$rc" -eq 0 ]
  exit
fi

# ---- inside the namespace -------------------------------------------------------------------------
tmp=$(mktemp -d)
cleanup() { kill "$srv_pid" "$indi_pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"; }
"$build/hexsim" serve --listen 127.0.0.1:7700 --start neutral --duration 110 >"$tmp/serve.log" 2>&1 &
srv_pid=$!
indiserver -p 7624 "$build/indi_hexapod" >"$tmp/indi.log" 2>&1 &
indi_pid=$!
trap cleanup EXIT
PY=/usr/bin/python3
get() { indi_getprop -1 -t 3 "$D.$1" 2>/dev/null; }
# wait_for EXPR SECONDS: indi_eval -w until the expression holds
wait_for() { timeout "$2" indi_eval -t "$2" -w "$1" >/dev/null 2>&1; }

for i in $(seq 50); do get CONNECTION.CONNECT >/dev/null && break; sleep 0.1; done
indi_setprop -t 3 "$D.DEVICE_ADDRESS.ADDRESS;PORT=127.0.0.1;7700"
indi_setprop -t 3 "$D.CONNECTION.CONNECT=On"
if wait_for "\"$D.CONNECTION.CONNECT\"==1 && \"$D.EQUATORIAL_EOD_COORD._STATE\"<3" 10; then ok; else bad "connect"; fi
sleep 0.5

# A star 0.15 h east of the meridian, 2 deg north of the zenith (about 4 deg from the neutral pose).
ra0=$(get EQUATORIAL_EOD_COORD.RA); dec0=$(get EQUATORIAL_EOD_COORD.DEC)
read -r ra dec < <($PY -c "import sys; ra=float('$ra0'); print('%.7f %.6f' % ((ra+0.15)%24, float('$dec0')+2.0))")
indi_setprop -t 3 "$D.ON_COORD_SET.TRACK=On"
indi_setprop -t 3 "$D.EQUATORIAL_EOD_COORD.RA;DEC=$ra;$dec"
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==2" 5; then ok; else bad "slew: EQUATORIAL_EOD_COORD not Busy"; fi
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==1" 20; then ok; else bad "slew: EQUATORIAL_EOD_COORD not Ok (on source to 1 arcsec) within 20 s"; fi
# The position is read while the state is Ok, until it is within 1 arcsec (deadline 20 s): when the
# loaded host holds hexsim serve off its core, serve re-anchors its UTC (a stalled controller finds the
# sky moved on) and the mount is behind the target until it catches up; a read in that moment is not
# on source, and the state says so only on the next record.
end=$((SECONDS + 20)); sep=999
while [ "$SECONDS" -lt "$end" ]; do
  wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==1" 5 || continue
  rra=$(get EQUATORIAL_EOD_COORD.RA); rdec=$(get EQUATORIAL_EOD_COORD.DEC)
  sep=$($PY -c "
import math
ra,dec,a,d=(float(v) for v in '$ra $dec $rra $rdec'.split())
print('%.3f' % math.hypot((a-ra)*15*3600*math.cos(math.radians(dec)), (d-dec)*3600))")
  $PY -c "import sys; sys.exit(0 if float('$sep') <= 1.0 else 1)" && break
  echo "slew: a read at $sep arcsec (Ok state, a host stall?), reading again"
  sleep 0.5
done
if $PY -c "import sys; sys.exit(0 if float('$sep') <= 1.0 else 1)"; then ok; else bad "position $rra $rdec is $sep arcsec from $ra $dec"; fi
echo "slew: reported position $sep arcsec from the target"

# Abort a slew: a second target 3 deg away, STOP after 1 s: the slew ends short of it, not Busy.
read -r ra2 dec2 < <($PY -c "print('%.7f %.6f' % (($ra-0.2)%24, $dec-1.0))")
indi_setprop -t 3 "$D.EQUATORIAL_EOD_COORD.RA;DEC=$ra2;$dec2"
sleep 1
indi_setprop -t 3 "$D.TELESCOPE_ABORT_MOTION.ABORT=On"
if wait_for "\"$D.TELESCOPE_ABORT_MOTION._STATE\"==1" 5; then ok; else bad "abort: TELESCOPE_ABORT_MOTION not Ok"; fi
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"!=2" 5; then ok; else bad "abort: still Busy"; fi
sleep 2
m=$(indi_getprop -1 -t 3 "$D.HEXAPOD_STATUS.MODE" 2>/dev/null)
[ "$m" = "hold" ] && ok || bad "abort: ACU mode '$m', wanted hold"

# Park = stow: Busy and the ACU in stow mode (the whole descent takes minutes; not waited for).
indi_setprop -t 3 "$D.TELESCOPE_PARK.PARK=On"
if wait_for "\"$D.TELESCOPE_PARK._STATE\"==2" 5; then ok; else bad "park: TELESCOPE_PARK not Busy"; fi
sleep 0.5
m=$(indi_getprop -1 -t 3 "$D.HEXAPOD_STATUS.MODE" 2>/dev/null)
[ "$m" = "stow" ] && ok || bad "park: ACU mode '$m', wanted stow"

# A fault raised by the simulator (drive 3 reports 0x2310): the driver shows it, Alert.
{ exec 3<>/dev/tcp/127.0.0.1/7700 && printf 'SIM FAULT 3 0x2310\nQUIT\n' >&3 && timeout 3 cat <&3; exec 3<&-; } >"$tmp/nc.out" 2>&1
grep -q '^OK SIM FAULT 3' "$tmp/nc.out" && ok || bad "SIM FAULT reply: $(cat "$tmp/nc.out")"
if wait_for "\"$D.HEXAPOD_STATUS._STATE\"==3" 5; then ok; else bad "fault: HEXAPOD_STATUS not Alert"; fi
f=$(indi_getprop -1 -t 3 "$D.HEXAPOD_STATUS.FAULTS" 2>/dev/null)
[ -n "$f" ] && [ "$f" != "none" ] && ok || bad "fault: HEXAPOD_STATUS.FAULTS '$f'"
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==3" 5; then ok; else bad "fault: EQUATORIAL_EOD_COORD not Alert"; fi

if [ "$cli_fail" -gt 0 ]; then echo "--- hexsim serve:"; cat "$tmp/serve.log"; echo "--- indiserver:"; tail -n 30 "$tmp/indi.log"; fi
summary
