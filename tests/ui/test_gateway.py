#!/usr/bin/python3
"""hexview's gateway without a browser: a fake ACU that streams TLM records at 50 times the ICD's 10 Hz,
one browser client that reads everything and one that never reads. The stalled one loses its
oldest frames (bounded queue); the reading one and the ACU link are not delayed. Also: the
read-only refusal, the command filter, the Origin check with control enabled, geometry errors.
Last line: "gateway: N passed, M failed".
usage: tests/ui/test_gateway.py BUILD_DIR
"""
import asyncio
import base64
import json
import os
import socket
import subprocess
import sys
import tempfile
import time

import aiohttp

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "host-sim", "hexview"))
import hexview  # noqa: E402

BUILD = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "build")
passed = failed = 0


def check(name, ok, detail=""):
    global passed, failed
    if ok:
        passed += 1
    else:
        failed += 1
    detail = str(detail).replace("\n", "\\n") if detail else ""
    print("%s %s%s" % ("PASS" if ok else "FAIL", name, (": " + detail) if detail else ""), flush=True)


TLM = ("TLM utc=%.6f t=%.3f tick=%d mode=track cmd=1.0,60.0,0.0 act=1.0,60.0,0.0 skypol=0.0,0.0 "
       "len=4.9,4.9,4.9,4.9,4.9,4.9 track_err_arcsec=0.100 ttl_s=-1.0 faults=0x00000000 control=remote track=controller "
       "onsource=1 corr=0x00 corrmode=radio tgt=4.9,4.9,4.9,4.9,4.9,4.9 spd_mm_s=0,0,0,0,0,0 ferr_um=0,0,0,0,0,0 "
       "corr_arcsec=0,0,0,0,0,0,0 dl_um=0,0,0,0,0,0 safety=Normal cause=None\r\n")


class FakeAcu:
    """Answers SUBSCRIBE/PING/STOP like the ICD and streams N records at 500 per second."""

    def __init__(self, records, preset_delay_s=0.0):
        self.records = records
        self.preset_delay_s = preset_delay_s  # a PRESET's reply that late (the ACU's planning), PING at once
        self.lines_in = []
        self.sent = 0
        self.blocked_s = 0.0
        self.done = asyncio.Event()

    async def handle(self, reader, writer):
        streaming = None
        while True:
            line = await reader.readline()
            if not line:
                break
            text = line.decode().strip()
            self.lines_in.append(text)
            if text.startswith("SUBSCRIBE"):
                writer.write(b"OK SUBSCRIBE 10\r\n")
                streaming = asyncio.create_task(self.stream(writer))
            elif text == "PING":
                writer.write(b"OK PONG access=command control=remote\r\n")
            elif text.startswith("PRESET") and self.preset_delay_s > 0:
                asyncio.get_running_loop().call_later(self.preset_delay_s, writer.write, b"OK PRESET\r\n")
            else:
                writer.write(("OK %s\r\n" % text.split()[0]).encode())
        if streaming:
            streaming.cancel()

    async def stream(self, writer):
        t0 = time.time()
        for k in range(self.records):
            writer.write((TLM % (t0 + k * 0.001, k * 0.001, k)).encode())
            self.sent += 1
            if k % 10 == 9:  # 500 records/s: 50 times the ICD's 10 Hz
                t = time.monotonic()
                await writer.drain()  # time the ACU side waits for the gateway to read
                self.blocked_s += time.monotonic() - t
                await asyncio.sleep(0.02)
        self.done.set()


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


async def stalled_client(port):
    """A WebSocket handshake by hand, a tiny receive buffer, and then no reading at all."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(("GET /ws HTTP/1.1\r\nHost: 127.0.0.1:%d\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\n\r\n" % (port, key)).encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(1)
    return s, head.split(b"\r\n")[0].decode()


async def run_gateway(args):
    p = await asyncio.create_subprocess_exec(
        "/usr/bin/python3", os.path.join(ROOT, "host-sim", "hexview", "hexview.py"), *args,
        "--hextool", os.path.join(BUILD, "hextool"), "--modules", os.path.join(BUILD, "npm", "node_modules"),
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT)
    line = (await asyncio.wait_for(p.stdout.readline(), 15)).decode()
    return p, line


async def slow_client_test():
    records = 2000
    acu = FakeAcu(records)
    server = await asyncio.start_server(acu.handle, "127.0.0.1", 0)
    acu_port = server.sockets[0].getsockname()[1]
    web_port = free_port()
    gw, banner = await run_gateway(["--acu", "127.0.0.1:%d" % acu_port, "--listen", "127.0.0.1:%d" % web_port,
                                    "--queue", "16", "--ping-s", "0.5"])
    check("gateway starts", "hexview: http://127.0.0.1:%d/" % web_port in banner, banner.strip())
    try:
        stalled, status = await stalled_client(web_port)
        check("stalled browser's WebSocket accepted", "101" in status, status)
        got = []
        async with aiohttp.ClientSession() as sess:
            async with sess.ws_connect("http://127.0.0.1:%d/ws" % web_port) as ws:
                async def reader():
                    async for m in ws:
                        msg = json.loads(m.data)
                        if msg["type"] == "tlm":
                            got.append(msg["rec"]["tick"])
                task = asyncio.create_task(reader())
                await asyncio.wait_for(acu.done.wait(), 30)
                await asyncio.sleep(1.0)
                async with sess.get("http://127.0.0.1:%d/stats" % web_port) as r:
                    stats = await r.json()
                task.cancel()
        frames_in = stats["frames_in"]
        check("the gateway read every record the ACU sent", frames_in == records, "%d of %d" % (frames_in, records))
        check("the ACU side waited little for the gateway (< 2 s over %d records)" % records, acu.blocked_s < 2.0,
              "%.3f s" % acu.blocked_s)
        clients = stats["clients"]
        stalled_c = min(clients.values(), key=lambda c: c["sent"])
        check("the stalled browser's queue stays bounded (16 frames)", stalled_c["queued"] <= 16, stalled_c)
        check("the stalled browser lost frames (oldest dropped)", stalled_c["dropped"] > records // 2, stalled_c)
        ticks = sorted(set(got))
        check("the reading browser got nearly every frame (>= 95 %)", len(ticks) >= 0.95 * records,
              "%d of %d" % (len(ticks), records))
        check("the reading browser's frames in order", got == sorted(got))
        check("PINGs keep the ACU session alive (one every 0.5 s here)", acu.lines_in.count("PING") >= 2, acu.lines_in[:6])
        check("one ACU session: one SUBSCRIBE", acu.lines_in.count("SUBSCRIBE 10") == 1, acu.lines_in[:3])

        # Read-only: nothing but SUBSCRIBE and PING reaches the ACU.
        async with aiohttp.ClientSession() as sess:
            async with sess.ws_connect("http://127.0.0.1:%d/ws" % web_port) as ws:
                await ws.send_str(json.dumps({"type": "cmd", "id": 7, "verb": "STOW", "args": []}))
                reply = None
                async for m in ws:
                    msg = json.loads(m.data)
                    if msg["type"] == "reply":
                        reply = msg
                        break
        check("read-only gateway refuses STOW", reply and reply["id"] == 7 and reply["reply"].startswith("ERR gateway: read-only"),
              reply)
        check("nothing but SUBSCRIBE and PING reached the ACU", set(acu.lines_in) <= {"SUBSCRIBE 10", "PING"},
              sorted(set(acu.lines_in)))
        stalled.close()
    finally:
        gw.terminate()
        await gw.wait()
        server.close()


async def control_test():
    acu = FakeAcu(20)
    server = await asyncio.start_server(acu.handle, "127.0.0.1", 0)
    acu_port = server.sockets[0].getsockname()[1]
    web_port = free_port()
    gw, banner = await run_gateway(["--acu", "127.0.0.1:%d" % acu_port, "--listen", "127.0.0.1:%d" % web_port, "--control"])
    try:
        await asyncio.sleep(0.5)
        async with aiohttp.ClientSession() as sess:
            async with sess.ws_connect("http://127.0.0.1:%d/ws" % web_port) as ws:
                for k, (verb, args) in enumerate([("PRESET", ["120", "60", "0"]), ("STOP", []), ("PRESET", ["1;STOW"]),
                                                  ("PRESET", ["1", "2\nSTOW"]), ("QUIT", [])]):
                    await ws.send_str(json.dumps({"type": "cmd", "id": k, "verb": verb, "args": args}))
                replies = {}
                async for m in ws:
                    msg = json.loads(m.data)
                    if msg["type"] == "reply":
                        replies[msg["id"]] = msg["reply"]
                        if len(replies) == 5:
                            break
            r = await sess.ws_connect("http://127.0.0.1:%d/ws" % web_port, headers={"Origin": "http://evil.example"})
            foreign = "accepted"
            await r.close()
    except aiohttp.WSServerHandshakeError as e:
        foreign = e.status
    finally:
        gw.terminate()
        await gw.wait()
        server.close()
    check("control: PRESET passed through, the ACU's reply returned", replies.get(0) == "OK PRESET", replies.get(0))
    check("control: STOP passed through", replies.get(1) == "OK STOP", replies.get(1))
    check("a non-number argument is refused by the gateway", replies.get(2, "").startswith("ERR gateway: PRESET takes")
          or "not a decimal number" in replies.get(2, ""), replies.get(2))
    check("a line break inside an argument never reaches the ACU", "not a decimal number" in replies.get(3, "")
          and "STOW" not in acu.lines_in, replies.get(3))
    check("a command outside the page's set is refused (QUIT)", replies.get(4, "").startswith("ERR gateway: unknown command"),
          replies.get(4))
    check("the ACU got exactly PRESET 120 60 0 and STOP", [l for l in acu.lines_in if l not in ("SUBSCRIBE 10", "PING")]
          == ["PRESET 120 60 0", "STOP"], acu.lines_in)
    check("control enabled: a WebSocket from another site's page is refused (403)", foreign == 403, foreign)


async def planned_reply_test():
    # The ACU answers a PING at once, before a PRESET whose plan is still being made: the gateway sends
    # no PING while a reply is awaited, so the page gets the PRESET's own reply.
    acu = FakeAcu(0, preset_delay_s=1.0)
    server = await asyncio.start_server(acu.handle, "127.0.0.1", 0)
    acu_port = server.sockets[0].getsockname()[1]
    web_port = free_port()
    gw, banner = await run_gateway(["--acu", "127.0.0.1:%d" % acu_port, "--listen", "127.0.0.1:%d" % web_port,
                                    "--control", "--ping-s", "0.1"])
    reply = None
    try:
        await asyncio.sleep(0.5)
        async with aiohttp.ClientSession() as sess:
            async with sess.ws_connect("http://127.0.0.1:%d/ws" % web_port) as ws:
                await ws.send_str(json.dumps({"type": "cmd", "id": 1, "verb": "PRESET", "args": ["120", "60", "0"]}))
                async for m in ws:
                    msg = json.loads(m.data)
                    if msg["type"] == "reply":
                        reply = msg["reply"]
                        break
    finally:
        gw.terminate()
        await gw.wait()
        server.close()
    check("a PRESET replied 1 s late, PINGs every 0.1 s: the page gets the PRESET's reply", reply == "OK PRESET", reply)
    check("PINGs were sent before the PRESET (the keepalive runs)", acu.lines_in.count("PING") >= 2, acu.lines_in[:8])


def unit_tests():
    q = hexview.ClientQueue.__new__(hexview.ClientQueue)
    import collections
    q.q, q.cap, q.dropped, q.sent = collections.deque(), 3, 0, 0
    q.ready = type("E", (), {"set": lambda s: None, "clear": lambda s: None})()
    for k in range(5):
        q.put(k)
    check("queue: drop oldest, keep the newest 3", list(q.q) == [2, 3, 4] and q.dropped == 2, (list(q.q), q.dropped))
    r = hexview.parse_tlm("TLM utc=1.5 mode=track len=1,2,3 faults=0x00000010 safety=Normal")
    check("TLM parse: numbers, lists, hex, words", r == {"utc": 1.5, "mode": "track", "len": [1.0, 2.0, 3.0], "faults": 16,
                                                          "safety": "Normal"}, r)
    good = subprocess.run([os.path.join(BUILD, "hextool"), "geometry"], capture_output=True, text=True).stdout
    g = hexview.parse_geometry(good, "x")
    check("geometry: hextool's default parses", g["leg_min_m"] == 2.8 and g["leg_max_m"] == 6.2 and len(g["base"]) == 6)
    bad = good.replace("platform 4 ", "platform 4 x")
    try:
        hexview.parse_geometry(bad, "my.geom")
        check("geometry: a bad number is named with FILE:LINE", False, "accepted")
    except hexview.GeometryError as e:
        line = 1 + next(i for i, l in enumerate(bad.splitlines()) if l.startswith("platform 4"))
        check("geometry: a bad number is named with FILE:LINE", str(e).startswith("my.geom:%d:" % line), e)
    try:
        hexview.parse_geometry("\n".join(l for l in good.splitlines() if not l.startswith("base 3")), "g2")
        check("geometry: a missing joint is named", False, "accepted")
    except hexview.GeometryError as e:
        check("geometry: a missing joint is named", "base joint 3 missing" in str(e), e)
    with tempfile.TemporaryDirectory() as d:
        p = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "host-sim", "hexview", "hexview.py"), "--geometry", d,
                            "--modules", os.path.join(BUILD, "npm", "node_modules")], capture_output=True, text=True)
        check("--geometry DIR: exit 2, 'not a regular file'", p.returncode == 2 and "not a regular file" in p.stderr, p.stderr.strip())
    p = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "host-sim", "hexview", "hexview.py"), "--listen", "localhost:80"],
                       capture_output=True, text=True)
    check("--listen not A.B.C.D:PORT: exit 2 naming it", p.returncode == 2 and "--listen is not A.B.C.D:PORT" in p.stderr, p.stderr.strip())


async def main():
    unit_tests()
    await slow_client_test()
    await control_test()
    await planned_reply_test()


asyncio.run(main())
print("gateway: %d passed, %d failed" % (passed, failed))
sys.exit(1 if failed else 0)
