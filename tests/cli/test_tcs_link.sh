#!/usr/bin/env bash
# The TCS link under hostile clients, with real sockets against `hexsim serve` (docs/icd.md, "Client
# slots", "CORR LOAD"): 8 idle connections and a STOP still answered OK (the reserved slot), and its
# holder giving way once silent; a line followed by end of input (`echo STOP | nc -N`, Python
# shutdown(SHUT_WR)) executed and answered; the idle timeout closing a silent client but not a
# subscribed one; CORR LOAD: /dev/zero refused within 1 s while another client's PING is answered within
# 100 ms, paths outside the set directory refused (absolute, ../, a symbolic link out), a FIFO, a
# directory, a 100 MB file, NUL bytes and a duplicate key each refused with its reason, a valid set
# loaded; a 90 MB set loaded while another client's PINGs keep being answered, and the loop's worst tick
# over that run printed (docs/benchmarks.md). The deadlines are test deadlines with margin, each wait
# event driven (a reply or a close), no speed is asserted beyond them. About 20 s wall.
# Arg: build dir.
set -u
build=${1:-build}
source "$(dirname "$0")/lib.bash"
bin=$build/hexsim
PY=/usr/bin/python3
tmp=$(mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
[ -x "$bin" ] || { bad "$bin not built"; finish tcs_link; exit; }
count() {
  local l
  while IFS= read -r l; do
    case "$l" in "ok "*) ok; echo "$l" ;; FAIL:*) cli_fail=$((cli_fail+1)); echo "$l" ;; *) echo "$l" ;; esac
  done <"$1"
}

# --- the set directory ------------------------------------------------------------------------------
sets=$tmp/sets
mkdir -p "$sets/subdir"
"$PY" - "$sets" <<'PYEOF'
import sys
d = sys.argv[1]
L = (["begin corrections 1", "label test set", "begin pitch"] +
     [f"jack {i} 4.5 1.7 0 0 0 0 0 0 0 0 0 0" for i in range(1, 7)] + ["end pitch", "begin thermal"] +
     [f"sensors {i} 0.5 2.5 4.5" for i in range(1, 7)] + ["end thermal", "begin rotation"] +
     [f"beta_ref_deg {i} 10" for i in range(1, 7)] + ["end rotation", "begin it", "az_deg 0 90 200", "el_deg 30 60",
     "hexpol_deg 0"] + [f"node {a} {e} 1 0 0" for a in (1, 2, 3) for e in (1, 2)] + ["end it", "end corrections"])
text = "\n".join(L) + "\n"
open(f"{d}/valid.corr", "w").write(text)
open(f"{d}/dup.corr", "w").write(text.replace("label test set\n", "label test set\nlabel again\n"))
open(f"{d}/nul.corr", "wb").write(text.replace("begin pitch", "begin pi\0tch").encode())
# 90 MB: the valid set, then comment lines up to 90e6 bytes (parsed like any other line).
pad = "# " + "x" * 3997 + "\n"
with open(f"{d}/big90.corr", "w") as f:
    f.write(text)
    n = len(text)
    while n + len(pad) <= 90_000_000:
        f.write(pad)
        n += len(pad)
PYEOF
truncate -s 100000000 "$sets/big100.corr"
mkfifo "$sets/fifo.corr"
ln -s /etc/passwd "$sets/escape.corr"

# --- the client -------------------------------------------------------------------------------------
cat >"$tmp/client.py" <<'PYEOF'
import socket, sys, threading, time
port, mode = int(sys.argv[1]), sys.argv[2]

def say(good, what):
    print(("ok " if good else "FAIL: ") + what, flush=True)

def connect():
    return socket.create_connection(("127.0.0.1", port), timeout=10)

class C:
    def __init__(self):
        self.s, self.buf = connect(), b""
    def send(self, line):
        self.s.sendall(line.encode() + b"\n")
    def line(self, timeout=10.0):
        """The next non-TLM line, or None on timeout or close."""
        end = time.monotonic() + timeout
        while True:
            while b"\n" in self.buf:
                l, self.buf = self.buf.split(b"\n", 1)
                l = l.decode().rstrip("\r")
                if not l.startswith("TLM "): return l
            left = end - time.monotonic()
            if left <= 0: return None
            self.s.settimeout(left)
            try: d = self.s.recv(65536)
            except (socket.timeout, OSError): return None
            if not d: return None
            self.buf += d
    def ask(self, line, timeout=10.0):
        t0 = time.monotonic()
        self.send(line)
        r = self.line(timeout)
        return r, time.monotonic() - t0
    def closed_within(self, timeout):
        """True once the server closes the connection (EOF) within timeout s."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.s.settimeout(max(0.01, end - time.monotonic()))
            try: d = self.s.recv(65536)
            except socket.timeout: return False
            except OSError: return True
            if not d: return True
        return False

def half_closed(line, end=b"\n"):
    """Sends line (and its end), then shutdown(SHUT_WR): everything until the server closes."""
    s = connect()
    s.sendall(line.encode() + end)
    s.shutdown(socket.SHUT_WR)
    d = b""
    while True:
        x = s.recv(4096)
        if not x: break
        d += x
    return d.decode()

if mode == "slots":
    first = C()
    r, _ = first.ask("PING")
    say(r == "OK PONG access=command control=remote", "PING (%r)" % r)
    first.s.close()
    idle = [connect() for _ in range(8)]
    time.sleep(0.3)  # the server has accepted them (they hold all 8 ordinary slots)
    c = C()
    r, dt = c.ask("STOP")
    say(r == "OK STOP", "8 idle connections: a 9th client's STOP answered OK (%r, %.3f s)" % (r, dt))
    # The reserved slot's holder (c) has spoken; silent for over 1 s it gives way to the next client.
    early = C()
    r = early.line(5)
    say(r is not None and r.startswith("ERR 31 too many clients"), "10th client while the reserve holder just spoke: ERR 31 (%r)" % r)
    time.sleep(1.3)
    late = C()
    r, dt = late.ask("STOP")
    say(r == "OK STOP", "10th client once the holder was silent 1 s: STOP answered OK (%r)" % r)
    say(c.closed_within(5), "the silent reserve holder was closed for it")
    for s in idle: s.close()
    late.s.close()
    # A line then end of input: executed and answered before the close.
    d = half_closed("STOP")
    say(d == "OK STOP\r\n", "STOP then shutdown(SHUT_WR): answered (%r)" % d)
    d = half_closed("PING\nSTATUS")
    say(d.startswith("OK PONG") and "\r\nOK STATUS utc=" in d, "two lines then end of input: both answered (%r)" % d[:60])
    d = half_closed("PRESET 10 40", b"")  # no line end: a partial line at the end of input changes nothing
    say(d == "", "a partial line then end of input: nothing executed, nothing answered (%r)" % d)
    # The idle timeout (3 s here): a silent client is closed, a subscribed one is not.
    quiet, sub = C(), C()
    r, _ = sub.ask("SUBSCRIBE 2")
    say(r == "OK SUBSCRIBE 2", "SUBSCRIBE 2 (%r)" % r)
    t0 = time.monotonic()
    closed = quiet.closed_within(10)
    dt = time.monotonic() - t0
    say(closed and dt > 2.0, "a silent client closed by the 3 s idle timeout (after %.1f s)" % dt)
    r, _ = sub.ask("PING")
    say(r is not None and r.startswith("OK PONG"), "the subscribed client is still served after the timeout (%r)" % r)

elif mode == "files":
    c = C()
    def load(name, want, what, timeout=10.0):
        r, dt = c.ask("CORR LOAD " + name, timeout)
        say(r is not None and want in r, "%s: %r (%.2f s)" % (what, r, dt))
    load("/etc/passwd", "ERR 50 CORR LOAD: '/etc/passwd' is outside the set directory", "an absolute path outside")
    load("../../../../etc/passwd", "is outside the set directory", "../ out of the directory")
    load("escape.corr", "ERR 50 CORR LOAD: 'escape.corr' is outside the set directory", "a symbolic link out of the directory")
    load("fifo.corr", "a FIFO, not a regular file", "a FIFO")
    load("subdir", "a directory, not a regular file", "a directory")
    load("big100.corr", "file of 100000000 bytes is over the 96000000-byte limit", "a 100 MB file")
    load("nul.corr", "ERR 50 CORR LOAD: line 3: NUL byte at column 9", "NUL bytes")
    load("dup.corr", "ERR 50 CORR LOAD: line 3: duplicate key 'label'", "a duplicate key")
    load("valid.corr", "OK CORR LOAD valid.corr", "a valid set")
    # 90 MB: the reply when parsing ends; meanwhile another client's PINGs are answered and a second
    # CORR LOAD is told to wait.
    p, other = C(), C()
    lat, stop = [], threading.Event()
    def pinger():
        while not stop.is_set():
            r, dt = p.ask("PING", 5)
            lat.append(dt if r and r.startswith("OK PONG") else 99.0)
            time.sleep(0.05)
    t = threading.Thread(target=pinger); t.start()
    time.sleep(0.2)
    t0 = time.monotonic()
    c.send("CORR LOAD big90.corr")
    time.sleep(0.05)
    r2, _ = other.ask("CORR LOAD valid.corr", 5)
    r = c.line(120)
    dt = time.monotonic() - t0
    stop.set(); t.join()
    say(r == "OK CORR LOAD big90.corr", "the 90 MB set loaded (%r, %.2f s)" % (r, dt))
    say(r2 is not None and r2.startswith("ERR 31 CORR LOAD: a set is loading"), "a second CORR LOAD meanwhile: ERR 31 (%r)" % r2)
    say(len(lat) >= 3 and max(lat) < 1.0, "PINGs during the load: %d answered, slowest %.3f s" % (len(lat), max(lat) if lat else -1))

elif mode == "zero":  # --set-dir /dev
    c, p = C(), C()
    t0 = time.monotonic()
    c.send("CORR LOAD zero")
    r2, dt2 = p.ask("PING", 5)
    r = c.line(5)
    dt = time.monotonic() - t0
    say(r is not None and r.startswith("ERR 50 CORR LOAD: 'zero': a character device, not a regular file") and dt < 1.0,
        "CORR LOAD /dev/zero refused within 1 s (%r, %.3f s)" % (r, dt))
    say(r2 is not None and r2.startswith("OK PONG") and dt2 < 0.1, "another client's PING meanwhile within 100 ms (%.3f s)" % dt2)
PYEOF

# start_serve LOG ARGS...: starts hexsim serve on a free port; sets $port, appends the pid.
start_serve() {
  local log=$1; shift
  "$bin" serve --listen 127.0.0.1:0 --start neutral "$@" >"$log" 2>&1 &
  pids+=($!)
  port=""
  for _ in $(seq 100); do
    port=$(grep -oE 'listening on 127\.0\.0\.1:[0-9]+' "$log" | grep -oE '[0-9]+$')
    [ -n "$port" ] && break
    sleep 0.1
  done
}
stop_serve() {  # LOG: SIGTERM, then the exit within 30 s (a load in progress is bounded)
  local pid=${pids[-1]}
  kill -TERM "$pid"
  for _ in $(seq 300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$pid" 2>/dev/null; then bad "hexsim serve ignored SIGTERM"; kill -9 "$pid"; else ok; fi
  wait "$pid" 2>/dev/null
}

start_serve "$tmp/a.log" --set-dir "$sets" --idle-timeout 3
if [ -z "$port" ]; then bad "hexsim serve did not start: $(cat "$tmp/a.log")"; finish tcs_link; exit; fi
timeout 60 "$PY" "$tmp/client.py" "$port" slots >"$tmp/slots.out" 2>&1 || echo "FAIL: slots client exit $?" >>"$tmp/slots.out"
count "$tmp/slots.out"
r=$(echo STOP | timeout 10 nc -N 127.0.0.1 "$port" | tr -d '\r')
[ "$r" = "OK STOP" ] && ok || bad "echo STOP | nc -N: '$r'"
timeout 180 "$PY" "$tmp/client.py" "$port" files >"$tmp/files.out" 2>&1 || echo "FAIL: files client exit $?" >>"$tmp/files.out"
count "$tmp/files.out"
stop_serve
grep "worst tick" "$tmp/a.log" | sed 's/^/during the run with the 90 MB load: /'

start_serve "$tmp/b.log" --set-dir /dev
if [ -n "$port" ]; then
  timeout 30 "$PY" "$tmp/client.py" "$port" zero >"$tmp/zero.out" 2>&1 || echo "FAIL: zero client exit $?" >>"$tmp/zero.out"
  count "$tmp/zero.out"
  stop_serve
else bad "hexsim serve --set-dir /dev did not start: $(cat "$tmp/b.log")"; fi

# Options: a set directory that is not one, a bad idle timeout: exit 2, one line.
expect_bad_input "--set-dir not a directory" "is not a directory" "$bin" serve --listen 127.0.0.1:0 --set-dir "$sets/valid.corr" --duration 1
expect_bad_input "--idle-timeout not a number" "--idle-timeout is not a number" "$bin" serve --listen 127.0.0.1:0 --idle-timeout x --duration 1
finish tcs_link
