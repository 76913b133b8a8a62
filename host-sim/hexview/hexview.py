#!/usr/bin/python3
"""hexview: the live engineering view's gateway (docs/liveview.md).

One TCS client of the ACU (docs/icd.md: SUBSCRIBE at up to 10 Hz, PING to keep the session alive)
fanned out to any number of browsers over HTTP + WebSocket (aiohttp, Debian's python3-aiohttp).
Read-only unless started with --control; then the page's commands (Preset, Track RA/Dec, Offset,
Stop, Stow, fault reset) are passed through, one line each, and the ACU's own allowlist applies.
Each browser has a bounded queue: a slow one loses its oldest frames and never delays the others
or the ACU link.
"""
import argparse
import asyncio
import collections
import json
import os
import re
import socket
import stat
import subprocess
import sys
import time

from aiohttp import WSMsgType, web

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
GEOMETRY_MAX_BYTES = 64 * 1024
HISTORY_S = 300.0          # tracking error and jack lengths kept for a new browser (s)
EVENTS_KEPT = 200
NUMBER = re.compile(r"^[+-]?[0-9]+(\.[0-9]+)?([eE][+-]?[0-9]+)?$")
# verb -> (ICD words, number of numeric arguments allowed (min, max))
COMMANDS = {
    "PRESET": ("PRESET", 2, 3),
    "TRACK": ("TRACK RADEC", 2, 2),
    "OFFSET": ("OFFSET", 2, 3),
    "STOP": ("STOP", 0, 0),
    "STOW": ("STOW", 0, 0),
    "RESET": ("RESET", 0, 0),
}


class GeometryError(Exception):
    pass


def parse_geometry(text, name):
    """The `hextool geometry` format: the joints (m), the rotation point and the jack limits."""
    g = {"base": [None] * 6, "platform": [None] * 6}
    for no, raw in enumerate(text.splitlines(), 1):
        w = raw.split("#", 1)[0].split()
        if not w:
            continue
        where = "%s:%d" % (name, no)
        try:
            if w[0] in ("base", "platform") and len(w) == 5:
                i = int(w[1])
                if not 1 <= i <= 6:
                    raise GeometryError("%s: %s joint %d is not 1..6" % (where, w[0], i))
                g[w[0]][i - 1] = [float(v) for v in w[2:5]]
            elif w[0] == "rotation_point" and len(w) == 4:
                g["rotation_point"] = [float(v) for v in w[1:4]]
            elif w[0] == "leg_range" and len(w) == 3:
                g["leg_min_m"], g["leg_max_m"] = float(w[1]), float(w[2])
            elif w[0] in ("stow", "neutral") and len(w) == 2:
                g[w[0] + "_m"] = float(w[1])
        except ValueError:
            raise GeometryError("%s: '%s' has a value that is not a number" % (where, raw.strip()))
    for k in ("rotation_point", "leg_min_m", "leg_max_m"):
        if k not in g:
            raise GeometryError("%s: no %s line" % (name, k))
    for k in ("base", "platform"):
        if None in g[k]:
            raise GeometryError("%s: %s joint %d missing" % (name, k, g[k].index(None) + 1))
    return g


def load_geometry(args):
    if args.geometry:
        try:
            st = os.stat(args.geometry)
        except OSError as e:
            raise GeometryError("%s: cannot read: %s" % (args.geometry, e.strerror))
        if not stat.S_ISREG(st.st_mode):
            raise GeometryError("%s: not a regular file" % args.geometry)
        if st.st_size > GEOMETRY_MAX_BYTES:
            raise GeometryError("%s: %d bytes, more than %d" % (args.geometry, st.st_size, GEOMETRY_MAX_BYTES))
        with open(args.geometry, encoding="ascii", errors="replace") as f:
            return parse_geometry(f.read(GEOMETRY_MAX_BYTES), args.geometry)
    try:
        out = subprocess.run([args.hextool, "geometry"], capture_output=True, text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError) as e:
        raise GeometryError("%s geometry: %s" % (args.hextool, e))
    return parse_geometry(out[:GEOMETRY_MAX_BYTES], args.hextool + " geometry")


def parse_tlm(line):
    """'TLM k=v k=v,v ...' -> dict; numbers as floats, comma lists as lists of floats."""
    rec = {}
    for tok in line.split()[1:]:
        k, sep, v = tok.partition("=")
        if not sep:
            continue
        if "," in v:
            try:
                rec[k] = [float(x) for x in v.split(",")]
            except ValueError:
                rec[k] = v
        else:
            try:
                rec[k] = int(v, 16) if v.startswith("0x") else float(v)
            except ValueError:
                rec[k] = v
    return rec


class ClientQueue:
    """A browser's outgoing frames: at most `cap`, the oldest dropped when full (and counted)."""

    def __init__(self, cap):
        self.q = collections.deque()
        self.cap = cap
        self.dropped = 0
        self.sent = 0
        self.ready = asyncio.Event()

    def put(self, msg):
        if len(self.q) >= self.cap:
            self.q.popleft()
            self.dropped += 1
        self.q.append(msg)
        self.ready.set()

    def take(self):
        msg = self.q.popleft()
        if not self.q:
            self.ready.clear()
        return msg


class Gateway:
    def __init__(self, args, geometry):
        self.args = args
        self.geometry = geometry
        self.clients = {}            # id -> ClientQueue
        self.next_client = 1
        self.latest = None           # newest frame (dict)
        self.frames_in = 0
        self.link_up = False
        self.link_since = time.time()
        self.reconnects = 0
        self.history = collections.deque()  # (utc s, track_err arcsec)
        self.events = collections.deque(maxlen=EVENTS_KEPT)
        self.pending = collections.deque()   # futures of replies, in command order
        self.writer = None
        self.seq = 0

    # ---- fan-out -------------------------------------------------------------------------
    def broadcast(self, msg):
        text = json.dumps(msg, separators=(",", ":"))
        for q in self.clients.values():
            q.put(text)

    def event(self, text, level="info"):
        e = {"utc": time.time(), "text": text, "level": level}
        self.events.append(e)
        self.broadcast({"type": "event", **e})

    # ---- the ACU link --------------------------------------------------------------------
    def on_record(self, rec):
        prev = self.latest
        self.seq += 1
        rec["seq"] = self.seq
        self.latest = rec
        self.frames_in += 1
        utc = rec.get("utc", time.time())
        if isinstance(rec.get("track_err_arcsec"), float):
            self.history.append((utc, rec["track_err_arcsec"], rec.get("len")))
        while self.history and self.history[0][0] < utc - HISTORY_S:
            self.history.popleft()
        if prev is None or prev.get("mode") != rec.get("mode"):
            self.event("mode %s" % rec.get("mode"))
        if prev is not None and prev.get("faults") != rec.get("faults"):
            self.event("faults 0x%08x" % int(rec.get("faults", 0)), "fault" if rec.get("faults") else "info")
        if prev is None or prev.get("safety") != rec.get("safety"):
            if prev is not None or rec.get("safety") not in (None, "Normal"):
                self.event("safety %s (cause %s)" % (rec.get("safety"), rec.get("cause")),
                           "info" if rec.get("safety") == "Normal" else "fault")
        if prev is not None and prev.get("control") != rec.get("control"):
            self.event("control %s" % rec.get("control"))
        self.broadcast({"type": "tlm", "rec": rec})

    def on_link(self, up, why=""):
        self.link_up = up
        self.link_since = time.time()
        self.broadcast({"type": "link", "up": up, "acu": self.args.acu, "why": why})
        self.event("ACU %s %s%s" % (self.args.acu, "connected" if up else "disconnected", (": " + why) if why else ""),
                   "info" if up else "fault")

    async def acu_loop(self):
        host, port = self.args.acu.rsplit(":", 1)
        delay = 0.2
        while True:
            try:
                reader, writer = await asyncio.wait_for(asyncio.open_connection(host, int(port)), 2.0)
            except (OSError, asyncio.TimeoutError):
                await asyncio.sleep(delay)
                delay = min(delay * 2, 2.0)
                continue
            delay = 0.2
            self.writer = writer
            sub = asyncio.get_running_loop().create_future()
            self.pending.append(sub)
            writer.write(b"SUBSCRIBE %d\n" % self.args.rate)
            keep = asyncio.create_task(self.keepalive())
            why = "closed by the ACU"
            try:
                first = True
                while True:
                    line = await reader.readline()
                    if not line:
                        break
                    if len(line) > 4096:
                        why = "line over 4096 bytes"
                        break
                    text = line.decode("ascii", "replace").rstrip("\r\n")
                    if text.startswith("TLM "):
                        self.on_record(parse_tlm(text))
                    elif self.pending:
                        fut = self.pending.popleft()
                        if not fut.done():
                            fut.set_result(text)
                    if first and sub.done():
                        first = False
                        if not sub.result().startswith("OK SUBSCRIBE"):
                            why = "SUBSCRIBE refused: " + sub.result()
                            break
                        self.reconnects += 1
                        self.on_link(True)
            except (OSError, asyncio.IncompleteReadError, ValueError) as e:
                why = str(e) or e.__class__.__name__
            keep.cancel()
            self.writer = None
            writer.close()
            while self.pending:
                fut = self.pending.popleft()
                if not fut.done():
                    fut.set_result("ERR link lost before the ACU replied")
            if self.link_up:
                self.on_link(False, why)
            await asyncio.sleep(delay)

    async def send_line(self, line, timeout=3.0):
        """One ICD line to the ACU; its one reply (or a gateway error)."""
        if self.writer is None:
            return "ERR gateway: not connected to the ACU"
        fut = asyncio.get_running_loop().create_future()
        self.pending.append(fut)
        self.writer.write(line.encode("ascii") + b"\n")
        try:
            return await asyncio.wait_for(asyncio.shield(fut), timeout)
        except asyncio.TimeoutError:
            return "ERR gateway: no reply from the ACU in %.0f s" % timeout

    async def keepalive(self):
        # The subscription streams to us; a PING now and then is input, so that the ACU's idle
        # timeout (if any) sees a live client, and a dead link is found. None while a command's reply
        # is awaited: the ACU answers a PING at once, before a PRESET or TRACK being planned (docs/icd.md),
        # and the replies are matched to the lines in the order they were sent.
        while True:
            await asyncio.sleep(self.args.ping_s)
            if not self.pending:
                await self.send_line("PING")

    # ---- browsers ------------------------------------------------------------------------
    def command_line(self, msg):
        """The ICD line for a page command, or (None, reason)."""
        verb = str(msg.get("verb", "")).upper()
        if verb not in COMMANDS:
            return None, "unknown command '%s' (the page sends %s)" % (verb[:20], ", ".join(COMMANDS))
        words, nmin, nmax = COMMANDS[verb]
        args = [str(a).strip() for a in msg.get("args", []) if str(a).strip() != ""]
        if not nmin <= len(args) <= nmax:
            return None, "%s takes %d..%d numbers, got %d" % (verb, nmin, nmax, len(args))
        for i, a in enumerate(args):
            if not NUMBER.match(a) or len(a) > 32:
                return None, "%s argument %d '%s' is not a decimal number" % (verb, i + 1, a[:32])
        return " ".join([words] + args), None

    async def handle_command(self, cid, msg, q):
        line, why = self.command_line(msg)
        if line is None:
            reply = "ERR gateway: " + why
        elif not self.args.control:
            reply = "ERR gateway: read-only (started without --control): %s not sent" % line
        else:
            reply = await self.send_line(line)
        q.put(json.dumps({"type": "reply", "id": msg.get("id"), "line": line, "reply": reply}))
        self.event("browser %d: %s -> %s" % (cid, line or msg.get("verb"), reply),
                   "info" if reply.startswith("OK") else "fault")

    async def ws_handler(self, request):
        origin = request.headers.get("Origin")
        if self.args.control and origin is not None and origin != "http://" + request.host:
            # Another site's page in the operator's browser must not command the mount through us.
            return web.Response(status=403, text="hexview: WebSocket from origin %s refused (control enabled)\n" % origin[:100])
        if len(self.clients) >= self.args.max_clients:
            return web.Response(status=503, text="hexview: more than %d browsers\n" % self.args.max_clients)
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=4096)
        await ws.prepare(request)
        sock = request.transport.get_extra_info("socket") if request.transport else None
        if sock is not None:
            # A small kernel buffer per browser: a stalled one shows up as a full queue within
            # seconds (its frames dropped) instead of megabytes buffered for it.
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.args.sndbuf)
        cid = self.next_client
        self.next_client += 1
        q = ClientQueue(self.args.queue)
        q.put(json.dumps({"type": "hello", "client": cid, "control": self.args.control, "acu": self.args.acu,
                          "link": self.link_up, "geometry": self.geometry, "rate_hz": self.args.rate,
                          "history": list(self.history), "events": list(self.events)}))
        if self.latest is not None:
            q.put(json.dumps({"type": "tlm", "rec": self.latest}))
        self.clients[cid] = q
        sender = asyncio.create_task(self.sender(ws, q))
        try:
            async for m in ws:
                if m.type != WSMsgType.TEXT:
                    continue
                try:
                    msg = json.loads(m.data)
                except ValueError:
                    continue
                if isinstance(msg, dict) and msg.get("type") == "cmd":
                    asyncio.create_task(self.handle_command(cid, msg, q))
        finally:
            sender.cancel()
            del self.clients[cid]
        return ws

    async def sender(self, ws, q):
        try:
            while not ws.closed:
                await q.ready.wait()
                while q.q:
                    await ws.send_str(q.take())
                    q.sent += 1
        except (ConnectionError, RuntimeError, asyncio.CancelledError):
            pass

    async def stats(self, request):
        return web.json_response({
            "acu": self.args.acu, "link": self.link_up, "frames_in": self.frames_in, "connects": self.reconnects,
            "control": self.args.control, "latest": self.latest,
            "clients": {str(k): {"queued": len(q.q), "sent": q.sent, "dropped": q.dropped} for k, q in self.clients.items()},
        })


def make_app(gw, args):
    app = web.Application()
    web_dir = os.path.join(HERE, "web")
    mods = args.modules

    async def index(request):
        return web.FileResponse(os.path.join(web_dir, "index.html"))

    async def no_icon(request):
        return web.Response(status=204)

    app.router.add_get("/", index)
    app.router.add_get("/favicon.ico", no_icon)
    app.router.add_get("/ws", gw.ws_handler)
    app.router.add_get("/stats", gw.stats)
    app.router.add_static("/static/", web_dir)
    app.router.add_static("/vendor/three/", os.path.join(mods, "three"))
    app.router.add_static("/vendor/uplot/", os.path.join(mods, "uplot", "dist"))
    return app


def die(text):
    """Bad options or files: one line on stderr naming what was wrong, exit 2."""
    print(text, file=sys.stderr)
    sys.exit(2)


def addr_port(text, what):
    m = re.match(r"^(\d+\.\d+\.\d+\.\d+):(\d+)$", text)
    if not m or int(m.group(2)) > 65535:
        die("hexview: %s is not A.B.C.D:PORT: '%s'" % (what, text))
    return m.group(1), int(m.group(2))


def main(argv=None):
    p = argparse.ArgumentParser(prog="hexview", description=__doc__.split("\n")[0])
    p.add_argument("--acu", default="127.0.0.1:7700", help="the ACU's TCS address (default 127.0.0.1:7700)")
    p.add_argument("--listen", default="127.0.0.1:8700", help="where browsers connect (default 127.0.0.1:8700)")
    p.add_argument("--control", action="store_true", help="pass the page's commands to the ACU (default: read-only)")
    p.add_argument("--rate", type=int, default=10, help="subscription rate, 1..10 Hz (default 10)")
    p.add_argument("--geometry", help="mount geometry file (hextool geometry format)")
    p.add_argument("--hextool", default=os.path.join(ROOT, "build", "hextool"),
                   help="without --geometry: the default geometry from HEXTOOL geometry")
    p.add_argument("--modules", default=os.path.join(ROOT, "build", "npm", "node_modules"),
                   help="node_modules with three and uplot (make deps)")
    p.add_argument("--queue", type=int, default=16, help="frames queued per browser before the oldest is dropped")
    p.add_argument("--max-clients", type=int, default=64)
    p.add_argument("--sndbuf", type=int, default=32768, help="kernel send buffer per browser (bytes)")
    p.add_argument("--ping-s", type=float, default=5.0, help="PING interval on the ACU link (s)")
    args = p.parse_args(argv)
    addr_port(args.acu, "--acu")
    host, port = addr_port(args.listen, "--listen")
    if not 1 <= args.rate <= 10:
        die("hexview: --rate %d is outside 1..10 Hz" % args.rate)
    if args.queue < 1:
        die("hexview: --queue must be at least 1")
    for f in ("three/build/three.module.js", "uplot/dist/uPlot.esm.js"):
        if not os.path.isfile(os.path.join(args.modules, f)):
            die("hexview: %s missing: run make deps (npm ci)" % os.path.join(args.modules, f))
    try:
        geometry = load_geometry(args)
    except GeometryError as e:
        die("hexview: %s" % e)
    gw = Gateway(args, geometry)

    async def run():
        app = make_app(gw, args)
        runner = web.AppRunner(app, access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, host, port)
        await site.start()
        bound = runner.addresses[0][1] if runner.addresses else port
        print("hexview: http://%s:%d/ for the ACU at %s, %s" % (host, bound, args.acu,
              "control enabled" if args.control else "read-only"), flush=True)
        await gw.acu_loop()

    try:
        asyncio.run(run())
    except KeyboardInterrupt:
        pass
    except OSError as e:
        die("hexview: cannot listen on %s: %s" % (args.listen, e.strerror))


if __name__ == "__main__":
    main()
