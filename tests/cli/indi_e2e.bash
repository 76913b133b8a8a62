#!/usr/bin/env bash
# End-to-end: hexsim serve (the simulated mount, TCS interface) and indiserver running build/indi_hexapod,
# inside a loopback-only network namespace (indiserver binds every interface); Debian's indi_setprop,
# indi_getprop and indi_eval connect. Every state the driver shows is checked against the ACU's own
# reply (a second TCS client: STATUS, INFO): site, UTC, corrections (docs/examples/sets/example.corr
# loaded by CORR LOAD: every switch on, then switched by another client and by the driver), goto (Slewing, then Tracking on
# source, position to 1 arcsec), a second goto (Slewing again), an out-of-range HORIZONTAL_COORD (the
# ACU's mode unchanged), a client's site (the ACU's kept, not saved), SYNC, a guide pulse, manual
# motion, abort, Tracking ON after the abort, a fault and its RESET, park (Parked only once stowed) and
# unpark (Busy while the ACU goes to neutral), the ACU killed (the link shown lost within 2 s) and
# restarted stowed (reconnected, Parked). HOME and the INDI config are temporary: ~/.indi is never read.
# Skipped (", 1 skipped") only where indi-bin is not installed or no namespace can be made.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
cli_skip=0
skip() { cli_skip=$((cli_skip+1)); echo "SKIP: $*"; }
summary() { echo "indi: $cli_pass passed, $cli_fail failed, $cli_skip skipped"; [ "$cli_fail" -eq 0 ]; }
D=Hexapod

if [ -z "${TCS_IN_NETNS:-}" ]; then
  for t in indiserver indi_setprop indi_getprop indi_eval ip python3; do
    command -v "$t" >/dev/null 2>&1 || { skip "$t not installed (Debian indi-bin / iproute2)"; summary; exit; }
  done
  [ -x "$build/hexsim" ] && [ -x "$build/indi_hexapod" ] || { bad "$build/hexsim or $build/indi_hexapod not built"; summary; exit; }
  netns_rerun indi TCS_IN_NETNS 170 "$0" "$build"
  exit
fi

# ---- inside the namespace -------------------------------------------------------------------------
tmp=$(mktemp -d)
export HOME="$tmp/home" INDICONFIG="$tmp/home/.indi/Hexapod_config.xml"
mkdir -p "$HOME/.indi"
srv_pid=; indi_pid=
rec_pid=
cleanup() { kill $srv_pid $indi_pid $rec_pid 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
start_acu() {  # start_acu stow|neutral
  "$build/hexsim" serve --listen 127.0.0.1:7700 --set-dir "$sets" --start "$1" --duration 160 >>"$tmp/serve.log" 2>&1 &
  srv_pid=$!
  for i in $(seq 50); do acu PING >/dev/null 2>&1 && return 0; sleep 0.1; done
  return 1
}
sets=$(cd "$(dirname "$0")/../../docs/examples/sets" && pwd)
PY=/usr/bin/python3
get() { indi_getprop -1 -t 3 "$D.$1" 2>/dev/null; }
# wait_for EXPR SECONDS: indi_eval -w until the expression holds
wait_for() { timeout "$2" indi_eval -t "$2" -w "$1" >/dev/null 2>&1; }
# near A B TOL: |A - B| <= TOL
near() { $PY -c "import sys; sys.exit(0 if abs(float('$1') - float('$2')) <= float('$3') else 1)" 2>/dev/null; }
sep_arcsec() { $PY -c "
import math
ra,dec,a,d=(float(v) for v in '$1 $2 $3 $4'.split())
print('%.3f' % math.hypot((a-ra)*15*3600*math.cos(math.radians(dec)), (d-dec)*3600))"; }

start_acu neutral || bad "hexsim serve did not start"
# The example set (enable all): the CORR switches below have a set to act on (without one the ACU
# refuses them, and the driver's switches would match its zero bits without anything having changed).
r=$(acu "CORR LOAD example.corr"); [ "$r" = "OK CORR LOAD example.corr" ] && ok || bad "CORR LOAD example.corr: '$r'"
# indiserver under a name of its own: an Ekos starting elsewhere on the host (another run's, a user's
# KStars) shuts down every process it sees named indiserver (pkill; tests/cli/lib.bash).
ln -s "$(command -v indiserver)" "$tmp/hexapod_indisrv"
"$tmp/hexapod_indisrv" -p 7624 "$build/indi_hexapod" >"$tmp/indi.log" 2>&1 &
indi_pid=$!
for i in $(seq 50); do get CONNECTION.CONNECT >/dev/null && break; sleep 0.1; done
$PY "$(dirname "$0")/indi_messages.py" 7624 "$tmp/messages.log" &   # every message the driver sends
rec_pid=$!
indi_setprop -t 3 "$D.DEVICE_ADDRESS.ADDRESS;PORT=127.0.0.1;7700"
indi_setprop -t 3 "$D.CONNECTION.CONNECT=On"
if wait_for "\"$D.CONNECTION.CONNECT\"==1 && \"$D.EQUATORIAL_EOD_COORD._STATE\"<3" 10; then ok; else bad "connect"; fi
sleep 1

# ---- TELESCOPE_INFO: the ACU knows no aperture or focal length, so the property is left out ------
# A client that asks after the connect (a fresh getProperties; libindi 1.9.9 alone would define
# TELESCOPE_INFO with zeros) sees no TELESCOPE_INFO, and no property defined twice (indi_getprop
# prints each element once per definition it receives).
all=$(indi_getprop -t 3 "$D.*.*" 2>/dev/null)
dup=$(cut -d= -f1 <<<"$all" | sort | uniq -d | cut -d. -f2 | sort -u | tr '\n' ' ')
if [ "$(grep -c . <<<"$all")" -ge 50 ] && ! grep -q "^$D\.TELESCOPE_INFO\." <<<"$all"; then ok; else bad "indi_getprop ($(grep -c . <<<"$all") elements) shows TELESCOPE_INFO: $(grep "^$D\.TELESCOPE_INFO\." <<<"$all" | tr '\n' ' ')"; fi
[ -z "$dup" ] && ok || bad "getProperties after connect: defined twice: $dup"

# ---- site, UTC, corrections: the ACU's ----------------------------------------------------------
info=$(acu INFO); site=$(field "$info" site)
IFS=, read -r alat alon ah <<<"$site"
lat=$(get GEOGRAPHIC_COORD.LAT); lon=$(get GEOGRAPHIC_COORD.LONG); el=$(get GEOGRAPHIC_COORD.ELEV)
alon360=$($PY -c "print(float('$alon') % 360)")
if near "$lat" "$alat" 1e-6 && near "$lon" "$alon360" 1e-6 && near "$el" "$ah" 0.1; then ok; else bad "site $lat $lon $el, the ACU's $site"; fi
st=$(acu STATUS); autc=$(field "$st" utc)
utc=$(get TIME_UTC.UTC)
uts=$($PY -c "import calendar,time; print(calendar.timegm(time.strptime('$utc','%Y-%m-%dT%H:%M:%S')))" 2>/dev/null)
if [ -n "$uts" ] && near "$uts" "$autc" 12; then ok; else bad "TIME_UTC '$utc', the ACU's utc $autc"; fi
check_corr() {  # the eight switches against the ACU's corr bits
  local c bits i n v want; c=$(field "$(acu STATUS)" corr); bits=$((c))
  i=0
  for n in PITCH THERMAL ROTATION CONE REFRACTION OT IT MODEL; do
    v=$(get "HEXAPOD_CORRECTIONS.$n"); want=Off; [ $(( (bits >> i) & 1 )) -eq 1 ] && want=On
    [ "$v" = "$want" ] || { echo "corrections: $n is $v, the ACU's corr=$c"; return 1; }
    i=$((i+1))
  done
}
corr_is() { [ $(( $(field "$(acu STATUS)" corr) )) -eq $(( $1 )) ]; }
# until_true SECONDS CMD...: CMD every 0.2 s until it succeeds (a STATUS just after a reply can show the
# tick before it; the driver follows the ACU's records at 10 Hz)
until_true() { local end=$(( $(date +%s) + $1 )); shift; while [ "$(date +%s)" -lt "$end" ]; do "$@" >/dev/null && return 0; sleep 0.2; done; "$@"; }
corr_is 0xff && ok || bad "the example set's 'enable all': the ACU's corr=$(field "$(acu STATUS)" corr), wanted 0xff"
check_corr && ok || bad "corrections at connect"
# Another client switches them (all off, then PITCH and MODEL on): the ACU takes it, the driver follows.
r=$(acu "CORR ALL OFF" "CORR PITCH ON" "CORR MODEL ON" | tr '\n' ' ')
[ "$r" = "OK CORR 0x00 OK CORR 0x01 OK CORR 0x81 " ] && ok || bad "another client's CORR: '$r'"
until_true 3 corr_is 0x81 && ok || bad "another client's CORR: the ACU's corr=$(field "$(acu STATUS)" corr), wanted 0x81"
until_true 3 check_corr && ok || bad "corrections after another client's CORR"
indi_setprop -t 3 "$D.HEXAPOD_CORRECTIONS.MODEL=Off"
until_true 3 corr_is 0x01 && ok || bad "the driver's CORR MODEL OFF: the ACU's corr=$(field "$(acu STATUS)" corr), wanted 0x01"
until_true 3 check_corr && ok || bad "corrections after the driver's CORR MODEL OFF"
r=$(acu "CORR ALL OFF"); [ "$r" = "OK CORR 0x00" ] && ok || bad "CORR ALL OFF: '$r'"

# ---- a client's site: the ACU's kept, not saved ---------------------------------------------------
indi_setprop -t 3 "$D.GEOGRAPHIC_COORD.LAT;LONG;ELEV=51.4769;0;46"
sleep 0.5
[ "$(field "$(acu INFO)" site)" = "$site" ] && ok || bad "a client's GEOGRAPHIC_COORD changed the ACU's site"
lat=$(get GEOGRAPHIC_COORD.LAT)
near "$lat" "$alat" 1e-6 && ok || bad "GEOGRAPHIC_COORD shows $lat after a client's site, the ACU's $alat"
indi_setprop -t 3 "$D.CONFIG_PROCESS.CONFIG_SAVE=On"
sleep 0.5
if [ -f "$INDICONFIG" ] && ! grep -q GEOGRAPHIC_COORD "$INDICONFIG"; then ok; else bad "the config file ($INDICONFIG) holds a site or was not written"; fi

# ---- goto, on source; a second goto: Slewing again -------------------------------------------------
ra0=$(get EQUATORIAL_EOD_COORD.RA); dec0=$(get EQUATORIAL_EOD_COORD.DEC)
read -r ra dec < <($PY -c "ra=float('$ra0'); print('%.7f %.6f' % ((ra+0.15)%24, float('$dec0')+2.0))")
indi_setprop -t 3 "$D.ON_COORD_SET.TRACK=On"
indi_setprop -t 3 "$D.EQUATORIAL_EOD_COORD.RA;DEC=$ra;$dec"
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==2" 5; then ok; else bad "slew: EQUATORIAL_EOD_COORD not Busy"; fi
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==1" 25; then ok; else bad "slew: EQUATORIAL_EOD_COORD not Ok within 25 s"; fi
[ "$(field "$(acu STATUS)" onsource)" = 1 ] && ok || bad "the driver says on source, the ACU does not"
rra=$(get EQUATORIAL_EOD_COORD.RA); rdec=$(get EQUATORIAL_EOD_COORD.DEC)
sep=$(sep_arcsec "$ra" "$dec" "$rra" "$rdec")
near "$sep" 0 1.0 && ok || bad "position $rra $rdec is $sep arcsec from $ra $dec"
echo "slew: reported position $sep arcsec from the target"
# A second target 1 deg away: Slewing must be seen (the previous track's onsource=1 is no evidence).
read -r ra2 dec2 < <($PY -c "print('%.7f %.6f' % (($ra-0.05)%24, $dec-0.5))")
indi_setprop -t 3 "$D.EQUATORIAL_EOD_COORD.RA;DEC=$ra2;$dec2"
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==2" 3; then ok; else bad "second goto: Slewing not seen"; fi
sleep 0.3
os=$(field "$(acu STATUS)" onsource)
if [ "$os" = 0 ]; then [ "$(indi_getprop -1 -t 3 "$D.EQUATORIAL_EOD_COORD._STATE" 2>/dev/null)" = Busy ] && ok || bad "second goto: not Busy while the ACU has onsource=0"; else ok; fi
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==1" 25; then ok; else bad "second goto: not Ok within 25 s"; fi

# ---- an out-of-range HORIZONTAL_COORD changes nothing ----------------------------------------------
m0=$(field "$(acu STATUS)" mode)
indi_setprop -t 3 "$D.HORIZONTAL_COORD.AZ;ALT=120;10" 2>/dev/null
sleep 1
m1=$(field "$(acu STATUS)" mode)
[ "$m0" = track ] && [ "$m1" = track ] && ok || bad "HORIZONTAL_COORD ALT=10: the ACU's mode $m0 -> $m1 (wanted track, unchanged)"
# SITE by a TCS client while the mount tracks: refused by the ACU (the site changes only at rest).
r=$(acu "SITE 51.47 0 39.1"); [ "${r:0:6}" = "ERR 50" ] && ok || bad "SITE while tracking: '$r'"

# ---- SYNC: the ACU applies a sync offset, the driver reports the synced place ---------------------
rra=$(get EQUATORIAL_EOD_COORD.RA); rdec=$(get EQUATORIAL_EOD_COORD.DEC)
read -r sra sdec < <($PY -c "print('%.7f %.6f' % (($rra+0.0004)%24, $rdec+0.002))")
indi_setprop -t 3 "$D.ON_COORD_SET.SYNC=On"
indi_setprop -t 3 "$D.EQUATORIAL_EOD_COORD.RA;DEC=$sra;$sdec"
sleep 1.5
indi_setprop -t 3 "$D.ON_COORD_SET.TRACK=On"
info=$(acu INFO); sy=$(field "$info" sync_arcsec)
IFS=, read -r saz sel <<<"$sy"
daz=$(get HEXAPOD_SYNC_OFFSET.DAZ); del=$(get HEXAPOD_SYNC_OFFSET.DEL)
if near "$daz" "$saz" 0.01 && near "$del" "$sel" 0.01 && ! near "$($PY -c "import math; print(math.hypot($saz,$sel))")" 0 3; then ok
else bad "sync: the ACU's sync_arcsec=$sy, the driver's $daz,$del"; fi
nra=$(get EQUATORIAL_EOD_COORD.RA); ndec=$(get EQUATORIAL_EOD_COORD.DEC)
sep=$(sep_arcsec "$sra" "$sdec" "$nra" "$ndec")
near "$sep" 0 1.5 && ok || bad "sync: reported $nra $ndec is $sep arcsec from the synced $sra $sdec"
st=$(acu STATUS); [ "$(field "$st" mode)" = track ] && [ "$(field "$st" onsource)" = 1 ] && ok || bad "sync moved the mount off source: $st"

# ---- a guide pulse: a short offset at the guide rate ----------------------------------------------
o0=$(field "$(acu INFO)" offset_arcsec)
indi_setprop -t 3 "$D.GUIDE_RATE.GUIDE_RATE_WE;GUIDE_RATE_NS=0.5;0.5"
indi_setprop -t 3 "$D.TELESCOPE_TIMED_GUIDE_NS.TIMED_GUIDE_N;TIMED_GUIDE_S=1000;0"
if wait_for "\"$D.TELESCOPE_TIMED_GUIDE_NS._STATE\"!=2" 4 && [ "$(get TELESCOPE_TIMED_GUIDE_NS._STATE)" != Alert ]; then ok
else bad "guide pulse: TELESCOPE_TIMED_GUIDE_NS $(get TELESCOPE_TIMED_GUIDE_NS._STATE) (wanted done, not Alert)"; fi
o1=$(field "$(acu INFO)" offset_arcsec)
g=$($PY -c "
a=[float(v) for v in '$o0'.split(',')]; b=[float(v) for v in '$o1'.split(',')]
import math; print('%.3f' % math.hypot(b[0]-a[0], b[1]-a[1]))")
near "$g" 7.52 0.2 && ok || bad "guide pulse N 1000 ms at 0.5x: the ACU's offset moved $g arcsec ($o0 -> $o1), wanted 7.52"
echo "guide: a 1 s pulse at 0.5x sidereal moved the ACU's offset by $g arcsec"
# Manual motion at TELESCOPE_SLEW_RATE Guide (15 arcsec/s) for about a second.
indi_setprop -t 3 "$D.TELESCOPE_SLEW_RATE.1x=On"
indi_setprop -t 3 "$D.TELESCOPE_MOTION_WE.MOTION_EAST=On"
sleep 1
indi_setprop -t 3 "$D.TELESCOPE_MOTION_WE.MOTION_EAST=Off"
o2=$(field "$(acu INFO)" offset_arcsec)
m=$($PY -c "
a=[float(v) for v in '$o1'.split(',')]; b=[float(v) for v in '$o2'.split(',')]
import math; print('%.3f' % math.hypot(b[0]-a[0], b[1]-a[1]))")
$PY -c "import sys; sys.exit(0 if 8 <= float('$m') <= 40 else 1)" && ok || bad "manual motion 1 s at 15 arcsec/s moved the ACU's offset $m arcsec"
echo "motion: about 1 s east at 15 arcsec/s moved the ACU's offset by $m arcsec"

# ---- abort a slew; Tracking ON tracks the current position ----------------------------------------
read -r ra3 dec3 < <($PY -c "print('%.7f %.6f' % (($ra-0.2)%24, $dec-1.0))")
indi_setprop -t 3 "$D.EQUATORIAL_EOD_COORD.RA;DEC=$ra3;$dec3"
sleep 1
indi_setprop -t 3 "$D.TELESCOPE_ABORT_MOTION.ABORT=On"
if wait_for "\"$D.TELESCOPE_ABORT_MOTION._STATE\"==1" 5; then ok; else bad "abort: TELESCOPE_ABORT_MOTION not Ok"; fi
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"!=2" 5; then ok; else bad "abort: still Busy"; fi
sleep 2
m=$(field "$(acu STATUS)" mode)
[ "$m" = hold ] && ok || bad "abort: ACU mode '$m', wanted hold"
[ "$(get TELESCOPE_TRACK_STATE.TRACK_OFF)" = On ] && ok || bad "abort: TELESCOPE_TRACK_STATE not Off"
hra=$(get EQUATORIAL_EOD_COORD.RA); hdec=$(get EQUATORIAL_EOD_COORD.DEC)
indi_setprop -t 3 "$D.TELESCOPE_TRACK_STATE.TRACK_ON=On"
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==1" 20; then ok; else bad "Tracking ON after abort: not on source within 20 s"; fi
st=$(acu STATUS); [ "$(field "$st" mode)" = track ] && [ "$(field "$st" onsource)" = 1 ] && ok \
  || bad "Tracking ON: the driver says on source, the ACU's mode is $(field "$st" mode), onsource $(field "$st" onsource)"
tra=$(get EQUATORIAL_EOD_COORD.RA); tdec=$(get EQUATORIAL_EOD_COORD.DEC)
sep=$(sep_arcsec "$hra" "$hdec" "$tra" "$tdec")
near "$sep" 0 60 && ok || bad "Tracking ON tracks $sep arcsec from where the mount was (wanted the current position)"

# ---- a fault raised by the simulator, then RESET ------------------------------------------------
r=$(acu "SIM FAULT 3 0x2310"); [ "${r:0:15}" = "OK SIM FAULT 3 " ] && ok || bad "SIM FAULT reply: $r"
if wait_for "\"$D.HEXAPOD_STATUS._STATE\"==3" 5; then ok; else bad "fault: HEXAPOD_STATUS not Alert"; fi
f=$(get HEXAPOD_STATUS.FAULTS); af=$(field "$(acu STATUS)" faults)
[ "$f" = "$af" ] && [ "$f" != 0x00000000 ] && ok || bad "fault: HEXAPOD_STATUS.FAULTS '$f', the ACU's $af"
if wait_for "\"$D.EQUATORIAL_EOD_COORD._STATE\"==3" 5; then ok; else bad "fault: EQUATORIAL_EOD_COORD not Alert"; fi
indi_setprop -t 3 "$D.HEXAPOD_RESET.RESET=On"
if wait_for "\"$D.HEXAPOD_STATUS._STATE\"==1" 5; then ok; else bad "RESET: HEXAPOD_STATUS still Alert"; fi
af=$(field "$(acu STATUS)" faults); [ "$af" = 0x00000000 ] && ok || bad "RESET: the ACU's faults $af"
[ "$(get HEXAPOD_STATUS.FAULTS)" = none ] && ok || bad "RESET: HEXAPOD_STATUS.FAULTS $(get HEXAPOD_STATUS.FAULTS)"

# ---- park = stow: Busy, not Parked while the ACU is not stowed (the whole stow takes 160 s) -------
indi_setprop -t 3 "$D.TELESCOPE_PARK.PARK=On"
if wait_for "\"$D.TELESCOPE_PARK._STATE\"==2" 5; then ok; else bad "park: TELESCOPE_PARK not Busy"; fi
sleep 0.5
m=$(field "$(acu STATUS)" mode); [ "$m" = stow ] && ok || bad "park: ACU mode '$m', wanted stow"
early=0
for i in 1 2 3 4 5 6; do
  ps=$(get TELESCOPE_PARK._STATE); stowed=$(field "$(acu INFO)" stowed)
  [ "$stowed" = 0 ] && [ "$ps" != Busy ] && early=1
  sleep 0.5
done
[ "$early" = 0 ] && ok || bad "park: TELESCOPE_PARK not Busy while the ACU is not stowed"
indi_setprop -t 3 "$D.TELESCOPE_ABORT_MOTION.ABORT=On"
sleep 1
[ "$(get TELESCOPE_PARK.PARK)" = Off ] && [ "$(field "$(acu INFO)" stowed)" = 0 ] && ok || bad "park aborted: TELESCOPE_PARK.PARK $(get TELESCOPE_PARK.PARK)"

# ---- the ACU goes away: shown within 2 s; it comes back stowed: reconnected, Parked ---------------
kill "$srv_pid"; wait "$srv_pid" 2>/dev/null
t0=$(date +%s.%N)
if wait_for "\"$D.CONNECTION._STATE\"==3" 2; then ok; else bad "ACU killed: CONNECTION not Alert within 2 s"; fi
echo "link: loss shown after $($PY -c "import time; print('%.2f' % (time.time() - $t0))") s"
[ "$(get HEXAPOD_STATUS.MODE)" = "no link" ] && ok || bad "ACU killed: HEXAPOD_STATUS.MODE '$(get HEXAPOD_STATUS.MODE)'"
start_acu stow || bad "hexsim serve did not restart"
if wait_for "\"$D.CONNECTION._STATE\"==1" 15; then ok; else bad "ACU restarted: not reconnected within 15 s"; fi
sleep 1
[ "$(get TELESCOPE_PARK.PARK)" = On ] && [ "$(get TELESCOPE_PARK._STATE)" = Ok ] && [ "$(field "$(acu INFO)" stowed)" = 1 ] && ok || bad "reconnected to a stowed ACU: TELESCOPE_PARK.PARK $(get TELESCOPE_PARK.PARK) $(get TELESCOPE_PARK._STATE)"
[ "$(get TELESCOPE_TRACK_STATE.TRACK_OFF)" = On ] && ok || bad "reconnected: TELESCOPE_TRACK_STATE not Off (stale state)"
[ "$(get HEXAPOD_SYNC_OFFSET.DAZ)" = "$(printf '%9.3f' 0)" ] || near "$(get HEXAPOD_SYNC_OFFSET.DAZ)" 0 0.001 && ok || bad "reconnected: a stale sync offset $(get HEXAPOD_SYNC_OFFSET.DAZ)"
# Unpark: Busy while the ACU goes to neutral (about 3 minutes from the stow; not waited for).
indi_setprop -t 3 "$D.TELESCOPE_PARK.UNPARK=On"
if wait_for "\"$D.TELESCOPE_PARK._STATE\"==2" 5; then ok; else bad "unpark: TELESCOPE_PARK not Busy"; fi
sleep 0.5   # a STATUS right after a command's reply can still show the record of the tick before it
busy=1
for i in 1 2 3 4 5 6; do
  m=$(field "$(acu STATUS)" mode); ps=$(get TELESCOPE_PARK._STATE)
  [ "$m" = neutral ] && [ "$ps" = Busy ] || busy=0
  sleep 0.5
done
[ "$busy" = 1 ] && ok || bad "unpark: ACU mode '$m', TELESCOPE_PARK $ps (wanted neutral and Busy throughout)"
n=$(grep -c "Lost the ACU" "$tmp/messages.log"); b=$(grep -c "The ACU is back" "$tmp/messages.log")
[ "$n" -eq 1 ] && [ "$b" -eq 1 ] && ok || bad "the link loss / return messaged $n / $b times (wanted once each)"
# "On source" once per goto that reached its target (goto 1, goto 2, Tracking ON): a stale line (the
# previous track's onsource=1 after a new TRACK) would add one, a Tracking shown before the ACU's
# onsource=1 would leave one out.
n=$(grep -c "On source, tracking" "$tmp/messages.log")
[ "$n" -eq 3 ] && ok || bad "'On source' messaged $n times for 3 arrivals"
# One message per change of the fault word: SIM FAULT sets the drive's bit, then the supervisor's a
# tick later (one or two words, as the 10 Hz records catch them), never the same word twice in a row.
words=$(grep -o "ACU faults 0x[0-9a-f]*" "$tmp/messages.log")
n=$(printf '%s\n' "$words" | grep -c .); rep=$(printf '%s\n' "$words" | uniq -d | grep -c .)
[ "$n" -ge 1 ] && [ "$n" -le 3 ] && [ "$rep" -eq 0 ] && ok || bad "fault messages: $(echo $words) (one per change wanted)"

if [ "$cli_fail" -gt 0 ]; then echo "--- hexsim serve:"; tail -n 20 "$tmp/serve.log"; echo "--- indiserver:"; tail -n 40 "$tmp/indi.log"; echo "--- driver messages:"; tail -n 30 "$tmp/messages.log"; fi
summary
