#!/usr/bin/env bash
# The ACU serving the TCS interface (docs/icd.md) on the target's real 5 ms loop: `hexsim rt-check 120
# --start neutral --listen 127.0.0.1:0`, ended by SIGTERM once the clients are done (the lifecycle of
# hexacu, fw::AcuProgram; port 0: the kernel picks a free port, the program prints it) against the
# simulated nodes (at neutral: a Preset from stow rises at 12.5 mm/s and would take minutes), driven by a
# small socket client (/usr/bin/python3): PING and STATUS replies, a bad command refused with ERR <code>
# <reason> and nothing changed, a Preset accepted and the reported position converging to it, a status
# subscription at 10 Hz, STOP, QUIT; a second hexacu whose allowlist excludes loopback refuses the client
# at connect; bad options exit 2 naming what was wrong. rt-check exits 0 on SIGTERM (the orderly stop
# systemctl asks for: drives quick-stopped, logs closed) and at the end of its duration, with the
# allocation trap armed throughout (it aborts on any heap call in the loop). About 25 s wall; one run, no
# second attempt: every wait ends on its event and has a generous wall-clock deadline (a loaded 2-core
# machine), no wall-clock timing is asserted (the 10 Hz stream is checked on the records' own clock).
# Arg: build dir. HEXACU=path tests another binary (e.g. build/static/hexacu, whose trap also sees libc).
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
bin=${HEXACU:-$build/hexacu}
sim=${HEXSIM:-$build/hexsim}
PY=/usr/bin/python3
tmp=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
[ -x "$bin" ] && [ -x "$sim" ] || { bad "$bin or $sim not built"; finish hexacu; exit; }
# Checks print "ok WHAT" or "FAIL: WHAT ..." (the client too); count FILE adds them up.
pass() { echo "ok $*"; }
fail() { echo "FAIL: $*"; }
count() {
  local l
  while IFS= read -r l; do
    case "$l" in "ok "*) ok ;; FAIL:*) cli_fail=$((cli_fail+1)); echo "$l" ;; *) echo "$l" ;; esac
  done <"$1"
}

# --- bad options: exit 2, the first stderr line names the bad value (then the usage) -----------------
# bad_opt DESCRIPTION WORD PROGRAM ARGS...: exit 2, nothing on stdout, stderr starts "hexacu: " or
# "hexsim: " and its first line contains WORD.
bad_opt() {
  local what=$1 word=$2; shift 2
  local out err rc
  out=$(timeout 20 "$@" 2>"$tmp/opt.err"); rc=$?; err=$(head -n 1 "$tmp/opt.err")
  if [ "$rc" -eq 2 ] && [ -z "$out" ] && [[ "$err" == "hexacu: "* || "$err" == "hexsim: "* || "$err" == "hexsim rt-check: "* ]] && grep -qF -- "$word" <<<"$err"; then pass "$what"
  else fail "$what: exit $rc (wanted 2), stdout '$out', first stderr line does not name '$word': $err"; fi
}
{
bad_opt "--listen without a port"      "'127.0.0.1'"      "$sim" rt-check 1 --listen 127.0.0.1
bad_opt "--listen port over 65535"     "127.0.0.1:70000"  "$sim" rt-check 1 --listen 127.0.0.1:70000
bad_opt "--listen host name"           "localhost:7700"   "$sim" rt-check 1 --listen localhost:7700
bad_opt "--allow prefix over 32"       "10.0.0.0/33"      "$sim" rt-check 1 --listen 127.0.0.1:0 --allow 10.0.0.0/33
bad_opt "--allow second item bad"      "'x'"              "$sim" rt-check 1 --listen 127.0.0.1:0 --allow 127.0.0.0/8,x
bad_opt "--allow without --listen"     "--listen"         "$sim" rt-check 1 --allow 127.0.0.0/8
bad_opt "--allow with --listen off"     "--listen"         "$sim" rt-check 1 --listen off --allow 127.0.0.0/8
bad_opt "--listen repeated"            "repeated option '--listen'" "$sim" rt-check 1 --listen 127.0.0.1:0 --listen 127.0.0.1:0
bad_opt "--listen without a value"     "--listen"         "$sim" rt-check 1 --listen
bad_opt "--start not stow or neutral"  "'zenith'"         "$sim" rt-check 1 --start zenith
bad_opt "--start with --bus"           "--start"          "$bin" --bus vcan0,vcan1 --start neutral
bad_opt "hexacu --rt-check moved"      "hexsim rt-check"  "$bin" --rt-check 1
bad_opt "hexacu --listen host name"    "localhost:7700"   "$bin" --bus vcan0,vcan1 --listen localhost:7700
} >"$tmp/opts.out"
count "$tmp/opts.out"
# A CAN interface that does not exist (yet): exit 5 (hexacu.service retries it), not a usage error's 2;
# a kernel without CAN (this host may be one): exit 2, naming the socket call. tests/socketcan has CAN.
if "$PY" -c 'import socket; socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)' 2>/dev/null; then
  expect_refusal 5 "hexacu: no such interface" "no such CAN interface nosuchcan0: No such device (exit 5)" \
    "$bin" --bus nosuchcan0,nosuchcan1 --listen off
else
  expect_bad_input "hexacu: no CAN in the kernel" "socket(PF_CAN) for nosuchcan0" "$bin" --bus nosuchcan0,nosuchcan1 --listen off
fi


# The client: prints "ok WHAT" or "FAIL: WHAT ..." per check.
cat >"$tmp/client.py" <<'PYEOF'
import re, socket, sys, time

port = int(sys.argv[1])
mode = sys.argv[2]
T0 = time.monotonic()

def say(good, what):
    print(("ok " if good else "FAIL: ") + what, flush=True)
    return good

class Client:
    def __init__(self):
        deadline = time.monotonic() + 20
        while True:
            try:
                self.s = socket.create_connection(("127.0.0.1", port), timeout=5)
                break
            except OSError:
                if time.monotonic() > deadline: raise
                time.sleep(0.2)
        self.buf = b""
        self.tlm = []
    def send(self, line):
        self.s.sendall(line.encode() + b"\n")
    def line(self, timeout=10.0):
        """Next line that is not a TLM record (those are kept in self.tlm), or None on timeout / close."""
        end = time.monotonic() + timeout
        while True:
            while b"\n" in self.buf:
                l, self.buf = self.buf.split(b"\n", 1)
                l = l.decode().rstrip("\r")
                if l.startswith("TLM "):
                    self.tlm.append((time.monotonic(), l))
                    continue
                return l
            left = end - time.monotonic()
            if left <= 0: return None
            self.s.settimeout(left)
            try:
                d = self.s.recv(4096)
            except socket.timeout:
                return None
            if not d: return None
            self.buf += d
    def ask(self, line, timeout=10.0):
        self.send(line)
        return self.line(timeout)

def fields(status):
    return dict(kv.split("=", 1) for kv in status.split()[2 if status.startswith("OK") else 1:] if "=" in kv)
def triple(f, key): return [float(x) for x in f[key].split(",")]
def angdiff(a, b): return abs((a - b + 180.0) % 360.0 - 180.0)

STATUS_RE = re.compile(r"^OK STATUS utc=\d+\.\d{6} t=\d+\.\d{3} tick=\d+ mode=[a-z]+ cmd=(-?\d+\.\d{7},){2}-?\d+\.\d{7} "
                       r"act=(-?\d+\.\d{7},){2}-?\d+\.\d{7} skypol=-?\d+\.\d{7},-?\d+\.\d{7} len=(\d+\.\d{6},){5}\d+\.\d{6} "
                       r"track_err_arcsec=\S+ ttl_s=\S+ faults=0x[0-9a-f]{8} control=(remote|local) track=\S+ "
                       r"onsource=[01] corr=0x[0-9a-f]{2} corrmode=(radio|optical) "
                       r"tgt=(\d+\.\d{6},){5}\d+\.\d{6} spd_mm_s=(-?\d+\.\d{3},){5}-?\d+\.\d{3} ferr_um=(-?\d+\.\d,){5}-?\d+\.\d "
                       r"corr_arcsec=(-?\d+\.\d{2},){6}-?\d+\.\d{2} dl_um=(-?\d+\.\d,){5}-?\d+\.\d safety=[A-Za-z]+ cause=[A-Za-z]+ "
                       r"hpc=[a-z]+ hpc_cause=[A-Za-z]+ eop=[a-z]+ log_drop=\d+ clock_steps=\d+ sky_behind_s=-?\d+\.\d{3} can=[a-z]+,[a-z]+$")

def first_record(c):
    """STATUS until the controller's first record is in (tick > 0): the loop runs, telemetry flows."""
    st, end = None, time.monotonic() + 15
    while time.monotonic() < end:
        st = c.ask("STATUS")
        if st and st.startswith("OK STATUS") and int(fields(st).get("tick", "0")) > 0: break
        time.sleep(0.2)
    return st

if mode == "status-only":  # a client outside the allowlist: refused at connect, before it takes a slot
    c = Client()
    r = c.line(10) or ""
    say(r == "ERR 20 client 127.0.0.1 is outside the allowlist: connection refused",
        "outside the allowlist: refused at connect with ERR 20 (%r)" % r)
    try:
        c.send("STOP")
        r = c.line(5)
    except OSError:
        r = None
    say(r is None, "outside the allowlist: the connection is closed, a STOP on it is not answered (%r)" % r)
    sys.exit(0)

c = Client()
r = c.ask("PING")
say(r == "OK PONG access=command control=remote", "PING -> OK PONG access=command control=remote (%r)" % r)

st = first_record(c)
say(bool(st) and STATUS_RE.match(st) is not None, "STATUS -> one OK STATUS line with every field of the ICD (%r)" % st)
f0 = fields(st or "OK STATUS")
say(f0.get("faults") == "0x00000000", "STATUS: no faults at start (%s)" % f0.get("faults"))

# Bad commands: each one ERR <code> <reason>, nothing changed.
for line, code, word in [("PRESET 10 20", 13, "el 20"), ("FOO", 10, "FOO"), ("PRESET 10 nan 0", 12, "nan"),
                         ("PRESET 10 40 0 7", 11, "PRESET"), ("SUBSCRIBE 11", 13, "11")]:
    r = c.ask(line) or ""
    say(re.match(r"^ERR %d \S" % code, r) is not None and word in r, "%r -> ERR %d naming %r (%r)" % (line, code, word, r))
time.sleep(0.5)
f1 = fields(c.ask("STATUS") or "OK STATUS")
say(f1.get("mode") == f0.get("mode") and f1.get("cmd") == f0.get("cmd") and "cmd" in f1,
    "after the bad commands: mode and commanded position unchanged (%s %s -> %s %s)" %
    (f0.get("mode"), f0.get("cmd"), f1.get("mode"), f1.get("cmd")))

# A Preset: OK when the controller took it, then the actual position converges to it (TLM stream).
target = (150.0, 86.0, 0.0)
r = c.ask("PRESET %g %g %g" % target)
say(r == "OK PRESET 150.0000000 86.0000000 0.0000000", "PRESET 150 86 0 -> OK PRESET (%r)" % r)
r = c.ask("SUBSCRIBE 10")
say(r == "OK SUBSCRIBE 10", "SUBSCRIBE 10 -> OK SUBSCRIBE 10 (%r)" % r)
c.tlm = []
conv, last, end = None, None, time.monotonic() + 45
while time.monotonic() < end and conv is None:
    c.line(0.5)
    for _, l in c.tlm[-3:]:
        f = fields(l)
        act = triple(f, "act")
        last = (f["mode"], act)
        if f["mode"] != "preset" and angdiff(act[0], target[0]) < 1e-3 and abs(act[1] - target[1]) < 1e-3 \
                and abs(act[2] - target[2]) < 1e-3:
            conv = (f["t"], act)
say(conv is not None, "Preset: actual position within 0.001 deg of 150/86/0 and the preset ended (45 s deadline) "
    "(last TLM: %s)" % (last,))
if conv: print("preset converged at t=%s s: act %s" % conv)

# The stream: TLM lines of the ICD, at 10 Hz of the record's own clock (t=), ticks increasing; read
# until 8 records are in (20 s deadline: a loaded host delays their delivery, not their clock).
c.tlm = []
end = time.monotonic() + 20
while len(c.tlm) < 8 and time.monotonic() < end:
    c.line(0.5)
ts = [float(fields(l)["t"]) for _, l in c.tlm]
ticks = [int(fields(l)["tick"]) for _, l in c.tlm]
gaps = sorted(b - a for a, b in zip(ts, ts[1:]))
med = gaps[len(gaps) // 2] if gaps else 0
say(len(ts) >= 8 and all(re.match(r"^TLM utc=\d+\.\d{6} t=", l) for _, l in c.tlm),
    "SUBSCRIBE 10: 8 TLM records of the ICD's form (%d in the 20 s deadline)" % len(ts))
# A late poll (a loaded host) may send the same record twice: ticks never go back, and most are new.
say(0.08 <= med <= 0.12 and all(b >= a for a, b in zip(ticks, ticks[1:])) and len(set(ticks)) >= 0.7 * len(ticks),
    "SUBSCRIBE 10: records 0.1 s apart on the record clock (median %.3f s), ticks not going back, %d of %d new"
    % (med, len(set(ticks)), len(ticks)))
r = c.ask("SUBSCRIBE 0")
say(r == "OK SUBSCRIBE 0", "SUBSCRIBE 0 -> OK SUBSCRIBE 0 (%r)" % r)
c.tlm = []
r = c.line(1.0)
say(r is None and not c.tlm, "after SUBSCRIBE 0: no more TLM (%d, %r)" % (len(c.tlm), r))

# STOP during a long move: OK STOP, the mount comes to rest short of the target and stays there.
r = c.ask("PRESET 300 80 -10")
say(r == "OK PRESET 300.0000000 80.0000000 -10.0000000", "second PRESET -> OK (%r)" % r)
moving, end = False, time.monotonic() + 10
a0 = triple(fields(c.ask("STATUS") or "OK STATUS act=0,0,0"), "act")
while time.monotonic() < end and not moving:
    time.sleep(0.3)
    a1 = triple(fields(c.ask("STATUS") or "OK STATUS act=0,0,0"), "act")
    moving = angdiff(a1[0], a0[0]) > 0.05 or abs(a1[1] - a0[1]) > 0.05
say(moving, "second PRESET: the mount moves (%s -> %s)" % (a0, a1))
r = c.ask("STOP")
say(r == "OK STOP", "STOP -> OK STOP (%r)" % r)
time.sleep(2.5)
fa = fields(c.ask("STATUS") or "OK STATUS act=0,0,0 mode=x")
time.sleep(1.0)
fb = fields(c.ask("STATUS") or "OK STATUS act=0,0,0 mode=x")
pa, pb = triple(fa, "act"), triple(fb, "act")
rest = all(abs(x - y) < 2e-3 for x, y in zip(pa, pb))  # deg in 1 s: holding, not slewing
short = angdiff(pb[0], 300.0) > 1.0 or abs(pb[1] - 80.0) > 1.0
say(rest and short and fb.get("mode") != "preset",
    "after STOP: at rest (%s -> %s), short of 300/80, mode %s" % (pa, pb, fb.get("mode")))

r = c.ask("QUIT")
say(r == "OK BYE", "QUIT -> OK BYE (%r)" % r)
say(c.line(5.0) is None, "QUIT: the server closes the connection")
PYEOF

# --- the runs ---------------------------------------------------------------------------------------
# The run: the main ACU (hexsim rt-check at neutral, TCS on a free port, stopped by SIGTERM after the
# clients; 120 s bounds it) with the full client session, and a second one (6 s, to its end) whose
# allowlist excludes loopback with the status-only client. Every
# check prints "ok WHAT" or "FAIL: WHAT ..."; counted at the end.
# wait_port LOG PID: the port from "hexacu: TCS interface on 127.0.0.1:PORT" (up to 20 s), or empty.
wait_port() {
  local log=$1 pid=$2 k port
  for k in $(seq 1 200); do
    port=$(sed -nE 's/^hexacu: TCS interface on 127\.0\.0\.1:([0-9]+) .*/\1/p' "$log" 2>/dev/null | head -n 1)
    [ -n "$port" ] && { echo "$port"; return; }
    kill -0 "$pid" 2>/dev/null || return
    sleep 0.1
  done
}
# wait_exit PID LOG ERR WHAT: bounded wait (130 s); exit 0, the exit line, no trap message, no fault.
# The trap aborts the program (SIGABRT, exit 134) with "alloc trap: heap call after init: ...".
wait_exit() {
  local pid=$1 log=$2 err=$3 what=$4 k rc
  for k in $(seq 1 1300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$pid" 2>/dev/null; then fail "$what still running 130 s later"; kill -9 "$pid"; fi
  wait "$pid"; rc=$?
  [ "$rc" -eq 0 ] && pass "$what exit 0" || fail "$what: exit $rc, wanted 0: $(tail -n 3 "$err")"
  grep -qE '^hexacu: exit 0 after [0-9]+ ticks' "$log" && pass "$what exit line" \
    || fail "$what: no 'hexacu: exit 0 after' line: $(grep -E '^hexacu: exit' "$log")"
  ! grep -q 'heap call after init' "$err" && pass "$what trap" || fail "$what: the allocation trap tripped: $(grep heap "$err")"
  ! grep -q 'safety fault' "$log" && pass "$what no fault" || fail "$what: $(grep 'safety fault' "$log" | head -n 3)"
}
attempt() {
  local d=$1 acu acu2 port port2 rc
  mkdir -p "$d"
  "$sim" rt-check 120 --start neutral --listen 127.0.0.1:0 >"$d/acu.log" 2>"$d/acu.err" &
  acu=$!; pids+=("$acu")
  port=$(wait_port "$d/acu.log" "$acu")
  if [ -z "$port" ]; then fail "hexacu did not print its TCS port: $(cat "$d/acu.log" "$d/acu.err")"; return; fi
  pass "port printed"
  # The same port twice: the second hexacu cannot listen (exit 2, the address and the reason).
  bad_opt "--listen on a port in use" "cannot listen on 127.0.0.1:$port: Address already in use" "$sim" rt-check 1 --listen "127.0.0.1:$port"
  timeout 100 "$PY" "$tmp/client.py" "$port" full >"$d/client.out" 2>&1; rc=$?
  cat "$d/client.out"
  [ "$rc" -eq 0 ] && pass "client" || fail "client exit $rc"

  "$sim" rt-check 6 --start neutral --listen 127.0.0.1:0 --allow 10.0.0.0/8 >"$d/acu2.log" 2>"$d/acu2.err" &
  acu2=$!; pids+=("$acu2")
  port2=$(wait_port "$d/acu2.log" "$acu2")
  if [ -n "$port2" ]; then
    grep -q "(allow 10.0.0.0/8)" "$d/acu2.log" && pass "allowlist printed" || fail "second hexacu does not print its allowlist: $(head -n 1 "$d/acu2.log")"
    timeout 30 "$PY" "$tmp/client.py" "$port2" status-only >"$d/client2.out" 2>&1; rc=$?
    cat "$d/client2.out"
    [ "$rc" -eq 0 ] && pass "status-only client" || fail "status-only client exit $rc"
    wait_exit "$acu2" "$d/acu2.log" "$d/acu2.err" "hexacu --allow 10.0.0.0/8"
  else
    fail "second hexacu did not print its TCS port: $(cat "$d/acu2.log" "$d/acu2.err")"
  fi
  kill -0 "$acu" 2>/dev/null && pass "running until stopped" || fail "hexsim rt-check 120 ended before SIGTERM"
  kill -TERM "$acu" 2>/dev/null
  wait_exit "$acu" "$d/acu.log" "$d/acu.err" "hexsim rt-check 120 --listen, SIGTERM"
  grep -qx 'hexacu: SIGTERM: drives stopped' "$d/acu.log" && pass "SIGTERM stop line" \
    || fail "no 'hexacu: SIGTERM: drives stopped' line: $(grep -E '^hexacu: (SIG|exit)' "$d/acu.log")"
  grep -qE '^hexacu: [0-9.]+ s control to the TCS: ok$' "$d/acu.log" && pass "hand-over" \
    || fail "no 'control to the TCS: ok' line: $(grep -i control "$d/acu.log")"
  ! grep -q 'command 0 submitted' "$d/acu.log" && pass "no default sequence" || fail "--listen without --sequence ran the default sequence"
}

# One run (no second attempt): rt-check allows 5 s of heartbeat silence, since its in-process nodes
# stall with the process on a loaded host.
attempt "$tmp/a1" >"$tmp/a1.out" 2>&1
count "$tmp/a1.out"
grep -h '^rt-check: ' "$tmp/a1/acu.log"

finish hexacu
