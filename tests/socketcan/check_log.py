#!/usr/bin/python3
"""Checks the candump log of the SocketCAN test (tests/socketcan/run.sh): NMT/SDO boot sequence, SYNC
period and jitter, PDO contents (commanded velocities vs reported positions), and the stop after the
nodes die. Prints figures and the summary line "socketcan: N passed, M failed"."""
import re, statistics, sys

log, console = sys.argv[1], sys.argv[2]
passed = failed = 0
def check(ok, what):
    global passed, failed
    if ok: passed += 1
    else: failed += 1; print("FAIL:", what)

frames = []  # (t, iface, id, bytes)
for line in open(log, errors="replace"):
    m = re.match(r"\((\d+\.\d{6})\) (\S+) ([0-9A-F]{3}|[0-9A-F]{8})#([0-9A-F]*)$", line.strip())
    if m: frames.append((float(m.group(1)), m.group(2), int(m.group(3), 16), bytes.fromhex(m.group(4))))
check(len(frames) > 1000, "log has frames (%d)" % len(frames))
con = open(console, errors="replace").read().replace("\r", "")
if not frames:
    print("socketcan: %d passed, %d failed" % (passed, failed + 1)); sys.exit(1)
t0 = frames[0][0]
can0 = [f for f in frames if f[1] == "vcan0"]
can1 = [f for f in frames if f[1] == "vcan1"]

# 1. Boot: reset communication, mode CSV written to each drive, every node started.
check(any(f[2] == 0 and f[3] == b"\x82\x00" for f in can0), "NMT reset communication on vcan0")
for n in range(1, 7):
    check(any(f[2] == 0x600 + n and f[3][:5] == bytes([0x2F, 0x60, 0x60, 0x00, 0x09]) for f in can0), "0x6060 = 9 to drive %d" % n)
    check(any(f[2] == 0x580 + n and f[3][:4] == bytes([0x60, 0x60, 0x60, 0x00]) for f in can0), "drive %d acknowledged 0x6060" % n)
    check(any(f[2] == 0 and f[3] == bytes([1, n]) for f in can0), "NMT start drive %d" % n)
for n in list(range(0x11, 0x17)) + [0x20, 0x21]:
    check(any(f[2] == 0 and f[3] == bytes([1, n]) for f in can1), "NMT start node 0x%02X on vcan1" % n)
sdo = sum(1 for f in frames if 0x601 <= f[2] <= 0x67F)
print("socketcan: boot: %d SDO requests, first SYNC at %.3f s" % (sdo, next(f[0] for f in can0 if f[2] == 0x80) - t0))

# 2. SYNC period on vcan0 while the nodes were alive.
last_hb = max(f[0] for f in can0 if 0x701 <= f[2] <= 0x706)
syncs = [f[0] for f in can0 if f[2] == 0x80 and f[0] <= last_hb]
d = [(b - a) * 1e3 for a, b in zip(syncs, syncs[1:])]
mean = statistics.mean(d); sd = statistics.pstdev(d)
p99 = sorted(abs(x - 5.0) for x in d)[int(0.99 * len(d))]
print("socketcan: SYNC period mean %.4f ms, jitter sd %.3f ms, p99 |dev| %.3f ms, max %.3f ms (%d periods)" % (mean, sd, p99, max(d), len(d)))
check(abs(mean - 5.0) < 0.5, "SYNC mean period 5 ms within 10 %% (%.4f; missed ticks under emulation raise it)" % mean)
per_cycle = len([f for f in frames if syncs[0] <= f[0] <= syncs[-1]]) / max(1, len(syncs))
print("socketcan: frames per 5 ms cycle (both buses): %.1f" % per_cycle)

# 3. PDOs: drive 1's commanded velocity (RPDO 0x201) integrates to its reported position (TPDO 0x181).
mpc = 0.020 / 10.67 / 8192
rp = [(f[0], int.from_bytes(f[3][0:2], "little"), int.from_bytes(f[3][2:6], "little", signed=True)) for f in can0 if f[2] == 0x201 and len(f[3]) == 7]
tp = [(f[0], int.from_bytes(f[3][0:2], "little"), int.from_bytes(f[3][2:6], "little", signed=True)) for f in can0 if f[2] == 0x181 and len(f[3]) == 7]
moving = [r for r in rp if r[1] & 0x0F == 0x0F and r[2] != 0]
check(len(moving) > 100, "RPDOs with Enable operation and a velocity (%d)" % len(moving))
check(any(t[1] & 0x6F == 0x27 for t in tp), "TPDO statusword Operation enabled")
if moving:
    a, b = moving[0][0], moving[-1][0]
    cmd = sum(r[2] for r in rp if a <= r[0] <= b) * 0.005
    p = [t for t in tp if a <= t[0] <= b + 0.01]
    moved = p[-1][2] - p[0][2]
    print("socketcan: drive 1: commanded %.0f counts, reported %.0f counts (%.1f mm)" % (cmd, moved, moved * mpc * 1e3))
    check(abs(moved) > 1000 and abs(moved - cmd) < 0.05 * abs(cmd) + 500, "reported positions follow the commanded velocities")
    check(max(abs(r[2]) for r in rp) * mpc <= 0.0201, "velocities within 20 mm/s")

# 4. After the nodes die: hexacu reports the loss and stops within three heartbeat periods (150 ms).
last_node = max(f[0] for f in frames if 0x181 <= f[2] <= 0x1A0 or 0x701 <= f[2] <= 0x720)
stop = [f[0] for f in can0 if f[2] == 0 and f[3] == b"\x02\x00" and f[0] > last_node]
qs = [f[0] for f in can0 if f[2] == 0x201 and f[0] > last_node and int.from_bytes(f[3][0:2], "little") == 0x0002]
check("heartbeat lost" in con and "hexacu exit 3" in con, "hexacu reported the heartbeat loss and exited 3")
check("hexacu: TCS interface on 127.0.0.1:7700" in con, "hexacu served its TCS on 127.0.0.1:7700 by default")
if stop:
    lat = (stop[0] - last_node) * 1e3
    print("socketcan: last node frame -> NMT stop all: %.1f ms (quick stop RPDO at %.1f ms)" % (lat, ((qs[0] - last_node) * 1e3) if qs else -1))
    check(lat <= 150 + 25, "stopped within three heartbeat periods (%.1f ms)" % lat)
else:
    check(False, "NMT stop after the nodes died")
m = re.search(r"boot done in ([0-9.]+) s", con)
if m: print("socketcan: CANopen boot (reset to all operational) %s s" % m.group(1))
print("socketcan: %d passed, %d failed" % (passed, failed))
sys.exit(1 if failed else 0)
