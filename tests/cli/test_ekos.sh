#!/usr/bin/env bash
# KStars/Ekos as the client (make test-ekos; in make test): hexsim serve (the simulated mount), KStars
# headless under Xvfb with a D-Bus session of its own, in a loopback-only network namespace, with a
# temporary HOME (KStars' config and user database, the INDI config: ~/.indi is never read). An Ekos
# profile "Hexapod" (build/indi_hexapod as the mount, the INDI CCD simulator as the camera) is started
# over D-Bus and driven through /KStars/Ekos/Mount (slew, abort, park, unpark) and KStars' INDI
# interface /KStars/INDI (sync, a guide pulse, RESET); every state Ekos shows is checked against the
# ACU's own reply (a TCS client: STATUS, INFO). Screenshots of the Ekos window go to build/ekos/.
# The mount is tests/data/ekos/hexacu.conf: the example mount with a stow 130 mm below neutral, so the
# park (zenith, lift, the 40 mm crawl) takes about 27 s and the unpark about 11 s, not 160 s and 150 s.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
cli_skip=0
skip() { cli_skip=$((cli_skip+1)); echo "SKIP: $*"; }
summary() { echo "ekos: $cli_pass passed, $cli_fail failed, $cli_skip skipped"; [ "$cli_fail" -eq 0 ]; }

if [ -z "${EKOS_IN_NETNS:-}" ]; then
  for t in kstars Xvfb dbus-daemon qdbus sqlite3 xdotool import indiserver indi_simulator_ccd ip python3; do
    command -v "$t" >/dev/null 2>&1 || { skip "$t not installed (make deps installs mk/ekos.deps)"; summary; exit; }
  done
  [ -x "$build/hexsim" ] && [ -x "$build/indi_hexapod" ] || { bad "$build/hexsim or $build/indi_hexapod not built"; summary; exit; }
  mkdir -p "$build/ekos"
  netns_rerun ekos EKOS_IN_NETNS 600 "$0" "$build"
  exit
fi

# ---- inside the namespace -------------------------------------------------------------------------
build=$(cd "$build" && pwd)
tmp=$(mktemp -d)
export HOME="$tmp/home" XDG_RUNTIME_DIR="$tmp/run" INDICONFIG="$tmp/home/.indi/Hexapod_config.xml"
mkdir -p "$HOME/.indi" "$HOME/.config" "$XDG_RUNTIME_DIR"; chmod 700 "$XDG_RUNTIME_DIR"
export PATH="$build:$PATH"   # Ekos starts indiserver with indi_hexapod by name
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  [ -n "${ks_pid:-}" ] && kill "$ks_pid" 2>/dev/null
  for p in $(cat "$tmp/dbus.pid" 2>/dev/null); do kill "$p" 2>/dev/null; done
  wait 2>/dev/null; rm -rf "$tmp"
}
trap cleanup EXIT
PY=/usr/bin/python3
near() { $PY -c "import sys; sys.exit(0 if abs(float('$1') - float('$2')) <= float('$3') else 1)" 2>/dev/null; }
q() { timeout 20 qdbus org.kde.kstars "$@" 2>/dev/null; }
q_ok() { q "$@" >/dev/null; }
# indi_set PROPERTY SWITCH|NUMBER NAME VALUE ...: KStars' INDI interface sets the elements and sends
# the property, all in one D-Bus connection (qdbus calls one by one leave room for a driver update to
# overwrite KStars' copy of the property in between). KStars applies the driver's updates between any
# two D-Bus calls, so a number property the driver keeps updating (EQUATORIAL_EOD_COORD while the
# mount tracks) is sent only once KStars' copy reads back every value set (at most 20 tries); what the
# ACU then received is checked by the caller.
indi_set() { $PY - "$@" <<'EOF'
import sys, dbus
o = dbus.Interface(dbus.SessionBus().get_object("org.kde.kstars", "/KStars/INDI"), "org.kde.kstars.INDI")
prop, kind, args = sys.argv[1], sys.argv[2], sys.argv[3:]
pairs = list(zip(args[0::2], args[1::2]))
for attempt in range(20):
    for name, value in pairs:
        if kind == "SWITCH": o.setSwitch("Hexapod", prop, name, value)
        else: o.setNumber("Hexapod", prop, name, float(value))
    if kind == "SWITCH" or all(abs(float(o.getNumber("Hexapod", prop, n)) - float(v)) <= 1e-9 * max(1.0, abs(float(v))) for n, v in pairs):
        break
print(o.sendProperty("Hexapod", prop))
EOF
}
mount() { q /KStars/Ekos/Mount "org.kde.kstars.Ekos.Mount.$1"; }
indi_num() { q /KStars/INDI getNumber Hexapod "$1" "$2"; }
indi_state() { q /KStars/INDI getPropertyState Hexapod "$1"; }
# until_true SECONDS CMD...: polls CMD every 0.2 s until it succeeds
until_true() { local end=$(( $(date +%s) + $1 )); shift; while [ "$(date +%s)" -lt "$end" ]; do "$@" && return 0; sleep 0.2; done; return 1; }
status_is() { [ "$(mount status)" = "$1" ]; }
can_park() { [ "$(mount canPark)" = true ]; }
hexstatus_is() { [ "$(indi_state HEXAPOD_STATUS)" = "$1" ]; }
# sql STATEMENT: KStars' user database, waiting up to 10 s for KStars' lock on it ("database is locked")
sql() { sqlite3 -cmd ".timeout 10000" "$db" "$@"; }
train_made() { [ -n "$(sql "SELECT id FROM opticaltrains WHERE profile = (SELECT id FROM profile WHERE name = 'Hexapod')")" ]; }
park_is() { [ "$(mount parkStatus)" = "$1" ]; }
# Ekos enums (KStars 3.6 ISD::Mount): status 0 idle, 2 slewing, 3 tracking, 4 parking, 5 parked, 6 error;
# parkStatus 1 parked, 2 parking, 3 unparking, 4 unparked.
shot() {  # shot NAME: the Ekos window to build/ekos/NAME.png (setup tab: the mount summary) and NAME-mount.png (mount tab)
  local w; w=$(xdotool search --name "Ekos - " 2>/dev/null | head -n 1)
  [ -n "$w" ] || return 1
  xdotool windowsize "$w" 1100 950 windowraise "$w" 2>/dev/null
  xdotool mousemove --window "$w" 40 33 click 1 2>/dev/null; sleep 1
  import -window root -crop 1100x950+0+0 "$build/ekos/$1.png" 2>/dev/null
  xdotool mousemove --window "$w" 427 33 click 1 2>/dev/null; sleep 1   # the sixth tab: Mount
  import -window root -crop 1100x950+0+0 "$build/ekos/$1-mount.png" 2>/dev/null
}

conf=$(cd "$(dirname "$0")/../data/ekos" && pwd)/hexacu.conf
"$build/hexsim" serve --config "$conf" --listen 127.0.0.1:7700 --start neutral --duration 580 >"$tmp/serve.log" 2>&1 &
pids+=($!)
until_true 5 acu PING >/dev/null || bad "hexsim serve did not start"
site0=$(field "$(acu INFO)" site)
disp=$(( 50 + $$ % 200 ))
Xvfb ":$disp" -screen 0 1280x1024x24 -nolisten tcp >"$tmp/xvfb.log" 2>&1 &
pids+=($!)
export DISPLAY=":$disp"
dbus-daemon --session --fork --print-address=3 --print-pid=4 3>"$tmp/dbus.addr" 4>"$tmp/dbus.pid"
export DBUS_SESSION_BUS_ADDRESS=$(cat "$tmp/dbus.addr")
# KStars' location: Hilo, 55 km from the ACU's site (Mauna Loa) - a different site that sees the same sky.
cat >"$HOME/.config/kstarsrc" <<'EOF'
[GUI]
RunStartupWizard=false

[Location]
CityName=Hilo
ProvinceName=Hawaii
CountryName=USA
Latitude=19.725
Longitude=-155.09
Elevation=18.75
TimeZone=-10
DST=--
EOF
# Up: the main window's actions are on D-Bus (KStars registers its name long before).
start_kstars() { kstars >>"$tmp/kstars.log" 2>&1 & ks_pid=$!; until_true 120 q_ok /kstars/MainWindow_1/actions/ekos; }
stop_kstars() {
  q /kstars/MainWindow_1/actions/quit trigger >/dev/null
  until_true 30 eval '! kill -0 "$ks_pid" 2>/dev/null' || kill "$ks_pid"
  wait "$ks_pid" 2>/dev/null; ks_pid=
}
# First start: KStars makes its user database; the profile goes in while it is stopped.
start_kstars || bad "KStars did not come up on D-Bus"
db="$HOME/.local/share/kstars/userdb.sqlite"
until_true 30 test -s "$db" || bad "KStars made no user database"
sleep 3
stop_kstars
sql <<'EOF' || bad "the Hexapod profile did not go into KStars' database"
INSERT INTO customdrivers (Name, Label, Manufacturer, Family, Exec, Version) VALUES ('Hexapod', 'Hexapod', 'Hexapod', 'Telescopes', 'indi_hexapod', '1.1');
INSERT INTO profile (name, autoconnect, portselector) VALUES ('Hexapod', 1, 0);
INSERT INTO driver (label, role, profile) VALUES ('Hexapod', 'Mount', (SELECT id FROM profile WHERE name = 'Hexapod')),
  ('CCD Simulator', 'CCD', (SELECT id FROM profile WHERE name = 'Hexapod'));
EOF
start_kstars || bad "KStars did not come back on D-Bus"
q_ok /kstars/MainWindow_1/actions/ekos trigger
until_true 30 q_ok /KStars/Ekos || bad "no /KStars/Ekos"
[ "$(q /KStars/Ekos setProfile Hexapod)" = true ] && ok || bad "Ekos: setProfile Hexapod"
q /KStars/Ekos start >/dev/null
# Ekos makes the profile's optical train at its first start, without a mount when the mount comes up
# after the camera; the train gets the mount, and Ekos starts again.
until_true 60 train_made || bad "Ekos made no optical train"
sleep 5
sql "UPDATE opticaltrains SET mount = 'Hexapod' WHERE profile = (SELECT id FROM profile WHERE name = 'Hexapod')" || bad "the optical train's mount did not go into KStars' database"
if ! until_true 10 can_park; then
  q_ok /KStars/Ekos stop
  sleep 5
  q_ok /KStars/Ekos start
fi
if until_true 90 can_park; then ok; else bad "Ekos: no mount (Hexapod) within 90 s"; fi
sleep 2
shot connected

# ---- KStars pushed its own location: the ACU's site stays and is what the driver shows -------------
[ "$(field "$(acu INFO)" site)" = "$site0" ] && ok || bad "KStars' location changed the ACU's site: $(field "$(acu INFO)" site), was $site0"
IFS=, read -r alat alon ah <<<"$site0"
lat=$(indi_num GEOGRAPHIC_COORD LAT)
near "$lat" "$alat" 1e-6 && ok || bad "the driver shows latitude $lat, the ACU's $alat"

# ---- goto a star near the ACU's zenith: Slewing, then Tracking on source ---------------------------
ra0=$(indi_num EQUATORIAL_EOD_COORD RA); dec0=$(indi_num EQUATORIAL_EOD_COORD DEC)
read -r ra dec < <($PY -c "print('%.7f %.6f' % ((float('$ra0') + 0.1) % 24, float('$dec0') + 1.0))")
[ "$(q /KStars/Ekos/Mount slew "$ra" "$dec")" = true ] && ok || bad "Ekos: slew $ra $dec refused"
if until_true 5 status_is 2; then ok; else bad "goto 1: Ekos never showed Slewing"; fi
if until_true 40 status_is 3; then ok; else bad "goto 1: Ekos not Tracking within 40 s (status $(mount status))"; fi
st=$(acu STATUS)
[ "$(field "$st" mode)" = track ] && [ "$(field "$st" onsource)" = 1 ] && ok || bad "goto 1: Ekos says Tracking, the ACU: mode $(field "$st" mode) onsource $(field "$st" onsource)"
era=$(indi_num EQUATORIAL_EOD_COORD RA); edec=$(indi_num EQUATORIAL_EOD_COORD DEC)
sep=$($PY -c "
import math
print('%.3f' % math.hypot((float('$era')-float('$ra'))*15*3600*math.cos(math.radians(float('$dec'))), (float('$edec')-float('$dec'))*3600))")
near "$sep" 0 1.0 && ok || bad "goto 1: Ekos' position is $sep arcsec from the target"
echo "ekos: goto 1 on source, Ekos' position $sep arcsec from the target"
shot tracking

# ---- a second star: Slewing seen again --------------------------------------------------------
read -r ra2 dec2 < <($PY -c "print('%.7f %.6f' % ((float('$ra') - 0.05) % 24, float('$dec') - 0.5))")
q /KStars/Ekos/Mount slew "$ra2" "$dec2" >/dev/null
if until_true 3 status_is 2; then ok; else bad "goto 2: Ekos never showed Slewing (status $(mount status))"; fi
if until_true 40 status_is 3; then ok; else bad "goto 2: not Tracking within 40 s"; fi
[ "$(field "$(acu STATUS)" onsource)" = 1 ] && ok || bad "goto 2: Tracking shown, the ACU not on source"

# ---- sync and a guide pulse through KStars' INDI interface ----------------------------------------
read -r sra sdec < <($PY -c "print('%.7f %.6f' % ((float('$ra2') + 0.0004) % 24, float('$dec2') + 0.002))")
indi_set ON_COORD_SET SWITCH SYNC On >/dev/null
sleep 0.5
indi_set EQUATORIAL_EOD_COORD NUMBER RA "$sra" DEC "$sdec" >/dev/null
sleep 2
indi_set ON_COORD_SET SWITCH TRACK On >/dev/null
sy=$(field "$(acu INFO)" sync_arcsec); IFS=, read -r saz sel <<<"$sy"
daz=$(indi_num HEXAPOD_SYNC_OFFSET DAZ); del=$(indi_num HEXAPOD_SYNC_OFFSET DEL)
if near "$daz" "$saz" 0.01 && near "$del" "$sel" 0.01 && ! near "$($PY -c "import math; print(math.hypot($saz, $sel))")" 0 3; then ok
else bad "sync: the ACU's sync_arcsec=$sy, Ekos sees $daz,$del"; fi
nra=$(indi_num EQUATORIAL_EOD_COORD RA); ndec=$(indi_num EQUATORIAL_EOD_COORD DEC)
sep=$($PY -c "
import math
print('%.3f' % math.hypot((float('$nra')-float('$sra'))*15*3600*math.cos(math.radians(float('$sdec'))), (float('$ndec')-float('$sdec'))*3600))")
near "$sep" 0 1.5 && ok || bad "sync: Ekos' position is $sep arcsec from the synced place"
o0=$(field "$(acu INFO)" offset_arcsec)
indi_set TELESCOPE_TIMED_GUIDE_NS NUMBER TIMED_GUIDE_N 1000 TIMED_GUIDE_S 0 >/dev/null
sleep 2
o1=$(field "$(acu INFO)" offset_arcsec)
g=$($PY -c "
import math
a=[float(v) for v in '$o0'.split(',')]; b=[float(v) for v in '$o1'.split(',')]
print('%.3f' % math.hypot(b[0]-a[0], b[1]-a[1]))")
near "$g" 7.52 0.2 && ok || bad "guide pulse N 1000 ms (0.5x): the ACU's offset moved $g arcsec ($o0 -> $o1)"
echo "ekos: sync offset $sy arcsec; a 1 s guide pulse moved the ACU's offset $g arcsec"

# ---- abort ------------------------------------------------------------------------------------
[ "$(q /KStars/Ekos/Mount abort)" = true ] && ok || bad "Ekos: abort refused"
if until_true 5 status_is 0; then ok; else bad "abort: Ekos status $(mount status), wanted idle"; fi
sleep 1
m=$(field "$(acu STATUS)" mode); [ "$m" = hold ] || [ "$m" = stop ] && ok || bad "abort: the ACU's mode $m"

# ---- a fault raised in the simulation, cleared from Ekos through RESET ------------------------------
r=$(acu "SIM FAULT 2 0x2310"); [ "${r:0:15}" = "OK SIM FAULT 2 " ] && ok || bad "SIM FAULT: $r"
if until_true 5 hexstatus_is Alert; then ok; else bad "fault: Ekos sees HEXAPOD_STATUS $(indi_state HEXAPOD_STATUS)"; fi
shot fault
indi_set HEXAPOD_RESET SWITCH RESET On >/dev/null
if until_true 5 hexstatus_is Ok; then ok; else bad "RESET from Ekos: HEXAPOD_STATUS $(indi_state HEXAPOD_STATUS)"; fi
af=$(field "$(acu STATUS)" faults); [ "$af" = 0x00000000 ] && ok || bad "RESET from Ekos: the ACU's faults $af"

# ---- park: Parked only once stowed; unpark: Busy until neutral ---------------------------------
[ "$(q /KStars/Ekos/Mount park)" = true ] && ok || bad "Ekos: park refused"
if until_true 5 park_is 2; then ok; else bad "park: Ekos parkStatus $(mount parkStatus), wanted parking"; fi
early=0; t0=$(date +%s)
while [ $(( $(date +%s) - t0 )) -lt 120 ]; do
  p=$(mount parkStatus); stowed=$(field "$(acu INFO)" stowed)
  if [ "$p" = 1 ]; then [ "$stowed" = 1 ] || early=1; break; fi
  sleep 1
done
[ "$p" = 1 ] && [ "$early" = 0 ] && [ "$(field "$(acu INFO)" stowed)" = 1 ] && ok || bad "park: Ekos parkStatus $p, the ACU's stowed=$stowed (early $early)"
echo "ekos: parked after $(( $(date +%s) - t0 )) s (the ACU stowed)"
shot parked
[ "$(q /KStars/Ekos/Mount unpark)" = true ] && ok || bad "Ekos: unpark refused"
if until_true 5 park_is 3; then ok; else bad "unpark: Ekos parkStatus $(mount parkStatus), wanted unparking"; fi
early=0; t0=$(date +%s)
while [ $(( $(date +%s) - t0 )) -lt 120 ]; do
  p=$(mount parkStatus); m=$(field "$(acu STATUS)" mode)
  if [ "$p" = 4 ]; then [ "$m" = hold ] || early=1; break; fi
  # While Ekos shows unparking the ACU moves to neutral, or has just arrived (the driver's next poll
  # ends the Busy); unparked before the ACU is at rest is the error the first line catches.
  [ "$m" = neutral ] || [ "$m" = hold ] || [ "$p" != 3 ] || early=1
  sleep 1
done
[ "$p" = 4 ] && [ "$early" = 0 ] && ok || bad "unpark: Ekos parkStatus $p, the ACU's mode $m (early $early)"
l=$(field "$(acu INFO)" lift_m); near "$l" 0 0.001 && ok || bad "unparked: the ACU's lift $l m, wanted the neutral 0"
echo "ekos: unparked after $(( $(date +%s) - t0 )) s (the ACU at neutral)"
shot unparked
[ "$(field "$(acu INFO)" site)" = "$site0" ] && ok || bad "the ACU's site changed during the session"

if [ "$cli_fail" -gt 0 ]; then
  echo "--- hexsim serve:"; tail -n 10 "$tmp/serve.log"
  echo "--- kstars (Hexapod, indiserver):"; grep -aiE "Hexapod|indiserver|driver" "$tmp/kstars.log" | grep -av "one\|Dispatch\|Could not find property" | tail -n 40
fi
summary
