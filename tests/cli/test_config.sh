#!/usr/bin/env bash
# The mount configuration (docs/configuration.md) end to end: `hexacu --check-config` on the example
# (exit 0: site, CAN, geometry, calibration, limits, corrections, IERS, each value with its source) and
# on copies with one bad line in the configuration, the geometry file or the correction set (exit 2
# naming FILE:LINE; no bus opened: the example names interfaces this machine does not have); hexacu
# refusing to start on a bad correction set; `hexacu --help` listing every option; `hexsim run
# --config` of the example (and serve, rt-check). Then the correction sets on the target's loop (fw::AcuProgram, the
# program hexacu runs, here on `hexsim rt-check --config` against the simulated CANopen nodes of the
# same configured mount, on node ids other than the built-in plan): the configured set loaded at boot and in force, CORR LOAD over TCP of a file
# under the set directory changing the corrections in the telemetry, /dev/zero and /etc/passwd
# refused, a restart coming back with the set loaded last (the state file in the log directory), and
# CORR ALL ON refused when no set is loaded. Every wait ends on its event with a generous deadline.
# Arg: build dir.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
acu=$build/hexacu
sim=$build/hexsim
PY=/usr/bin/python3
tmp=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
[ -x "$acu" ] && [ -x "$sim" ] || { bad "$acu or $sim not built"; finish test_config; exit; }
ex=docs/examples/hexacu.conf

# --- --check-config on the example ------------------------------------------------------------------
out=$("$acu" --check-config "$ex" 2>"$tmp/err"); rc=$?
[ "$rc" -eq 0 ] && ok || bad "--check-config on the example: exit $rc: $(cat "$tmp/err")"
# contains OUTPUT-PATTERN DESCRIPTION: a line of the check's output matches the extended regex
contains() { grep -qE -- "$1" <<<"$out" && ok || bad "--check-config output has no line matching '$1' ($2)"; }
contains "^  site_lat_deg +19\.536 +deg +docs/examples/hexacu\.conf:[0-9]+$" "site with unit and file:LINE"
contains "^  site_height_m +3396 +m " "site height"
contains "^  geometry_file +docs/examples/mount\.geometry .*checked" "geometry checked"
contains "neutral legs 4\.947342 " "the measured geometry, not the built-in one"
contains "^  main_encoder 3  ref 2\.800000 m at count 435295, direction \+1, 228\.8103 nm/count" "calibration"
contains "^  drive_nodes +0x01 0x02 0x03 0x04 0x05 0x06" "node ids"
contains "^  corrections_file +docs/examples/sets/example\.corr .*checked: label 'example mount" "correction set checked"
contains "^  iers_file +docs/examples/finals2000A\.all .*checked: .*14 days, MJD 57754 to 57767" "IERS file parsed"
contains "^  tcs_listen +127\.0\.0\.1:7700 " "TCS"
contains "^  rt_cpu +1 " "real-time CPU"
contains "^  duration +0 +s +default$" "a default shown as such"
contains "^hexacu: docs/examples/hexacu\.conf is valid$" "the verdict"

# --- copies with one bad line --------------------------------------------------------------------------
# copy DIR: the example's folder in DIR (the configuration names its files relative to itself).
copy() { rm -rf "$1"; mkdir -p "$1"; cp -r docs/examples/. "$1/"; }
# bad_line DESCRIPTION FILE LINE REPLACEMENT MESSAGE: FILE (in a fresh copy) with line LINE replaced:
# --check-config exits 2 with one stderr line naming MESSAGE.
bad_line() {
  local what=$1 file=$2 line=$3 repl=$4 want=$5 d=$tmp/bad
  copy "$d"
  sed -i "${line}s|.*|${repl}|" "$d/$file"
  expect_bad_input "$what" "${want//@/$d}" "$acu" --check-config "$d/hexacu.conf"
}
ln=$(grep -n '^el_min_deg' "$ex" | cut -d: -f1)
bad_line "a non-number" hexacu.conf "$ln" "el_min_deg abc" "@/hexacu.conf:$ln: el_min_deg: 'abc' is not a number"
bad_line "NaN" hexacu.conf "$ln" "el_min_deg nan" "@/hexacu.conf:$ln: el_min_deg: 'nan' is not a number"
bad_line "out of range" hexacu.conf "$ln" "el_min_deg 95" "@/hexacu.conf:$ln: el_min_deg: 95 is outside 5..85 deg"
bad_line "an unknown key" hexacu.conf "$ln" "elevation_min 30" "@/hexacu.conf:$ln: unknown config key 'elevation_min'"
bad_line "a duplicate key" hexacu.conf "$ln" "site_lat_deg 19" "@/hexacu.conf:$ln: duplicate key 'site_lat_deg' (first on line 7)"
ln=$(grep -n '^aux_encoder 4' "$ex" | cut -d: -f1)
last=$(wc -l <"$ex")
bad_line "a missing required key (the last line)" hexacu.conf "$ln" "# gone" "@/hexacu.conf:$last: missing required key 'aux_encoder 4'"
ln=$(grep -n '^base 3' docs/examples/mount.geometry | cut -d: -f1)
bad_line "a bad line in the geometry file" mount.geometry "$ln" "base 3 1 2" "@/mount.geometry:$ln:"
ln=$(grep -n '^hy_arcsec' docs/examples/sets/example.corr | cut -d: -f1)
bad_line "a bad line in the correction set" sets/example.corr "$ln" "hy_arcsec x" "@/sets/example.corr:$ln:"
copy "$tmp/bad"; rm "$tmp/bad/finals2000A.all"
expect_bad_input "a missing IERS file" "iers_file $tmp/bad/finals2000A.all:" "$acu" --check-config "$tmp/bad/hexacu.conf"
copy "$tmp/bad"; rm "$tmp/bad/finals2000A.all"; mkfifo "$tmp/bad/finals2000A.all"
expect_bad_input "an IERS FIFO" "a FIFO, not a regular file" "$acu" --check-config "$tmp/bad/hexacu.conf"
expect_bad_input "the configuration a device" "/dev/zero: a character device, not a regular file" "$acu" --check-config /dev/zero

# hexacu itself: a bad configured set refuses the start (before any bus), naming FILE:LINE.
copy "$tmp/bad"
ln=$(grep -n '^hy_arcsec' "$tmp/bad/sets/example.corr" | cut -d: -f1)
sed -i "${ln}s|.*|hy_arcsec 99999|" "$tmp/bad/sets/example.corr"
sed -i 's|^log_dir .*|log_dir '"$tmp/bad"'|; s|^tcs_listen .*|tcs_listen off|' "$tmp/bad/hexacu.conf"
expect_bad_input "hexacu refuses a bad set at boot" "correction set refused, not starting: $tmp/bad/sets/example.corr:$ln:" \
  "$acu" --config "$tmp/bad/hexacu.conf"

# --help lists every option.
help=$("$acu" --help); rc=$?
[ "$rc" -eq 0 ] && ok || bad "hexacu --help: exit $rc"
for o in --config --check-config --bus --sequence --duration --listen --allow --help; do
  grep -qE -- "(^| )$o( |,|$)" <<<"$help" && ok || bad "hexacu --help does not list $o"
done

# --- hexsim run --config ---------------------------------------------------------------------------
out=$(timeout 120 "$sim" run --config "$ex" --telemetry "$tmp/t.csv" 2>"$tmp/err"); rc=$?
[ "$rc" -eq 0 ] && ok || bad "hexsim run --config $ex: exit $rc: $(cat "$tmp/err")"
grep -qE '^stow +[0-9.]+ .* ok$' <<<"$out" && ok || bad "hexsim run --config: no stow phase ended ok: $out"
copy "$tmp/bad"; sed -i 's|^el_min_deg .*|el_min_deg abc|' "$tmp/bad/hexacu.conf"
expect_bad_input "hexsim run --config with a bad line" "$tmp/bad/hexacu.conf:$(grep -n '^el_min_deg' "$ex" | cut -d: -f1):" \
  "$sim" run --config "$tmp/bad/hexacu.conf"

expect_bad_input "hexsim serve --config with a bad line" "$tmp/bad/hexacu.conf:$(grep -n '^el_min_deg' "$ex" | cut -d: -f1):" \
  "$sim" serve --config "$tmp/bad/hexacu.conf" --listen 127.0.0.1:0 --duration 1
expect_bad_input "hexsim rt-check --config with a bad line" "$tmp/bad/hexacu.conf:$(grep -n '^el_min_deg' "$ex" | cut -d: -f1):" \
  "$sim" rt-check 1 --config "$tmp/bad/hexacu.conf"
out=$(timeout 60 "$sim" serve --config "$ex" --listen 127.0.0.1:0 --duration 2 2>"$tmp/err"); rc=$?
[ "$rc" -eq 0 ] && grep -q "^hexsim serve: listening on 127.0.0.1:" <<<"$out" && ok || bad "hexsim serve --config $ex: exit $rc: $out $(cat "$tmp/err")"

# --- correction sets on the target's loop -------------------------------------------------------------
d=$tmp/mount
copy "$d"
mkdir -p "$d/log"
sed -i 's|^log_dir .*|log_dir log|' "$d/hexacu.conf"
# Node ids other than the built-in plan: the master and the simulated nodes boot only if both use them.
sed -i 's|^drive_nodes .*|drive_nodes 0x31 0x32 0x33 0x34 0x35 0x36|; s|^encoder_nodes .*|encoder_nodes 0x41 0x42 0x43 0x44 0x45 0x46|; s|^io_node .*|io_node 0x50|; s|^sensor_node .*|sensor_node 0x51|' "$d/hexacu.conf"
# A second set: the example with other OT tilts (the corrections in the telemetry change).
sed 's|^hx_arcsec .*|hx_arcsec 120|; s|^label .*|label second set|' "$d/sets/example.corr" >"$d/sets/second.corr"

cat >"$tmp/client.py" <<'PYEOF'
import socket, sys, time
port, mode = int(sys.argv[1]), sys.argv[2]
def say(good, what):
    print(("ok " if good else "FAIL: ") + what, flush=True)
class C:
    def __init__(self):
        end = time.monotonic() + 20
        while True:
            try:
                self.s = socket.create_connection(("127.0.0.1", port), timeout=5); break
            except OSError:
                if time.monotonic() > end: raise
                time.sleep(0.2)
        self.buf = b""
    def ask(self, line, timeout=20.0):
        self.s.sendall(line.encode() + b"\n")
        end = time.monotonic() + timeout
        while True:
            while b"\n" in self.buf:
                l, self.buf = self.buf.split(b"\n", 1)
                l = l.decode().rstrip("\r")
                if not l.startswith("TLM "): return l
            left = end - time.monotonic()
            if left <= 0: return None
            self.s.settimeout(left)
            try: d = self.s.recv(4096)
            except socket.timeout: return None
            if not d: return None
            self.buf += d
def fields(st): return dict(kv.split("=", 1) for kv in st.split()[2:] if "=" in kv)
def corr(c):
    """corr switches and corr_arcsec once the controller's records flow (tick > 0)."""
    end = time.monotonic() + 20
    while time.monotonic() < end:
        st = c.ask("STATUS")
        if st and st.startswith("OK STATUS") and int(fields(st).get("tick", "0")) > 0:
            f = fields(st); return f["corr"], [float(x) for x in f["corr_arcsec"].split(",")]
        time.sleep(0.2)
    return None, None
c = C()
if mode == "load":
    sw, a0 = corr(c)
    say(sw == "0xff" and a0 is not None and max(abs(x) for x in a0) > 0.5,
        "the configured set in force at boot: corr=%s corr_arcsec=%s" % (sw, a0))
    r = c.ask("CORR LOAD /dev/zero")
    say(r is not None and r.startswith("ERR 50 CORR LOAD: '/dev/zero' is outside the set directory"), "/dev/zero refused (%r)" % r)
    r = c.ask("CORR LOAD /etc/passwd")
    say(r is not None and r.startswith("ERR 50 CORR LOAD: '/etc/passwd' is outside the set directory"), "/etc/passwd refused (%r)" % r)
    r = c.ask("CORR LOAD second.corr")
    say(r == "OK CORR LOAD second.corr", "a set under the set directory accepted (%r)" % r)
    end, a1 = time.monotonic() + 10, a0
    while time.monotonic() < end and a1 == a0:
        time.sleep(0.3); _, a1 = corr(c)
    say(a1 is not None and a1 != a0, "the corrections in the telemetry changed: %s -> %s" % (a0, a1))
elif mode == "restart":
    sw, a = corr(c)
    say(sw == "0xff", "after the restart a set is in force (corr=%s)" % sw)
elif mode == "none":
    r = c.ask("CORR ALL ON")
    say(r is not None and r.startswith("ERR 50 CORR refused: no correction set is loaded"), "CORR ALL ON with no set refused (%r)" % r)
    r = c.ask("CORR REFRACTION OFF")
    say(r is not None and r.startswith("ERR 50 CORR refused"), "any CORR switch with no set refused (%r)" % r)
    sw, _ = corr(c)
    say(sw == "0x00", "nothing switched on (corr=%s)" % sw)
PYEOF

# run_acu NAME SECONDS CONF MODE: rt-check on CONF with the TCS on a free port, the client in MODE,
# then the run's end (exit 0, no allocation-trap abort).
run_acu() {
  local name=$1 secs=$2 conf=$3 mode=$4 log=$tmp/$1.log pid port k rc
  "$sim" rt-check "$secs" --config "$conf" --start neutral --listen 127.0.0.1:0 >"$log" 2>"$tmp/$name.err" &
  pid=$!; pids+=("$pid")
  port=
  for k in $(seq 1 200); do
    port=$(sed -nE 's/^hexacu: TCS interface on 127\.0\.0\.1:([0-9]+) .*/\1/p' "$log" | head -n 1)
    [ -n "$port" ] && break
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  if [ -z "$port" ]; then bad "$name: no TCS port: $(cat "$log" "$tmp/$name.err")"; return; fi
  timeout 60 "$PY" "$tmp/client.py" "$port" "$mode" >"$tmp/$name.client" 2>&1; rc=$?
  while IFS= read -r l; do case "$l" in "ok "*) ok ;; *) bad "$name: $l" ;; esac; done <"$tmp/$name.client"
  [ "$rc" -eq 0 ] && ok || bad "$name: client exit $rc"
  for k in $(seq 1 900); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  wait "$pid"; rc=$?
  [ "$rc" -eq 0 ] && ok || bad "$name: rt-check exit $rc: $(tail -n 3 "$tmp/$name.err")"
}
run_acu boot 12 "$d/hexacu.conf" load
grep -q "can0 node 54 operational" "$tmp/boot.err" && grep -q "can1 node 81 operational" "$tmp/boot.err" && ok \
  || bad "the configured node ids (drive 0x36, sensor 0x51) not booted: $(grep operational "$tmp/boot.err" | head -n 3)"
grep -qF "hexacu: correction set $(realpath "$d/sets/example.corr") (generation 1)" "$tmp/boot.log" && ok \
  || bad "the configured set not loaded at boot: $(head -n 3 "$tmp/boot.log")"
[ "$(cat "$d/log/active_set" 2>/dev/null)" = "$(realpath "$d/sets/second.corr")" ] && ok \
  || bad "the state file does not name the set loaded last: '$(cat "$d/log/active_set" 2>/dev/null)'"
[ ! -e "$d/log/active_set.tmp" ] && ok || bad "the state file's temporary copy left behind"
run_acu restart 6 "$d/hexacu.conf" restart
grep -qF "hexacu: correction set $(realpath "$d/sets/second.corr") (generation 1)" "$tmp/restart.log" && ok \
  || bad "the restart did not come back with the set loaded last: $(head -n 3 "$tmp/restart.log")"
# The state file naming a set that is no longer valid: the start is refused, naming the file's line.
echo "hy_arcsec x" >>"$d/sets/second.corr"
expect_bad_input "a restart onto an invalid active set" "correction set refused, not starting: $d/log/active_set:1: the active set" \
  "$sim" rt-check 1 --config "$d/hexacu.conf" --listen off
# No set at all: CORR switches refused.
sed -i 's|^corrections_file .*|# no set|; s|^log_dir .*|# no log|' "$d/hexacu.conf"
run_acu none 6 "$d/hexacu.conf" none

finish test_config
